//! The default sampler's sequence, through probe kernels running the shader's own code:
//! Owen-scrambled Sobol' points keep the (0,2)-net property in every power-of-two prefix
//! and aligned block, every prefix has a far lower L2-star discrepancy than random points,
//! and the jittered sampler's prefixes are unbiased.

use crate::gpu;
use prism::Prepared;
use prism::gpu::flatten::sampling_features;
use prism::render::probe::ProbeConstants;
use prism::scene::{FilterKind, SamplerKind};

/// `sample_point` of dimension pair `pair` for indices 0..n of each pixel in `pixels`
/// (replicate 0), and `pattern_point` for the jittered sampler.
fn points(sampler: SamplerKind, spp: u32, pair: u32, pixels: u32, n: u32) -> Option<Vec<[f64; 2]>> {
    let gpu = gpu()?;
    let prepared = Prepared::new(
        prism::scene::parse_str(
            "[camera]\nwidth = 64\nheight = 64\n",
            std::path::Path::new("test.toml"),
            std::path::Path::new("."),
        )
        .unwrap(),
    );
    let settings = crate::probe_settings(64, 11, spp, sampler, FilterKind::Box);
    let constants = ProbeConstants::new(&prepared.scene, &prepared.gpu, &settings);
    let body = format!(
        "fn probe(i: u32) -> vec4f {{
            let pixel = vec2u(i / {n}u % 64u, i / {n}u / 64u);
            let k = i % {n}u;
            // Replicate 0 holds the even sample indices.
            var state = sample_state(pixel, 2u * k);
            let u = sample_point(state, {pair}u, state.index);
            return vec4f(pattern_point(pixel, k, u), 0.0, 0.0);
        }}"
    );
    let out = prism::render::probe::probe(
        gpu,
        sampling_features(sampler, FilterKind::Box),
        &constants,
        &body,
        pixels * n,
    )
    .expect("probe");
    Some(out.iter().map(|p| [p[0] as f64, p[1] as f64]).collect())
}

/// Squared L2-star discrepancy of points in [0,1)² by Warnock's closed form (Warnock
/// 1972; Matoušek, "Geometric Discrepancy", 1999): 1/9 − (2/n) Σ_i Π_k (1 − x_ik²)/2 +
/// (1/n²) Σ_i Σ_j Π_k (1 − max(x_ik, x_jk)). Its expectation for n uniform random points is
/// (1/4 − 1/9)/n.
fn l2_star_discrepancy_sq(p: &[[f64; 2]]) -> f64 {
    let n = p.len() as f64;
    let single: f64 = p
        .iter()
        .map(|x| (1.0 - x[0] * x[0]) * (1.0 - x[1] * x[1]) / 4.0)
        .sum();
    let mut pairs = 0.0;
    for a in p {
        for b in p {
            pairs += (1.0 - a[0].max(b[0])) * (1.0 - a[1].max(b[1]));
        }
    }
    1.0 / 9.0 - 2.0 / n * single + pairs / (n * n)
}

#[test]
fn every_power_of_two_block_of_a_pixel_is_a_zero_two_net() {
    // 64 pixels × 256 indices, two dimension pairs: every aligned block of 2^k points
    // (k ≤ 8) has exactly one point in each elementary interval [a/2^i, (a+1)/2^i) ×
    // [b/2^j, (b+1)/2^j) with i + j = k.
    for pair in [0, 5] {
        let Some(pts) = points(SamplerKind::Sobol, 256, pair, 64, 256) else {
            return;
        };
        for pixel in pts.chunks(256) {
            for k in 0..=8u32 {
                let block = 1usize << k;
                for start in (0..256).step_by(block) {
                    let set = &pixel[start..start + block];
                    for i in 0..=k {
                        let j = k - i;
                        let mut seen = vec![false; block];
                        for p in set {
                            let a = (p[0] * (1u64 << i) as f64) as usize;
                            let b = (p[1] * (1u64 << j) as f64) as usize;
                            let cell = (a << j) | b;
                            assert!(
                                !seen[cell],
                                "pair {pair}: points {start}..{} put two in a 2^-{i} × 2^-{j} box",
                                start + block
                            );
                            seen[cell] = true;
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn every_prefix_is_far_more_uniform_than_random_points() {
    let pixels = 64;
    let n = 64;
    let (Some(sobol), Some(random)) = (
        points(SamplerKind::Sobol, 64, 2, pixels, n),
        points(SamplerKind::Random, 64, 2, pixels, n),
    ) else {
        return;
    };
    let mean = |pts: &[[f64; 2]], m: usize| {
        pts.chunks(n as usize)
            .map(|pixel| l2_star_discrepancy_sq(&pixel[..m]))
            .sum::<f64>()
            / pixels as f64
    };
    let mut report = Vec::new();
    for m in 1..=n as usize {
        let expected_random = (0.25 - 1.0 / 9.0) / m as f64;
        report.push(format!("{m}: {:.3}", mean(&sobol, m) / expected_random));
    }
    eprintln!(
        "sobol / random mean squared L2-star discrepancy by prefix: {}",
        report.join(", ")
    );
    for m in 1..=n as usize {
        let expected_random = (0.25 - 1.0 / 9.0) / m as f64;
        let (s, r) = (mean(&sobol, m), mean(&random, m));
        // The random sampler is what theory says random points are (64 pixels: within 35 %),
        // which checks the measure itself.
        assert!(
            (r / expected_random - 1.0).abs() < 0.35,
            "prefix {m}: random points' discrepancy² {r:.5} vs expected {expected_random:.5}"
        );
        // A (0,2)-sequence: O(log m / m²) against random's 1/m, so the ratio falls about
        // as log m / m; held to 1.5 (1 + ln m) / m at every prefix (measured: 0.63 at 2,
        // 0.30 at 9, 0.12 at 37, 0.044 at 64; random points stay at 1).
        let bound = (1.5 * (1.0 + (m as f64).ln()) / m as f64).min(1.2);
        assert!(
            s < bound * expected_random,
            "prefix {m}: sobol discrepancy² {s:.6} is {:.3} of random's",
            s / expected_random
        );
    }
}

#[test]
fn jittered_prefixes_cover_the_whole_pixel() {
    // 64 strata (8 × 8): the first 8 samples of each pixel used to be the first row of
    // strata (y < 1/8). Visited in a per-pixel order, their mean is the pixel's middle.
    let pixels = 256;
    let Some(pts) = points(SamplerKind::Jittered, 64, 0, pixels, 64) else {
        return;
    };
    for prefix in [1usize, 4, 8, 16] {
        let (mut sx, mut sy) = (0.0, 0.0);
        for pixel in pts.chunks(64) {
            for p in &pixel[..prefix] {
                sx += p[0];
                sy += p[1];
            }
        }
        let count = (pixels * prefix as u32) as f64;
        let (mx, my) = (sx / count, sy / count);
        // A uniform mean has standard deviation sqrt(1/12 / count) ≤ 0.018 here.
        assert!(
            (mx - 0.5).abs() < 0.06 && (my - 0.5).abs() < 0.06,
            "prefix {prefix}: mean point ({mx:.3}, {my:.3})"
        );
    }
    // And the whole pattern is still one point per stratum.
    for pixel in pts.chunks(64) {
        let mut seen = [false; 64];
        for p in pixel {
            let cell = (p[1] * 8.0) as usize * 8 + (p[0] * 8.0) as usize;
            assert!(!seen[cell], "two samples in stratum {cell}");
            seen[cell] = true;
        }
    }
}
