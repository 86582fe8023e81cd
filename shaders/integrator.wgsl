// The render kernel: one thread per pixel of a tile, `sample_count` samples each, added in
// sample order to the running sums so the result does not depend on how a render is split
// into dispatches. Direct lighting: ambient + Phong from each light, its visibility from
// one hard shadow ray or N soft-shadow rays.

// A ray cone (Akenine-Moller et al., "Texture Level of Detail Strategies for Real-Time
// Ray Tracing", Ray Tracing Gems, 2019): its width where the ray starts and its spread
// angle. Camera rays start at width 0 with the spread of one pixel; image textures read the
// mip level of the cone's footprint.
struct Cone {
    width: f32,
    spread: f32,
}

fn camera_cone() -> Cone {
    return Cone(0.0, 2.0 * frame_info.tan_half_fov_y / f32(scene_info.height));
}

// The cone after a hit at distance t: a mirror keeps the width there and widens the spread
// by twice the angle the normal turns across it (convex surfaces spread, concave ones
// focus); a refracted ray keeps the spread (the lens effect of curved glass is left out).
fn cone_after(c: Cone, t: f32, s: Surface, front: bool, mirror: bool) -> Cone {
    let width = c.width + c.spread * t;
    var spread = c.spread;
    if mirror {
        spread += 2.0 * abs(width) * select(-s.curvature, s.curvature, front);
    }
    return Cone(width, spread);
}

// The surface as shading sees it: with bump or normal mapping, a tilted shading normal;
// with image textures, the footprint of a cone of `cone_width` at the hit.
fn shading_surface(ray: Ray, hit: Hit, cone_width: f32) -> Surface {
    var s = surface_at(ray, hit);
//#if image_textures
    s.duv = uv_footprint(s, ray.direction, abs(cone_width));
//#endif
//#if bumps || normal_maps
    s = bumped(s);
//#endif
    return s;
}

fn direct_light(s: Surface, ray: Ray, state: ptr<function, SampleState>, counts: ptr<function, RayCounts>) -> vec3f {
//#if textures
    let m = textured(material_record(s.material), s);
//#else
    let m = material_record(s.material);
//#endif
    let v = -ray.direction;
    // Shade the side the ray arrived on.
    let flip = select(1.0, -1.0, dot(s.ng, v) < 0.0);
    let ng = s.ng * flip;
    let ns = s.ns * flip;
    var c = vec3f(0.0);
//#if !path
    // Path tracing carries the light ambient stands in for.
    c = scene_info.ambient * m.ambient;
//#endif
//#if point_lights
    let origin = offset_ray_origin(s.p, s.error, ng);
    // One dimension pair per light at every shaded point, used or not, and with light
    // selection one more for the choice.
    let selecting = scene_info.light_selection != 0u && scene_info.light_count > 1u;
    let first_pair = take_pairs(state, scene_info.light_count + select(0u, 1u, selecting));
    // The lights this point is shaded by: all of them, or with light selection one, chosen
    // with probability w_i / Σw (w: its unshadowed contribution summed over channels) and
    // its shadowed contribution divided by that probability. One loop either way, so the
    // shadow rays' traversal is inlined once.
    var first_light = 0u;
    var end_light = scene_info.light_count;
    var total = 0.0;
//#if light_selection
    if selecting {
        for (var i = 0u; i < scene_info.light_count; i++) {
            total += light_weight(unshadowed_light(light_record(i), origin, ns, ng, v, m, s.tangent).value);
        }
        if total <= 0.0 {
            return c;
        }
        let u = sample_point(*state, first_pair + scene_info.light_count, (*state).index).x * total;
        var chosen = NONE;
        var last = NONE;
        var below = 0.0;
        for (var i = 0u; i < scene_info.light_count; i++) {
            let w = light_weight(unshadowed_light(light_record(i), origin, ns, ng, v, m, s.tangent).value);
            if w > 0.0 {
                last = i;
                below += w;
                if u < below {
                    chosen = i;
                    break;
                }
            }
        }
        // Rounding can leave u at the top of the last interval.
        chosen = select(chosen, last, chosen == NONE);
        first_light = chosen;
        end_light = chosen + 1u;
    }
//#endif
    for (var i = first_light; i < end_light; i++) {
        let light = light_record(i);
        let ls = unshadowed_light(light, origin, ns, ng, v, m, s.tangent);
        if max3(ls.value) <= 0.0 {
            continue;
        }
        let visible = light_visibility(light, origin, ls.l, ls.distance, *state, first_pair + i, counts);
//#if light_selection
        if selecting {
            c += ls.value * visible * (total / light_weight(ls.value));
            continue;
        }
//#endif
        c += ls.value * visible;
    }
//#endif
    return c;
}

//#if point_lights
// A light as a shaded point sees it before shadows: its unit direction and distance, and
// its Phong contribution; zero where the point is behind it or outside its spot.
struct LightSample {
    value: vec3f,
    l: vec3f,
    distance: f32,
}

fn unshadowed_light(light: Light, origin: vec3f, ns: vec3f, ng: vec3f, v: vec3f, m: Material, tangent: vec3f) -> LightSample {
    let to_light = light.position - origin;
    let distance = length(to_light);
    let l = to_light / distance;
    var out = LightSample(vec3f(0.0), l, distance);
    if dot(ns, l) <= 0.0 || dot(ng, l) <= 0.0 {
        return out;
    }
    var spot = 1.0;
//#if spot_lights
    if (light.flags & LIGHT_SPOT) != 0u {
        spot = spot_factor(light, -l);
        if spot <= 0.0 {
            return out;
        }
    }
//#endif
//#if path
    let reflectance = path_reflectance(m, ns, l, v, tangent);
//#else
    let reflectance = phong_reflectance(m, ns, l, v, tangent);
//#endif
    out.value = light.radiance * (light_attenuation(light, distance) * spot) * reflectance;
    return out;
}

fn light_weight(value: vec3f) -> f32 {
    return value.x + value.y + value.z;
}
//#endif


//#if !path
//#if reflection || transparency
// A secondary ray waiting on the stack, with the weight its radiance counts with.
// Only shaders with image textures carry the cone (nothing else reads it).
struct PendingRay {
    ray: Ray,
    weight: vec3f,
    depth: u32,
    media: Media,
//#if image_textures
    cone: Cone,
//#endif
}

fn pending_ray(ray: Ray, weight: vec3f, depth: u32, media: Media, cone: Cone) -> PendingRay {
    var p: PendingRay;
    p.ray = ray;
    p.weight = weight;
    p.depth = depth;
    p.media = media;
//#if image_textures
    p.cone = cone;
//#endif
    return p;
}

fn pending_cone(p: PendingRay) -> Cone {
//#if image_textures
    return p.cone;
//#else
    return Cone(0.0, 0.0);
//#endif
}

// Pushes `r` unless it is lighter than `min_weight` (pruned). On a full stack the lightest
// of the pending rays and `r` is dropped, so the image only loses the least it can.
fn push_branch(stack: ptr<function, array<PendingRay, RAY_STACK_SIZE>>, sp: ptr<function, u32>, r: PendingRay, counts: ptr<function, RayCounts>) -> bool {
    let w = max3(r.weight);
    if w <= 0.0 {
        return false;
    }
    if w < scene_info.min_weight {
        (*counts).n[COUNT_PRUNED] += 1u;
        return false;
    }
    (*counts).max_branch_weight = max((*counts).max_branch_weight, bitcast<u32>(w));
    if *sp < scene_info.ray_stack_limit {
        (*stack)[*sp] = r;
        *sp += 1u;
        return true;
    }
    (*counts).n[COUNT_DROPPED] += 1u;
    var lightest = 0u;
    for (var i = 1u; i < *sp; i++) {
        if max3((*stack)[i].weight) < max3((*stack)[lightest].weight) {
            lightest = i;
        }
    }
    if max3((*stack)[lightest].weight) < w {
        (*stack)[lightest] = r;
        return true;
    }
    return false;
}

// Whitted ray tree, iteratively: a node adds alpha * local light and pushes its reflected
// and transmitted rays; a node at max_depth adds its full local light instead (so depth 0
// is exactly the direct-lighting render).
fn radiance(camera: Ray, state: ptr<function, SampleState>, counts: ptr<function, RayCounts>) -> vec3f {
    var stack: array<PendingRay, RAY_STACK_SIZE>;
    var start: Media;
    if frame_info.camera_medium != NONE {
        start.ids[0] = frame_info.camera_medium;
        start.count = 1u;
    }
    stack[0] = pending_ray(camera, vec3f(1.0), 0u, start, camera_cone());
    var sp = 1u;
    var color = vec3f(0.0);
    // Sum of the weights with which light reaches the camera: pruned and dropped branches
    // are simply missing from it, so it stays <= 1 whenever splitting conserves weight.
    var weight_sum = 0.0;
    loop {
        if sp == 0u {
            break;
        }
        sp -= 1u;
        let r = stack[sp];
        (*counts).n[select(COUNT_SECONDARY, COUNT_CAMERA, r.depth == 0u)] += 1u;
        let hit = traverse(r.ray, 0.0, F32_MAX, false);
        var w = r.weight;
//#if absorption
        let medium = media_top(r.media);
        if medium != NONE {
            // Beer-Lambert along the segment just travelled inside the medium.
            let sigma = material_record(medium).absorption;
            w *= exp(-min(sigma * hit.t, vec3f(80.0)));
        }
//#endif
        if hit.prim == NONE {
            color += w * background_radiance(r.ray.direction);
            weight_sum += max3(w);
            continue;
        }
        let cone = pending_cone(r);
        let s = shading_surface(r.ray, hit, cone.width + cone.spread * hit.t);
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
        if r.depth == 0u {
            camera_hit_noted(r.ray, hit, s);
        }
//#endif
        let m = material_record(s.material);
//#if emission
        color += w * m.emission;
//#endif
        let local = direct_light(s, r.ray, state, counts);
        if r.depth >= scene_info.max_depth {
            color += w * local;
            weight_sum += max3(w);
            continue;
        }
        color += w * m.alpha * local;
        weight_sum += max3(w) * m.alpha;

        let d = r.ray.direction;
        // Normals facing the side the ray came from.
        let front = dot(s.ng, d) < 0.0;
        let ng = select(-s.ng, s.ng, front);
        var ns = select(-s.ns, s.ns, front);
        if dot(ns, d) >= 0.0 {
            ns = ng;
        }
        var w_reflect = w * m.reflectivity;
        var w_transmit = vec3f(0.0);
        var t_dir = d;
        var t_media = r.media;
//#if transparency
        if m.alpha < 1.0 {
            let w_t = w * (1.0 - m.alpha);
            t_media = media_toggle(r.media, s.material);
            var eta = 1.0;
            var n1 = 1.0;
            var n2 = 1.0;
//#if refraction
            n1 = media_ior(r.media);
            n2 = media_ior(t_media);
            eta = n1 / n2;
//#endif
            if eta == 1.0 {
                w_transmit = w_t * m.transmission;
            } else {
//#if refraction
                let refracted = refract_direction(d, ns, eta);
                var f = 1.0;
                if refracted.w >= 0.0 {
                    t_dir = refracted.xyz;
                    f = 0.0;
//#if fresnel
                    f = fresnel_reflectance(m.fresnel, n1, n2, clamp(-dot(d, ns), 0.0, 1.0), refracted.w);
//#endif
                }
                // Total internal reflection gives all of the transmitted weight to the mirror ray.
                w_reflect += w_t * f;
                w_transmit = w_t * (1.0 - f) * m.transmission;
//#endif
            }
        }
//#endif
        // Transmission goes on top, so it is traced first (it usually carries more weight).
        var r_dir = reflect(d, ns);
        if dot(r_dir, ng) <= 0.0 {
            r_dir = reflect(d, ng);
        }
        let reflected = pending_ray(Ray(offset_ray_origin(s.p, s.error, ng), r_dir), w_reflect, r.depth + 1u, r.media, cone_after(cone, hit.t, s, front, true));
        let transmitted = pending_ray(Ray(offset_ray_origin(s.p, s.error, -ng), t_dir), w_transmit, r.depth + 1u, t_media, cone_after(cone, hit.t, s, front, false));
        push_branch(&stack, &sp, reflected, counts);
        push_branch(&stack, &sp, transmitted, counts);
    }
    (*counts).max_weight_sum = max((*counts).max_weight_sum, bitcast<u32>(weight_sum));
    return color;
}
//#else
fn radiance(ray: Ray, state: ptr<function, SampleState>, counts: ptr<function, RayCounts>) -> vec3f {
    (*counts).n[COUNT_CAMERA] += 1u;
    let hit = traverse(ray, 0.0, F32_MAX, false);
    if hit.prim == NONE {
        return background_radiance(ray.direction);
    }
    let s = shading_surface(ray, hit, camera_cone().spread * hit.t);
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
    camera_hit_noted(ray, hit, s);
//#endif
    var c = direct_light(s, ray, state, counts);
//#if emission
    c += material_record(s.material).emission;
//#endif
    return c;
}
//#endif
//#endif

// Adds samples `first .. first + count` (capped at the render's spp) to `pixel`.
fn render_pixel(pixel: vec2u, first: u32, count: u32, counts: ptr<function, RayCounts>) {
    let index = film_index(pixel);
    var sum = accum_sum[index];
    var sq = accum_sq[index];
    var odd = accum_odd[index];
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
    var layers = layer_sums_load(index);
//#endif
    let end = min(first + count, scene_info.spp);
    for (var sample_index = first; sample_index < end; sample_index++) {
        var state = sample_state(pixel, sample_index);
        let film = vec2f(pixel) + pixel_sample(&state);
        // Pair 1 is the lens's; without depth of field it is only reserved.
        var lens = vec2f(0.5);
//#if depth_of_field
        lens = next_2d(&state);
//#else
        take_pairs(&state, 1u);
//#endif
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
        camera_hit_reset();
//#endif
        let c = radiance(camera_ray(film, lens), &state, counts);
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
        layer_sums_add(&layers);
//#endif
        sq.w += 1.0;
        // A NaN or Inf sample is dropped and counted, never averaged into the image.
        if is_finite3(c) && is_finite3(c * c) {
            sum += vec4f(c, 1.0);
            sq += vec4f(c * c, 0.0);
            if (sample_index & 1u) != 0u {
                odd += vec4f(c, 1.0);
            }
        } else {
            (*counts).n[COUNT_NAN] += 1u;
        }
    }
    accum_sum[index] = sum;
    accum_sq[index] = sq;
    accum_odd[index] = odd;
//#if aov_albedo || aov_normal || aov_depth || aov_position || aov_primitive
    layer_sums_store(index, layers);
//#endif
}

// The pixel this invocation renders, its first sample and how many it takes, or false past
// the tile or list.
fn dispatch_pixel(gid: vec2u, group: u32, local: u32, pixel: ptr<function, vec2u>, first: ptr<function, u32>, count: ptr<function, u32>) -> bool {
//#if sampler_adaptive
    if dispatch.list_count > 0u {
        let k = group * RENDER_WORKGROUP_THREADS + local;
        if k >= dispatch.list_count {
            return false;
        }
        let index = active_pixels[dispatch.list_begin + k];
        *pixel = film_pixel(index);
        *first = u32(accum_sq[index].w);
        *count = adaptive_round_samples(*first);
        return true;
    }
//#endif
    *pixel = dispatch.tile_origin + gid;
    *first = dispatch.sample_begin;
    *count = dispatch.sample_count;
    return all(gid < dispatch.tile_size) && (*pixel).x < scene_info.width && (*pixel).y < scene_info.height;
}

// The workgroup's shape, chosen per adapter when the pipeline is made (dispatch.rs).
override render_workgroup_x: u32 = 8u;
override render_workgroup_y: u32 = 8u;
override RENDER_WORKGROUP_THREADS: u32 = render_workgroup_x * render_workgroup_y;

@compute @workgroup_size(render_workgroup_x, render_workgroup_y, 1)
fn render(@builtin(global_invocation_id) gid: vec3u, @builtin(workgroup_id) group: vec3u, @builtin(local_invocation_index) local: u32) {
    var counts: RayCounts;
    var pixel: vec2u;
    var first: u32;
    var count: u32;
    if dispatch_pixel(gid.xy, group.x, local, &pixel, &first, &count) {
        render_pixel(pixel, first, count, &counts);
        if counts.n[COUNT_NAN] != 0u {
            note_nan_pixel(pixel);
        }
    }
    flush_counts(counts, local, RENDER_WORKGROUP_THREADS);
}
