//! How a render is cut into dispatches never changes it: a tiny time budget (many small
//! dispatches), other workgroup shapes and tile sizes give the image bit for bit. A device
//! lost mid-render is an error (exit 3) that leaves the last checkpoint loadable.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::checkpoint::Checkpoint;
use prism::render::{Accumulation, Gpu, GpuOptions, RenderOptions};
use prism::scene::SamplerKind;

fn showcase(width: u32, height: u32, spp: u32, sampler: SamplerKind) -> (Prepared, RenderOptions) {
    let prepared = Prepared::new(load_scene("scenes/showcase.toml"));
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = width;
    options.settings.height = height;
    options.settings.spp = spp;
    options.settings.sampler = sampler;
    options.settings.adaptive_min_spp = 4;
    (prepared, options)
}

fn bits(acc: &Accumulation) -> Vec<u32> {
    [&acc.sum, &acc.sum_sq, &acc.sum_odd]
        .into_iter()
        .flat_map(|v| v.iter().flatten().map(|x| x.to_bits()))
        .collect()
}

fn assert_same(a: &Accumulation, b: &Accumulation, what: &str) {
    assert!(bits(a) == bits(b), "{what} changed the image");
    assert_eq!(
        a.rays.total(),
        b.rays.total(),
        "{what} changed the ray counts"
    );
    assert_eq!(
        a.rays.camera, b.rays.camera,
        "{what} changed the camera rays"
    );
    assert_eq!(
        a.rays.shadow, b.rays.shadow,
        "{what} changed the shadow rays"
    );
}

#[test]
fn a_tiny_dispatch_budget_splits_the_render_into_rows_and_keeps_the_image() {
    let Some(gpu) = gpu() else { return };
    for (sampler, (w, h, spp)) in [
        (SamplerKind::Sobol, (40, 24, 6)),
        (SamplerKind::Adaptive, (20, 12, 16)),
    ] {
        let (prepared, options) = showcase(w, h, spp, sampler);
        let plain = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        let tiny = RenderOptions {
            dispatch_seconds: Some(1e-9),
            ..options.clone()
        };
        let split = prepared.render(gpu, &tiny, &mut |_, _| {}).unwrap();
        assert_same(&plain, &split, "a 1 ns dispatch budget");
        // One row of one sample is the least a dispatch takes: rows × samples of them.
        assert!(
            split.dispatches >= h * spp.min(4),
            "{sampler:?}: {} dispatches",
            split.dispatches
        );
        assert!(
            split.dispatches > 4 * plain.dispatches,
            "{sampler:?}: {} dispatches with the tiny budget, {} without",
            split.dispatches,
            plain.dispatches
        );
        assert_eq!(split.dispatch.budget_seconds, 1e-9);
        assert!(split.dispatch.longest_seconds > 0.0);
    }
}

#[test]
fn workgroup_shapes_and_tile_sizes_give_identical_images() {
    let Some(gpu) = gpu() else { return };
    for sampler in [SamplerKind::Sobol, SamplerKind::Adaptive] {
        let (prepared, options) = showcase(37, 29, 8, sampler);
        let plain = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        assert_eq!(plain.dispatch.workgroup, gpu.tuning.render_workgroup);
        // 1x1 and 3x1 have fewer threads than the counters' slots; 13x5 divides nothing.
        for (workgroup, tile) in [
            ([1, 1], None),
            ([3, 1], None),
            ([16, 4], Some(16)),
            ([4, 16], None),
            ([13, 5], Some(7)),
            ([32, 8], None),
        ] {
            let other = RenderOptions {
                workgroup: Some(workgroup),
                tile_size: tile,
                ..options.clone()
            };
            let acc = prepared.render(gpu, &other, &mut |_, _| {}).unwrap();
            assert_eq!(acc.dispatch.workgroup, workgroup);
            assert_same(
                &plain,
                &acc,
                &format!("{sampler:?}, workgroup {workgroup:?}"),
            );
        }
    }
}

#[test]
fn workgroups_beyond_the_device_are_refused() {
    let Some(gpu) = gpu() else { return };
    let (prepared, mut options) = showcase(8, 8, 1, SamplerKind::Sobol);
    let l = gpu.device.limits();
    options.workgroup = Some([l.max_compute_workgroup_size_x + 1, 1]);
    let e = prepared.render(gpu, &options, &mut |_, _| {}).unwrap_err();
    assert_eq!(e.exit_code(), 2, "{e}");
    assert!(e.to_string().contains("invocations per workgroup"), "{e}");
}

#[test]
fn a_device_lost_mid_render_is_an_error_and_keeps_the_last_checkpoint() {
    if gpu().is_none() {
        return;
    }
    // A device of its own: losing it must not take the other tests' with it.
    let lost = Gpu::new(&GpuOptions::default()).unwrap();
    let dir = scratch_dir("dispatch", "lost");
    let checkpoint = dir.join("lost.prism");
    let (prepared, mut options) = showcase(64, 48, 64, SamplerKind::Sobol);
    options.checkpoint = Some(checkpoint.clone());
    options.checkpoint_seconds = 0.0;
    let total = 64 * 48 * 64;
    let result = prepared.render(&lost, &options, &mut |done, _| {
        if done > total / 2 {
            lost.device.destroy();
        }
    });
    let e = result.expect_err("a render on a destroyed device must fail");
    assert_eq!(e.exit_code(), 3, "{e}");
    assert!(e.to_string().contains("lost"), "{e}");
    // The periodic checkpoint from before the loss is whole and resumable.
    let saved = Checkpoint::load(&checkpoint).expect("the last checkpoint loads");
    assert!(
        saved.samples_done > 0 && saved.samples_done < 64,
        "{}",
        saved.samples_done
    );
    let resumed = RenderOptions {
        resume: Some(std::sync::Arc::new(saved)),
        checkpoint: None,
        ..options.clone()
    };
    let gpu = gpu().unwrap();
    let finished = prepared.render(gpu, &resumed, &mut |_, _| {}).unwrap();
    let whole = prepared
        .render(
            gpu,
            &RenderOptions {
                checkpoint: None,
                ..options
            },
            &mut |_, _| {},
        )
        .unwrap();
    assert!(
        bits(&finished) == bits(&whole),
        "resuming the lost render's checkpoint does not give the whole render"
    );
}
