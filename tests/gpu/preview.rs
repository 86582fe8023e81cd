//! The windowed preview under Xvfb: a real window on lavapipe, its presented image against
//! the headless render, and the scene file watch.

use crate::common::*;
use crate::gpu;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

/// A command that runs `prism preview` with a display: the current one, else a private
/// Xvfb server through xvfb-run. None (a skip) without either, except under CI=true.
fn preview_command() -> Option<Command> {
    let ci = std::env::var("CI").is_ok_and(|v| v == "true" || v == "1");
    let has_xvfb = Command::new("xvfb-run").arg("--help").output().is_ok();
    let mut cmd = if has_xvfb {
        let mut c = Command::new("xvfb-run");
        c.args(["-a", "-s", "-screen 0 640x480x24"]);
        c.arg(env!("CARGO_BIN_EXE_prism"));
        c
    } else if std::env::var_os("DISPLAY").is_some() {
        Command::new(env!("CARGO_BIN_EXE_prism"))
    } else {
        assert!(!ci, "CI requires xvfb-run for the preview test");
        eprintln!("skipping: no display and no xvfb-run");
        return None;
    };
    cmd.arg("preview");
    Some(cmd)
}

/// After enough frames to reach the scene's spp, the screenshot (read back from the
/// presented surface where the driver allows) is the headless render of the same scene at
/// the same size and spp, up to 8-bit rounding: sRGB RMSE ≤ 1/255.
#[test]
fn preview_screenshot_matches_the_headless_render() {
    if gpu().is_none() {
        return;
    }
    let Some(mut cmd) = preview_command() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("prism-preview-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("shot.png");
    let scene = repo_path("scenes/hard_shadows.toml");
    let out = cmd
        .arg(&scene)
        .args([
            "--width",
            "96",
            "--height",
            "64",
            "--frames",
            "80",
            "--screenshot",
        ])
        .arg(&shot)
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr).to_string();
    eprintln!("{log}");
    assert!(out.status.success(), "preview failed: {log}");
    assert!(log.contains("80 frames"), "{log}");
    assert!(dir.join("shot.camera.toml").exists());
    let reference = dir.join("reference.png");
    let render = Command::new(env!("CARGO_BIN_EXE_prism"))
        .arg("render")
        .arg(&scene)
        .args(["--width", "96", "--height", "64", "-o"])
        .arg(&reference)
        .output()
        .unwrap();
    assert!(render.status.success());
    let pair = prism::metrics::load_pair(&shot, &reference).unwrap();
    let rmse = prism::metrics::rmse(&pair.a, &pair.b);
    let mean: f32 = pair.a.iter().flatten().sum::<f32>() / (3 * pair.a.len()) as f32;
    eprintln!("preview vs headless: sRGB RMSE {rmse:.2e}, mean {mean:.3}");
    assert!(mean > 0.05, "the screenshot is black");
    assert!(rmse <= 1.0 / 255.0, "RMSE {rmse}");
    std::fs::remove_dir_all(dir).ok();
}

/// Saving the scene reloads it; a broken save is reported and the last good scene stays.
#[test]
fn preview_reloads_the_scene_and_survives_a_broken_save() {
    if gpu().is_none() {
        return;
    }
    let Some(mut cmd) = preview_command() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("prism-reload-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    let good = std::fs::read_to_string(repo_path("scenes/minimal.toml")).unwrap();
    std::fs::write(&scene, &good).unwrap();
    let mut child = cmd
        .arg(&scene)
        .args([
            "--width",
            "48",
            "--height",
            "32",
            "--frames",
            "400",
            "--screenshot",
        ])
        .arg(dir.join("shot.png"))
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let mut log = String::new();
    let mut wait_for = |needle: &str, log: &mut String| {
        for line in lines.by_ref() {
            let line = line.unwrap();
            log.push_str(&line);
            log.push('\n');
            if line.contains(needle) {
                return true;
            }
        }
        false
    };
    assert!(wait_for("preview:", &mut log), "no window: {log}");
    std::fs::write(&scene, good.replace("[render]", "[render]\nspp = \"many\"")).unwrap();
    assert!(wait_for("reload failed", &mut log), "{log}");
    assert!(
        log.contains("scene.toml:"),
        "the error names the file: {log}"
    );
    std::fs::write(&scene, good.replace("radius = 0.8", "radius = 0.7")).unwrap();
    assert!(wait_for("reloaded", &mut log), "{log}");
    assert!(wait_for("frames;", &mut log), "{log}");
    let status = child.wait().unwrap();
    assert!(status.success(), "{log}");
    std::fs::remove_dir_all(dir).ok();
}
