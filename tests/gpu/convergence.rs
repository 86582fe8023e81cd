//! Error against run time: Monte Carlo convergence rate, the render's own error estimate,
//! the stop rules, and the `diff` command.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::{RenderOptions, StopReason};
use prism::scene::{RenderSettings, SamplerKind};
use std::process::Command;

fn showcase(width: u32, height: u32) -> Option<(Prepared, RenderOptions)> {
    gpu()?;
    let prepared = Prepared::new(load_scene("scenes/soft_shadows_r1.toml"));
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = width;
    options.settings.height = height;
    options.settings.sampler = SamplerKind::Random;
    Some((prepared, options))
}

#[test]
fn rmse_falls_as_one_over_root_n_and_the_estimate_tracks_it() {
    let Some((prepared, options)) = showcase(32, 24) else {
        return;
    };
    let gpu = gpu().unwrap();
    let reference = prepared
        .render(
            gpu,
            &RenderOptions {
                settings: RenderSettings {
                    spp: 8192,
                    seed: 12345,
                    ..options.settings.clone()
                },
                ..options.clone()
            },
            &mut |_, _| {},
        )
        .unwrap()
        .mean();
    let mut points = Vec::new();
    for spp in [4, 8, 16, 32, 64] {
        let acc = prepared
            .render(
                gpu,
                &RenderOptions {
                    settings: RenderSettings {
                        spp,
                        ..options.settings.clone()
                    },
                    ..options.clone()
                },
                &mut |_, _| {},
            )
            .unwrap();
        let measured = prism::metrics::rmse(&acc.mean(), &reference);
        let ratio = acc.estimated_rmse / measured;
        eprintln!(
            "{spp} spp: measured RMSE {measured:.5}, estimated {:.5} (ratio {ratio:.3})",
            acc.estimated_rmse
        );
        // The sampling issue's bound: within 1.5× either way (measured 0.94–1.22).
        assert!(
            (1.0 / 1.5..=1.5).contains(&ratio),
            "{spp} spp: estimate {} vs measured {measured}",
            acc.estimated_rmse
        );
        points.push((spp as f64, measured));
    }
    let slope = prism::converge::log_log_slope(&points);
    eprintln!("log-log slope of RMSE against spp: {slope:.3}");
    assert!((-0.6..=-0.4).contains(&slope), "slope {slope}");
}

#[test]
fn time_limit_stops_within_one_pass_of_the_limit() {
    let Some((prepared, options)) = showcase(64, 48) else {
        return;
    };
    // A device of its own: waiting on the shared queue would also wait for other tests.
    let gpu = &prism::render::Gpu::new(&Default::default()).unwrap();
    let limit = 1.0;
    let acc = prepared
        .render(
            gpu,
            &RenderOptions {
                settings: RenderSettings {
                    spp: 1 << 16,
                    ..options.settings.clone()
                },
                time_limit: Some(limit),
                ..options.clone()
            },
            &mut |_, _| {},
        )
        .unwrap();
    let pass = acc.longest_pass_seconds;
    eprintln!(
        "time limit {limit} s: stopped at {:.3} s after {} passes (longest {pass:.4} s)",
        acc.seconds, acc.passes
    );
    assert_eq!(acc.stopped_by, StopReason::TimeLimit);
    assert!(acc.passes > 3, "passes too coarse to test the limit");
    // Within one pass of the limit, either side (plus the final readback).
    assert!(
        (acc.seconds - limit).abs() <= pass + 0.05,
        "{} s for a {limit} s limit",
        acc.seconds
    );
}

fn prism() -> Command {
    Command::new(env!("CARGO_BIN_EXE_prism"))
}

fn write_png(path: &std::path::Path, w: u32, h: u32, value: u8) {
    image::RgbImage::from_pixel(w, h, image::Rgb([value; 3]))
        .save(path)
        .unwrap();
}

#[test]
fn diff_reports_known_errors_and_fails_past_its_threshold() {
    let dir = std::env::temp_dir().join(format!("prism-diff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (a, b, c) = (dir.join("a.png"), dir.join("b.png"), dir.join("c.png"));
    write_png(&a, 8, 8, 100);
    write_png(&b, 8, 8, 100 + 51); // offset 51/255 = 0.2
    write_png(&c, 4, 8, 100);
    let run = |args: &[&std::path::Path], extra: &[&str]| {
        let out = prism()
            .arg("diff")
            .args(args)
            .args(extra)
            .output_within(120);
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).to_string()
                + &String::from_utf8_lossy(&out.stderr),
        )
    };
    let (code, text) = run(&[&a, &a], &["--metric", "psnr"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("PSNR inf"), "{text}");
    let (code, text) = run(&[&a, &a], &[]);
    assert_eq!(code, Some(0));
    assert!(text.contains("RMSE 0.000000"), "{text}");
    let (code, text) = run(&[&a, &b], &["--threshold", "0.25"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("RMSE 0.200000"), "{text}");
    let (code, text) = run(&[&a, &b], &["--metric", "psnr"]);
    assert_eq!(code, Some(0));
    assert!(text.contains("PSNR 13.979"), "{text}"); // 20 log10(1 / 0.2)
    let (code, text) = run(&[&a, &a], &["--metric", "flip", "--threshold", "0"]);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("FLIP 0.000000"), "{text}");
    let (code, text) = run(&[&a, &b], &["--metric", "flip", "--threshold", "0.01"]);
    assert_eq!(code, Some(1), "a 0.2 offset is visible: {text}");
    let heat = dir.join("heat.png");
    let (code, text) = run(
        &[&a, &b],
        &["--threshold", "0.1", "--heatmap", heat.to_str().unwrap()],
    );
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("past the threshold"), "{text}");
    assert!(heat.exists(), "no heatmap");
    let (code, text) = run(&[&a, &c], &[]);
    assert_eq!(code, Some(2), "{text}");
    assert!(
        text.contains("differ in size") && text.contains("8x8") && text.contains("4x8"),
        "{text}"
    );
    std::fs::remove_dir_all(dir).ok();
}
