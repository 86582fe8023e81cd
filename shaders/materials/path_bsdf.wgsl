// The path integrator's material (BSDF): the energy-conserving lobes a Material stands
// for in path tracing, how much light each reflects (for shadow rays), how a direction is
// drawn from them, and the density it is drawn with (for multiple importance sampling).
// Reads only the Material it is given and, for a dielectric, the media stack.
//
// The lobes, each conserving energy:
// - Lambert, kd/π;
// - the normalised modified Phong lobe ks (n + 2)/(2π) max(R·V, 0)^n (Lafortune and
//   Willems, "Using the modified Phong reflectance model for physically based
//   rendering", 1994), sampled by its cosine power around the mirror direction, or for an
//   anisotropic material Ward's lobe in its bounded-albedo form (materials/ward.wgsl),
//   sampled by Walter's half-vector inversion ("Notes on the Ward BRDF", PCG-05-06, 2005);
// - a perfect mirror of weight `reflectivity`;
// - and, for the transparent share 1 − alpha, a dielectric: Fresnel reflection and Snell
//   refraction through the media stack, filtered by `transmission`.
// kd, ks and reflectivity share alpha and are scaled down together where they sum past 1.

// The opaque lobes' weights, scaled so they conserve energy.
struct Lobes {
    diffuse: vec3f,
    glossy: vec3f,
    mirror: vec3f,
}

fn path_lobes(m: Material) -> Lobes {
    let k = m.alpha / max(max3(m.diffuse + m.specular + m.reflectivity), 1.0);
    return Lobes(m.diffuse * k, m.specular * k, m.reflectivity * k);
}

// What a light of unit irradiance π at normal incidence reflects towards v: π·f·(n·l) of
// the non-delta lobes, the path integrator's counterpart of phong_reflectance (n·l > 0
// checked by the caller); t is the surface tangent Ward's lobe is oriented by.
fn path_reflectance(m: Material, n: vec3f, l: vec3f, v: vec3f, t: vec3f) -> vec3f {
    let lobes = path_lobes(m);
    let n_dot_l = dot(n, l);
    var glossy = 0.0;
//#if anisotropic
    if m.anisotropy.x > 0.0 {
        // ward_lobe is already π·f·(n·l).
        return lobes.diffuse * n_dot_l + lobes.glossy * ward_lobe(m.anisotropy, n, t, l, v);
    }
//#endif
    let rv = dot(reflect(-l, n), v);
    if rv > 0.0 {
        glossy = 0.5 * (m.shininess + 2.0) * pow(rv, m.shininess) * n_dot_l;
    }
    return lobes.diffuse * n_dot_l + lobes.glossy * glossy;
}

// The continuation a material picks for a path arriving along d.
struct Scatter {
    direction: vec3f,
    // f·cos/pdf, the lobe's choice included; zero ends the path.
    weight: vec3f,
    // Whether the path goes through the surface (to the other side and medium).
    through: bool,
    // Whether the lobe is a mirror or a refraction (the texture cone stays narrow, and no
    // shadow ray could have found the direction).
    specular: bool,
}

// The probabilities with which scatter picks each lobe.
struct LobeChoice {
    diffuse: f32,
    glossy: f32,
    mirror: f32,
    through: f32,
    total: f32,
}

fn lobe_choice(m: Material, lobes: Lobes) -> LobeChoice {
    var c = LobeChoice(dot(lobes.diffuse, vec3f(1.0 / 3.0)), dot(lobes.glossy, vec3f(1.0 / 3.0)), dot(lobes.mirror, vec3f(1.0 / 3.0)), 0.0, 0.0);
//#if transparency
    c.through = (1.0 - m.alpha) * max(dot(m.transmission, vec3f(1.0 / 3.0)), 1e-3);
//#endif
    c.total = c.diffuse + c.glossy + c.mirror + c.through;
    return c;
}

// The density per steradian with which scatter draws the reflected direction l from v
// through its non-delta lobes (the lobe choice included): what multiple importance
// sampling weighs a shadow ray's direction against. ns faces v.
fn scatter_pdf(m: Material, ns: vec3f, v: vec3f, l: vec3f, tangent: vec3f) -> f32 {
    let c = lobe_choice(m, path_lobes(m));
    if c.total <= 0.0 {
        return 0.0;
    }
    var pdf = c.diffuse * cosine_power_pdf(ns, 1.0, l);
    if c.glossy > 0.0 {
        var glossy = 0.0;
//#if anisotropic
        if m.anisotropy.x > 0.0 {
            glossy = ward_pdf(m.anisotropy, ns, tangent, v, l);
        } else {
            glossy = cosine_power_pdf(reflect(-v, ns), m.shininess, l);
        }
//#else
        glossy = cosine_power_pdf(reflect(-v, ns), m.shininess, l);
//#endif
        pdf += c.glossy * glossy;
    }
    return pdf / c.total;
}

// Picks one lobe with probability proportional to its mean weight and samples it:
// `choice` picks (and its remainder picks reflection or refraction in a dielectric),
// `u` places the direction. ng and ns face the side d came from.
fn scatter(m: Material, d: vec3f, ng: vec3f, ns: vec3f, tangent: vec3f, media: Media, material: u32, choice: f32, u: vec2f) -> Scatter {
    var out = Scatter(d, vec3f(0.0), false, false);
    let lobes = path_lobes(m);
    let choice_of = lobe_choice(m, lobes);
    let p_diffuse = choice_of.diffuse;
    let p_glossy = choice_of.glossy;
    let p_mirror = choice_of.mirror;
    let p_through = choice_of.through;
    let total = choice_of.total;
    if total <= 0.0 {
        return out;
    }
    var x = choice * total;
    if x < p_diffuse {
        out.direction = cosine_power_direction(ns, 1.0, u);
        out.weight = lobes.diffuse * (total / p_diffuse);
    } else if x < p_diffuse + p_glossy {
//#if anisotropic
        if m.anisotropy.x > 0.0 {
            let ward = sample_ward(m.anisotropy, ns, tangent, -d, u);
            out.direction = ward.xyz;
            out.weight = lobes.glossy * (ward.w * (total / p_glossy));
            return kept_above(out, ng);
        }
//#endif
        // cos^n around the mirror direction: f·cos/pdf = ks (n + 2)/(n + 1) (n·l).
        let r = reflect(d, ns);
        out.direction = cosine_power_direction(r, m.shininess, u);
        let n_dot_l = dot(ns, out.direction);
        out.weight = lobes.glossy * ((m.shininess + 2.0) / (m.shininess + 1.0) * max(n_dot_l, 0.0) * (total / p_glossy));
    } else if x < p_diffuse + p_glossy + p_mirror {
        out.direction = reflect(d, ns);
        out.weight = lobes.mirror * (total / p_mirror);
        out.specular = true;
    } else {
//#if transparency
        x = (x - p_diffuse - p_glossy - p_mirror) / p_through;
        let share = (1.0 - m.alpha) * (total / p_through);
        out.specular = true;
        var f = 0.0;
        var t_dir = d;
//#if refraction
        let n1 = media_ior(media);
        let n2 = media_ior(media_toggle(media, material));
        if n1 != n2 {
            let refracted = refract_direction(d, ns, n1 / n2);
            if refracted.w < 0.0 {
                f = 1.0;
            } else {
                t_dir = refracted.xyz;
//#if fresnel
                f = fresnel_reflectance(m.fresnel, n1, n2, clamp(-dot(d, ns), 0.0, 1.0), refracted.w);
//#endif
            }
        }
//#endif
        if x < f {
            out.direction = reflect(d, ns);
            out.weight = vec3f(share);
        } else {
            out.direction = t_dir;
            out.weight = m.transmission * share;
            out.through = true;
        }
//#endif
    }
    return kept_above(out, ng);
}

// A direction on the wrong side of the geometric surface carries nothing.
fn kept_above(scattered: Scatter, ng: vec3f) -> Scatter {
    var out = scattered;
    let side = dot(out.direction, ng);
    if (out.through && side >= 0.0) || (!out.through && side <= 0.0) {
        out.weight = vec3f(0.0);
    }
    return out;
}
