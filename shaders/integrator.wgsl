// The render kernel: one thread per pixel of a tile, `sample_count` samples each, added in
// sample order to the running sums so the result does not depend on how a render is split
// into dispatches. Direct lighting: ambient + Phong from each light, its visibility from
// one hard shadow ray or N soft-shadow rays.

struct Dispatch {
    tile_origin: vec2u,
    tile_size: vec2u,
    sample_begin: u32,
    sample_count: u32,
    _pad: vec2u,
}

@group(0) @binding(1) var<uniform> dispatch: Dispatch;
// Per pixel: (sum of r, g, b, sample count) and (sum of r^2, g^2, b^2, unused).
@group(0) @binding(2) var<storage, read_write> accum_sum: array<vec4f>;
@group(0) @binding(3) var<storage, read_write> accum_sq: array<vec4f>;
// (low, high) u32 pairs: camera rays, shadow rays, secondary rays, NaN/Inf samples.
@group(0) @binding(4) var<storage, read_write> counters: array<atomic<u32>, 8>;

const COUNT_CAMERA: u32 = 0u;
const COUNT_SHADOW: u32 = 1u;
const COUNT_SECONDARY: u32 = 2u;
const COUNT_NAN: u32 = 3u;

var<workgroup> workgroup_counts: array<atomic<u32>, 4>;

// Ray counts of one thread, flushed once per dispatch.
struct RayCounts {
    n: array<u32, 4>,
}

fn direct_light(s: Surface, ray: Ray, rng: ptr<function, Rng>, counts: ptr<function, RayCounts>) -> vec3f {
    let m = materials[s.material];
    let v = -ray.direction;
    // Shade the side the ray arrived on.
    let flip = select(1.0, -1.0, dot(s.ng, v) < 0.0);
    let ng = s.ng * flip;
    let ns = s.ns * flip;
    var c = scene_info.ambient * m.ambient;
//#if point_lights
    let origin = offset_ray_origin(s.p, ng);
    for (var i = 0u; i < scene_info.light_count; i++) {
        let light = lights[i];
        let to_light = light.position - origin;
        let distance = length(to_light);
        let l = to_light / distance;
        if dot(ns, l) <= 0.0 || dot(ng, l) <= 0.0 {
            continue;
        }
        var spot = 1.0;
//#if spot_lights
        if (light.flags & LIGHT_SPOT) != 0u {
            spot = spot_factor(light, -l);
            if spot <= 0.0 {
                continue;
            }
        }
//#endif
        let visible = light_visibility(light, origin, l, distance, rng, counts);
        if visible <= 0.0 {
            continue;
        }
        c += light.radiance * (light_attenuation(light, distance) * spot * visible) * phong_reflectance(m, ns, l, v);
    }
//#endif
    return c;
}

fn radiance(ray: Ray, rng: ptr<function, Rng>, counts: ptr<function, RayCounts>) -> vec3f {
    (*counts).n[COUNT_CAMERA] += 1u;
    let hit = traverse(ray, 0.0, F32_MAX, false);
    if hit.prim == NONE {
        return scene_info.background;
    }
    return direct_light(surface_at(ray, hit), ray, rng, counts);
}

//#if sampler_adaptive
// The adaptive sampler's stopping rule: the standard error of the pixel mean, in its
// noisiest channel, is at most the threshold (after the minimum sample count).
fn adaptive_done(sum: vec4f, sq: vec4f) -> bool {
    let n = sum.w;
    if scene_info.pixel_sampler != SAMPLER_ADAPTIVE || n < f32(scene_info.adaptive_min_spp) {
        return false;
    }
    let variance = max(sq.xyz - sum.xyz * sum.xyz / n, vec3f(0.0)) / (n - 1.0);
    let standard_error = sqrt(max(max(variance.x, variance.y), variance.z) / n);
    return standard_error <= scene_info.adaptive_threshold;
}
//#endif

fn render_pixel(pixel: vec2u, counts: ptr<function, RayCounts>) {
    let index = pixel.y * scene_info.width + pixel.x;
    var sum = accum_sum[index];
    var sq = accum_sq[index];
    for (var k = 0u; k < dispatch.sample_count; k++) {
//#if sampler_adaptive
        if adaptive_done(sum, sq) {
            break;
        }
//#endif
        let sample_index = dispatch.sample_begin + k;
        var rng = rng_new(pixel, sample_index, scene_info.seed);
        let u = rng_next4(&rng);
        let film = vec2f(pixel) + pixel_sample(pixel, sample_index, u.xy);
        let c = radiance(camera_ray(film, u.zw), &rng, counts);
        // A NaN or Inf sample is dropped and counted, never averaged into the image.
        if is_finite3(c) && is_finite3(c * c) {
            sum += vec4f(c, 1.0);
            sq += vec4f(c * c, 0.0);
        } else {
            (*counts).n[COUNT_NAN] += 1u;
        }
    }
    accum_sum[index] = sum;
    accum_sq[index] = sq;
}

// 64-bit counters from u32 atomics: carry into the high word when the low word wraps.
fn add_counter(slot: u32, amount: u32) {
    let old = atomicAdd(&counters[2u * slot], amount);
    if old + amount < old {
        atomicAdd(&counters[2u * slot + 1u], 1u);
    }
}

@compute @workgroup_size(8, 8, 1)
fn render(@builtin(global_invocation_id) gid: vec3u, @builtin(local_invocation_index) local: u32) {
    var counts: RayCounts;
    let pixel = dispatch.tile_origin + gid.xy;
    if all(gid.xy < dispatch.tile_size) && pixel.x < scene_info.width && pixel.y < scene_info.height {
        render_pixel(pixel, &counts);
    }
    for (var k = 0u; k < 4u; k++) {
        if counts.n[k] != 0u {
            atomicAdd(&workgroup_counts[k], counts.n[k]);
        }
    }
    workgroupBarrier();
    if local < 4u {
        add_counter(local, atomicLoad(&workgroup_counts[local]));
    }
}
