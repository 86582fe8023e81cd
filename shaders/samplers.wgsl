// Where a sample falls in its pixel (the sampler), the random numbers of every later
// dimension (lens, shadow rays), how the reconstruction filter spreads a sample
// (importance-sampled filters: each sample keeps weight 1), and points on a unit disk for
// the lens. Only the branches of the scene's sampler and filter are compiled in; the code
// tested at run time is the one in SceneInfo, so the full shader can serve any scene.

//#if sampler_poisson
@group(FRAME_GROUP) @binding(POISSON_POINTS_BINDING) var<storage, read> poisson_points: array<vec2f>;
//#endif

// One camera sample's source of numbers, handed out one 2D dimension pair at a time.
// With the sequence samplers (sobol, adaptive) samples alternate between two replicates,
// independently scrambled copies of the pixel's sequence: the spread between their means
// is an unbiased estimate of the error that stratification leaves (randomised QMC).
struct SampleState {
    pixel: vec2u,
    // The camera sample's index among all of the pixel's samples.
    sample_index: u32,
    // Its index within its replicate's sequence, and that replicate (0 or 1).
    index: u32,
    replicate: u32,
    // The next unused dimension pair.
    next_pair: u32,
}

fn uses_sequence() -> bool {
    return scene_info.pixel_sampler == SAMPLER_SOBOL || scene_info.pixel_sampler == SAMPLER_ADAPTIVE;
}

fn sample_state(pixel: vec2u, sample_index: u32) -> SampleState {
    if uses_sequence() {
        return SampleState(pixel, sample_index, sample_index >> 1u, sample_index & 1u, 0u);
    }
    return SampleState(pixel, sample_index, sample_index, 0u, 0u);
}

// Reserves `n` dimension pairs and returns the first. Callers that may skip a pair (a
// light facing away) still reserve it, so every later dimension keeps its number.
fn take_pairs(s: ptr<function, SampleState>, n: u32) -> u32 {
    let first = (*s).next_pair;
    (*s).next_pair += n;
    return first;
}

// What the points of dimension pair `pair` are drawn from, worked out once per pair so a
// light's shadow-ray loop does not repeat it per ray: the pair's three scramble seeds
// (sequence samplers), or the seed-mixed pixel and the pair (the others).
fn pair_key(s: SampleState, pair: u32) -> vec4u {
//#if sampler_sobol || sampler_adaptive
    if uses_sequence() {
        return vec4u(pcg4d(vec4u(s.pixel, frame_info.seed ^ (s.replicate * 0x9e3779b9u), pair)).xyz, 0u);
    }
//#endif
    let seed_hash = pcg4d(vec4u(frame_info.seed, 0x9e3779b9u, 0x85ebca6bu, 0xc2b2ae35u)).x;
    return vec4u(s.pixel.x ^ seed_hash, s.pixel.y, pair, 0u);
}

// Point `index` of the pair with `key`, in [0, 1)^2: a point of the scrambled Sobol'
// sequence, or with the other samplers two independent uniform numbers (pcg4d of the key
// and the index; the top 24 bits, since dividing a full u32 could round to 1).
fn pair_point(key: vec4u, index: u32) -> vec2f {
//#if sampler_sobol || sampler_adaptive
    if uses_sequence() {
        return sobol_point(index, key.xyz);
    }
//#endif
    let bits = pcg4d(vec4u(key.x, key.y, index, key.z));
    return vec2f(bits.xy >> vec2u(8u)) * (1.0 / 16777216.0);
}

// Point `index` of dimension pair `pair` of this sample's pixel.
fn sample_point(s: SampleState, pair: u32, index: u32) -> vec2f {
    return pair_point(pair_key(s, pair), index);
}

// The next dimension pair of this sample.
fn next_2d(s: ptr<function, SampleState>) -> vec2f {
    return sample_point(*s, take_pairs(s, 1u), (*s).index);
}

// A bijection of [0, n) chosen by `seed`: a permutation of the next power of two built
// from steps that are each invertible modulo it (xor, odd multiplies, xor-shifts),
// applied again until the value falls below n ("cycle walking", which keeps a bijection).
fn permute_index(i: u32, n: u32, seed: u32) -> u32 {
    var mask = n - 1u;
    mask |= mask >> 1u;
    mask |= mask >> 2u;
    mask |= mask >> 4u;
    mask |= mask >> 8u;
    mask |= mask >> 16u;
    var x = i;
    loop {
        x = (x ^ seed) & mask;
        x = (x * 0x9e3779b1u + (seed >> 9u)) & mask;
        x ^= x >> 3u;
        x = (x * 0x85ebca6bu) & mask;
        x ^= x >> 5u;
        x = (x * 0xc2b2ae35u + (seed >> 19u)) & mask;
        x ^= x >> 2u;
        if x < n {
            break;
        }
    }
    return x;
}

// A point in [0, 1)^2 for sample `k` of `pixel`; `u` are the sample's first two numbers.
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
        // Strata are visited in an order of their own for each pixel and block, so a render
        // that stops early has an unbiased (if less even) set of strata, not the first rows.
        let strata = scene_info.strata_x * scene_info.strata_y;
        let order = pcg4d(vec4u(pixel, frame_info.seed, 0x4a495454u + k / strata)).x;
        let s = permute_index(k % strata, strata, order);
        let cell = vec2f(f32(s % scene_info.strata_x), f32(s / scene_info.strata_x));
        p = (cell + u) / vec2f(f32(scene_info.strata_x), f32(scene_info.strata_y));
    }
//#endif
//#if sampler_poisson
    if scene_info.pixel_sampler == SAMPLER_POISSON {
        // A random toroidal shift per pixel decorrelates neighbours and keeps the
        // pattern's minimum distance.
        let h = pcg4d(vec4u(pixel, frame_info.seed, 0x504f4953u));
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

// The film position of the sample, in pixels from the pixel's corner (dimension pair 0).
fn pixel_sample(s: ptr<function, SampleState>) -> vec2f {
    let u = next_2d(s);
    let p = pattern_point((*s).pixel, (*s).sample_index, u);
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
