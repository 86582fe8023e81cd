// Stack-based BVH traversal (GpuBvhNode, depth-first, first child adjacent). Both children
// are tested and the nearer one is visited first; the farther is pushed. Unbounded planes
// are tested before the tree so their hit distance prunes it.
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

@group(1) @binding(0) var<storage, read> bvh_nodes: array<BvhNode>;
@group(1) @binding(1) var<storage, read> prim_refs: array<u32>;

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

// Closest hit in (t_min, t_max), or with `any_hit` the first one found (shadow rays).
fn traverse(ray: Ray, t_min: f32, t_max: f32, any_hit: bool) -> Hit {
    var hit = Hit(t_max, NONE, vec2f(0.0));
//#if planes
    for (var i = 0u; i < scene_info.plane_count; i++) {
        if intersect_shape(scene_info.bounded_shape_count + i, ray, t_min, &hit) && any_hit {
            return hit;
        }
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
        // Descend through interior nodes until this ray stands at a leaf.
        var count = bvh_nodes[index].count;
        loop {
            if count > 0u {
                break;
            }
            let left = index + 1u;
            let right = bvh_nodes[index].left_or_first;
            let t_left = node_entry(bvh_nodes[left], ray.origin, pre.inv_direction, t_min, hit.t);
            let t_right = node_entry(bvh_nodes[right], ray.origin, pre.inv_direction, t_min, hit.t);
            if t_left == F32_MAX && t_right == F32_MAX {
                if sp == 0u {
                    return hit;
                }
                sp -= 1u;
                index = stack[sp];
            } else if t_right == F32_MAX {
                index = left;
            } else if t_left == F32_MAX {
                index = right;
            } else {
                let left_first = t_left <= t_right;
                index = select(right, left, left_first);
                stack[sp] = select(left, right, left_first);
                sp += 1u;
            }
            count = bvh_nodes[index].count;
        }
        let first = bvh_nodes[index].left_or_first;
        for (var i = first; i < first + count; i++) {
            if intersect_ref(prim_refs[i], ray, pre, t_min, &hit) && any_hit {
                return hit;
            }
        }
        if sp == 0u {
            break;
        }
        sp -= 1u;
        index = stack[sp];
    }
    return hit;
}
