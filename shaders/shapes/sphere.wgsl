// The unit sphere in its anchored frame (shapes/frame.wgsl): the anchor a is a point of the
// sphere, so in frame coordinates p (k = 2^e) the sphere is |p/k + a|^2 = |a|^2, i.e.
//   f(p) = |p|^2/k + 2 p.a = 0,
// the equation expanded so that the large terms (|a|^2 against 1) cancel exactly instead
// of in f32: near the anchor f is small where p is, and no coordinate carries the sphere's
// size. (Dropping |a|^2 - 1 makes the surface the sphere through the f32 anchor about the
// centre, radius |a| = 1 within an ulp.) For the ray p = o + s dn (dn unit, s = t |d|),
// divided by k so nothing scales with the size:
//   s^2/k + 2 beta s + gamma = 0, beta = dn.o/k + dn.a, gamma = |o|^2/k + 2 o.a.
// The discriminant beta^2 - gamma/k is formed as Haines et al. do ("Precision Improvements
// for Ray/Sphere Intersection", Ray Tracing Gems ch. 7, 2019) from the part of o across
// the ray, o_perp = o - (dn.o) dn, which cancels the (dn.o)^2 - |o|^2 of b^2 - 4ac
// analytically:
//   beta^2 - gamma/k = (dn.a)^2 - (2 a.o_perp + |o_perp|^2/k) / k,
// and q = -(beta + sign(beta) sqrt(disc)) gives both roots stably: s = gamma/q and q k.

// Nearest t in (t_min, t_max) where o + t d meets the sphere, or -1.
fn intersect_unit_sphere(o: vec3f, d: vec3f, a: vec3f, e: i32, t_min: f32, t_max: f32) -> f32 {
    let len = length(d);
    let dn = d / len;
    let o_along = dot(o, dn);
    let o_perp = o - o_along * dn;
    let a_along = dot(a, dn);
    let disc = a_along * a_along - ldexp(2.0 * dot(a, o_perp) + ldexp(dot(o_perp, o_perp), -e), -e);
    if disc < 0.0 {
        return -1.0;
    }
    let beta = ldexp(o_along, -e) + a_along;
    let q = -beta - select(-1.0, 1.0, beta >= 0.0) * sqrt(disc);
    if q == 0.0 {
        return -1.0;
    }
    let gamma = ldexp(dot(o, o), -e) + 2.0 * dot(o, a);
    let s0 = gamma / q;
    let s1 = ldexp(q, e);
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

// How far (per unit of |p|, in frame units) unit_sphere_reproject may leave p off the f32
// surface: f(p) = p.(p/k + 2a) is rounded within 4 ulps of |p|^2/k + 2|p| <= 4|p| (on the
// sphere |p|^2/k = -2 p.a <= 2|p|), and |grad f| / 2 = |p/k + a| = |a| ~ 1 there, so one
// Newton step lands within ~8 ulps of |p| of it, plus an ulp for the update: 12 ulps with
// margin for GPU arithmetic that is not correctly rounded. The second step removes the
// quadratic term of a far-off start (a grazing ray's t), so this bound is what is left.
const SPHERE_REPROJECT_ERROR: f32 = 7.1525574e-7;

// Two Newton steps of p towards f(p) = 0 along grad f = 2 (p/k + a): the radial
// projection of the unit-sphere code, written so that it never forms p/k + a - a.
fn unit_sphere_reproject(p_in: vec3f, a: vec3f, e: i32) -> vec3f {
    var p = p_in;
    for (var i = 0; i < 2; i++) {
        let g = ldexp(p, vec3i(-e)) + a;
        let f = dot(p, g + a);
        p -= (f / (2.0 * dot(g, g))) * g;
    }
    return p;
}

// u = 0.5 + atan2(z, x) / 2pi, v = 0.5 - asin(y) / pi.
fn unit_sphere_uv(n: vec3f) -> vec2f {
    let inv_two_pi = 0.15915494;
    let inv_pi = 0.31830989;
    return vec2f(0.5 + atan2(n.z, n.x) * inv_two_pi, 0.5 - asin(clamp(n.y, -1.0, 1.0)) * inv_pi);
}

// A hit at frame point p_hit on the sphere with anchor a, scale 2^e.
fn unit_sphere_surface(p_hit: vec3f, a: vec3f, e: i32) -> UnitSurface {
    // Reproject onto the sphere: removes the error of o + t d.
    let p = unit_sphere_reproject(p_hit, a, e);
    let n = normalize(ldexp(p, vec3i(-e)) + a);
    return UnitSurface(p, n, n, unit_sphere_uv(n), SPHERE_REPROJECT_ERROR * length(p));
}

//#if anisotropic || image_textures
// dp/du and dp/dv of unit_sphere_uv at p (the derivatives of the lecture's formulas):
// v = 1/2 - asin(y)/pi, so dp/dv = -pi dp/dtheta; dp/du is zero at the poles.
fn unit_sphere_dp_duv(p: vec3f) -> array<vec3f, 2> {
    let two_pi = 6.2831853;
    let around = two_pi * vec3f(-p.z, 0.0, p.x);
    let rho = length(p.xz);
    let radial = select(vec3f(0.0), vec3f(p.x, 0.0, p.z) / rho, rho > 0.0);
    return array<vec3f, 2>(around, -3.14159265 * (vec3f(0.0, rho, 0.0) - p.y * radial));
}
//#endif
