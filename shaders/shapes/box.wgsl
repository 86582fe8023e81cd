// The cube [-1, 1]^3 in its anchored frame (shapes/frame.wgsl): slabs [-1 - a, 1 - a] scaled by
// 2^e. The anchor is the camera clamped into the cube, so the faces nearest the camera
// are the slab bounds it was clamped to, where 1 - a is exactly 0. Slab test in the frame
// (safe_inverse is in common.wgsl).

// The cube's slab bounds in the frame: (lower, upper).
fn unit_box_slabs(a: vec3f, e: i32) -> array<vec3f, 2> {
    return array<vec3f, 2>(ldexp(vec3f(-1.0) - a, vec3i(e)), ldexp(vec3f(1.0) - a, vec3i(e)));
}

fn intersect_unit_box(o: vec3f, d: vec3f, lo_slab: vec3f, hi_slab: vec3f, t_min: f32, t_max: f32) -> f32 {
    let inv = safe_inverse(d);
    let t0 = (lo_slab - o) * inv;
    let t1 = (hi_slab - o) * inv;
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

// The face normal: the axis on which the point lies nearest a slab bound (in object space
// the axis where it lies furthest out), measured in the frame so that it stays exact
// next to the anchor.
fn unit_box_normal(p: vec3f, lo_slab: vec3f, hi_slab: vec3f) -> vec3f {
    let to_lo = abs(p - lo_slab);
    let to_hi = abs(hi_slab - p);
    let gap = min(to_lo, to_hi);
    let side = select(vec3f(-1.0), vec3f(1.0), to_hi <= to_lo);
    if gap.x <= gap.y && gap.x <= gap.z {
        return vec3f(side.x, 0.0, 0.0);
    }
    if gap.y <= gap.z {
        return vec3f(0.0, side.y, 0.0);
    }
    return vec3f(0.0, 0.0, side.z);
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

// A hit at frame point p_hit on the cube with anchor a, scale 2^e.
fn unit_box_surface(p_hit: vec3f, a: vec3f, e: i32) -> UnitSurface {
    let slabs = unit_box_slabs(a, e);
    let n = unit_box_normal(p_hit, slabs[0], slabs[1]);
    // Reproject onto the face: o + t d has an error that grows with t.
    let p = select(p_hit, select(slabs[0], slabs[1], n > vec3f(0.0)), n != vec3f(0.0));
    let q = select(ldexp(p, vec3i(-e)) + a, n, n != vec3f(0.0));
    return UnitSurface(p, q, n, unit_box_uv(q, n), 0.0);
}

//#if anisotropic || image_textures
// dp/du and dp/dv of unit_box_uv on the face with normal n: uv = (q.zy | q.xz | q.xy)
// with q = (p + 1) / 2.
fn unit_box_dp_duv(n: vec3f) -> array<vec3f, 2> {
    if n.x != 0.0 {
        return array<vec3f, 2>(vec3f(0.0, 0.0, 2.0), vec3f(0.0, 2.0, 0.0));
    }
    if n.y != 0.0 {
        return array<vec3f, 2>(vec3f(2.0, 0.0, 0.0), vec3f(0.0, 0.0, 2.0));
    }
    return array<vec3f, 2>(vec3f(2.0, 0.0, 0.0), vec3f(0.0, 2.0, 0.0));
}
//#endif
