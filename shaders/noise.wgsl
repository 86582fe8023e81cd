// Perlin gradient noise, as src/noise.rs computes it on the CPU (the tests hold the two
// together): Perlin, "An Image Synthesizer", SIGGRAPH 1985, and "Improving Noise",
// SIGGRAPH 2002 (quintic fade, twelve edge gradients in 3D). The permutation table is
// uploaded once; a texture's seed offsets the lattice.

@group(SCENE_GROUP) @binding(NOISE_PERMUTATION_BINDING) var noise_permutation_records: texture_2d<u32>;

fn noise_p(i: i32) -> u32 {
    return record_word(noise_permutation_records, u32(i) & 255u);
}

fn noise_hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    return noise_p(i32(noise_p(i32(noise_p(x + i32(seed))) + y)) + z);
}

// 3t^2 - 2t^3 (the lecture's ease curve) or 6t^5 - 15t^4 + 10t^3.
fn noise_fade(t: vec3f, quintic: bool) -> vec3f {
    if quintic {
        return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    }
    return t * t * (3.0 - 2.0 * t);
}

// Perlin's twelve cube-edge gradients, dotted with d.
fn noise_grad3(h: u32, d: vec3f) -> f32 {
    switch h % 12u {
        case 0u: { return d.x + d.y; }
        case 1u: { return -d.x + d.y; }
        case 2u: { return d.x - d.y; }
        case 3u: { return -d.x - d.y; }
        case 4u: { return d.x + d.z; }
        case 5u: { return -d.x + d.z; }
        case 6u: { return d.x - d.z; }
        case 7u: { return -d.x - d.z; }
        case 8u: { return d.y + d.z; }
        case 9u: { return -d.y + d.z; }
        case 10u: { return d.y - d.z; }
        default: { return -d.y - d.z; }
    }
}

fn noise3(p: vec3f, seed: u32, quintic: bool) -> f32 {
    let cell = floor(p);
    let i = vec3i(cell);
    let f = p - cell;
    let s = noise_fade(f, quintic);
    let c000 = noise_grad3(noise_hash3(i.x, i.y, i.z, seed), f);
    let c100 = noise_grad3(noise_hash3(i.x + 1, i.y, i.z, seed), f - vec3f(1.0, 0.0, 0.0));
    let c010 = noise_grad3(noise_hash3(i.x, i.y + 1, i.z, seed), f - vec3f(0.0, 1.0, 0.0));
    let c110 = noise_grad3(noise_hash3(i.x + 1, i.y + 1, i.z, seed), f - vec3f(1.0, 1.0, 0.0));
    let c001 = noise_grad3(noise_hash3(i.x, i.y, i.z + 1, seed), f - vec3f(0.0, 0.0, 1.0));
    let c101 = noise_grad3(noise_hash3(i.x + 1, i.y, i.z + 1, seed), f - vec3f(1.0, 0.0, 1.0));
    let c011 = noise_grad3(noise_hash3(i.x, i.y + 1, i.z + 1, seed), f - vec3f(0.0, 1.0, 1.0));
    let c111 = noise_grad3(noise_hash3(i.x + 1, i.y + 1, i.z + 1, seed), f - vec3f(1.0, 1.0, 1.0));
    let x00 = mix(c000, c100, s.x);
    let x10 = mix(c010, c110, s.x);
    let x01 = mix(c001, c101, s.x);
    let x11 = mix(c011, c111, s.x);
    return mix(mix(x00, x10, s.y), mix(x01, x11, s.y), s.z);
}

// Sum of 2^-k noise(2^k p); with `absolute`, of |noise| (turbulence).
fn noise_octaves(p: vec3f, octaves: u32, seed: u32, quintic: bool, absolute: bool) -> f32 {
    var sum = 0.0;
    var scale = 1.0;
    for (var k = 0u; k < octaves; k++) {
        let n = noise3(p * scale, seed, quintic);
        sum += select(n, abs(n), absolute) / scale;
        scale *= 2.0;
    }
    return sum;
}
