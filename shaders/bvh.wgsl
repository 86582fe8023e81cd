// Stack-based BVH traversal (GpuBvhNode, depth-first, first child adjacent). Both children
// are tested and the nearer one is visited first; the farther is pushed. Unbounded planes
// are tested before the tree so their hit distance prunes it. Mesh instances are leaves of
// this top-level tree that hold a BLAS: the mesh's own tree, walked the same way with the
// ray in the mesh's object space.
//
// "While-while" loops (Aila & Laine, HPG 2009): a ray descends interior nodes until it
// stands at a leaf, and only then tests primitives. Lanes of one SIMD group (lavapipe runs
// 8 invocations per 256-bit vector) then run the leaf code together instead of paying for
// both branches on every step (it measured faster than one if/else loop: README,
// Performance). Nodes are read as texels (common.wgsl, record_texel).

struct BvhNode {
    bounds_min: vec3f,
    left_or_first: u32,
    bounds_max: vec3f,
    count: u32,
}

@group(SCENE_GROUP) @binding(NODES_BINDING) var bvh_node_records: texture_2d<u32>;
@group(SCENE_GROUP) @binding(PRIM_REFS_BINDING) var prim_ref_records: texture_2d<u32>;

// Node `i`: two texels, its words in GpuBvhNode's order.
fn bvh_node(i: u32) -> BvhNode {
    let a = record_texel(bvh_node_records, 2u * i);
    let b = record_texel(bvh_node_records, 2u * i + 1u);
    return BvhNode(bitcast<vec3f>(a.xyz), a.w, bitcast<vec3f>(b.xyz), b.w);
}

// Primitive ref `i`: four to a texel.
fn prim_ref(i: u32) -> u32 {
    return record_word(prim_ref_records, i);
}

// Entry distance of the ray into a node's box, or F32_MAX when it misses (t_min, t_max).
// The far distance is widened by 1 + 2 gamma(3) so rounding never culls a box the ray
// touches: Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013.
fn node_entry(node: BvhNode, origin: vec3f, inv_d: vec3f, t_min: f32, t_max: f32) -> f32 {
    let t0 = (node.bounds_min - origin) * inv_d;
    let t1 = (node.bounds_max - origin) * inv_d;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let t_near = max(max(max(lo.x, lo.y), lo.z), t_min);
    let t_far = min(min(min(hi.x, hi.y), hi.z), t_max) * 1.0000004;
    return select(F32_MAX, t_near, t_near <= t_far);
}

fn pop_node(stack: ptr<function, array<u32, BVH_STACK_SIZE>>, sp: ptr<function, u32>) -> u32 {
    if *sp == 0u {
        return NONE;
    }
    *sp -= 1u;
    return (*stack)[*sp];
}

// From node `start`, descends through interior nodes (nearer child first, the farther one
// pushed, popping where the ray enters neither) to the next leaf the ray enters, whose
// record it leaves in `leaf`; NONE when the tree is done. A node is fetched once, as a
// child being tested (or when popped): its record says whether it is a leaf.
fn descend_to_leaf(start: u32, origin: vec3f, inv_d: vec3f, t_min: f32, t_max: f32, stack: ptr<function, array<u32, BVH_STACK_SIZE>>, sp: ptr<function, u32>, leaf: ptr<function, BvhNode>) -> u32 {
    var index = start;
    var node: BvhNode;
    if index != NONE {
        node = bvh_node(index);
    }
    loop {
        if index == NONE {
            return index;
        }
        if node.count > 0u {
            *leaf = node;
            return index;
        }
        let left = index + 1u;
        let right = node.left_or_first;
        let left_node = bvh_node(left);
        let right_node = bvh_node(right);
        let t_left = node_entry(left_node, origin, inv_d, t_min, t_max);
        let t_right = node_entry(right_node, origin, inv_d, t_min, t_max);
        if t_left == F32_MAX && t_right == F32_MAX {
            index = pop_node(stack, sp);
            if index != NONE {
                node = bvh_node(index);
            }
        } else if t_right == F32_MAX {
            index = left;
            node = left_node;
        } else if t_left == F32_MAX {
            index = right;
            node = right_node;
        } else {
            let left_first = t_left <= t_right;
            index = select(right, left, left_first);
            node = right_node;
            if left_first {
                node = left_node;
            }
            (*stack)[*sp] = select(left, right, left_first);
            *sp += 1u;
        }
    }
    return NONE;
}

//#if instances
// Tests the triangles of instance `index` through its BLAS, with the ray in the mesh's
// object space (direction not renormalised, so t is the same in both spaces).
fn intersect_instance(index: u32, render_ray: Ray, t_min: f32, hit: ptr<function, Hit>, any_hit: bool) -> bool {
    let inst = instance_record(index);
    let ray = Ray(affine_point(inst.object_from_render, render_ray.origin), affine_vector(inst.object_from_render, render_ray.direction));
    let inv_d = safe_inverse(ray.direction);
    let tri_ray = triangle_ray(ray);
    if node_entry(bvh_node(inst.root), ray.origin, inv_d, t_min, (*hit).t) == F32_MAX {
        return false;
    }
    var found = false;
    var stack: array<u32, BVH_STACK_SIZE>;
    var sp = 0u;
    var node = inst.root;
    loop {
        var leaf: BvhNode;
        node = descend_to_leaf(node, ray.origin, inv_d, t_min, (*hit).t, &stack, &sp, &leaf);
        if node == NONE {
            break;
        }
        for (var i = leaf.left_or_first; i < leaf.left_or_first + leaf.count; i++) {
            if intersect_triangle(prim_ref(i), tri_ray, t_min, hit) {
                (*hit).instance = index;
                found = true;
                if any_hit {
                    return true;
                }
            }
        }
        node = pop_node(&stack, &sp);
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
    if node_entry(bvh_node(0u), ray.origin, pre.inv_direction, t_min, hit.t) == F32_MAX {
        return hit;
    }
    var stack: array<u32, BVH_STACK_SIZE>;
    var sp = 0u;
    var index = 0u;
    loop {
        var leaf: BvhNode;
        index = descend_to_leaf(index, ray.origin, pre.inv_direction, t_min, hit.t, &stack, &sp, &leaf);
        if index == NONE {
            break;
        }
        for (var i = leaf.left_or_first; i < leaf.left_or_first + leaf.count; i++) {
            if intersect_ref(prim_ref(i), ray, pre, t_min, &hit, any_hit) && any_hit {
                return hit;
            }
        }
        index = pop_node(&stack, &sp);
    }
    return hit;
}
