//! `prism diff`: two images compared by RMSE, PSNR or FLIP, failing past a threshold.

use prism::{Error, say};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct DiffArgs {
    /// The reference image (PNG or EXR).
    a: PathBuf,
    /// The image compared with it (same size).
    b: PathBuf,
    /// rmse (lower is closer), psnr in dB (higher is closer) or flip (mean LDR FLIP,
    /// perceptual, 0 = identical; the first image is the reference).
    #[arg(long, default_value = "rmse")]
    metric: prism::metrics::Metric,
    /// Fail (exit 1) when rmse or flip is above, or psnr below, this value.
    #[arg(long)]
    threshold: Option<f64>,
    /// Write a per-pixel error image.
    #[arg(long)]
    heatmap: Option<PathBuf>,
}

/// A comparison that passed its threshold: exit status 1, with the figure printed.
#[derive(Debug)]
pub struct DiffFailed(pub String);

impl std::fmt::Display for DiffFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for DiffFailed {}

pub fn run(args: &DiffArgs) -> anyhow::Result<()> {
    let (a, b, metric, threshold, heatmap) = (
        args.a.as_path(),
        args.b.as_path(),
        args.metric,
        args.threshold,
        args.heatmap.as_deref(),
    );
    use prism::metrics::{Metric, psnr, rmse};
    if let Some(t) = threshold.filter(|t| !t.is_finite()) {
        return Err(Error::Usage(format!(
            "--threshold {t}: expected a finite number (a NaN threshold would pass every image)"
        ))
        .into());
    }
    if let Some(path) = heatmap {
        prism::output::check_outputs(&[("--heatmap", path)])?;
    }
    let input = prism::metrics::load_pair(a, b)?;
    // An image holding NaN or Inf is broken whatever it is compared with: it fails, rather
    // than passing a threshold test that NaN always passes.
    for (path, pixels) in [(a, &input.a), (b, &input.b)] {
        let bad: Vec<usize> = pixels
            .iter()
            .enumerate()
            .filter(|(_, p)| !p.iter().all(|c| c.is_finite()))
            .map(|(i, _)| i)
            .collect();
        if let Some(&first) = bad.first() {
            let w = input.width as usize;
            return Err(DiffFailed(format!(
                "{}: {} pixels hold NaN or Inf (the first at {}, {}); a broken image fails every comparison",
                path.display(),
                bad.len(),
                first % w,
                first / w
            ))
            .into());
        }
    }
    let e = rmse(&input.a, &input.b);
    let flip = (metric == Metric::Flip).then(|| {
        // FLIP judges displayed images: linear (EXR) values are shown as a PNG would be.
        let display = |img: &[[f32; 3]]| -> Vec<[f32; 3]> {
            match input.space {
                "srgb" => img.to_vec(),
                _ => prism::metrics::as_displayed(img),
            }
        };
        let (w, h) = (input.width as usize, input.height as usize);
        prism::metrics::flip_map(
            &display(&input.a),
            &display(&input.b),
            w,
            h,
            prism::metrics::DEFAULT_PPD,
        )
    });
    let (name, value, over) = match (metric, &flip) {
        (Metric::Psnr, _) => {
            let p = psnr(&input.a, &input.b, 1.0);
            ("PSNR", p, threshold.is_some_and(|t| p < t))
        }
        (Metric::Flip, Some(map)) => {
            let mean = map.iter().map(|&v| v as f64).sum::<f64>() / map.len().max(1) as f64;
            ("FLIP", mean, threshold.is_some_and(|t| mean > t))
        }
        _ => ("RMSE", e, threshold.is_some_and(|t| e > t)),
    };
    let unit = if metric == Metric::Psnr { " dB" } else { "" };
    say!(
        "{name} {value:.6}{unit} ({}x{}, {} values)",
        input.width,
        input.height,
        input.space
    );
    if let Some(path) = heatmap {
        let scale = match (metric, threshold) {
            (Metric::Rmse, Some(t)) => t as f32 * 4.0,
            _ => input
                .a
                .iter()
                .zip(&input.b)
                .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
                .fold(0.0, f32::max),
        };
        let map = match &flip {
            Some(errors) => prism::metrics::error_ramp(errors, 1.0),
            None => prism::metrics::heatmap(&input.a, &input.b, scale),
        };
        prism::output::write_image(path, input.width, input.height, &map)?;
    }
    // PSNR is +inf for identical images; anything else not finite means a broken input.
    let identical = metric == Metric::Psnr && value == f64::INFINITY;
    if !value.is_finite() && !identical {
        return Err(DiffFailed(format!(
            "{name} is {value}: the comparison has no meaning, so it fails"
        ))
        .into());
    }
    if over {
        return Err(DiffFailed(format!(
            "{name} {value:.6}{unit} is past the threshold {}",
            threshold.unwrap_or_default()
        ))
        .into());
    }
    Ok(())
}
