// The plane y = 0 (unbounded, tested outside the BVH).

fn intersect_unit_plane(o: vec3f, d: vec3f, t_min: f32, t_max: f32) -> f32 {
    if d.y == 0.0 {
        return -1.0;
    }
    let t = -o.y / d.y;
    if t > t_min && t < t_max {
        return t;
    }
    return -1.0;
}

// A hit at frame point p_hit on the plane with anchor a, scale 2^e. The anchor is on the
// plane (a.y = 0): it shifts only uv.
fn unit_plane_surface(p_hit: vec3f, a: vec3f, e: i32) -> UnitSurface {
    var p = p_hit;
    p.y = 0.0;
    let q = ldexp(p, vec3i(-e)) + a;
    return UnitSurface(p, q, vec3f(0.0, 1.0, 0.0), q.xz, 0.0);
}

//#if anisotropic || image_textures
// dp/du and dp/dv of the plane's uv = (x, z).
fn unit_plane_dp_duv() -> array<vec3f, 2> {
    return array<vec3f, 2>(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0));
}
//#endif
