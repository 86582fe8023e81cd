//! The Ray driver (tools/ray_render.py) on a local single-machine cluster on 127.0.0.1:
//! three shards, one of which fails once and is retried, merge to the unsplit render.
//! Needs `pip install ray` (CI installs it); a local run without it skips.

use crate::common::*;
use crate::gpu;
use std::process::Command;

fn ray_available() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import ray"])
        .output_within(120)
        .status
        .success();
    if !ok && std::env::var("CI").is_ok_and(|v| v == "true" || v == "1") {
        panic!("CI requires the Ray Python package (pip install ray)");
    }
    ok
}

#[test]
fn ray_driver_renders_three_shards_like_the_unsplit_render() {
    if gpu().is_none() || !ray_available() {
        eprintln!("skipping: no GPU adapter or no Ray");
        return;
    }
    let dir = std::env::temp_dir().join(format!("prism-ray-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prism = env!("CARGO_BIN_EXE_prism");
    // A prism that fails the first time it renders shard 4..8, to exercise the retry.
    let flaky = dir.join("flaky-prism.sh");
    let marker = dir.join("failed-once");
    std::fs::write(
        &flaky,
        format!(
            "#!/bin/sh\ncase \"$*\" in *'--samples 4..8'*) if [ ! -e '{m}' ]; then touch '{m}'; exit 1; fi;; esac\nexec '{prism}' \"$@\"\n",
            m = marker.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&flaky, std::fs::Permissions::from_mode(0o755)).unwrap();
    let scene = repo_path("scenes/showcase.toml");
    let size = ["--width", "40", "--height", "30"];
    let whole = dir.join("whole.exr");
    let out = Command::new(prism)
        .arg("render")
        .arg(&scene)
        .args(size)
        .args(["--spp", "12", "-o"])
        .arg(&whole)
        .output_within(300);
    assert!(out.status.success());
    let merged = dir.join("ray.exr");
    let run = Command::new("python3")
        .arg(repo_path("tools/ray_render.py"))
        .arg(&scene)
        .args(["--shards", "3", "--spp", "12", "--workers", "2", "-o"])
        .arg(&merged)
        .arg("--prism")
        .arg(&flaky)
        .arg("--")
        .args(size)
        .output_within(300);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(marker.exists(), "the flaky shard never ran");
    assert!(stderr.contains("3/3"), "{stderr}");
    let a = prism::output::read_image(&whole).unwrap().2;
    let b = prism::output::read_image(&merged).unwrap().2;
    let worst = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs() / x.abs().max(1e-3))
        .fold(0.0, f32::max);
    assert!(worst < 1e-5, "merged Ray render differs by {worst}");

    // Frames: one Ray task per frame gives the frames prism renders itself.
    let orbit = repo_path("scenes/orbit.toml");
    let direct = Command::new(prism)
        .arg("render")
        .arg(&orbit)
        .args(size)
        .args(["--frames", "0..2", "-o"])
        .arg(dir.join("d_##.png"))
        .output_within(300);
    assert!(
        direct.status.success(),
        "{}",
        String::from_utf8_lossy(&direct.stderr)
    );
    let run = Command::new("python3")
        .arg(repo_path("tools/ray_render.py"))
        .arg(&orbit)
        .args(["--frames", "0..2", "--workers", "2", "-o"])
        .arg(dir.join("r_##.png"))
        .arg("--prism")
        .arg(prism)
        .arg("--")
        .args(size)
        .output_within(300);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for f in ["00", "01"] {
        let a = std::fs::read(dir.join(format!("d_{f}.png"))).unwrap();
        let b = std::fs::read(dir.join(format!("r_{f}.png"))).unwrap();
        assert_eq!(
            image::load_from_memory(&a).unwrap().to_rgb8(),
            image::load_from_memory(&b).unwrap().to_rgb8(),
            "frame {f}"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A shard that prism refuses (exit status 2: bad input) fails the run at once, in one
/// line and without a retry: every try would fail alike.
#[test]
fn ray_driver_does_not_retry_refused_shards() {
    if gpu().is_none() || !ray_available() {
        eprintln!("skipping: no GPU adapter or no Ray");
        return;
    }
    let dir = std::env::temp_dir().join(format!("prism-ray-refused-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let prism = env!("CARGO_BIN_EXE_prism");
    // A prism that refuses shard 4..8 every time, counting its tries.
    let refusing = dir.join("refusing-prism.sh");
    let tries = dir.join("tries");
    std::fs::write(
        &refusing,
        format!(
            "#!/bin/sh\ncase \"$*\" in *'--samples 4..8'*) echo x >> '{t}'; echo 'error: refused' >&2; exit 2;; esac\nexec '{prism}' \"$@\"\n",
            t = tries.display()
        ),
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&refusing, std::fs::Permissions::from_mode(0o755)).unwrap();
    let run = Command::new("python3")
        .arg(repo_path("tools/ray_render.py"))
        .arg(repo_path("scenes/showcase.toml"))
        .args(["--shards", "3", "--spp", "12", "--workers", "2", "-o"])
        .arg(dir.join("out.png"))
        .arg("--prism")
        .arg(&refusing)
        .args(["--", "--width", "16", "--height", "12"])
        .output_within(300);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("shard 4..8 failed (exit status 2): error: refused"),
        "{stderr}"
    );
    assert!(!stderr.contains("Traceback"), "{stderr}");
    let count = std::fs::read_to_string(&tries).unwrap().lines().count();
    assert_eq!(count, 1, "a refused shard was tried {count} times");
    std::fs::remove_dir_all(dir).ok();
}
