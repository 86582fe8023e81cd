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
// Performance). Nodes are read field by field so only the words used are loaded.

struct BvhNode {
    bounds_min: vec3f,
    left_or_first: u32,
    bounds_max: vec3f,
    count: u32,
}

@group(SCENE_GROUP) @binding(NODES_BINDING) var<storage, read> bvh_nodes: array<BvhNode>;
@group(SCENE_GROUP) @binding(PRIM_REFS_BINDING) var<storage, read> prim_refs: array<u32>;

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
// pushed, popping where the ray enters neither) to the next leaf the ray enters; NONE when
// the tree is done.
fn descend_to_leaf(start: u32, origin: vec3f, inv_d: vec3f, t_min: f32, t_max: f32, stack: ptr<function, array<u32, BVH_STACK_SIZE>>, sp: ptr<function, u32>) -> u32 {
    var index = start;
    loop {
        if index == NONE || bvh_nodes[index].count > 0u {
            return index;
        }
        let left = index + 1u;
        let right = bvh_nodes[index].left_or_first;
        let t_left = node_entry(bvh_nodes[left], origin, inv_d, t_min, t_max);
        let t_right = node_entry(bvh_nodes[right], origin, inv_d, t_min, t_max);
        if t_left == F32_MAX && t_right == F32_MAX {
            index = pop_node(stack, sp);
        } else if t_right == F32_MAX {
            index = left;
        } else if t_left == F32_MAX {
            index = right;
        } else {
            let left_first = t_left <= t_right;
            index = select(right, left, left_first);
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
    let inst = instances[index];
    let ray = Ray(affine_point(inst.object_from_render, render_ray.origin), affine_vector(inst.object_from_render, render_ray.direction));
    let inv_d = safe_inverse(ray.direction);
    let tri_ray = triangle_ray(ray);
    if node_entry(bvh_nodes[inst.root], ray.origin, inv_d, t_min, (*hit).t) == F32_MAX {
        return false;
    }
    var found = false;
    var stack: array<u32, BVH_STACK_SIZE>;
    var sp = 0u;
    var node = inst.root;
    loop {
        node = descend_to_leaf(node, ray.origin, inv_d, t_min, (*hit).t, &stack, &sp);
        if node == NONE {
            break;
        }
        let first = bvh_nodes[node].left_or_first;
        for (var i = first; i < first + bvh_nodes[node].count; i++) {
            if intersect_triangle(prim_refs[i], tri_ray, t_min, hit) {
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
    if node_entry(bvh_nodes[0], ray.origin, pre.inv_direction, t_min, hit.t) == F32_MAX {
        return hit;
    }
    var stack: array<u32, BVH_STACK_SIZE>;
    var sp = 0u;
    var index = 0u;
    loop {
        index = descend_to_leaf(index, ray.origin, pre.inv_direction, t_min, hit.t, &stack, &sp);
        if index == NONE {
            break;
        }
        let first = bvh_nodes[index].left_or_first;
        for (var i = first; i < first + bvh_nodes[index].count; i++) {
            if intersect_ref(prim_refs[i], ray, pre, t_min, &hit, any_hit) && any_hit {
                return hit;
            }
        }
        index = pop_node(&stack, &sp);
    }
    return hit;
}
