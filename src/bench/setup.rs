//! Time to the first pixel: a fresh `prism render` process per scene and run, cold (no Mesa
//! shader cache and no pipeline cache, as on a fresh CI machine or for a scene an
//! image-diff test has not rendered before) and warm (both caches filled by an untimed run
//! before). Separate processes, because a driver keeps compiled shaders in memory for as
//! long as the process lives.

use super::{BenchStep, median};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The image each run renders: setup dominates it.
const SIZE: (u32, u32) = (64, 48);

/// One scene's medians.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SetupRow {
    pub scene: String,
    /// `--stats`' `setup_seconds`: from the command's start to the first dispatch ready
    /// (scene loaded, BVH built, pipelines compiled, buffers uploaded).
    pub cold_seconds: f64,
    pub warm_seconds: f64,
    /// The whole process, start to exit (64×48, 1 spp).
    pub cold_process_seconds: f64,
    pub warm_process_seconds: f64,
}

/// Measures `scenes` by running `exe` (this binary) `repeats` times each, cold and warm
/// interleaved, in a scratch folder under the system's temporary directory.
pub fn setup(
    exe: &Path,
    scenes: &[&Path],
    repeats: usize,
    progress: &mut dyn FnMut(BenchStep),
) -> Result<Vec<SetupRow>> {
    let scratch = std::env::temp_dir().join(format!("prism-bench-setup-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).map_err(|e| Error::io(&scratch, e))?;
    let result = measure(exe, scenes, repeats, &scratch, progress);
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

fn measure(
    exe: &Path,
    scenes: &[&Path],
    repeats: usize,
    scratch: &Path,
    progress: &mut dyn FnMut(BenchStep),
) -> Result<Vec<SetupRow>> {
    let total = scenes.len() * (1 + 2 * repeats);
    let mut done = 0;
    let mut rows = Vec::new();
    for scene in scenes {
        let name = scene.display().to_string();
        let mut step = |what: &str| {
            progress(BenchStep {
                done,
                total,
                what: &format!("{name}: {what}"),
            });
            done += 1;
        };
        // One cache folder per scene, so a warm run finds only what its own fill left.
        let caches = scratch.join(format!("caches-{}", rows.len()));
        step("filling the caches");
        run(exe, scene, scratch, Some(&caches))?;
        let (mut cold, mut warm) = (Vec::new(), Vec::new());
        for _ in 0..repeats {
            step("cold");
            cold.push(run(exe, scene, scratch, None)?);
            step("warm");
            warm.push(run(exe, scene, scratch, Some(&caches))?);
        }
        rows.push(SetupRow {
            scene: name,
            cold_seconds: median(cold.iter().map(|t| t.0).collect()),
            warm_seconds: median(warm.iter().map(|t| t.0).collect()),
            cold_process_seconds: median(cold.iter().map(|t| t.1).collect()),
            warm_process_seconds: median(warm.iter().map(|t| t.1).collect()),
        });
    }
    Ok(rows)
}

/// One render: (setup seconds from its stats, whole process seconds). `caches` is the
/// folder for both caches, or `None` for a cold run without them.
fn run(exe: &Path, scene: &Path, scratch: &Path, caches: Option<&Path>) -> Result<(f64, f64)> {
    let stats = scratch.join("stats.json");
    let mut command = Command::new(exe);
    command
        .arg("render")
        .arg(scene)
        .args([
            "--width",
            &SIZE.0.to_string(),
            "--height",
            &SIZE.1.to_string(),
        ])
        .args(["--spp", "1", "-o"])
        .arg(scratch.join("image.png"))
        .arg("--stats")
        .arg(&stats);
    match caches {
        None => {
            command
                .arg("--no-pipeline-cache")
                .env("MESA_SHADER_CACHE_DISABLE", "true");
        }
        Some(dir) => {
            command
                .env("XDG_CACHE_HOME", dir)
                .env("MESA_SHADER_CACHE_DIR", dir.join("mesa"))
                .env_remove("MESA_SHADER_CACHE_DISABLE");
        }
    }
    let start = Instant::now();
    let output = command.output().map_err(|e| Error::io(exe, e))?;
    let process_seconds = start.elapsed().as_secs_f64();
    if !output.status.success() {
        return Err(Error::Usage(format!(
            "{}: the render failed ({}): {}",
            scene.display(),
            output.status,
            String::from_utf8_lossy(&output.stderr).trim()
        )));
    }
    let text = std::fs::read_to_string(&stats).map_err(|e| Error::io(&stats, e))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::Usage(format!("{}: {e}", stats.display())))?;
    let setup = json["setup_seconds"]
        .as_f64()
        .ok_or_else(|| Error::Usage(format!("{}: no setup_seconds", stats.display())))?;
    Ok((setup, process_seconds))
}

/// The scenes measured when none are named: every scene in `folder` (sorted).
pub fn default_scenes(folder: &Path) -> Result<Vec<PathBuf>> {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(folder)
        .map_err(|e| Error::io(folder, e))?
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    Ok(scenes)
}
