// Sampling the path integrator's continuous lobes, and the density of each sampler, for
// multiple importance sampling (path.wgsl) and for the χ² tests that hold every sampler to
// its density. Pure functions of directions and random numbers.

// An orthonormal basis whose third axis is the unit vector n (Duff et al., JCGT 6(1) 2017).
fn basis_around(n: vec3f) -> mat3x3f {
    let s = select(-1.0, 1.0, n.z >= 0.0);
    let a = -1.0 / (s + n.z);
    let b = n.x * n.y * a;
    return mat3x3f(vec3f(1.0 + s * n.x * n.x * a, s * b, -s * n.x), vec3f(b, s + n.y * n.y * a, -n.y), n);
}

// A direction around the unit axis with density ∝ cos^exponent of its angle to it
// (exponent 1: the cosine-weighted hemisphere).
fn cosine_power_direction(axis: vec3f, exponent: f32, u: vec2f) -> vec3f {
    let cos_t = pow(1.0 - u.x, 1.0 / (exponent + 1.0));
    let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    let phi = 2.0 * PI * u.y;
    return basis_around(axis) * vec3f(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}

// The density per steradian of cosine_power_direction: (e + 1)/(2π) cos^e, 0 behind the axis.
fn cosine_power_pdf(axis: vec3f, exponent: f32, l: vec3f) -> f32 {
    let c = dot(axis, l);
    if c <= 0.0 {
        return 0.0;
    }
    return (exponent + 1.0) * INV_TWO_PI * pow(c, exponent);
}

//#if anisotropic
// A direction for Ward's lobe seen from v about n (tangent t): the half vector h drawn with
// density E/(π αx αy (h·n)³), l = v mirrored about h, and f·(n·l)/pdf = ks (n·l)/((h·v)(h·n))
// (Walter 2005; the bounded-albedo normalisation of ward.wgsl cancels to this). Returns the
// direction and that weight over ks (0 below the surface; all zero for a lost draw).
fn sample_ward(alpha: vec2f, n: vec3f, tangent: vec3f, v: vec3f, u: vec2f) -> vec4f {
    let frame = ward_frame(n, tangent);
    let t = frame[0];
    let b = frame[1];
    let angle = 2.0 * PI * u.y;
    // atan((αy/αx)·tan 2πu) in the quadrant of 2πu.
    let phi = atan2(alpha.y * sin(angle), alpha.x * cos(angle));
    let c = cos(phi) / alpha.x;
    let s = sin(phi) / alpha.y;
    let tan2 = -log(max(1.0 - u.x, 1e-30)) / (c * c + s * s);
    let cos_h = 1.0 / sqrt(1.0 + tan2);
    let sin_h = sqrt(max(1.0 - cos_h * cos_h, 0.0));
    let h = sin_h * cos(phi) * t + sin_h * sin(phi) * b + cos_h * n;
    let hv = dot(h, v);
    if hv <= 0.0 {
        // No direction: h faces away from v, and the draw is lost (ward_pdf leaves it out).
        return vec4f(0.0);
    }
    let l = 2.0 * hv * h - v;
    let n_dot_l = dot(n, l);
    if n_dot_l <= 0.0 {
        return vec4f(l, 0.0);
    }
    return vec4f(l, n_dot_l / (hv * cos_h));
}

// The density per steradian of sample_ward's directions: the half vector's
// E/(π αx αy (h·n)³) times the reflection's Jacobian 1/(4 h·v) (Walter 2005); 0 where h
// faces away from n or v.
fn ward_pdf(alpha: vec2f, n: vec3f, tangent: vec3f, v: vec3f, l: vec3f) -> f32 {
    let h = normalize(l + v);
    let hn = dot(h, n);
    let hv = dot(h, v);
    if hn <= 0.0 || hv <= 0.0 {
        return 0.0;
    }
    let frame = ward_frame(n, tangent);
    let ht = dot(h, frame[0]) / alpha.x;
    let hb = dot(h, frame[1]) / alpha.y;
    let e = exp(-(ht * ht + hb * hb) / (hn * hn));
    return e / (4.0 * PI * alpha.x * alpha.y * hn * hn * hn * hv);
}
//#endif
