//! The command line end to end: output files, the summary line, stats, exit codes.

use crate::common::*;
use crate::gpu;
use std::process::Command;

fn prism() -> Command {
    Command::new(env!("CARGO_BIN_EXE_prism"))
}

#[test]
fn render_writes_png_exr_and_stats() {
    if gpu().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("prism-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = repo_path("scenes/hard_shadows.toml");
    for ext in ["png", "exr"] {
        let out = dir.join(format!("img.{ext}"));
        let stats = dir.join("stats.json");
        let run = prism()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(&out)
            .args(["--width", "48", "--height", "32", "--spp", "2", "--stats"])
            .arg(&stats)
            .output_within(120);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(run.status.success(), "{stderr}");
        assert!(
            stderr.contains("48x32, 2 spp") && stderr.contains("Mrays/s"),
            "{stderr}"
        );
        let (w, h, _) = prism::output::read_image(&out).unwrap();
        assert_eq!((w, h), (48, 32));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        for key in [
            "width",
            "height",
            "spp",
            "seconds",
            "setup_seconds",
            "rays",
            "mrays_per_s",
            "adapter",
            "bvh_nodes",
            "primitives",
        ] {
            assert!(json.get(key).is_some(), "stats lack {key}");
        }
        assert_eq!(json["rays_by_kind"]["camera"], 48 * 32 * 2);
    }
    // No temporary files are left beside the outputs.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn unknown_adapter_exits_3_with_a_hint() {
    let run = prism()
        .arg("render")
        .arg(repo_path("scenes/hard_shadows.toml"))
        .args([
            "-o",
            "/tmp/prism-never-written.png",
            "--adapter",
            "no-such-adapter-xyz",
        ])
        .output_within(120);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("no-such-adapter-xyz"), "{stderr}");
    assert!(!std::path::Path::new("/tmp/prism-never-written.png").exists());
}

#[test]
fn frames_render_one_image_each_and_alone_the_same() {
    if gpu().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("prism-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = repo_path("scenes/orbit.toml");
    let run = |frames: &str, pattern: &str| {
        let out = prism()
            .arg("render")
            .arg(&scene)
            .args(["--width", "32", "--height", "24", "--frames", frames, "-o"])
            .arg(dir.join(pattern))
            .output_within(120);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run("0..3", "all_####.png");
    run("2..3", "one.png");
    let read = |name: &str| image::open(dir.join(name)).unwrap().to_rgb8();
    let frames: Vec<_> = ["all_0000.png", "all_0001.png", "all_0002.png"]
        .iter()
        .map(|n| read(n))
        .collect();
    assert_ne!(frames[0], frames[1], "the camera did not move");
    assert_eq!(
        read("one_0002.png"),
        frames[2],
        "frame 2 alone differs from frame 2 of the batch"
    );
    let bad = prism()
        .arg("render")
        .arg(&scene)
        .args(["--frames", "3..99", "-o"])
        .arg(dir.join("x.png"))
        .output_within(120);
    assert_eq!(bad.status.code(), Some(2));
    std::fs::remove_dir_all(dir).ok();
}

/// A closed stderr or stdout (`prism render … 2>&1 | head -c 0`, a hung-up terminal) costs
/// nothing: the summary's failed writes are ignored, the render exits 0 and every file,
/// the stats included, is written.
#[test]
fn a_closed_pipe_loses_no_work() {
    if gpu().is_none() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("prism-cli-pipe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (image, stats) = (dir.join("img.png"), dir.join("stats.json"));
    let mut child = prism()
        .arg("render")
        .arg(repo_path("scenes/minimal.toml"))
        .arg("-o")
        .arg(&image)
        .args(["--width", "16", "--height", "12", "--spp", "2", "--stats"])
        .arg(&stats)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Close the read ends: every write the child makes to them fails with EPIPE.
    drop(child.stdout.take());
    drop(child.stderr.take());
    let out = wait_output_within(child, 120);
    assert_eq!(out.status.code(), Some(0), "exit {:?}", out.status);
    let (w, h, _) = prism::output::read_image(&image).unwrap();
    assert_eq!((w, h), (16, 12));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(json["width"], 16);
    std::fs::remove_dir_all(dir).ok();
}

/// A successful headless render prints no `error:` line where XDG_RUNTIME_DIR is unset
/// (containers, CI, ssh), where some drivers' Wayland probe used to print two.
#[test]
fn no_error_lines_without_xdg_runtime_dir() {
    if gpu().is_none() {
        return;
    }
    let image = std::env::temp_dir().join(format!("prism-cli-xdg-{}.png", std::process::id()));
    let run = prism()
        .arg("render")
        .arg(repo_path("scenes/minimal.toml"))
        .arg("-o")
        .arg(&image)
        .args(["--width", "8", "--height", "8", "--spp", "1"])
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("WAYLAND_DISPLAY")
        .output_within(120);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(!stderr.contains("error:"), "{stderr}");
    std::fs::remove_file(image).ok();
}
