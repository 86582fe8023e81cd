// Traversal of the compressed 8-wide BVH (GpuWideNode; Ylitie, Karras and Laine, "Efficient
// Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017). A node holds
// its eight children's boxes as 8-bit grid coordinates against its own frame: 80 bytes for
// eight boxes, 2.5 words a box against the binary tree's 8. On lavapipe a ray's cost
// follows the words each lane loads (README, Performance), and on GPUs the bytes moved.
//
// A ray pops a node, tests its eight slots, tests the primitives of the leaf slots it
// enters at once (so their hits shorten the ray before it goes deeper), and pushes the
// interior slots it enters, nearest on top, each with its entry distance; a popped entry
// farther than the closest hit so far is skipped. Unbounded planes are tested before the
// tree, as in bvh.wgsl. Mesh instances are leaves of the top-level tree whose BLAS is a
// wide tree of its own in the same buffer.

struct WideNode {
    origin: vec3f,
    // Bytes 0-2: exponents of the x, y, z grid steps, biased by 127; byte 3: interior mask.
    exponents_imask: u32,
    child_base: u32,
    prim_base: u32,
    // Byte per slot: leaf (first primitive offset << 3 | count), interior (child offset),
    // or 0 for an empty slot that is not interior.
    slot_meta: vec2u,
    q_lo_x: vec2u,
    q_lo_y: vec2u,
    q_lo_z: vec2u,
    q_hi_x: vec2u,
    q_hi_y: vec2u,
    q_hi_z: vec2u,
}

@group(SCENE_GROUP) @binding(NODES_BINDING) var wide_node_records: texture_2d<u32>;
@group(SCENE_GROUP) @binding(PRIM_REFS_BINDING) var prim_ref_records: texture_2d<u32>;

// Node `i`: five texels, its words in GpuWideNode's order.
fn wide_node(i: u32) -> WideNode {
    let a = record_texel(wide_node_records, 5u * i);
    let b = record_texel(wide_node_records, 5u * i + 1u);
    let c = record_texel(wide_node_records, 5u * i + 2u);
    let d = record_texel(wide_node_records, 5u * i + 3u);
    let e = record_texel(wide_node_records, 5u * i + 4u);
    return WideNode(bitcast<vec3f>(a.xyz), a.w, b.x, b.y, b.zw, c.xy, c.zw, d.xy, d.zw, e.xy, e.zw);
}

// Primitive ref `i`: four to a texel.
fn prim_ref(i: u32) -> u32 {
    return record_word(prim_ref_records, i);
}

// Pending interior nodes and their entry distances.
struct WideStack {
    node: array<u32, WIDE_STACK_SIZE>,
    t: array<f32, WIDE_STACK_SIZE>,
    size: u32,
}

fn slot_byte(v: vec2u, slot: u32) -> u32 {
    return (select(v.x, v.y, slot >= 4u) >> ((slot & 3u) * 8u)) & 0xffu;
}

// The grid step 2^e per axis, exactly: the biased exponent put in an f32's exponent field.
fn wide_steps(n: WideNode) -> vec3f {
    let e = n.exponents_imask;
    return vec3f(bitcast<f32>((e & 0xffu) << 23u), bitcast<f32>(((e >> 8u) & 0xffu) << 23u), bitcast<f32>(((e >> 16u) & 0xffu) << 23u));
}

// Entry distance of the ray into slot `slot`'s box, or F32_MAX when it misses. The box is
// decoded as origin + step · q in f32 (the product is exact; the builder checked that the
// one rounding of the sum leaves the child inside), then tested with the robust slab test
// of bvh.wgsl (Ize, JCGT 2013).
fn wide_slot_entry(n: WideNode, steps: vec3f, slot: u32, origin: vec3f, inv_d: vec3f, t_min: f32, t_max: f32) -> f32 {
    let q_lo = vec3f(f32(slot_byte(n.q_lo_x, slot)), f32(slot_byte(n.q_lo_y, slot)), f32(slot_byte(n.q_lo_z, slot)));
    let q_hi = vec3f(f32(slot_byte(n.q_hi_x, slot)), f32(slot_byte(n.q_hi_y, slot)), f32(slot_byte(n.q_hi_z, slot)));
    let t0 = (n.origin + steps * q_lo - origin) * inv_d;
    let t1 = (n.origin + steps * q_hi - origin) * inv_d;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let t_near = max(max(max(lo.x, lo.y), lo.z), t_min);
    let t_far = min(min(min(hi.x, hi.y), hi.z), t_max) * 1.0000004;
    return select(F32_MAX, t_near, t_near <= t_far);
}

fn wide_push(stack: ptr<function, WideStack>, node: u32, t: f32) {
    (*stack).node[(*stack).size] = node;
    (*stack).t[(*stack).size] = t;
    (*stack).size += 1u;
}

// What visiting a node gives: the leaf slots the ray enters, and the nearest interior
// child it enters (NONE if none), which the ray goes on with; the others are pushed.
struct WideVisit {
    leaves: u32,
    next: u32,
    t_next: f32,
    // The node's primitive base and slot bytes, which give its leaves' ranges.
    prim_base: u32,
    slot_meta: vec2u,
}

// Tests the slots of node `index` (see WideVisit).
fn wide_visit(index: u32, origin: vec3f, inv_d: vec3f, t_min: f32, t_max: f32, stack: ptr<function, WideStack>) -> WideVisit {
    let n = wide_node(index);
    let steps = wide_steps(n);
    let imask = n.exponents_imask >> 24u;
    var leaves = 0u;
    var next = NONE;
    var t_next = F32_MAX;
    for (var slot = 0u; slot < 8u; slot++) {
        let m = slot_byte(n.slot_meta, slot);
        let interior = ((imask >> slot) & 1u) != 0u;
        if m == 0u && !interior {
            continue;
        }
        let t = wide_slot_entry(n, steps, slot, origin, inv_d, t_min, t_max);
        if t == F32_MAX {
            continue;
        }
        if !interior {
            leaves |= 1u << slot;
        } else if t < t_next {
            if next != NONE {
                wide_push(stack, next, t_next);
            }
            next = n.child_base + m;
            t_next = t;
        } else {
            wide_push(stack, n.child_base + m, t);
        }
    }
    return WideVisit(leaves, next, t_next, n.prim_base, n.slot_meta);
}

// The next pending node the ray can still reach before `t_max`, or NONE.
fn wide_pop(stack: ptr<function, WideStack>, t_max: f32) -> u32 {
    while (*stack).size > 0u {
        (*stack).size -= 1u;
        if (*stack).t[(*stack).size] < t_max {
            return (*stack).node[(*stack).size];
        }
    }
    return NONE;
}

// The range of primitive refs of leaf slot `slot` of the visited node: (first, count).
fn wide_leaf(visit: WideVisit, slot: u32) -> vec2u {
    let m = slot_byte(visit.slot_meta, slot);
    return vec2u(visit.prim_base + (m >> 3u), m & 7u);
}

//#if instances
// Tests the triangles of instance `index` through its BLAS, with the ray in the mesh's
// object space (direction not renormalised, so t is the same in both spaces).
fn intersect_instance(index: u32, render_ray: Ray, t_min: f32, hit: ptr<function, Hit>, any_hit: bool) -> bool {
    let inst = instance_record(index);
    let ray = Ray(affine_point(inst.object_from_render, render_ray.origin), affine_vector(inst.object_from_render, render_ray.direction));
    let inv_d = safe_inverse(ray.direction);
    let tri_ray = triangle_ray(ray);
    var found = false;
    var stack: WideStack;
    stack.size = 0u;
    var node = inst.root;
    loop {
        let visit = wide_visit(node, ray.origin, inv_d, t_min, (*hit).t, &stack);
        var leaves = visit.leaves;
        while leaves != 0u {
            let range = wide_leaf(visit, firstTrailingBit(leaves));
            leaves &= leaves - 1u;
            for (var i = range.x; i < range.x + range.y; i++) {
                if intersect_triangle(prim_ref(i), tri_ray, t_min, hit) {
                    (*hit).instance = index;
                    found = true;
                    if any_hit {
                        return true;
                    }
                }
            }
        }
        node = select(NONE, visit.next, visit.t_next < (*hit).t);
        if node == NONE {
            node = wide_pop(&stack, (*hit).t);
        }
        if node == NONE {
            break;
        }
    }
    return found;
}
//#endif

// Closest hit in (t_min, t_max), or with `any_hit` the first one found (shadow rays).
fn traverse(ray: Ray, t_min: f32, t_max: f32, any_hit: bool) -> Hit {
    var hit = Hit(t_max, NONE, vec2f(0.0), NONE);
//#if planes
    if intersect_planes(ray, t_min, &hit, any_hit) {
        return hit;
    }
//#endif
    if scene_info.bvh_node_count == 0u {
        return hit;
    }
    let pre = prepare_ray(ray);
    var stack: WideStack;
    stack.size = 0u;
    var node = 0u;
    loop {
        let visit = wide_visit(node, ray.origin, pre.inv_direction, t_min, hit.t, &stack);
        var leaves = visit.leaves;
        while leaves != 0u {
            let range = wide_leaf(visit, firstTrailingBit(leaves));
            leaves &= leaves - 1u;
            for (var i = range.x; i < range.x + range.y; i++) {
                if intersect_ref(prim_ref(i), ray, pre, t_min, &hit, any_hit) && any_hit {
                    return hit;
                }
            }
        }
        node = select(NONE, visit.next, visit.t_next < hit.t);
        if node == NONE {
            node = wide_pop(&stack, hit.t);
        }
        if node == NONE {
            break;
        }
    }
    return hit;
}
