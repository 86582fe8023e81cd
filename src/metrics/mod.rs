//! Image comparison: the metrics the golden tests use, and that users get for their own
//! image-diff tests.

mod flip;
pub use flip::{DEFAULT_PPD, flip_map, mean_flip};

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

/// A metric the `diff` command reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    Rmse,
    Psnr,
    /// Mean LDR FLIP (perceptual, in [0, 1]).
    Flip,
}

impl std::str::FromStr for Metric {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "rmse" => Ok(Metric::Rmse),
            "psnr" => Ok(Metric::Psnr),
            "flip" => Ok(Metric::Flip),
            _ => Err("expected rmse, psnr or flip".into()),
        }
    }
}

/// Two images made comparable: PNG against PNG compares the stored (sRGB-encoded) values
/// in [0, 1], as the golden tests do; anything involving EXR compares linear values.
pub struct DiffInput {
    pub width: u32,
    pub height: u32,
    pub a: Vec<[f32; 3]>,
    pub b: Vec<[f32; 3]>,
    /// "srgb" or "linear".
    pub space: &'static str,
}

/// A linear image as a display shows it, the way FLIP (which judges displayed images)
/// must see it: clamped to [0, 1] and sRGB-encoded, as a PNG of it would be.
pub fn as_displayed(linear: &[[f32; 3]]) -> Vec<[f32; 3]> {
    linear
        .iter()
        .map(|p| p.map(|c| crate::output::linear_to_srgb(c.clamp(0.0, 1.0))))
        .collect()
}

/// Reads two images for comparison; a size mismatch is an error naming both sizes.
pub fn load_pair(a: &std::path::Path, b: &std::path::Path) -> crate::Result<DiffInput> {
    let is_png = |p: &std::path::Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("png"))
    };
    let (wa, ha, mut va) = crate::output::read_image(a)?;
    let (wb, hb, mut vb) = crate::output::read_image(b)?;
    if (wa, ha) != (wb, hb) {
        return Err(crate::Error::Usage(format!(
            "images differ in size: {} is {wa}x{ha}, {} is {wb}x{hb}",
            a.display(),
            b.display()
        )));
    }
    let srgb = is_png(a) && is_png(b);
    if srgb {
        for p in va.iter_mut().chain(vb.iter_mut()) {
            *p = p.map(crate::output::linear_to_srgb);
        }
    }
    Ok(DiffInput {
        width: wa,
        height: ha,
        a: va,
        b: vb,
        space: if srgb { "srgb" } else { "linear" },
    })
}

/// Per-pixel error image: the largest channel difference, scaled so `scale` is white,
/// through a black → red → yellow → white ramp.
pub fn heatmap(a: &[[f32; 3]], b: &[[f32; 3]], scale: f32) -> Vec<[f32; 3]> {
    let errors: Vec<f32> = a
        .iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|c| (p[c] - q[c]).abs()).fold(0.0, f32::max))
        .collect();
    error_ramp(&errors, scale)
}

/// Per-pixel errors (e.g. a FLIP map) through the heatmap's colour ramp, `scale` white.
pub fn error_ramp(errors: &[f32], scale: f32) -> Vec<[f32; 3]> {
    errors
        .iter()
        .map(|&e| {
            let x = (e / scale.max(f32::MIN_POSITIVE)).clamp(0.0, 1.0) * 3.0;
            let rgb = [
                x.min(1.0),
                (x - 1.0).clamp(0.0, 1.0),
                (x - 2.0).clamp(0.0, 1.0),
            ];
            // write_image encodes to sRGB; store linear values of the intended sRGB ramp.
            rgb.map(crate::output::srgb_to_linear)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_images_have_zero_error_and_infinite_psnr() {
        let a = vec![[0.2, 0.5, 0.9]; 16];
        assert_eq!(rmse(&a, &a), 0.0);
        assert!(psnr(&a, &a, 1.0).is_infinite());
    }

    #[test]
    fn constant_offset_gives_the_known_rmse_and_psnr() {
        let a = vec![[0.25f32; 3]; 64];
        let b = vec![[0.35f32; 3]; 64];
        assert!((rmse(&a, &b) - 0.1).abs() < 1e-6);
        assert!((psnr(&a, &b, 1.0) - 20.0).abs() < 1e-4);
    }
}
