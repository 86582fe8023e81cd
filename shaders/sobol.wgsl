// The default sampler's sequence: the first two dimensions of Sobol' (a (0,2)-sequence, so
// every aligned block of 2^k points is stratified in every elementary interval of area
// 2^-k), shuffled and Owen-scrambled by hashing (Burley, "Practical Hash-based Owen
// Scrambling", JCGT 9(4), 2020). Each 2D dimension pair of each pixel has its own seeds, so
// pairs are decorrelated from each other and from neighbouring pixels without breaking the
// stratification inside a pair; the index shuffle is itself an Owen scramble, which maps
// aligned blocks of indices to aligned blocks, so every power-of-two prefix of a pixel's
// samples is still a net.

// Owen scrambling of the bits of `v` (most significant first): each bit is flipped by a
// hash of the bits above it. Reversed, that is a hash in which every bit depends only on
// the bits below it; the hash is Vegdahl's improvement of Laine and Karras's (as in
// pbrt-v4's FastOwenScrambler).
fn owen_scramble(v: u32, seed: u32) -> u32 {
    var x = reverseBits(v);
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16u) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return reverseBits(x);
}

// Sobol' dimensions 0 and 1 of point `index` as 32-bit fractions. Dimension 0 is the van
// der Corput sequence; dimension 1's direction numbers are the rows of Pascal's triangle
// mod 2 (v_0 = 1/2, v_k = v_(k-1) xor v_(k-1)/2). A fixed 32-step loop: with a loop that
// ended when the index's remaining bits were zero, lavapipe (Mesa 22.3) stopped taking a
// pixel's samples after about 1,700 shadow rays in one dispatch (seen, not understood;
// tests/gpu/sampling.rs's solid-angle test renders 6,400 per pixel and caught it).
fn sobol_2d(index: u32) -> vec2u {
    var y = 0u;
    var v = 0x80000000u;
    for (var bit = 0u; bit < 32u; bit++) {
        y ^= v * ((index >> bit) & 1u);
        v ^= v >> 1u;
    }
    return vec2u(reverseBits(index), y);
}

// Point `index` of the scrambled sequence with `seeds` (index shuffle, x and y scrambles).
fn sobol_point(index: u32, seeds: vec3u) -> vec2f {
    let p = sobol_2d(owen_scramble(index, seeds.x));
    let x = vec2u(owen_scramble(p.x, seeds.y), owen_scramble(p.y, seeds.z));
    return vec2f(x >> vec2u(8u)) * (1.0 / 16777216.0);
}
