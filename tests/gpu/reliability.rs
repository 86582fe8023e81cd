//! Reliability: checkpoints resume bit-identically, Ctrl-C leaves a valid checkpoint and
//! image, and buffers beyond the device's limits are refused with the figures.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::gpu::{Feature, GpuScene};
use prism::render::checkpoint::Checkpoint;
use prism::render::{RenderOptions, StopReason};
use prism::scene::RenderSettings;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn scratch(name: &str) -> std::path::PathBuf {
    scratch_dir("rel", name)
}

#[test]
fn resumed_render_equals_uninterrupted_bit_for_bit() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(load_scene("scenes/soft_shadows_r1.toml"));
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = 40;
    options.settings.height = 30;
    options.settings.spp = 48;
    let whole = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();

    // Interrupt after the first pass, keeping a checkpoint, then resume it.
    let dir = scratch("resume");
    let path = dir.join("ck.bin");
    let flag = Arc::new(AtomicBool::new(false));
    let stop = flag.clone();
    let first = prepared
        .render(
            gpu,
            &RenderOptions {
                checkpoint: Some(path.clone()),
                interrupt: Some(flag),
                ..options.clone()
            },
            &mut |done, total| {
                if done > 0 && done < total {
                    stop.store(true, Ordering::Relaxed);
                }
            },
        )
        .unwrap();
    assert_eq!(first.stopped_by, StopReason::Interrupted);
    assert!(
        first.samples_done > 0 && first.samples_done < 48,
        "{}",
        first.samples_done
    );
    let checkpoint = Checkpoint::load(&path).unwrap();
    assert_eq!(checkpoint.samples_done, first.samples_done);
    let resumed = prepared
        .render(
            gpu,
            &RenderOptions {
                resume: Some(Arc::new(checkpoint)),
                ..options.clone()
            },
            &mut |_, _| {},
        )
        .unwrap();
    let bits = |a: &prism::render::Accumulation| -> Vec<u32> {
        a.sum
            .iter()
            .chain(&a.sum_sq)
            .flatten()
            .map(|x| x.to_bits())
            .collect()
    };
    assert_eq!(bits(&resumed), bits(&whole));
    assert_eq!(resumed.rays.total(), whole.rays.total());

    // A checkpoint of other settings is refused.
    let other = RenderOptions {
        settings: RenderSettings {
            seed: 99,
            ..options.settings.clone()
        },
        resume: Some(Arc::new(Checkpoint::load(&path).unwrap())),
        ..options.clone()
    };
    let err = prepared
        .render(gpu, &other, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("another scene or other settings") && err.contains("seed 99 in this render"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

/// Ctrl-C, and the SIGTERM and SIGHUP that `timeout`, `docker stop` and batch schedulers
/// send, all finish the pass, write the image and the checkpoint and exit with 128 + n.
#[test]
fn stop_signals_save_a_valid_checkpoint_and_image() {
    if gpu().is_none() {
        return;
    }
    for (signal, code) in [("INT", 130), ("TERM", 143), ("HUP", 129)] {
        stopped_by_signal(signal, code);
    }
}

fn stopped_by_signal(signal: &str, code: i32) {
    let dir = scratch(&format!("sig{signal}"));
    let (image, ck) = (dir.join("out.exr"), dir.join("ck.bin"));
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_prism"))
        .arg("render")
        .arg(repo_path("scenes/soft_shadows_r1.toml"))
        .arg("-o")
        .arg(&image)
        .args([
            "--width",
            "48",
            "--height",
            "32",
            "--spp",
            "100000",
            "--checkpoint-every",
            "0.2",
            "--checkpoint",
        ])
        .arg(&ck)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The first periodic checkpoint shows the render (and its Ctrl-C handler) is running.
    let started = std::time::Instant::now();
    while !ck.exists() {
        if started.elapsed().as_secs() > 120 {
            child.kill().ok();
            panic!("no checkpoint appeared in 120 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = std::process::Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let out = wait_output_within(child, 60);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "SIG{signal}: {stderr}");
    assert!(stderr.contains("interrupted by"), "SIG{signal}: {stderr}");
    let (w, h, pixels) = prism::output::read_image(&image).unwrap();
    assert_eq!((w, h), (48, 32));
    assert!(pixels.iter().flatten().all(|x| x.is_finite()));
    let c = Checkpoint::load(&ck).unwrap();
    assert!(c.samples_done > 0 && c.samples_done < 100_000);
    assert!(c.sum.iter().all(|s| s[3] == c.samples_done as f32));
    let leftovers = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains(".tmp-")
        })
        .count();
    assert_eq!(leftovers, 0, "temporary files left behind");
    std::fs::remove_dir_all(dir).ok();
}

/// A checkpoint that can no longer be saved (its folder removed mid-render) costs the
/// checkpoint, not the render: the accumulation comes back, with the reason.
#[test]
fn a_failed_checkpoint_save_keeps_the_render() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(load_scene("scenes/minimal.toml"));
    let dir = scratch("gone");
    let options = RenderOptions {
        checkpoint: Some(dir.join("ck.bin")),
        ..RenderOptions::new(RenderSettings {
            width: 24,
            height: 16,
            spp: 8,
            ..prepared.scene.render.clone()
        })
    };
    let acc = prepared
        .render(gpu, &options, &mut |_, _| {
            let _ = std::fs::remove_dir_all(&dir);
        })
        .expect("the render itself succeeds");
    assert_eq!(acc.samples_done, 8);
    assert!(acc.sum.iter().all(|s| s[3] == 8.0));
    let why = acc.checkpoint_error.expect("the failed save is reported");
    assert!(why.contains("ck.bin"), "{why}");
}

#[test]
fn buffers_beyond_the_device_limit_are_refused_with_the_figures() {
    let Some(gpu) = gpu() else { return };
    // A triangle record texture one record past the rows the device holds.
    let rows = gpu.device.limits().max_texture_dimension_2d as u64;
    let capacity = rows * prism::gpu::layout::RECORD_ROW_TEXELS as u64 * 16;
    let triangles = (capacity / 48 + 1) as usize;
    let mut scene = GpuScene {
        triangles: vec![bytemuck::Zeroable::zeroed(); triangles],
        materials: vec![bytemuck::Zeroable::zeroed()],
        ..Default::default()
    };
    scene.features.insert(Feature::Triangles);
    let base = load_scene("scenes/minimal.toml");
    let options = RenderOptions::new(RenderSettings {
        width: 4,
        height: 4,
        spp: 1,
        ..base.render.clone()
    });
    let identity = options.identity(&base);
    let err =
        prism::render::render(gpu, &base, &scene, &options, &identity, &mut |_, _| {}).unwrap_err();
    let text = err.to_string();
    assert_eq!(err.exit_code(), 2);
    assert!(
        text.contains(&format!("{} bytes", triangles * 48))
            && text.contains(&format!("{capacity} bytes"))
            && text.contains("use smaller meshes"),
        "{text}"
    );
    let limit = gpu.device.limits().max_storage_buffer_binding_size;

    // The image's accumulation buffers too, through the CLI.
    let side = ((limit / 16) as f64).sqrt() as u32 + 16;
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_prism"))
        .arg("render")
        .arg(repo_path("scenes/minimal.toml"))
        .args([
            "-o",
            "/tmp/prism-too-big.png",
            "--width",
            &side.to_string(),
            "--height",
            &side.to_string(),
            "--spp",
            "1",
        ])
        .output_within(120);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("accumulated sum") && stderr.contains(&limit.to_string()),
        "{stderr}"
    );
    assert!(!std::path::Path::new("/tmp/prism-too-big.png").exists());
}
