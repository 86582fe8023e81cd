// Counter-based random numbers: every value is a pure function of (pixel, sample index,
// dimension, seed), so a render is reproducible whatever the tiling or pass split.
// pcg4d from Jarzynski & Olano, "Hash Functions for GPU Rendering", JCGT 9(3), 2020.

fn pcg4d(input: vec4u) -> vec4u {
    var v = input * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v ^= v >> vec4u(16u);
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}

struct Rng {
    key: vec3u,
    // Dimension counter: each draw consumes one.
    dimension: u32,
}

fn rng_new(pixel: vec2u, sample_index: u32, seed: u32) -> Rng {
    let seed_hash = pcg4d(vec4u(seed, 0x9e3779b9u, 0x85ebca6bu, 0xc2b2ae35u)).x;
    return Rng(vec3u(pixel.x ^ seed_hash, pixel.y, sample_index), 0u);
}

// Four uniform numbers in [0, 1). Uses the top 24 bits: dividing a full u32 could round to 1.
fn rng_next4(rng: ptr<function, Rng>) -> vec4f {
    let bits = pcg4d(vec4u((*rng).key, (*rng).dimension));
    (*rng).dimension += 1u;
    return vec4f(bits >> vec4u(8u)) * (1.0 / 16777216.0);
}
