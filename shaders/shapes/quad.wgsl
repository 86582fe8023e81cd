// The square [-1, 1]² of the plane y = 0 (x and z), normal +y, in its anchored frame
// (shapes/frame.wgsl): the plane y = 0 again, since the anchor (the camera clamped into
// the square) lies on it, bounded by the slabs [-1 - a, 1 - a] · 2^e in x and z.

fn intersect_unit_quad(o: vec3f, d: vec3f, a: vec3f, e: i32, t_min: f32, t_max: f32) -> f32 {
    if d.y == 0.0 {
        return -1.0;
    }
    let t = -o.y / d.y;
    if !(t > t_min && t < t_max) {
        return -1.0;
    }
    let p = (o + t * d).xz;
    let lo = ldexp(vec2f(-1.0) - a.xz, vec2i(e));
    let hi = ldexp(vec2f(1.0) - a.xz, vec2i(e));
    if any(p < lo) || any(p > hi) {
        return -1.0;
    }
    return t;
}

// A hit at frame point p_hit on the square with anchor a, scale 2^e; uv = ((x + 1)/2,
// (z + 1)/2), as on the box's faces of constant y.
fn unit_quad_surface(p_hit: vec3f, a: vec3f, e: i32) -> UnitSurface {
    var p = p_hit;
    p.y = 0.0;
    let q = ldexp(p, vec3i(-e)) + a;
    return UnitSurface(p, q, vec3f(0.0, 1.0, 0.0), (q.xz + 1.0) * 0.5, 0.0);
}

//#if anisotropic || image_textures
fn unit_quad_dp_duv() -> array<vec3f, 2> {
    return array<vec3f, 2>(vec3f(2.0, 0.0, 0.0), vec3f(0.0, 0.0, 2.0));
}
//#endif
