// The cube [-1, 1]^3: slab test in object space (safe_inverse is in common.wgsl).

fn intersect_unit_box(o: vec3f, d: vec3f, t_min: f32, t_max: f32) -> f32 {
    let inv = safe_inverse(d);
    let t0 = (vec3f(-1.0) - o) * inv;
    let t1 = (vec3f(1.0) - o) * inv;
    let lo = min(t0, t1);
    let hi = max(t0, t1);
    let t_near = max(max(lo.x, lo.y), lo.z);
    let t_far = min(min(hi.x, hi.y), hi.z);
    if t_near > t_far {
        return -1.0;
    }
    if t_near > t_min && t_near < t_max {
        return t_near;
    }
    if t_far > t_min && t_far < t_max {
        return t_far;
    }
    return -1.0;
}

// The face normal: the axis on which the point lies furthest out.
fn unit_box_normal(p: vec3f) -> vec3f {
    let a = abs(p);
    if a.x >= a.y && a.x >= a.z {
        return vec3f(sign(p.x), 0.0, 0.0);
    }
    if a.y >= a.z {
        return vec3f(0.0, sign(p.y), 0.0);
    }
    return vec3f(0.0, 0.0, sign(p.z));
}

// Per face: |x| = 1 -> ((z+1)/2, (y+1)/2); |y| = 1 -> ((x+1)/2, (z+1)/2); else ((x+1)/2, (y+1)/2).
fn unit_box_uv(p: vec3f, n: vec3f) -> vec2f {
    let q = (p + 1.0) * 0.5;
    if n.x != 0.0 {
        return q.zy;
    }
    if n.y != 0.0 {
        return q.xz;
    }
    return q.xy;
}
