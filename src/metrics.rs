//! Image comparison: the metrics the golden tests use, and that users get for their own
//! image-diff tests.

/// Root-mean-square error over all channels.
pub fn rmse(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    let sum: f64 = a
        .iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64 - q[c] as f64).powi(2)))
        .sum();
    (sum / (3 * a.len().max(1)) as f64).sqrt()
}

/// Peak signal-to-noise ratio in dB for values in [0, peak]; infinite for identical images.
pub fn psnr(a: &[[f32; 3]], b: &[[f32; 3]], peak: f64) -> f64 {
    let e = rmse(a, b);
    if e == 0.0 {
        f64::INFINITY
    } else {
        20.0 * (peak / e).log10()
    }
}

/// Fraction of pixels whose largest channel difference exceeds `tolerance`.
pub fn fraction_differing(a: &[[f32; 3]], b: &[[f32; 3]], tolerance: f32) -> f64 {
    assert_eq!(a.len(), b.len(), "images differ in size");
    let n = a
        .iter()
        .zip(b)
        .filter(|(p, q)| (0..3).any(|c| (p[c] - q[c]).abs() > tolerance))
        .count();
    n as f64 / a.len().max(1) as f64
}
