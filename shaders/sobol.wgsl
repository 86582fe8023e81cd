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
// der Corput sequence. Dimension 1's generator matrix is Pascal's triangle mod 2 (v_0 = 1/2,
// v_k = v_(k-1) xor v_(k-1)/2): by Lucas's theorem its digit r (weight 2^-(r+1)) is the
// xor of the index bits c whose positions contain r's bits (r & c == r), a superset sum
// over the five bits of a bit position, done here in five masked shift-xors. (A loop over
// the index's set bits, the textbook form, also made lavapipe on Mesa 22.3 stop taking a
// pixel's samples after about 1,700 shadow rays in one dispatch; seen, not understood.)
fn sobol_2d(index: u32) -> vec2u {
    var digits = index;
    digits ^= (digits >> 1u) & 0x55555555u;
    digits ^= (digits >> 2u) & 0x33333333u;
    digits ^= (digits >> 4u) & 0x0f0f0f0fu;
    digits ^= (digits >> 8u) & 0x00ff00ffu;
    digits ^= (digits >> 16u) & 0x0000ffffu;
    return vec2u(reverseBits(index), reverseBits(digits));
}

// Point `index` of the scrambled sequence with `seeds` (index shuffle, x and y scrambles).
fn sobol_point(index: u32, seeds: vec3u) -> vec2f {
    let p = sobol_2d(owen_scramble(index, seeds.x));
    let x = vec2u(owen_scramble(p.x, seeds.y), owen_scramble(p.y, seeds.z));
    return vec2f(x >> vec2u(8u)) * (1.0 / 16777216.0);
}
