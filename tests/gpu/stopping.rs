//! Stop rules held to the truth: a render stopped by `--target-error` or `--time-limit` is
//! compared with a high-spp reference of the same scene (another seed, so its own error is
//! independent), and its self-estimated RMSE with the RMSE it really has.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::{Accumulation, RenderOptions, StopReason};
use prism::scene::{RenderSettings, SamplerKind};
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

const SIZE: u32 = 48;
/// Reference samples: its RMSE (about 1e-4 at these sizes) is under 3 % of the smallest
/// target's in quadrature.
const REFERENCE_SPP: u32 = 512;

fn prepared(scene: &str) -> &'static Prepared {
    static SCENES: OnceLock<Mutex<HashMap<String, &'static Prepared>>> = OnceLock::new();
    let mut map = SCENES.get_or_init(Default::default).lock().unwrap();
    map.entry(scene.to_string())
        .or_insert_with(|| Box::leak(Box::new(Prepared::new(load_scene(scene)))))
}

/// A `SIZE`² render of `scene` with `sampler` and `seed`, at most `spp` samples.
fn options(scene: &str, sampler: SamplerKind, seed: u32, spp: u32) -> RenderOptions {
    RenderOptions::new(RenderSettings {
        width: SIZE,
        height: SIZE,
        spp,
        seed,
        sampler,
        ..prepared(scene).scene.render.clone()
    })
}

fn reference(scene: &str) -> Option<Vec<[f32; 3]>> {
    static REFS: OnceLock<Mutex<HashMap<String, Vec<[f32; 3]>>>> = OnceLock::new();
    let gpu = gpu()?;
    let mut map = REFS.get_or_init(Default::default).lock().unwrap();
    let image = map.entry(scene.to_string()).or_insert_with(|| {
        let o = options(scene, SamplerKind::Sobol, 7777, REFERENCE_SPP);
        prepared(scene)
            .render(gpu, &o, &mut |_, _| {})
            .unwrap()
            .mean()
    });
    Some(image.clone())
}

/// Renders `o` and returns it with its true RMSE against the scene's reference.
fn stopped(scene: &str, o: &RenderOptions) -> Option<(Accumulation, f64)> {
    let reference = reference(scene)?;
    let acc = prepared(scene).render(gpu()?, o, &mut |_, _| {}).unwrap();
    let truth = prism::metrics::rmse(&acc.mean(), &reference);
    Some((acc, truth))
}

/// The estimate is within a factor 1.5 of the truth, both ways.
fn assert_estimate_honest(what: &str, acc: &Accumulation, truth: f64) {
    let ratio = acc.estimated_rmse / truth;
    eprintln!(
        "{what}: {:.1} spp, estimated {:.5}, true {truth:.5}, ratio {ratio:.3}",
        acc.mean_spp(),
        acc.estimated_rmse
    );
    assert!(
        (1.0 / 1.5..=1.5).contains(&ratio),
        "{what}: estimated RMSE {:.5} against a true {truth:.5} (ratio {ratio:.3})",
        acc.estimated_rmse
    );
}

/// A target-error stop: the true RMSE at most 1.25 × the target, the estimate honest.
fn assert_target_held(what: &str, acc: &Accumulation, truth: f64, target: f32) {
    assert!(
        truth <= 1.25 * target as f64,
        "{what}: true RMSE {truth:.5} beyond 1.25 × the target"
    );
    assert_estimate_honest(what, acc, truth);
}

#[test]
fn target_error_holds_against_the_reference_on_six_scenes() {
    for scene in [
        "scenes/soft_shadows_r1.toml",
        "scenes/soft_shadows_r5.toml",
        "scenes/glass_sphere.toml",
        "scenes/depth_of_field.toml",
        "scenes/showcase.toml",
        "scenes/textures.toml",
    ] {
        for target in [0.01f32, 0.003] {
            let o = RenderOptions {
                target_error: Some(target),
                ..options(scene, SamplerKind::Sobol, 5, 1 << 14)
            };
            let Some((acc, truth)) = stopped(scene, &o) else {
                return;
            };
            assert_eq!(acc.stopped_by, StopReason::TargetError, "{scene}");
            assert_target_held(&format!("{scene} target {target}"), &acc, truth, target);
        }
    }
}

/// Random and adaptive renders stop at their target error, and are as good as they say.
/// An adaptive threshold far above the target stops every pixel while the image is still
/// above it; the render must then lower the threshold and go on, not stop short.
#[test]
fn random_and_adaptive_estimates_are_honest_at_their_stops() {
    let scene = "scenes/soft_shadows_r5.toml";
    for (sampler, target, threshold) in [
        (SamplerKind::Random, 0.01f32, 0.01),
        (SamplerKind::Adaptive, 0.004, 0.004),
        (SamplerKind::Adaptive, 0.004, 0.03),
    ] {
        let mut o = RenderOptions {
            target_error: Some(target),
            ..options(scene, sampler, 9, 1 << 14)
        };
        o.settings.adaptive_threshold = threshold;
        let Some((acc, truth)) = stopped(scene, &o) else {
            return;
        };
        assert_eq!(
            acc.stopped_by,
            StopReason::TargetError,
            "{sampler:?}, threshold {threshold}"
        );
        assert_target_held(
            &format!("{scene} {sampler:?} target {target}"),
            &acc,
            truth,
            target,
        );
    }
}

/// A time-limited stop knows its error. 0.2 s keeps the render (about 160 spp here) well
/// below the reference's 512 spp, whose own error is part of the measured truth.
#[test]
fn a_time_limited_render_knows_its_error() {
    let scene = "scenes/textures.toml";
    let o = RenderOptions {
        time_limit: Some(0.2),
        ..options(scene, SamplerKind::Sobol, 3, 1 << 14)
    };
    let Some((acc, truth)) = stopped(scene, &o) else {
        return;
    };
    assert_eq!(acc.stopped_by, StopReason::TimeLimit);
    assert_estimate_honest("textures, 0.2 s", &acc, truth);
}

#[test]
fn resuming_to_more_samples_equals_rendering_them_at_once() {
    let Some(gpu) = gpu() else { return };
    let scene = "scenes/soft_shadows_r1.toml";
    let dir = std::env::temp_dir().join(format!("prism-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let checkpoint = dir.join("ck.bin");
    let first = RenderOptions {
        checkpoint: Some(checkpoint.clone()),
        ..options(scene, SamplerKind::Sobol, 4, 6)
    };
    prepared(scene).render(gpu, &first, &mut |_, _| {}).unwrap();
    let saved = prism::render::checkpoint::Checkpoint::load(&checkpoint).unwrap();
    let more = RenderOptions {
        resume: Some(std::sync::Arc::new(saved)),
        ..options(scene, SamplerKind::Sobol, 4, 21)
    };
    let resumed = prepared(scene).render(gpu, &more, &mut |_, _| {}).unwrap();
    let whole = options(scene, SamplerKind::Sobol, 4, 21);
    let whole = prepared(scene).render(gpu, &whole, &mut |_, _| {}).unwrap();
    assert_eq!(resumed.sum, whole.sum);
    assert_eq!(resumed.sum_sq, whole.sum_sq);
    assert_eq!(resumed.sum_odd, whole.sum_odd);
    assert_eq!(resumed.estimated_rmse, whole.estimated_rmse);

    // A pattern laid out for 6 samples cannot become the one for 21.
    let first = RenderOptions {
        checkpoint: Some(checkpoint.clone()),
        ..options(scene, SamplerKind::Jittered, 4, 6)
    };
    prepared(scene).render(gpu, &first, &mut |_, _| {}).unwrap();
    let saved = prism::render::checkpoint::Checkpoint::load(&checkpoint).unwrap();
    let more = RenderOptions {
        resume: Some(std::sync::Arc::new(saved)),
        ..options(scene, SamplerKind::Jittered, 4, 21)
    };
    let err = prepared(scene)
        .render(gpu, &more, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("cannot continue to 21"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn stop_rules_refuse_patterns_made_for_a_fixed_count() {
    let Some(gpu) = gpu() else { return };
    let scene = "scenes/edges.toml";
    for sampler in [
        SamplerKind::Jittered,
        SamplerKind::Grid,
        SamplerKind::Poisson,
    ] {
        let o = RenderOptions {
            target_error: Some(0.01),
            ..options(scene, sampler, 1, 16)
        };
        let err = prepared(scene)
            .render(gpu, &o, &mut |_, _| {})
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("lays its pattern out for exactly spp samples"),
            "{sampler:?}: {err}"
        );
    }
}
