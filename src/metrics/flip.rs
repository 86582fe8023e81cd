//! LDR FLIP: a perceptual difference between two sRGB images, from Andersson, Nilsson,
//! Akenine-Möller, Oskarsson, Åström and Fairchild, "FLIP: A Difference Evaluator for
//! Alternating Images", HPG 2020. Unlike RMSE it weighs errors the way a viewer flipping
//! between the two images at a given distance sees them: colour errors after the eye's
//! contrast sensitivity blurs them, boosted where edges or points differ.
//!
//! Written from the paper's equations; checked against the authors' `flip-evaluator`
//! package in the tests below.

/// Pixels per degree of visual angle: the paper's default, a 0.7 m wide 4K screen seen
/// from 0.7 m.
pub const DEFAULT_PPD: f32 = 67.0;

/// Per-pixel FLIP error in [0, 1] for two images of `width` × `height` sRGB-encoded
/// values in [0, 1] (values outside are clamped).
pub fn flip_map(
    reference: &[[f32; 3]],
    test: &[[f32; 3]],
    width: usize,
    height: usize,
    ppd: f32,
) -> Vec<f32> {
    assert_eq!(reference.len(), width * height, "reference size");
    assert_eq!(test.len(), width * height, "test size");
    let linear = |img: &[[f32; 3]]| -> Vec<[f32; 3]> {
        img.iter()
            .map(|p| p.map(|c| srgb_to_linear(c.clamp(0.0, 1.0))))
            .collect()
    };
    let (ref_lin, test_lin) = (linear(reference), linear(test));
    let colour = colour_pipeline(&ref_lin, &test_lin, width, height, ppd);
    let feature = feature_pipeline(&ref_lin, &test_lin, width, height, ppd);
    colour
        .iter()
        .zip(&feature)
        .map(|(&c, &f)| c.powf(1.0 - f))
        .collect()
}

/// Mean of the FLIP map: the single figure FLIP reports.
pub fn mean_flip(reference: &[[f32; 3]], test: &[[f32; 3]], width: usize, height: usize) -> f64 {
    let map = flip_map(reference, test, width, height, DEFAULT_PPD);
    map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64
}

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear sRGB (D65) to CIE XYZ.
fn rgb_to_xyz(c: [f32; 3]) -> [f32; 3] {
    [
        0.412_456_4 * c[0] + 0.357_576_1 * c[1] + 0.180_437_5 * c[2],
        0.212_672_9 * c[0] + 0.715_152_2 * c[1] + 0.072_175_0 * c[2],
        0.019_333_9 * c[0] + 0.119_192 * c[1] + 0.950_304_1 * c[2],
    ]
}

fn xyz_to_rgb(c: [f32; 3]) -> [f32; 3] {
    [
        3.240_454_2 * c[0] - 1.537_138_5 * c[1] - 0.498_531_4 * c[2],
        -0.969_266 * c[0] + 1.876_010_8 * c[1] + 0.041_556 * c[2],
        0.055_643_4 * c[0] - 0.204_025_9 * c[1] + 1.057_225_2 * c[2],
    ]
}

/// XYZ of linear white (1, 1, 1): the reference white for both opponent spaces.
fn white() -> [f32; 3] {
    rgb_to_xyz([1.0; 3])
}

/// YCxCz: CIELAB without the cube root, a linear opponent space in which the contrast
/// sensitivity filters are applied (paper section 3.1).
fn xyz_to_ycxcz(c: [f32; 3]) -> [f32; 3] {
    let w = white();
    let (x, y, z) = (c[0] / w[0], c[1] / w[1], c[2] / w[2]);
    [116.0 * y - 16.0, 500.0 * (x - y), 200.0 * (y - z)]
}

fn ycxcz_to_xyz(c: [f32; 3]) -> [f32; 3] {
    let w = white();
    let y = (c[0] + 16.0) / 116.0;
    let x = c[1] / 500.0 + y;
    let z = y - c[2] / 200.0;
    [x * w[0], y * w[1], z * w[2]]
}

fn xyz_to_lab(c: [f32; 3]) -> [f32; 3] {
    let w = white();
    let delta: f32 = 6.0 / 29.0;
    let f = |t: f32| {
        if t > delta.powi(3) {
            t.cbrt()
        } else {
            t / (3.0 * delta * delta) + 4.0 / 29.0
        }
    };
    let (fx, fy, fz) = (f(c[0] / w[0]), f(c[1] / w[1]), f(c[2] / w[2]));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// The Hunt effect: chroma is perceived weaker at low lightness (paper eq. 2).
fn hunt(lab: [f32; 3]) -> [f32; 3] {
    [lab[0], 0.01 * lab[0] * lab[1], 0.01 * lab[0] * lab[2]]
}

/// HyAB distance (Abasi et al. 2020): city-block in lightness, Euclidean in chroma,
/// which fits large colour differences better than ΔE*ab.
fn hyab(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).abs() + ((a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Exponent compressing colour differences (paper: q_c = 0.7).
const QC: f32 = 0.7;
/// Exponent of the feature difference (q_f = 0.5).
const QF: f32 = 0.5;
/// Fraction of the maximum colour difference mapped to `PT` of the error range.
const PC: f32 = 0.4;
const PT: f32 = 0.95;
/// Edge and point detector width in degrees (w = 0.082°).
const FEATURE_WIDTH_DEG: f32 = 0.082;

/// Colour pipeline: CSF-filtered images compared in Hunt-adjusted L*a*b* by HyAB,
/// compressed and mapped into [0, 1] (paper section 3.1).
fn colour_pipeline(
    reference: &[[f32; 3]],
    test: &[[f32; 3]],
    width: usize,
    height: usize,
    ppd: f32,
) -> Vec<f32> {
    let filtered = |img: &[[f32; 3]]| -> Vec<[f32; 3]> {
        let opponent: Vec<[f32; 3]> = img.iter().map(|&p| xyz_to_ycxcz(rgb_to_xyz(p))).collect();
        let blurred = csf_filter(&opponent, width, height, ppd);
        blurred
            .into_iter()
            .map(|p| {
                let rgb = xyz_to_rgb(ycxcz_to_xyz(p)).map(|c| c.clamp(0.0, 1.0));
                hunt(xyz_to_lab(rgb_to_xyz(rgb)))
            })
            .collect()
    };
    let (r, t) = (filtered(reference), filtered(test));
    let lab = |c: [f32; 3]| hunt(xyz_to_lab(rgb_to_xyz(c)));
    let cmax = hyab(lab([0.0, 1.0, 0.0]), lab([0.0, 0.0, 1.0])).powf(QC);
    let (knee, ramp) = (PC * cmax, (1.0 - PT) / (cmax - PC * cmax));
    r.iter()
        .zip(&t)
        .map(|(&a, &b)| {
            let e = hyab(a, b).powf(QC);
            if e < knee {
                PT / knee * e
            } else {
                PT + (e - knee) * ramp
            }
        })
        .collect()
}

/// Contrast sensitivity parameters per opponent channel: (a1, b1, a2, b2) of the sum of
/// two Gaussians a·√(π/b)·exp(−π²x²/b), x in degrees (paper table 1).
const CSF: [[f32; 4]; 3] = [
    [1.0, 0.0047, 0.0, 1e-5],
    [1.0, 0.0053, 0.0, 1e-5],
    [34.1, 0.04, 13.5, 0.025],
];

/// Applies each channel's contrast sensitivity filter, normalised to unit sum. Each
/// Gaussian term is separable, so the 2D filter is a weighted sum of separable passes.
fn csf_filter(img: &[[f32; 3]], width: usize, height: usize, ppd: f32) -> Vec<[f32; 3]> {
    let b_max = CSF.iter().flat_map(|c| [c[1], c[3]]).fold(0.0, f32::max);
    let radius = (3.0 * (b_max / (2.0 * std::f32::consts::PI.powi(2))).sqrt() * ppd).ceil() as i32;
    let mut out = vec![[0.0f32; 3]; img.len()];
    for (ch, &[a1, b1, a2, b2]) in CSF.iter().enumerate() {
        let plane: Vec<f32> = img.iter().map(|p| p[ch]).collect();
        let mut sum = vec![0.0f32; img.len()];
        let mut weight = 0.0f32;
        for (a, b) in [(a1, b1), (a2, b2)] {
            if a == 0.0 {
                continue;
            }
            let kernel: Vec<f32> = (-radius..=radius)
                .map(|i| {
                    let x = i as f32 / ppd;
                    (-std::f32::consts::PI.powi(2) * x * x / b).exp()
                })
                .collect();
            let scale = a * (std::f32::consts::PI / b).sqrt();
            let k_sum: f32 = kernel.iter().sum();
            weight += scale * k_sum * k_sum;
            let blurred = convolve_separable(&plane, width, height, &kernel, &kernel);
            for (s, v) in sum.iter_mut().zip(blurred) {
                *s += scale * v;
            }
        }
        for (o, s) in out.iter_mut().zip(sum) {
            o[ch] = s / weight;
        }
    }
    out
}

/// 2D convolution with `kx` along rows then `ky` along columns, clamping at the borders.
fn convolve_separable(
    plane: &[f32],
    width: usize,
    height: usize,
    kx: &[f32],
    ky: &[f32],
) -> Vec<f32> {
    let pass = |src: &[f32], k: &[f32], horizontal: bool| -> Vec<f32> {
        let r = (k.len() / 2) as isize;
        let mut dst = vec![0.0f32; src.len()];
        for y in 0..height {
            for x in 0..width {
                let mut acc = 0.0;
                for (i, &w) in k.iter().enumerate() {
                    let d = i as isize - r;
                    let (sx, sy) = if horizontal {
                        ((x as isize + d).clamp(0, width as isize - 1) as usize, y)
                    } else {
                        (x, (y as isize + d).clamp(0, height as isize - 1) as usize)
                    };
                    acc += w * src[sy * width + sx];
                }
                dst[y * width + x] = acc;
            }
        }
        dst
    };
    pass(&pass(plane, kx, true), ky, false)
}

/// Feature pipeline: differences in edge (first Gaussian derivative) and point (second
/// derivative) magnitudes of the achromatic channel (paper section 3.2).
fn feature_pipeline(
    reference: &[[f32; 3]],
    test: &[[f32; 3]],
    width: usize,
    height: usize,
    ppd: f32,
) -> Vec<f32> {
    let sigma = 0.5 * FEATURE_WIDTH_DEG * ppd;
    let radius = (3.0 * sigma).ceil() as i32;
    let gauss: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let g_sum: f32 = gauss.iter().sum();
    let gauss: Vec<f32> = gauss.iter().map(|g| g / g_sum).collect();
    // Derivative kernels with their positive and negative weights each summing to ±1.
    let balance = |k: Vec<f32>| -> Vec<f32> {
        let pos: f32 = k.iter().filter(|&&v| v > 0.0).sum();
        let neg: f32 = -k.iter().filter(|&&v| v < 0.0).sum::<f32>();
        k.into_iter()
            .map(|v| if v > 0.0 { v / pos } else { v / neg })
            .collect()
    };
    let edge = balance(
        (-radius..=radius)
            .zip(&gauss)
            .map(|(i, g)| -(i as f32) * g)
            .collect(),
    );
    let point = balance(
        (-radius..=radius)
            .zip(&gauss)
            .map(|(i, g)| ((i * i) as f32 / (sigma * sigma) - 1.0) * g)
            .collect(),
    );
    let features = |img: &[[f32; 3]]| -> (Vec<f32>, Vec<f32>) {
        // Normalised achromatic channel of YCxCz: (Y + 16) / 116 = Y / Y_white.
        let y: Vec<f32> = img
            .iter()
            .map(|&p| (xyz_to_ycxcz(rgb_to_xyz(p))[0] + 16.0) / 116.0)
            .collect();
        let magnitude = |k: &[f32]| -> Vec<f32> {
            let dx = convolve_separable(&y, width, height, k, &gauss);
            let dy = convolve_separable(&y, width, height, &gauss, k);
            dx.iter().zip(&dy).map(|(a, b)| a.hypot(*b)).collect()
        };
        (magnitude(&edge), magnitude(&point))
    };
    let ((re, rp), (te, tp)) = (features(reference), features(test));
    (0..reference.len())
        .map(|i| {
            let d = (re[i] - te[i]).abs().max((rp[i] - tp[i]).abs());
            (d / std::f32::consts::SQRT_2).powf(QF)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_score_zero() {
        let img: Vec<[f32; 3]> = (0..32 * 32)
            .map(|i| [(i % 7) as f32 / 7.0, (i % 5) as f32 / 5.0, 0.3])
            .collect();
        let map = flip_map(&img, &img, 32, 32, DEFAULT_PPD);
        assert!(map.iter().all(|&v| v == 0.0));
    }

    const W: usize = 64;
    const H: usize = 48;

    /// The crafted reference of tools/flip_reference.py, before 8-bit quantisation.
    fn crafted(x: usize, y: usize) -> [f32; 3] {
        if (20..30).contains(&y) && (10..40).contains(&x) {
            return [0.9, 0.1, 0.1];
        }
        let xf = x as f64;
        [
            (xf / W as f64) as f32,
            (y as f64 / H as f64) as f32,
            (0.5 + 0.5 * (xf / 5.0).sin()) as f32,
        ]
    }

    fn quantise(img: impl Iterator<Item = [f32; 3]>) -> Vec<[f32; 3]> {
        img.map(|p| p.map(|c| (c * 255.0).round() / 255.0))
            .collect()
    }

    fn grid() -> impl Iterator<Item = (usize, usize)> {
        (0..H).flat_map(|y| (0..W).map(move |x| (x, y)))
    }

    /// Mean FLIP of the four distortions agrees with the authors' implementation
    /// (`flip-evaluator` 1.7, values printed by tools/flip_reference.py) to 1e-3.
    #[test]
    fn matches_the_reference_implementation() {
        let reference = quantise(grid().map(|(x, y)| crafted(x, y)));
        let wrap = |v: isize, n: usize| v.rem_euclid(n as isize) as usize;
        let cases: [(&str, Vec<[f32; 3]>, f64); 4] = [
            (
                "offset",
                quantise(grid().map(|(x, y)| crafted(x, y).map(|c| (c + 0.1).clamp(0.0, 1.0)))),
                0.395614,
            ),
            (
                "shift",
                quantise(grid().map(|(x, y)| crafted(wrap(x as isize - 2, W), y))),
                0.321863,
            ),
            (
                "blur",
                quantise(grid().map(|(x, y)| {
                    let taps = [
                        crafted(x, y),
                        crafted(x, wrap(y as isize - 1, H)),
                        crafted(wrap(x as isize - 1, W), y),
                        crafted(x, wrap(y as isize + 1, H)),
                    ];
                    [0, 1, 2].map(|c| taps.iter().map(|t| t[c]).sum::<f32>() / 4.0)
                })),
                0.141981,
            ),
            (
                "dark",
                quantise(grid().map(|(x, y)| crafted(x, y).map(|c| c * 0.1))),
                0.947189,
            ),
        ];
        for (name, test, expected) in cases {
            let got = mean_flip(&reference, &test, W, H);
            assert!(
                (got - expected).abs() < 1e-3,
                "{name}: FLIP {got:.6}, reference implementation {expected:.6}"
            );
        }
    }

    /// More noise must never look closer: FLIP rises with the noise amplitude.
    #[test]
    fn rises_with_noise() {
        let reference = quantise(grid().map(|(x, y)| crafted(x, y)));
        let mut state = 0x9e37_79b9u32;
        let noise: Vec<f32> = (0..W * H * 3)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
            })
            .collect();
        let scores: Vec<f64> = [0.02, 0.05, 0.1, 0.2]
            .iter()
            .map(|&amplitude| {
                let test = quantise(reference.iter().enumerate().map(|(i, p)| {
                    [0, 1, 2].map(|c| (p[c] + amplitude * noise[3 * i + c]).clamp(0.0, 1.0))
                }));
                mean_flip(&reference, &test, W, H)
            })
            .collect();
        assert!(scores.windows(2).all(|w| w[0] < w[1]), "{scores:?}");
        assert!(scores[0] > 0.0);
    }

    #[test]
    fn colour_conversions_round_trip() {
        let c = [0.2, 0.7, 0.4];
        let back = xyz_to_rgb(ycxcz_to_xyz(xyz_to_ycxcz(rgb_to_xyz(c))));
        for i in 0..3 {
            assert!((back[i] - c[i]).abs() < 1e-5, "{back:?}");
        }
    }
}
