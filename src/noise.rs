//! Perlin gradient noise and the procedural texture patterns, on the CPU. The shader's
//! shaders/noise.wgsl and shaders/textures.wgsl compute the same functions in f32 from the
//! same permutation table; this mirror is what the tests hold them to, and where the
//! noise's range is measured.
//!
//! Ken Perlin, "An Image Synthesizer", SIGGRAPH 1985 (gradient noise, the cubic fade
//! 3t² − 2t³); "Improving Noise", SIGGRAPH 2002 (the quintic fade 6t⁵ − 15t⁴ + 10t³ and the
//! twelve edge gradients in 3D).

use crate::scene::{FadeKind, Texture, TextureKind};
use glam::{Vec2, Vec3};

/// Lattice size of the permutation table.
const PERIOD: usize = 256;

/// The permutation table, doubled to 512 entries so two lookups never wrap: a fixed
/// shuffle of 0..255 (SplitMix64 from a constant), the same in every run. Texture seeds
/// offset the lattice instead of reshuffling, so one upload serves every texture.
pub fn permutation() -> Vec<u32> {
    let mut state = 0x005e_ed0f_9e37_79b9_u64;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut p: Vec<u32> = (0..PERIOD as u32).collect();
    for i in (1..PERIOD).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        p.swap(i, j);
    }
    let mut doubled = p.clone();
    doubled.extend_from_slice(&p);
    doubled
}

/// Noise evaluation with one permutation table.
pub struct Noise {
    perm: Vec<u32>,
}

impl Default for Noise {
    fn default() -> Self {
        Noise {
            perm: permutation(),
        }
    }
}

fn fade(t: f32, kind: FadeKind) -> f32 {
    match kind {
        FadeKind::Cubic => t * t * (3.0 - 2.0 * t),
        FadeKind::Quintic => t * t * t * (t * (t * 6.0 - 15.0) + 10.0),
    }
}

fn lerp(a: f32, b: f32, t: f32) -> f32 {
    a + t * (b - a)
}

/// Eight unit gradients at multiples of 45°.
const GRAD2: [[f32; 2]; 8] = [
    [1.0, 0.0],
    [
        std::f32::consts::FRAC_1_SQRT_2,
        std::f32::consts::FRAC_1_SQRT_2,
    ],
    [0.0, 1.0],
    [
        -std::f32::consts::FRAC_1_SQRT_2,
        std::f32::consts::FRAC_1_SQRT_2,
    ],
    [-1.0, 0.0],
    [
        -std::f32::consts::FRAC_1_SQRT_2,
        -std::f32::consts::FRAC_1_SQRT_2,
    ],
    [0.0, -1.0],
    [
        std::f32::consts::FRAC_1_SQRT_2,
        -std::f32::consts::FRAC_1_SQRT_2,
    ],
];

/// Perlin's twelve cube-edge gradients (length √2).
const GRAD3: [[f32; 3]; 12] = [
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
    [1.0, -1.0, 0.0],
    [-1.0, -1.0, 0.0],
    [1.0, 0.0, 1.0],
    [-1.0, 0.0, 1.0],
    [1.0, 0.0, -1.0],
    [-1.0, 0.0, -1.0],
    [0.0, 1.0, 1.0],
    [0.0, -1.0, 1.0],
    [0.0, 1.0, -1.0],
    [0.0, -1.0, -1.0],
];

impl Noise {
    fn p(&self, i: i32) -> u32 {
        self.perm[(i as u32 & 255) as usize]
    }

    fn hash2(&self, x: i32, y: i32, seed: u32) -> u32 {
        self.p(self.p(x.wrapping_add(seed as i32)) as i32 + y)
    }

    fn hash3(&self, x: i32, y: i32, z: i32, seed: u32) -> u32 {
        self.p(self.hash2(x, y, seed) as i32 + z)
    }

    /// 2D gradient noise as the lecture derives it: four corner gradients, their dot
    /// products with the corner-to-point vectors, blended along x then y by the fade.
    /// Range: |n| ≤ √2/2.
    pub fn noise2(&self, p: Vec2, seed: u32, kind: FadeKind) -> f32 {
        let cell = p.floor();
        let (ix, iy) = (cell.x as i32, cell.y as i32);
        let f = p - cell;
        let corner = |dx: i32, dy: i32| {
            let g = GRAD2[(self.hash2(ix + dx, iy + dy, seed) & 7) as usize];
            g[0] * (f.x - dx as f32) + g[1] * (f.y - dy as f32)
        };
        let (sx, sy) = (fade(f.x, kind), fade(f.y, kind));
        let bottom = lerp(corner(0, 0), corner(1, 0), sx);
        let top = lerp(corner(0, 1), corner(1, 1), sx);
        lerp(bottom, top, sy)
    }

    /// 3D gradient noise over the eight corners of a lattice cell.
    pub fn noise3(&self, p: Vec3, seed: u32, kind: FadeKind) -> f32 {
        let cell = p.floor();
        let (ix, iy, iz) = (cell.x as i32, cell.y as i32, cell.z as i32);
        let f = p - cell;
        let corner = |dx: i32, dy: i32, dz: i32| {
            let g = GRAD3[(self.hash3(ix + dx, iy + dy, iz + dz, seed) % 12) as usize];
            g[0] * (f.x - dx as f32) + g[1] * (f.y - dy as f32) + g[2] * (f.z - dz as f32)
        };
        let (sx, sy, sz) = (fade(f.x, kind), fade(f.y, kind), fade(f.z, kind));
        let x00 = lerp(corner(0, 0, 0), corner(1, 0, 0), sx);
        let x10 = lerp(corner(0, 1, 0), corner(1, 1, 0), sx);
        let x01 = lerp(corner(0, 0, 1), corner(1, 0, 1), sx);
        let x11 = lerp(corner(0, 1, 1), corner(1, 1, 1), sx);
        lerp(lerp(x00, x10, sy), lerp(x01, x11, sy), sz)
    }

    /// Fractal sum Σ 2⁻ᵏ noise(2ᵏ p) over `octaves`.
    pub fn fbm3(&self, p: Vec3, octaves: u32, seed: u32, kind: FadeKind) -> f32 {
        (0..octaves)
            .map(|k| {
                let s = (1u32 << k) as f32;
                self.noise3(p * s, seed, kind) / s
            })
            .sum()
    }

    /// Turbulence Σ 2⁻ᵏ |noise(2ᵏ p)|: creases where the noise crosses zero (marble).
    pub fn turbulence3(&self, p: Vec3, octaves: u32, seed: u32, kind: FadeKind) -> f32 {
        (0..octaves)
            .map(|k| {
                let s = (1u32 << k) as f32;
                self.noise3(p * s, seed, kind).abs() / s
            })
            .sum()
    }

    /// The texture's blend factor f in [0, 1] at surface coordinates `uv` and 3D point `p`
    /// (shaders/textures.wgsl, `texture_blend`); images are not procedural and give 0.
    pub fn blend(&self, t: &Texture, uv: Vec2, p: Vec3) -> f32 {
        let Vec2 { x: uu, y: vv } = t.apply_uv(uv);
        let tau = std::f32::consts::TAU;
        match t.kind {
            TextureKind::Checker => ((uu.floor() + vv.floor()).rem_euclid(2.0) > 0.5) as u8 as f32,
            TextureKind::Stripes => (uu.floor().rem_euclid(2.0) > 0.5) as u8 as f32,
            TextureKind::Brick => brick_mortar(uu, vv) as u8 as f32,
            TextureKind::Wood => {
                let q = p * t.frequency;
                let n = self.noise3(p * t.noise_frequency, t.seed, t.fade);
                (q.x * q.x + q.z * q.z + t.noise_amplitude * n).rem_euclid(1.0)
            }
            TextureKind::Marble => {
                let turb = self.turbulence3(p * t.noise_frequency, t.octaves, t.seed, t.fade);
                0.5 + 0.5 * (tau * t.frequency * p.x + t.noise_amplitude * turb).sin()
            }
            TextureKind::Noise => {
                let n = self.fbm3(p * t.noise_frequency, t.octaves, t.seed, t.fade);
                0.5 + 0.5 * (tau * t.frequency * p.x + t.noise_amplitude * n).sin()
            }
            TextureKind::Image => 0.0,
        }
    }
}

/// The lecture's brick pattern at (u, v): ten bricks per unit, rows offset by half a brick
/// through the parity test, mortar 0.1 wide.
pub fn brick_mortar(u: f32, v: f32) -> bool {
    let (tx, ty) = ((10.0 * u).floor(), (10.0 * v).floor());
    let oddity = (tx as i32 & 1) == (ty as i32 & 1);
    (oddity && 10.0 * u - tx < 0.1) || 10.0 * v - ty < 0.1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutation_is_a_permutation_twice() {
        let p = permutation();
        assert_eq!(p.len(), 512);
        let mut first: Vec<u32> = p[..256].to_vec();
        first.sort();
        assert_eq!(first, (0..256).collect::<Vec<u32>>());
        assert_eq!(p[..256], p[256..]);
    }

    /// A small deterministic point set away from the origin, negative coordinates included.
    fn points(n: usize) -> Vec<Vec3> {
        let mut s = 12345u32;
        let mut next = || {
            s = s.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
            (s >> 8) as f32 / (1u32 << 24) as f32
        };
        (0..n)
            .map(|_| {
                Vec3::new(
                    next() * 40.0 - 20.0,
                    next() * 40.0 - 20.0,
                    next() * 40.0 - 20.0,
                )
            })
            .collect()
    }

    /// Continuity: the largest jump between samples h apart shrinks in proportion to h
    /// (noise is C¹, so halving h about halves the jump), and it is small in absolute
    /// terms, also across lattice cell boundaries (the points straddle many cells).
    #[test]
    fn noise_is_continuous_across_cells() {
        let n = Noise::default();
        for fade_kind in [FadeKind::Cubic, FadeKind::Quintic] {
            let jumps: Vec<f32> = [1e-2f32, 5e-3, 2.5e-3]
                .iter()
                .map(|&h| {
                    points(20_000)
                        .iter()
                        .map(|&p| {
                            let d = Vec3::new(h, h * 0.7, -h * 0.4);
                            (n.noise3(p + d, 0, fade_kind) - n.noise3(p, 0, fade_kind)).abs()
                        })
                        .fold(0.0, f32::max)
                })
                .collect();
            assert!(
                jumps[0] < 0.05,
                "{fade_kind:?}: jump {} at h = 0.01",
                jumps[0]
            );
            for w in jumps.windows(2) {
                let ratio = w[1] / w[0];
                assert!((0.35..0.65).contains(&ratio), "{fade_kind:?}: {jumps:?}");
            }
        }
    }

    #[test]
    fn noise_is_repeatable_and_seeds_differ() {
        let (a, b) = (Noise::default(), Noise::default());
        let mut differ = 0;
        for p in points(1000) {
            let v = a.noise3(p, 0, FadeKind::Cubic);
            assert_eq!(v, b.noise3(p, 0, FadeKind::Cubic));
            if (v - a.noise3(p, 7, FadeKind::Cubic)).abs() > 1e-3 {
                differ += 1;
            }
        }
        assert!(
            differ > 900,
            "seed 7 matches seed 0 at {} of 1000 points",
            1000 - differ
        );
    }

    /// The documented ranges: |noise2| ≤ √2/2 (unit gradients, a proven bound) and
    /// |noise3| ≤ 1 measured over 10⁵ points (the README states the measured extremes).
    #[test]
    fn noise_stays_within_its_documented_range() {
        let n = Noise::default();
        let (mut max2, mut max3) = (0.0f32, 0.0f32);
        for p in points(100_000) {
            max2 = max2.max(n.noise2(p.truncate(), 0, FadeKind::Cubic).abs());
            max3 = max3.max(n.noise3(p, 0, FadeKind::Cubic).abs());
        }
        eprintln!("measured |noise2| ≤ {max2:.4}, |noise3| ≤ {max3:.4}");
        assert!(max2 <= std::f32::consts::FRAC_1_SQRT_2 + 1e-6, "{max2}");
        assert!(max3 <= 1.0, "{max3}");
        assert!(
            max2 > 0.4 && max3 > 0.5,
            "the range is not exercised: {max2}, {max3}"
        );
    }

    #[test]
    fn brick_pattern_follows_the_lecture_formula() {
        // Mortar along the bottom of each row, and at the left of every other brick.
        assert!(brick_mortar(0.05, 0.005));
        assert!(!brick_mortar(0.05, 0.05));
        assert!(brick_mortar(0.005, 0.05)); // tx = 0, ty = 0: even row, joint at u = 0
        assert!(!brick_mortar(0.005, 0.15)); // ty = 1: the joint moved
        assert!(brick_mortar(0.105, 0.15)); // tx = 1, ty = 1: joint here instead
    }

    #[test]
    fn noise_is_zero_on_the_lattice() {
        let n = Noise::default();
        for (x, y, z) in [(0, 0, 0), (3, -2, 7), (-5, 4, -1)] {
            assert_eq!(
                n.noise2(Vec2::new(x as f32, y as f32), 0, FadeKind::Cubic),
                0.0
            );
            assert_eq!(
                n.noise3(
                    Vec3::new(x as f32, y as f32, z as f32),
                    0,
                    FadeKind::Quintic
                ),
                0.0
            );
        }
    }
}
