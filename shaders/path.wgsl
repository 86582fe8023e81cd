// The path integrator (`render.integrator = "path"`): unidirectional path tracing. At
// each surface a path adds what it sees emitted there, the direct light of the scene's
// lights (next-event estimation: the lights are points, spots and sphere lights that no
// ray can hit, so nothing is counted twice) and of the environment image, then continues
// in one direction sampled from the material's lobes, its throughput multiplied by
// f·cos/pdf. A ray that leaves the scene adds the background (a constant, or the
// environment image) as radiance arriving from that direction. Russian roulette ends dim
// paths after two bounces; `max_depth` bounds the rest, and depth 0 is the direct light
// alone, as in the Whitted integrator.
//
// The material's lobes in this mode are materials/path_bsdf.wgsl's. Light that both a
// shadow ray and the path's next direction can find (the environment image) is found both
// ways and weighed by multiple importance sampling (Veach's power heuristic), or by one
// technique alone with render.path_sampling = "light" or "bsdf" (checks: the same image).
// A light's `intensity` is the irradiance π·I·attenuation at normal incidence, so a
// diffuse surface's direct light is what the Whitted integrator gives it.

// Bounces before Russian roulette may end a path.
const ROULETTE_DEPTH: u32 = 2u;

// Veach's power heuristic (β = 2) for a sample drawn with density `chosen` where another
// technique would have drawn it with density `other`.
fn power_heuristic(chosen: f32, other: f32) -> f32 {
    if chosen <= 0.0 {
        return 0.0;
    }
    let r = other / chosen;
    return 1.0 / (1.0 + r * r);
}

// The weights of a shadow-ray sample and of a material-sampled direction meeting the same
// light (render.path_sampling): the power heuristic, or one technique alone.
fn light_technique_weight(light_pdf: f32, scatter_pdf: f32) -> f32 {
    if scene_info.path_sampling == PATH_SAMPLING_LIGHT {
        return 1.0;
    }
    if scene_info.path_sampling == PATH_SAMPLING_BSDF {
        return 0.0;
    }
    return power_heuristic(light_pdf, scatter_pdf);
}

fn scatter_technique_weight(scatter_pdf: f32, light_pdf: f32) -> f32 {
    if scene_info.path_sampling == PATH_SAMPLING_LIGHT {
        return 0.0;
    }
    if scene_info.path_sampling == PATH_SAMPLING_BSDF {
        return 1.0;
    }
    return power_heuristic(scatter_pdf, light_pdf);
}

// Far enough for a shadow ray to leave any scene (MAX_MAGNITUDE is far smaller), near
// enough that its squared length stays finite in f32.
const ESCAPE_DISTANCE: f32 = 1e18;

//#if environment_map || emission
// A direction drawn towards a light that a bounced ray could also find (the environment
// image or an emitting surface), for a shadow ray weighed against that by MIS.
struct LightDraw {
    direction: vec3f,
    // How far the shadow ray goes: to just short of the emitter, or out of the scene.
    distance: f32,
    // The radiance arriving along `direction` if nothing is in the way.
    radiance: vec3f,
    // Per steradian, the choice of the light included; 0: nothing drawn.
    pdf: f32,
}

// The direct light of a drawn direction at a surface (ng and ns face v): the radiance times
// f·cos/pdf if a shadow ray gets through, weighed against the material's own sampling.
// Both kinds of light meet here, so the BSDF and the shadow ray's traversal are inlined
// once, not once per kind of light.
fn drawn_light(draw: LightDraw, s: Surface, m: Material, v: vec3f, ng: vec3f, ns: vec3f, counts: ptr<function, RayCounts>) -> vec3f {
    let l = draw.direction;
    if scene_info.path_sampling == PATH_SAMPLING_BSDF || draw.pdf <= 0.0 || dot(ns, l) <= 0.0 || dot(ng, l) <= 0.0 {
        return vec3f(0.0);
    }
    let f_cos = path_reflectance(m, ns, l, v, s.tangent) * INV_PI;
    let w = light_technique_weight(draw.pdf, scatter_pdf(m, ns, v, l, s.tangent));
    if max3(f_cos) <= 0.0 || w <= 0.0 {
        return vec3f(0.0);
    }
    (*counts).n[COUNT_SHADOW] += 1u;
    let seen = shadow_transmittance(offset_ray_origin(s.p, s.error, ng), l, draw.distance);
    return draw.radiance * f_cos * seen * (w / draw.pdf);
}
//#endif

//#if environment_map
// A direction drawn from the environment image by its brightness. Takes one dimension
// pair (drawn even when unused).
fn draw_environment(state: ptr<function, SampleState>) -> LightDraw {
    let u = next_2d(state);
    let es = sample_environment(u);
    return LightDraw(es.direction, ESCAPE_DISTANCE, es.radiance, es.pdf);
}
//#endif

//#if emission
// A point on an emitting surface: one emitter chosen by power, a point of it drawn (a
// sphere by its cone, a quad by its solid angle, a triangle by area) as seen from surface
// s on the side of ng. Takes two dimension pairs (drawn even when unused).
fn draw_emitter(s: Surface, ng: vec3f, state: ptr<function, SampleState>) -> LightDraw {
    let choice = next_2d(state);
    let u = next_2d(state);
    let e = emitter_record(choose_emitter(choice.x));
    let es = sample_emitter(e, offset_ray_origin(s.p, s.error, ng), u);
    return LightDraw(es.direction, es.distance, material_record(e.material).emission, e.probability * es.pdf);
}

// The weight of emission a ray found: 1 for the camera ray, after a mirror or refraction,
// or on a surface not in the emitter list; otherwise MIS against the shadow ray that could
// have drawn the same point from where the ray started.
fn found_emission_weight(ray: Ray, hit: Hit, last_pdf: f32) -> f32 {
    if last_pdf <= 0.0 || scene_info.emitter_count == 0u || hit.instance != NONE {
        return 1.0;
    }
    let i = emitter_of(hit.prim);
    if i == NONE {
        return 1.0;
    }
    let e = emitter_record(i);
    let light_pdf = e.probability * emitter_pdf(e, ray.origin, ray.direction, hit.t);
    return scatter_technique_weight(last_pdf, light_pdf);
}
//#endif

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
    // The density the last bounce drew this ray's direction with, for MIS; 0 for the camera
    // ray and after a mirror or refraction, which no shadow ray can sample.
    var last_pdf = 0.0;
    for (var depth = 0u; ; depth++) {
        (*counts).n[select(COUNT_SECONDARY, COUNT_CAMERA, depth == 0u)] += 1u;
        let hit = traverse(ray, 0.0, F32_MAX, false);
//#if absorption
        let medium = media_top(media);
        if medium != NONE {
            throughput *= exp(-min(material_record(medium).absorption * hit.t, vec3f(80.0)));
        }
//#endif
        if hit.prim == NONE {
//#if environment_map
            if has_environment_image() && last_pdf > 0.0 {
                // A material-sampled direction that a shadow ray to the image could also
                // have drawn: weighed against that technique.
                let light_pdf = environment_pdf(ray.direction, environment_texel(ray.direction));
                let w = scatter_technique_weight(last_pdf, light_pdf);
                color += throughput * environment_radiance(ray.direction) * w;
                break;
            }
//#endif
            color += throughput * background_radiance(ray.direction);
            break;
        }
        let s = shading_surface(ray, hit, cone.width + cone.spread * hit.t);
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
        if depth == 0u {
            camera_hit_noted(ray, hit, s);
        }
//#endif
//#if textures
        let m = textured(material_record(s.material), s);
//#else
        let m = material_record(s.material);
//#endif
        let d = ray.direction;
//#if emission
        color += throughput * m.emission * found_emission_weight(ray, hit, last_pdf);
//#endif
        let front = dot(s.ng, d) < 0.0;
        let ng = select(-s.ng, s.ng, front);
        var ns = select(-s.ns, s.ns, front);
        if dot(ns, d) >= 0.0 {
            ns = ng;
        }
        color += throughput * direct_light(s, ray, state, counts);
//#if environment_map || emission
        // Only where the path may bounce on: the image and the emitters are then found both
        // ways (a shadow ray here, or the next ray), as the constant background is found by
        // the next ray alone.
        var draws: array<LightDraw, 2>;
        var draw_count = 0u;
        if depth < scene_info.max_depth {
//#if environment_map
            if has_environment_image() {
                draws[draw_count] = draw_environment(state);
                draw_count += 1u;
            }
//#endif
//#if emission
            if scene_info.emitter_count > 0u {
                draws[draw_count] = draw_emitter(s, ng, state);
                draw_count += 1u;
            }
//#endif
        }
        for (var k = 0u; k < draw_count; k++) {
            color += throughput * drawn_light(draws[k], s, m, -d, ng, ns, counts);
        }
//#endif
        if depth >= scene_info.max_depth {
            break;
        }
        let choice = next_2d(state);
        let u = next_2d(state);
        let next = scatter(m, d, ng, ns, s.tangent, media, s.material, choice.x, u);
//#if environment_map || emission
        last_pdf = select(scatter_pdf(m, ns, -d, next.direction, s.tangent), 0.0, next.specular);
//#endif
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
