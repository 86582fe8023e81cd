//! Command-line failures that need no GPU: output paths checked before any work, corrupt
//! or truncated checkpoints and partials, `prism diff` on broken images, and the messages
//! for values out of range. Each asserts the exit code and what the message names.

mod common;

use common::*;
use prism::render::RayCounts;
use prism::render::checkpoint::{Checkpoint, RenderIdentity};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn scratch(name: &str) -> PathBuf {
    scratch_dir("cli", name)
}

fn prism(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(args)
        .current_dir(dir)
        .output_within(120)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A small valid partial: a 6×4 region of an 8×8 image, samples 0..3.
fn partial() -> Checkpoint {
    let pixels = 6 * 4;
    Checkpoint {
        identity: RenderIdentity {
            key: 42,
            scene_key: 7,
            settings: "size 8x8|seed 0|sampler sobol".into(),
        },
        width: 8,
        height: 8,
        sample_begin: 0,
        samples_done: 3,
        region: [1, 2, 6, 4],
        spp: 3,
        seconds: 0.5,
        rays: RayCounts {
            camera: 72,
            ..Default::default()
        },
        sum: (0..pixels)
            .map(|i| [0.1 * i as f32, 0.2, 0.3, 3.0])
            .collect(),
        sum_sq: vec![[0.01, 0.04, 0.09, 3.0]; pixels],
        sum_odd: vec![[0.05, 0.1, 0.15, 1.0]; pixels],
        sequence: true,
    }
}

/// Every file a command writes is checked before the work starts: with a scene path that
/// does not exist, the output error (exit 1) comes first, so no render could have begun.
#[test]
fn unwritable_outputs_are_refused_before_any_work() {
    let dir = scratch("outputs");
    std::fs::write(dir.join("a_file"), "").unwrap();
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["render", "missing.toml", "-o", "nodir/out.png"],
            "nodir/out.png",
            "-o: the folder nodir does not exist",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "ok.png",
                "--stats",
                "nodir/s.json",
            ],
            "nodir/s.json",
            "--stats: the folder nodir",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "ok.png",
                "--checkpoint",
                "nodir/ck.bin",
            ],
            "nodir/ck.bin",
            "--checkpoint: the folder nodir",
        ),
        (
            &["render", "missing.toml", "--partial", "nodir/p.bin"],
            "nodir/p.bin",
            "--partial: the folder nodir",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "ok.png",
                "--aov",
                "spp",
                "nodir/spp.png",
            ],
            "nodir/spp.png",
            "--aov spp: the folder nodir",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "same.png",
                "--aov",
                "spp",
                "same.png",
            ],
            "same.png",
            "--aov spp: -o writes the same file",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "ok.png",
                "--stats",
                "./ok.png",
            ],
            "ok.png",
            "--stats: -o writes the same file",
        ),
        (&["render", "missing.toml", "-o", "."], ".", "is a folder"),
        (
            &["render", "missing.toml", "-o", "a_file/out.png"],
            "a_file/out.png",
            "a_file is a file, not a folder",
        ),
        (
            &["merge", "missing.prism", "-o", "nodir/m.png"],
            "nodir/m.png",
            "-o: the folder nodir",
        ),
        (
            &[
                "merge",
                "missing.prism",
                "-o",
                "m.png",
                "--stats",
                "nodir/m.json",
            ],
            "nodir/m.json",
            "--stats: the folder nodir",
        ),
        (
            &[
                "diff",
                "missing_a.png",
                "missing_b.png",
                "--heatmap",
                "nodir/h.png",
            ],
            "nodir/h.png",
            "--heatmap: the folder nodir",
        ),
        (
            &["converge", "missing.toml", "--out", "a_file/study"],
            "a_file/study",
            "--out: cannot create the folder",
        ),
    ];
    let mut failures = Vec::new();
    for (args, path, message) in cases {
        let out = prism(args, &dir);
        let text = stderr(&out);
        if out.status.code() != Some(1) || !text.contains(path) || !text.contains(message) {
            failures.push(format!("{args:?}: exit {:?}: {text}", out.status.code()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let written: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "a_file")
        .collect();
    assert!(written.is_empty(), "files left behind: {written:?}");
    std::fs::remove_dir_all(dir).ok();
}

/// One flipped bit anywhere in a partial (header, sums, settings) or a truncated file is
/// refused by name, by `merge` and by `--resume`, never merged into an image.
#[test]
fn corrupt_and_truncated_partials_are_refused() {
    let dir = scratch("corrupt");
    let good = dir.join("good.prism");
    partial().save(&good).unwrap();
    assert_eq!(Checkpoint::load(&good).unwrap(), partial());
    let bytes = std::fs::read(&good).unwrap();
    let mut rng = TestRng::new(0xc0de);
    // Every byte of the header, then random ones of the payload and settings.
    let mut positions: Vec<usize> = (0..136).collect();
    positions.extend((0..400).map(|_| (rng.next_u64() % bytes.len() as u64) as usize));
    for &at in &positions {
        let mut bad = bytes.clone();
        bad[at] ^= 1 << (rng.next_u64() % 8);
        let path = dir.join("bad.prism");
        std::fs::write(&path, &bad).unwrap();
        match Checkpoint::load(&path) {
            Ok(c) => panic!("byte {at} flipped, yet it loaded: {c:?}"),
            Err(e) => {
                let text = e.to_string();
                assert!(
                    text.contains("bad.prism") && text.contains("corrupt"),
                    "byte {at}: {text}"
                );
                assert_eq!(e.exit_code(), 2);
            }
        }
    }
    for keep in [0, 7, 100, bytes.len() / 2, bytes.len() - 1] {
        let path = dir.join("short.prism");
        std::fs::write(&path, &bytes[..keep]).unwrap();
        assert!(Checkpoint::load(&path).is_err(), "{keep} bytes loaded");
    }

    // Through the CLI: merge and resume name the file and exit 2, writing nothing.
    let mut bad = bytes.clone();
    bad[bytes.len() / 2] ^= 0x10;
    std::fs::write(dir.join("bad.prism"), &bad).unwrap();
    let out = prism(&["merge", "good.prism", "bad.prism", "-o", "m.png"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("bad.prism: corrupt"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.join("m.png").exists());
    std::fs::write(dir.join("s.toml"), "[camera]\nwidth = 8\nheight = 8\n").unwrap();
    let out = prism(
        &["render", "s.toml", "-o", "r.png", "--resume", "bad.prism"],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("bad.prism: corrupt"),
        "{}",
        stderr(&out)
    );
    assert!(!dir.join("r.png").exists());
    std::fs::remove_dir_all(dir).ok();
}

/// A checkpoint or partial of format 3 (whose keys hashed a printout of the loaded scene,
/// where format 4's hash the files' bytes) could never match a render now: it is refused as
/// the older format, with what to do, by `--resume` and by `merge`.
#[test]
fn format_3_checkpoints_are_refused_as_older() {
    let dir = scratch("format3");
    let path = dir.join("old.prism");
    partial().save(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[..8], b"PRISMCK4");
    bytes[7] = b'3';
    std::fs::write(&path, &bytes).unwrap();
    std::fs::write(dir.join("s.toml"), "[camera]\nwidth = 8\nheight = 8\n").unwrap();
    for args in [
        &["render", "s.toml", "-o", "r.png", "--resume", "old.prism"][..],
        &["merge", "old.prism", "-o", "m.png"],
    ] {
        let out = prism(args, &dir);
        let text = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {text}");
        assert!(
            text.contains("old.prism")
                && text.contains("format 3, written by an older prism")
                && text.contains("render it again"),
            "{args:?}: {text}"
        );
    }
    assert!(!dir.join("r.png").exists() && !dir.join("m.png").exists());
    std::fs::remove_dir_all(dir).ok();
}

/// `prism diff` cannot be passed by a broken image: NaN or Inf pixels fail (exit 1) with
/// or without a threshold, and a threshold that is not a number is refused (exit 2).
#[test]
fn diff_fails_images_holding_nan_and_refuses_nan_thresholds() {
    let dir = scratch("diff");
    let clean = vec![[0.5f32, 0.25, 0.125]; 16];
    let mut broken = clean.clone();
    broken[5] = [f32::NAN, 0.0, 0.0];
    broken[9] = [0.0, f32::INFINITY, 0.0];
    prism::output::write_image(&dir.join("clean.exr"), 4, 4, &clean).unwrap();
    prism::output::write_image(&dir.join("broken.exr"), 4, 4, &broken).unwrap();
    for args in [
        &["diff", "clean.exr", "broken.exr"][..],
        &["diff", "clean.exr", "broken.exr", "--threshold", "0.1"],
        &["diff", "broken.exr", "broken.exr", "--threshold", "0.1"],
        &[
            "diff",
            "clean.exr",
            "broken.exr",
            "--metric",
            "psnr",
            "--threshold",
            "20",
        ],
        &[
            "diff",
            "clean.exr",
            "broken.exr",
            "--metric",
            "flip",
            "--threshold",
            "0.5",
        ],
    ] {
        let out = prism(args, &dir);
        let text = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {text}");
        assert!(
            text.contains("broken.exr: 2 pixels hold NaN or Inf (the first at 1, 1)"),
            "{args:?}: {text}"
        );
    }
    for t in ["nan", "inf", "-inf"] {
        let threshold = format!("--threshold={t}");
        let out = prism(&["diff", "clean.exr", "clean.exr", &threshold], &dir);
        assert_eq!(out.status.code(), Some(2), "{t}: {}", stderr(&out));
        assert!(
            stderr(&out).contains("expected a finite number"),
            "{}",
            stderr(&out)
        );
    }
    // Identical clean images still pass, PSNR's +inf included.
    for metric in ["rmse", "psnr", "flip"] {
        let threshold = if metric == "psnr" { "40" } else { "0.01" };
        let out = prism(
            &[
                "diff",
                "clean.exr",
                "clean.exr",
                "--metric",
                metric,
                "--threshold",
                threshold,
            ],
            &dir,
        );
        assert_eq!(out.status.code(), Some(0), "{metric}: {}", stderr(&out));
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Values out of range on the command line get a message about the option, not clap's
/// "unexpected argument" or a misleading "not a positive number".
#[test]
fn option_values_out_of_range_are_named() {
    let dir = scratch("values");
    std::fs::write(dir.join("s.toml"), "[camera]\nwidth = 8\nheight = 8\n").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["render", "s.toml", "--spp", "-1"],
            "invalid value '-1' for '--spp <SPP>'",
        ),
        (
            &["render", "s.toml", "--width", "-4"],
            "invalid value '-4' for '--width <WIDTH>'",
        ),
        (
            &["render", "s.toml", "--time-limit", "-2"],
            "--time-limit must be a positive number",
        ),
        (
            &["render", "s.toml", "--target-error", "-0.1"],
            "--target-error -0.1: expected a positive number",
        ),
        (
            &["render", "s.toml", "--target-error", "1e-300"],
            "--target-error 1e-300: below 1e-6",
        ),
        (
            &["render", "s.toml", "--adaptive-threshold", "0"],
            "--adaptive-threshold 0: expected a positive number",
        ),
        (
            &["converge", "s.toml", "--max-spp", "0", "--out", "study"],
            "--max-spp must be at least 1",
        ),
        // Bounces, like image sizes, by one check naming the option (scene::check_bounces).
        (
            &["render", "s.toml", "--max-depth", "17"],
            "--max-depth: expected 0..=16 with the whitted integrator, got 17",
        ),
        // Every image size is checked by the one scene::check_image_side, naming the option.
        (
            &["render", "s.toml", "--width", "0"],
            "--width: expected 1..=16384, got 0",
        ),
        (
            &["render", "s.toml", "--height", "16385"],
            "--height: expected 1..=16384, got 16385",
        ),
        (
            &["converge", "s.toml", "--width", "0", "--out", "study"],
            "--width: expected 1..=16384, got 0",
        ),
    ];
    let preview: &[(&[&str], &str)] = &[(
        &["preview", "s.toml", "--height", "8193"],
        "--height: expected 1..=8192, got 8193",
    )];
    let with_preview = if cfg!(feature = "preview") {
        preview
    } else {
        &[]
    };
    for (args, message) in cases.iter().chain(with_preview) {
        let out = prism(args, &dir);
        let text = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {text}");
        assert!(text.contains(message), "{args:?}: {text}");
        assert!(!text.contains("panicked"), "{args:?}: {text}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A scene file that is not UTF-8 is reported at the bad byte's line and column.
#[test]
fn invalid_utf8_is_located() {
    let dir = scratch("utf8");
    std::fs::write(dir.join("s.toml"), b"[camera]\nfov_deg = 40\n# caf\xe9\n").unwrap();
    let out = prism(&["render", "s.toml", "-o", "o.png"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("s.toml:3:6: byte 0xe9 is not UTF-8"),
        "{}",
        stderr(&out)
    );
    let out = prism(&["render", ".", "-o", "o.png"], &dir);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("is a folder; expected a scene file"),
        "{}",
        stderr(&out)
    );
    std::fs::remove_dir_all(dir).ok();
}

/// Without a display the preview says so and what to do, not the windowing library's
/// error with a path into the cargo registry.
#[cfg(feature = "preview")]
#[test]
fn preview_without_a_display_says_what_to_do() {
    let dir = scratch("no-display");
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(["preview"])
        .arg(repo_path("scenes/minimal.toml"))
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .current_dir(&dir)
        .output_within(120);
    let text = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{text}");
    assert!(
        text.contains("needs a display") && text.contains("xvfb-run"),
        "{text}"
    );
    assert!(!text.contains(".rs:"), "a source location leaked: {text}");
    std::fs::remove_dir_all(dir).ok();
}

/// A headless build (`--no-default-features`) keeps `prism preview` to say that it has no
/// window and how to get one, whatever the arguments, with the usage exit status.
#[cfg(not(feature = "preview"))]
#[test]
fn preview_in_a_headless_build_says_it_is_missing() {
    let dir = scratch("headless");
    for args in [
        &["preview"][..],
        &["preview", "s.toml", "--width", "64"],
        &["preview", "--help"],
    ] {
        let out = prism(args, &dir);
        let text = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {text}");
        assert!(
            text.contains("built without the preview window")
                && text.contains("--no-default-features"),
            "{args:?}: {text}"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

/// `--dry-run` checks the scene and options and prints the settings with no GPU: the
/// resolved sample count (the scene's, or the option's), and nothing written.
#[test]
fn dry_run_prints_the_settings_and_writes_nothing() {
    let dir = scratch("dry-run");
    let scene = repo_path("scenes/showcase.toml");
    let settings = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "render",
            scene.to_str().unwrap(),
            "--dry-run",
            "-o",
            "x.png",
        ];
        args.extend_from_slice(extra);
        let out = prism(&args, &dir);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let plain = settings(&[]);
    assert_eq!(plain["spp"], 16, "showcase.toml's render.spp");
    assert_eq!(
        (plain["width"].clone(), plain["height"].clone()),
        (512.into(), 512.into())
    );
    let given = settings(&["--spp", "3", "--width", "40"]);
    assert_eq!(
        (given["spp"].clone(), given["width"].clone()),
        (3.into(), 40.into())
    );
    assert!(!dir.join("x.png").exists(), "a dry run wrote the image");
    // A bad option still fails as it would for a render.
    let out = prism(
        &[
            "render",
            scene.to_str().unwrap(),
            "--dry-run",
            "--samples",
            "8..2",
        ],
        &dir,
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    std::fs::remove_dir_all(dir).ok();
}

/// tools/ray_render.py fails in one line before starting Ray: without a prism binary
/// (naming --prism and $PRISM), and on a scene error (prism's own file:line:column).
#[test]
fn ray_driver_reports_bad_setup_in_one_line() {
    let dir = scratch("ray-setup");
    let driver = repo_path("tools/ray_render.py");
    let run = |prism: &Path, scene: &Path| {
        Command::new("python3")
            .arg(&driver)
            .arg(scene)
            .args(["-o", "out.png", "--prism"])
            .arg(prism)
            .env_remove("PRISM")
            .current_dir(&dir)
            .output_within(120)
    };
    let scene = repo_path("scenes/minimal.toml");
    let out = run(Path::new("/nonexistent/prism"), &scene);
    let text = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert_eq!(text.trim().lines().count(), 1, "{text}");
    assert!(
        text.contains("--prism") && text.contains("PRISM="),
        "{text}"
    );

    let broken = dir.join("broken.toml");
    std::fs::write(&broken, "[camera]\nfov_deg = \"wide\"\n").unwrap();
    let out = run(Path::new(env!("CARGO_BIN_EXE_prism")), &broken);
    let text = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{text}");
    assert!(text.contains("broken.toml:2:"), "{text}");
    assert!(!text.contains("Traceback"), "{text}");
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn output_layer_requests_that_cannot_be_written_are_refused_before_any_work() {
    let dir = scratch("aovs");
    let cases: &[(&[&str], &str)] = &[
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.png",
                "--aov",
                "albedo,depth",
            ],
            "--aov albedo: layers go into the -o image, and a.png is not an EXR",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.exr",
                "--aov",
                "albedo,colour",
            ],
            "--aov: unknown output layer \"colour\": expected albedo, normal, depth, position, primitive, spp, variance",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.exr",
                "--aov",
                "normal",
                "n.png",
            ],
            "--aov: normal n.png: an 8-bit PNG cannot hold the normal layer; write it as .exr",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.exr",
                "--aov",
                "depth",
                "d.tif",
            ],
            "--aov: depth d.tif: the file must end in .exr (the scene goes before --aov)",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.exr",
                "--aov",
                "depth,albedo",
                "--aov",
                "albedo",
                "b.png",
            ],
            "--aov: albedo is asked for twice",
        ),
        (
            &[
                "render",
                "missing.toml",
                "-o",
                "a.exr",
                "--aov",
                "depth",
                "--checkpoint",
                "c.bin",
            ],
            "--aov depth: --checkpoint keeps the beauty's sums only",
        ),
        (
            &[
                "render",
                "missing.toml",
                "--partial",
                "p.bin",
                "--aov",
                "primitive",
                "p.exr",
            ],
            "--aov primitive: --partial keeps the beauty's sums only",
        ),
        (
            &["render", "missing.toml", "-o", "a.exr", "--aov", "x.exr"],
            "--aov: x.exr: expected a layer name before the file",
        ),
    ];
    for (args, message) in cases {
        let out = prism(args, &dir);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(message),
            "{args:?}: expected {message:?} in {err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing is written"
    );
}
