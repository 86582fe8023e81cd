// Where a sample falls in its pixel (the sampler), how the reconstruction filter spreads
// it (importance-sampled filters: each sample keeps weight 1), and points on a unit disk
// for the lens. Only the branches of the scene's sampler and filter are compiled in; the
// code tested at run time is the one in SceneInfo, so the full shader can serve any scene.

//#if sampler_poisson
@group(0) @binding(8) var<storage, read> poisson_points: array<vec2f>;
//#endif

// A point in [0, 1)^2 for sample `k` of `pixel`; `u` are two fresh uniform numbers.
fn pattern_point(pixel: vec2u, k: u32, u: vec2f) -> vec2f {
    var p = u;
//#if sampler_center
    if scene_info.pixel_sampler == SAMPLER_CENTER {
        p = vec2f(0.5);
    }
//#endif
//#if sampler_grid
    if scene_info.pixel_sampler == SAMPLER_GRID {
        let n = scene_info.strata_x;
        let cell = k % (n * n);
        p = (vec2f(f32(cell % n), f32(cell / n)) + 0.5) / f32(n);
    }
//#endif
//#if sampler_jittered
    if scene_info.pixel_sampler == SAMPLER_JITTERED {
        let s = k % (scene_info.strata_x * scene_info.strata_y);
        let cell = vec2f(f32(s % scene_info.strata_x), f32(s / scene_info.strata_x));
        p = (cell + u) / vec2f(f32(scene_info.strata_x), f32(scene_info.strata_y));
    }
//#endif
//#if sampler_poisson
    if scene_info.pixel_sampler == SAMPLER_POISSON {
        // A random toroidal shift per pixel decorrelates neighbours and keeps the
        // pattern's minimum distance.
        let h = pcg4d(vec4u(pixel, scene_info.seed, 0x504f4953u));
        let shift = vec2f(h.xy >> vec2u(8u)) * (1.0 / 16777216.0);
        p = fract(poisson_points[k % arrayLength(&poisson_points)] + shift);
    }
//#endif
    return p;
}

// Offset inside (or, for wide filters, around) the pixel, in pixels from its corner.
fn filter_offset(p: vec2f) -> vec2f {
    var offset = p;
//#if filter_tent
    if scene_info.pixel_filter == FILTER_TENT {
        // Inverse CDF of the tent on [-1, 1], per axis.
        let lo = sqrt(2.0 * p) - 1.0;
        let hi = 1.0 - sqrt(2.0 - 2.0 * p);
        offset = 0.5 + select(hi, lo, p < vec2f(0.5));
    }
//#endif
//#if filter_gaussian
    if scene_info.pixel_filter == FILTER_GAUSSIAN {
        // Radial inverse CDF of a Gaussian (sigma 0.5) truncated at radius 1.5.
        let sigma = 0.5;
        let radius = 1.5;
        let tail = 1.0 - exp(-radius * radius / (2.0 * sigma * sigma));
        let r = sigma * sqrt(-2.0 * log(max(1.0 - p.x * tail, 1e-30)));
        let phi = 6.2831853 * p.y;
        offset = 0.5 + r * vec2f(cos(phi), sin(phi));
    }
//#endif
    return offset;
}

// The film position of sample `k` of `pixel`, in pixels.
fn pixel_sample(pixel: vec2u, k: u32, u: vec2f) -> vec2f {
    let p = pattern_point(pixel, k, u);
    if scene_info.pixel_sampler == SAMPLER_CENTER {
        return vec2f(0.5);
    }
    return filter_offset(p);
}

// Shirley & Chiu's concentric map ("A Low Distortion Map Between Disk and Square", JGT
// 2(3), 1997): keeps strata compact, so stratified squares give stratified disks.
fn concentric_disk(u: vec2f) -> vec2f {
    let o = 2.0 * u - 1.0;
    if o.x == 0.0 && o.y == 0.0 {
        return vec2f(0.0);
    }
    let quarter_pi = 0.78539816;
    if abs(o.x) > abs(o.y) {
        let theta = quarter_pi * (o.y / o.x);
        return o.x * vec2f(cos(theta), sin(theta));
    }
    let theta = 2.0 * quarter_pi - quarter_pi * (o.x / o.y);
    return o.y * vec2f(cos(theta), sin(theta));
}
