// The unit sphere. Discriminant in the form of Haines et al., "Precision Improvements for
// Ray/Sphere Intersection", Ray Tracing Gems ch. 7 (2019): r^2 - |f - (f.d)d|^2 avoids the
// cancellation of b^2 - 4ac, and q = -b - sign(b) sqrt(disc) gives both roots stably.

// Nearest t in (t_min, t_max) where o + t d meets the unit sphere, or -1.
fn intersect_unit_sphere(o: vec3f, d: vec3f, t_min: f32, t_max: f32) -> f32 {
    let len = length(d);
    let dn = d / len;
    let b = dot(o, dn);
    let f = o - b * dn;
    let disc = 1.0 - dot(f, f);
    if disc < 0.0 {
        return -1.0;
    }
    let q = -b - select(-1.0, 1.0, b >= 0.0) * sqrt(disc);
    if q == 0.0 {
        return -1.0;
    }
    let c = dot(o, o) - 1.0;
    let s0 = c / q;
    let s1 = q;
    let t0 = min(s0, s1) / len;
    let t1 = max(s0, s1) / len;
    if t0 > t_min && t0 < t_max {
        return t0;
    }
    if t1 > t_min && t1 < t_max {
        return t1;
    }
    return -1.0;
}

// u = 0.5 + atan2(z, x) / 2pi, v = 0.5 - asin(y) / pi.
fn unit_sphere_uv(n: vec3f) -> vec2f {
    let inv_two_pi = 0.15915494;
    let inv_pi = 0.31830989;
    return vec2f(0.5 + atan2(n.z, n.x) * inv_two_pi, 0.5 - asin(clamp(n.y, -1.0, 1.0)) * inv_pi);
}
