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
        // The whole set is RenderStats' (its unit test lists the 36 keys).
        assert_eq!(
            json.as_object().map(serde_json::Map::len),
            Some(36),
            "{json:#}"
        );
        assert_eq!(json["rays_by_kind"]["camera"], 48 * 32 * 2);
        let by_kind = &json["rays_by_kind"];
        let rays = ["camera", "shadow", "secondary"]
            .iter()
            .map(|k| by_kind[k].as_u64().unwrap())
            .sum::<u64>();
        assert_eq!(json["rays"], rays);
        assert_eq!(json["rays_per_pixel"], rays as f64 / (48.0 * 32.0));
        assert_eq!(json["output"], out.to_str().unwrap());
        assert_eq!(json["stopped_by"], "samples_done");
        assert_eq!(json["mean_spp"], 2.0);
    }
    // No temporary files are left beside the outputs.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(std::result::Result::ok)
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
    // A checkpoint holds one image's samples: refused for several frames, before any work.
    let checkpointed = prism()
        .arg("render")
        .arg(&scene)
        .args(["--frames", "0..2", "--checkpoint"])
        .arg(dir.join("c.ck"))
        .arg("-o")
        .arg(dir.join("c_####.png"))
        .output_within(120);
    let stderr = String::from_utf8_lossy(&checkpointed.stderr);
    assert_eq!(checkpointed.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("one at a time"), "{stderr}");
    assert!(
        !dir.join("c_0000.png").exists(),
        "a frame was rendered before the refusal"
    );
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

/// Runs `prism ARGS` on a pseudo-terminal (util-linux `script`, as a user's shell would),
/// returning its exit status and everything it drew.
fn on_a_terminal(args: &[&str], seconds: u64) -> (bool, String) {
    let quoted: Vec<String> = std::iter::once(env!("CARGO_BIN_EXE_prism"))
        .chain(args.iter().copied())
        .map(|a| format!("'{}'", a.replace('\'', r"'\''")))
        .collect();
    let run = Command::new("script")
        .args(["-qfec", &quoted.join(" "), "/dev/null"])
        .env("TERM", "xterm")
        .output_within(seconds);
    let text = String::from_utf8_lossy(&run.stdout).replace('\r', "\n");
    (run.status.success(), text)
}

/// `prism converge` on a terminal: a bar for the reference and one for the study naming
/// each rung; with a reference as noisy as its finest rung, a warning says so.
#[test]
fn converge_shows_progress_and_warns_of_a_noisy_reference() {
    if gpu().is_none() {
        return;
    }
    let dir = scratch_dir("converge", "tty");
    let out = dir.to_string_lossy().to_string();
    let scene = repo_path("scenes/showcase.toml");
    let (ok, text) = on_a_terminal(
        &[
            "converge",
            &scene.to_string_lossy(),
            "--width",
            "16",
            "--height",
            "16",
            "--reference-spp",
            "8",
            "--max-spp",
            "8",
            "--samplers",
            "sobol",
            "--out",
            &out,
        ],
        300,
    );
    assert!(ok, "{text}");
    assert!(text.contains("reference [00:"), "no reference bar:\n{text}");
    assert!(text.contains("study [00:"), "no study bar:\n{text}");
    assert!(
        text.contains("sobol 8 spp (4 of 4)"),
        "no rung label:\n{text}"
    );
    assert!(
        text.contains("warning: the reference's own estimated RMSE"),
        "an 8-spp reference against 8-spp rungs gives no warning:\n{text}"
    );
    let csv = std::fs::read_to_string(dir.join("convergence.csv")).unwrap();
    let spps: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(spps, ["1", "2", "4", "8"], "{csv}");
    std::fs::remove_dir_all(dir).ok();
}

/// Without --reference-spp the reference renders for --reference-seconds, announced
/// before it starts; off a terminal no bar is drawn, and a reference far finer than the
/// rungs brings no warning.
#[test]
fn converge_reference_takes_the_time_it_is_given() {
    if gpu().is_none() {
        return;
    }
    let dir = scratch_dir("converge", "timed");
    let run = prism()
        .arg("converge")
        .arg(repo_path("scenes/showcase.toml"))
        .args(["--width", "16", "--height", "16", "--max-spp", "4"])
        .args(["--samplers", "sobol", "--reference-seconds", "2", "--out"])
        .arg(&dir)
        .output_within(300);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let announced = stderr
        .find("rendering the reference: sobol at 16x16 for about 2 s")
        .unwrap_or_else(|| panic!("no estimate first:\n{stderr}"));
    let written = stderr.find("reference.exr: ").expect("reference written");
    assert!(announced < written, "{stderr}");
    // The time-limited reference took far more samples than the 4-spp rungs.
    let line = &stderr[written..];
    let spp: f64 = line["reference.exr: ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        spp >= 64.0,
        "a 2 s reference at 16x16 took {spp} spp:\n{stderr}"
    );
    assert!(
        !stderr.contains("[00:"),
        "a bar was drawn off a terminal:\n{stderr}"
    );
    assert!(!stderr.contains("warning"), "{stderr}");
    std::fs::remove_dir_all(dir).ok();
}

/// `prism bench` names the adapter once, in the table heading.
#[test]
fn bench_names_the_adapter_once() {
    let Some(gpu) = gpu() else {
        return;
    };
    let run = prism()
        .args(["bench", "suite"])
        .arg(repo_path("scenes/minimal.toml"))
        .args(["--size", "8", "--spp", "1", "--repeats", "1"])
        .output_within(300);
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    let name = gpu.adapter_name();
    let count = stdout.matches(&name).count() + stderr.matches(&name).count();
    assert_eq!(count, 1, "stdout:\n{stdout}\nstderr:\n{stderr}");
}

#[test]
fn output_layers_go_into_the_exr_beside_the_beauty_or_into_files_of_their_own() {
    if gpu().is_none() {
        return;
    }
    let dir = scratch_dir("cli", "aovs");
    let scene = repo_path("scenes/minimal.toml");
    let small = ["--width", "24", "--height", "16", "--spp", "4"];
    let run = |args: &[&str]| {
        let out = prism()
            .arg("render")
            .arg(&scene)
            .args(small)
            .args(args)
            .current_dir(&dir)
            .output_within(120);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&["-o", "plain.exr"]);
    run(&[
        "-o",
        "layered.exr",
        "--aov",
        "albedo,depth,primitive,variance",
        "--aov",
        "normal",
        "normal.exr",
        "--aov",
        "spp",
        "spp.png",
    ]);
    let (w, h, channels) = prism::output::read_exr_channels(&dir.join("layered.exr")).unwrap();
    assert_eq!((w, h), (24, 16));
    let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "B",
            "G",
            "R",
            "albedo.B",
            "albedo.G",
            "albedo.R",
            "depth.Z",
            "primitive.id",
            "variance.V"
        ]
    );
    assert!(matches!(channels[7].1, prism::output::Samples::U32(_)));
    // Viewers (and prism diff) read the beauty of a layered file: the plain render's.
    let plain = prism::output::read_image(&dir.join("plain.exr")).unwrap();
    let layered = prism::output::read_image(&dir.join("layered.exr")).unwrap();
    assert!(
        plain == layered,
        "the beauty is the same with layers beside it"
    );
    // A layer in a file of its own: its R, G, B.
    let (_, _, normal) = prism::output::read_image(&dir.join("normal.exr")).unwrap();
    let lengths: Vec<f32> = normal
        .iter()
        .map(|n| glam::Vec3::from_array(*n).length())
        .collect();
    let background = lengths.iter().filter(|&&l| l == 0.0).count();
    let unit = lengths.iter().filter(|&&l| (l - 1.0).abs() < 0.02).count();
    assert!(
        background > 0 && background + unit > lengths.len() * 3 / 4,
        "{lengths:?}"
    );
    let (_, _, spp) = prism::output::read_image(&dir.join("spp.png")).unwrap();
    assert!(
        spp.iter().all(|p| (p[0] - 1.0).abs() < 1e-6),
        "every pixel took the most"
    );
}

#[test]
fn each_frame_of_a_sequence_has_its_own_layers() {
    if gpu().is_none() {
        return;
    }
    let dir = scratch_dir("cli", "aov_frames");
    let scene = repo_path("scenes/orbit.toml");
    for (frames, name) in [("0..2", "two_####.exr"), ("1..2", "one_####.exr")] {
        let out = prism()
            .arg("render")
            .arg(&scene)
            .args(["--width", "24", "--height", "16", "--spp", "2"])
            .args(["--frames", frames, "-o", name, "--aov", "depth,primitive"])
            .current_dir(&dir)
            .output_within(120);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let (_, _, after_frame_0) =
        prism::output::read_exr_channels(&dir.join("two_0001.exr")).unwrap();
    let (_, _, alone) = prism::output::read_exr_channels(&dir.join("one_0001.exr")).unwrap();
    assert!(
        after_frame_0 == alone,
        "frame 1's layers do not hold frame 0's samples"
    );
    let (_, _, frame_0) = prism::output::read_exr_channels(&dir.join("two_0000.exr")).unwrap();
    assert!(frame_0 != alone, "the camera moved between the frames");
}
