// The path integrator (`render.integrator = "path"`): unidirectional path tracing. At
// each surface a path adds what it sees emitted there, the direct light of the scene's
// lights (next-event estimation: the lights are points, spots and sphere lights that no
// ray can hit, so nothing is counted twice), then continues in one direction sampled
// from the material's lobes, its throughput multiplied by f·cos/pdf. A ray that leaves
// the scene adds the background as radiance from every direction (a uniform environment
// light). Russian roulette ends dim paths after two bounces; `max_depth` bounds the rest,
// and depth 0 is the direct light alone, as in the Whitted integrator.
//
// The material's lobes in this mode, each conserving energy:
// - Lambert, kd/π;
// - the normalised modified Phong lobe ks (n + 2)/(2π) max(R·V, 0)^n (Lafortune and
//   Willems, "Using the modified Phong reflectance model for physically based
//   rendering", 1994), sampled by its cosine power around the mirror direction, or for an
//   anisotropic material Ward's lobe in its bounded-albedo form (materials/ward.wgsl),
//   sampled by Walter's half-vector inversion ("Notes on the Ward BRDF", PCG-05-06, 2005);
// - a perfect mirror of weight `reflectivity`;
// - and, for the transparent share 1 − alpha, a dielectric: Fresnel reflection and Snell
//   refraction through the media stack, filtered by `transmission`, Beer-Lambert inside.
// kd, ks and reflectivity share alpha and are scaled down together where they sum past 1.
// A light's `intensity` is the irradiance π·I·attenuation at normal incidence, so a
// diffuse surface's direct light is what the Whitted integrator gives it.

const PI: f32 = 3.14159265;
const INV_PI: f32 = 0.31830989;
const INV_TWO_PI: f32 = 0.15915494;

// Bounces before Russian roulette may end a path.
const ROULETTE_DEPTH: u32 = 2u;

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

//#if anisotropic
// A direction for Ward's lobe seen from v about n (tangent t): the half vector h drawn with
// density E/(π αx αy (h·n)³), l = v mirrored about h, and f·(n·l)/pdf = ks (n·l)/((h·v)(h·n))
// (Walter 2005; the bounded-albedo normalisation of ward.wgsl cancels to this). Returns the
// direction and that weight over ks (0 below the surface).
fn sample_ward(alpha: vec2f, n: vec3f, tangent: vec3f, v: vec3f, u: vec2f) -> vec4f {
    var t = tangent - dot(tangent, n) * n;
    t = select(normalize(cross(n, vec3f(0.0, 0.0, 1.0) + n.yzx)), normalize(t), dot(t, t) > 1e-12);
    let b = cross(n, t);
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
    let l = 2.0 * hv * h - v;
    let n_dot_l = dot(n, l);
    if hv <= 0.0 || n_dot_l <= 0.0 {
        return vec4f(l, 0.0);
    }
    return vec4f(l, n_dot_l / (hv * cos_h));
}
//#endif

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

// The continuation a material picks for a path arriving along d.
struct Scatter {
    direction: vec3f,
    // f·cos/pdf, the lobe's choice included; zero ends the path.
    weight: vec3f,
    // Whether the path goes through the surface (to the other side and medium).
    through: bool,
    // Whether the lobe is a mirror or a refraction (the texture cone stays narrow).
    specular: bool,
}

// Picks one lobe with probability proportional to its mean weight and samples it:
// `choice` picks (and its remainder picks reflection or refraction in a dielectric),
// `u` places the direction. ng and ns face the side d came from.
fn scatter(m: Material, d: vec3f, ng: vec3f, ns: vec3f, tangent: vec3f, media: Media, material: u32, choice: f32, u: vec2f) -> Scatter {
    var out = Scatter(d, vec3f(0.0), false, false);
    let lobes = path_lobes(m);
    let p_diffuse = dot(lobes.diffuse, vec3f(1.0 / 3.0));
    let p_glossy = dot(lobes.glossy, vec3f(1.0 / 3.0));
    let p_mirror = dot(lobes.mirror, vec3f(1.0 / 3.0));
    var p_through = 0.0;
//#if transparency
    p_through = (1.0 - m.alpha) * max(dot(m.transmission, vec3f(1.0 / 3.0)), 1e-3);
//#endif
    let total = p_diffuse + p_glossy + p_mirror + p_through;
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

fn radiance(camera: Ray, state: ptr<function, SampleState>, counts: ptr<function, RayCounts>) -> vec3f {
    var ray = camera;
    var throughput = vec3f(1.0);
    var color = vec3f(0.0);
    var media: Media;
    if frame_info.camera_medium != NONE {
        media.ids[0] = frame_info.camera_medium;
        media.count = 1u;
    }
    var cone = camera_cone();
    for (var depth = 0u; ; depth++) {
        (*counts).n[select(COUNT_SECONDARY, COUNT_CAMERA, depth == 0u)] += 1u;
        let hit = traverse(ray, 0.0, F32_MAX, false);
//#if absorption
        let medium = media_top(media);
        if medium != NONE {
            throughput *= exp(-min(materials[medium].absorption * hit.t, vec3f(80.0)));
        }
//#endif
        if hit.prim == NONE {
            color += throughput * scene_info.background;
            break;
        }
        let s = shading_surface(ray, hit, cone.width + cone.spread * hit.t);
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
        if depth == 0u {
            camera_hit_noted(ray, hit, s);
        }
//#endif
//#if textures
        let m = textured(materials[s.material], s);
//#else
        let m = materials[s.material];
//#endif
        let d = ray.direction;
//#if emission
        color += throughput * m.emission;
//#endif
        color += throughput * direct_light(s, ray, state, counts);
        if depth >= scene_info.max_depth {
            break;
        }
        let choice = next_2d(state);
        let u = next_2d(state);
        let front = dot(s.ng, d) < 0.0;
        let ng = select(-s.ng, s.ng, front);
        var ns = select(-s.ns, s.ns, front);
        if dot(ns, d) >= 0.0 {
            ns = ng;
        }
        let next = scatter(m, d, ng, ns, s.tangent, media, s.material, choice.x, u);
        throughput *= next.weight;
        if max3(throughput) <= 0.0 {
            break;
        }
        if depth >= ROULETTE_DEPTH {
            // Survive with probability max(throughput) (at most 1), weighted up by it.
            let survive = min(max3(throughput), 1.0);
            if choice.y >= survive {
                break;
            }
            throughput /= survive;
        }
        let width = cone.width + cone.spread * hit.t;
        cone = Cone(width, select(cone.spread + 1.0, cone.spread, next.specular));
        if next.through {
//#if transparency
            media = media_toggle(media, s.material);
//#endif
            ray = Ray(offset_ray_origin(s.p, s.error, -ng), next.direction);
        } else {
            ray = Ray(offset_ray_origin(s.p, s.error, ng), next.direction);
        }
    }
    return color;
}
