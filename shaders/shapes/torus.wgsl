// The torus about the y axis with major radius 1 and minor radius k (0 < k <= 1), exact
// ray intersection in f32. Three steps keep it accurate where a closed-form quartic
// solver (Ferrari) falls apart in single precision:
// 1. The ray origin moves onto the bounding sphere (radius 1 + k) before the quartic is
//    formed, so every coefficient is O(1) however far the camera is (POV-Ray's torus
//    does the same).
// 2. Roots are isolated by the critical points of the quartic: the roots of its
//    derivative cubic, themselves isolated by the roots of the quadratic below that. On
//    each interval where the quartic is monotone there is at most one root, found by
//    Newton steps safeguarded by bisection. Yuksel, "High-Performance Polynomial Root
//    Finding for Graphics", HPG 2022.
// 3. Signs and Newton steps use the factored implicit function (rho - 1)^2 + y^2 - k^2,
//    which has the quartic's roots and sign but none of its cancellation, and the final
//    root is polished with Newton steps on the exact distance from the original origin.

// (rho - 1)^2 + y^2 - k^2: negative inside the tube. The quartic equals this times
// (rho + 1)^2 + y^2 - k^2 > 0, so both have the same roots and sign.
fn torus_implicit(p: vec3f, k: f32) -> f32 {
    let ring = length(p.xz) - 1.0;
    return (ring - k) * (ring + k) + p.y * p.y;
}

// Derivative of torus_implicit along the unit direction d at p.
fn torus_implicit_slope(p: vec3f, d: vec3f) -> f32 {
    let rho = length(p.xz);
    let drho = select(0.0, dot(p.xz, d.xz) / rho, rho > 0.0);
    return 2.0 * ((rho - 1.0) * drho + p.y * d.y);
}

// Exact signed distance to the torus (Hart 1996): its slope along a ray is at most 1.
fn torus_distance(p: vec3f, k: f32) -> f32 {
    return length(vec2f(length(p.xz) - 1.0, p.y)) - k;
}

// The point of the unit ring nearest p (the centre line of the tube).
fn torus_ring_point(p: vec3f) -> vec3f {
    let rho = length(p.xz);
    if rho > 0.0 {
        return vec3f(p.x / rho, 0.0, p.z / rho);
    }
    return vec3f(1.0, 0.0, 0.0);
}

// The quartic's derivative divided by 4, with c = (c0, c1, c2, c3) of
// u^4 + c3 u^3 + c2 u^2 + c1 u + c0.
fn torus_cubic(c: vec4f, u: f32) -> f32 {
    return ((u + 0.75 * c.w) * u + 0.5 * c.z) * u + 0.25 * c.y;
}

fn torus_cubic_slope(c: vec4f, u: f32) -> f32 {
    return (3.0 * u + 1.5 * c.w) * u + 0.5 * c.z;
}

// A bracket [a, b] around one root, the current estimate u, and the sign of the
// function at a.
struct RootBracket {
    a: f32,
    b: f32,
    u: f32,
    fa_negative: bool,
}

fn root_bracket(a: f32, b: f32, fa: f32) -> RootBracket {
    return RootBracket(a, b, 0.5 * (a + b), fa < 0.0);
}

// One Newton step safeguarded by bisection, given f and its slope at u: the bracket
// shrinks to the side of u holding the root, and a step that leaves it is replaced by
// the midpoint. True once u has converged.
fn newton_bisection_step(r: ptr<function, RootBracket>, f: f32, slope: f32) -> bool {
    if f == 0.0 {
        return true;
    }
    if (f < 0.0) == (*r).fa_negative {
        (*r).a = (*r).u;
    } else {
        (*r).b = (*r).u;
    }
    var next = (*r).u - f / slope;
    if !(next > (*r).a && next < (*r).b) {
        next = 0.5 * ((*r).a + (*r).b);
    }
    let done = next == (*r).u || (*r).b - (*r).a <= 1e-7 * max(abs((*r).u), 1.0);
    (*r).u = next;
    return done;
}

// A root of the cubic in [a, b], given a sign change there.
fn torus_cubic_root(c: vec4f, a: f32, b: f32) -> f32 {
    var r = root_bracket(a, b, torus_cubic(c, a));
    for (var i = 0; i < 40; i++) {
        if newton_bisection_step(&r, torus_cubic(c, r.u), torus_cubic_slope(c, r.u)) {
            break;
        }
    }
    return r.u;
}

// The root of torus_implicit along p + u d in [a, b], given a sign change there.
fn torus_root(p: vec3f, d: vec3f, k: f32, a: f32, b: f32) -> f32 {
    var r = root_bracket(a, b, torus_implicit(p + a * d, k));
    for (var i = 0; i < 40; i++) {
        let q = p + r.u * d;
        if newton_bisection_step(&r, torus_implicit(q, k), torus_implicit_slope(q, d)) {
            break;
        }
    }
    return r.u;
}

// Nearest t in (t_min, t_max) where o + t d meets the torus of minor radius k, or -1.
fn intersect_unit_torus(o: vec3f, d: vec3f, k: f32, t_min: f32, t_max: f32) -> f32 {
    let len = length(d);
    let dn = d / len;
    // Bounding sphere of radius 1 + k, in the stable form of intersect_unit_sphere.
    let b = dot(o, dn);
    let f = o - b * dn;
    let bound = 1.0 + k;
    let disc = bound * bound - dot(f, f);
    if disc < 0.0 {
        return -1.0;
    }
    // A margin outside the sphere: where a ray meets the torus on its outer equator, right
    // at the sphere, the implicit function there would be zero within rounding and the
    // sign change lost.
    let h = sqrt(disc) + 1e-3 * bound;
    let start = max(-b - h, t_min * len);
    let end = min(-b + h, t_max * len);
    if !(start < end) {
        return -1.0;
    }
    // The quartic in u = s - start from p = o + start dn (|dn| = 1): with m = |p|^2,
    // n = p.dn and e = m - 1 - k^2,
    // u^4 + 4n u^3 + 2(e + 2(n^2 + dy^2)) u^2 + 4(n e + 2 py dy) u + e^2 + 4(py^2 - k^2).
    let p = o + start * dn;
    let n = dot(p, dn);
    let e = dot(p, p) - 1.0 - k * k;
    let c = vec4f(
        e * e + 4.0 * (p.y - k) * (p.y + k),
        4.0 * (n * e + 2.0 * p.y * dn.y),
        2.0 * (e + 2.0 * (n * n + dn.y * dn.y)),
        4.0 * n,
    );
    let span = end - start;

    // Critical points of the cubic: roots of 3u^2 + 1.5 c3 u + 0.5 c2 (stable quadratic).
    var cubic_splits = array<f32, 4>(0.0, span, span, span);
    var cubic_count = 1;
    let qa = 3.0;
    let qb = 1.5 * c.w;
    let qc = 0.5 * c.z;
    let qdisc = qb * qb - 4.0 * qa * qc;
    if qdisc > 0.0 {
        let q = -0.5 * (qb + select(-1.0, 1.0, qb >= 0.0) * sqrt(qdisc));
        let r0 = q / qa;
        let r1 = select(r0, qc / q, q != 0.0);
        for (var j = 0; j < 2; j++) {
            let r = select(max(r0, r1), min(r0, r1), j == 0);
            if r > 0.0 && r < span {
                cubic_splits[cubic_count] = r;
                cubic_count++;
            }
        }
    }
    cubic_splits[cubic_count] = span;

    // Critical points of the quartic: the cubic's roots, one per monotone piece at most.
    var splits = array<f32, 5>(0.0, span, span, span, span);
    var count = 1;
    for (var j = 0; j < cubic_count; j++) {
        let a = cubic_splits[j];
        let z = cubic_splits[j + 1];
        if (torus_cubic(c, a) < 0.0) != (torus_cubic(c, z) < 0.0) {
            splits[count] = torus_cubic_root(c, a, z);
            count++;
        }
    }
    splits[count] = span;

    // The first monotone piece with a sign change holds the nearest root.
    var g_lo = torus_implicit(p, k);
    for (var j = 0; j < count; j++) {
        let a = splits[j];
        let z = splits[j + 1];
        let g_hi = torus_implicit(p + z * dn, k);
        if (g_lo < 0.0) != (g_hi < 0.0) {
            var s = start + torus_root(p, dn, k, a, z);
            // Polish on the exact distance from the original origin: removes the rounding
            // of the shifted origin p.
            for (var i = 0; i < 2; i++) {
                let q = o + s * dn;
                let normal = normalize(q - torus_ring_point(q));
                let slope = dot(normal, dn);
                let step = torus_distance(q, k) / slope;
                if abs(slope) > 1e-3 && abs(step) < 1e-3 * k {
                    s -= step;
                }
            }
            let t = s / len;
            if t > t_min && t < t_max {
                return t;
            }
            return -1.0;
        }
        g_lo = g_hi;
    }
    return -1.0;
}

// Hit point reprojected onto the surface and the object-space normal.
fn unit_torus_surface(p: vec3f, k: f32) -> array<vec3f, 2> {
    let ring = torus_ring_point(p);
    let n = normalize(p - ring);
    return array<vec3f, 2>(ring + k * n, n);
}

// u around the ring, v around the tube, both in [0, 1).
fn unit_torus_uv(p: vec3f) -> vec2f {
    let inv_two_pi = 0.15915494;
    let rho = length(p.xz);
    return vec2f(0.5 + atan2(p.z, p.x) * inv_two_pi, 0.5 + atan2(p.y, rho - 1.0) * inv_two_pi);
}

// A hit at object point p_hit on the torus of minor radius k (its frame is object space).
fn unit_torus_surface_at(p_hit: vec3f, k: f32) -> UnitSurface {
    let surface = unit_torus_surface(p_hit, k);
    return UnitSurface(surface[0], surface[0], surface[1], unit_torus_uv(surface[0]), 0.0);
}

//#if anisotropic || image_textures
// dp/du and dp/dv of unit_torus_uv at p: v = 1/2 + psi/2pi around the tube, so
// dp/dpsi = (rho - 1) y-hat - y radial.
fn unit_torus_dp_duv(p: vec3f) -> array<vec3f, 2> {
    let two_pi = 6.2831853;
    let around = two_pi * vec3f(-p.z, 0.0, p.x);
    let rho = length(p.xz);
    let radial = select(vec3f(0.0), vec3f(p.x, 0.0, p.z) / rho, rho > 0.0);
    return array<vec3f, 2>(around, two_pi * (vec3f(0.0, rho - 1.0, 0.0) - p.y * radial));
}
//#endif
