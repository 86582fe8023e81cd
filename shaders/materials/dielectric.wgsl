// Refraction and Fresnel at a boundary between media of refractive indices n1 (incident
// side) and n2. Snell's law in vector form and the dielectric Fresnel equations as in
// pbrt-v4 (util/scattering.h); Schlick, "An Inexpensive BRDF Model for Physically-based
// Rendering", CGF 13(3), 1994.

// Refracted direction of unit `d` through a surface with unit normal `n` facing the
// incident side, eta = n1 / n2. Returns (direction, cos_t); cos_t < 0 means total internal
// reflection (sin^2 t >= 1: the arcsine's argument exceeds 1).
fn refract_direction(d: vec3f, n: vec3f, eta: f32) -> vec4f {
    let cos_i = clamp(-dot(d, n), 0.0, 1.0);
    let sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return vec4f(reflect(d, n), -1.0);
    }
    let cos_t = sqrt(1.0 - sin2_t);
    return vec4f(normalize(eta * d + (eta * cos_i - cos_t) * n), cos_t);
}

// Fraction of the energy reflected, for unpolarised light.
fn fresnel_reflectance(code: u32, n1: f32, n2: f32, cos_i: f32, cos_t: f32) -> f32 {
    if cos_t < 0.0 {
        return 1.0;
    }
    if code == FRESNEL_SCHLICK {
        let r = (n1 - n2) / (n1 + n2);
        let f0 = r * r;
        // Leaving the denser medium the transmitted angle is the one that matters.
        let c = select(cos_i, cos_t, n1 > n2);
        let m = 1.0 - c;
        return f0 + (1.0 - f0) * m * m * m * m * m;
    }
    if code == FRESNEL_EXACT {
        let r_par = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
        let r_perp = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
        return clamp(0.5 * (r_par * r_par + r_perp * r_perp), 0.0, 1.0);
    }
    return 0.0;
}
