//! Render shards: sample ranges and tiles rendered apart and merged equal the single
//! render; mismatched or overlapping partials are refused; gaps are reported.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;
use prism::render::checkpoint::Checkpoint;
use prism::render::merge::merge;
use prism::scene::RenderSettings;

fn setup() -> Option<(Prepared, RenderOptions)> {
    gpu()?;
    let prepared = Prepared::new(load_scene("scenes/soft_shadows_r1.toml"));
    let options = RenderOptions::new(RenderSettings {
        width: 36,
        height: 28,
        spp: 12,
        ..prepared.scene.render.clone()
    });
    Some((prepared, options))
}

fn part(
    prepared: &Prepared,
    options: &RenderOptions,
    f: impl FnOnce(&mut RenderOptions),
) -> Checkpoint {
    let mut o = options.clone();
    f(&mut o);
    prepared
        .render(gpu().unwrap(), &o, &mut |_, _| {})
        .unwrap()
        .checkpoint()
}

#[test]
fn tile_shards_merge_bit_identically() {
    let Some((prepared, options)) = setup() else {
        return;
    };
    let whole = prepared
        .render(gpu().unwrap(), &options, &mut |_, _| {})
        .unwrap();
    // An uneven 3 x 2 split.
    let mut parts = Vec::new();
    for (x, w) in [(0, 10), (10, 17), (27, 9)] {
        for (y, h) in [(0, 13), (13, 15)] {
            parts.push(part(&prepared, &options, |o| o.region = Some([x, y, w, h])));
        }
    }
    let merged = merge(&parts, &[]).unwrap();
    assert!(merged.gaps.is_empty(), "{:?}", merged.gaps);
    assert_eq!(merged.accumulation.sum, whole.sum);
    assert_eq!(merged.accumulation.sum_sq, whole.sum_sq);
    assert_eq!(merged.accumulation.rays.total(), whole.rays.total());
}

#[test]
fn sample_shards_merge_to_float_summation_order() {
    let Some((prepared, options)) = setup() else {
        return;
    };
    let whole = prepared
        .render(gpu().unwrap(), &options, &mut |_, _| {})
        .unwrap();
    for split in [vec![0, 6, 12], vec![0, 1, 5, 12], vec![0, 4, 8, 11, 12]] {
        let parts: Vec<Checkpoint> = split
            .windows(2)
            .map(|r| {
                part(&prepared, &options, |o| {
                    o.first_sample = r[0];
                    o.sample_end = Some(r[1]);
                })
            })
            .collect();
        let merged = merge(&parts, &[]).unwrap();
        assert!(merged.gaps.is_empty());
        assert_eq!(
            merged.accumulation.rays.total(),
            whole.rays.total(),
            "split {split:?}"
        );
        let worst = merged
            .accumulation
            .sum
            .iter()
            .flatten()
            .zip(whole.sum.iter().flatten())
            .map(|(a, b)| ((a - b).abs() / b.abs().max(1e-6)) as f64)
            .fold(0.0, f64::max);
        eprintln!("split {split:?}: largest relative difference of the sums {worst:.2e}");
        // Only the order of float additions differs: a few ulps of the sums.
        assert!(worst < 1e-5, "split {split:?}: {worst}");
        assert!(
            merged
                .accumulation
                .sum
                .iter()
                .zip(&whole.sum)
                .all(|(a, b)| a[3] == b[3])
        );
    }
}

#[test]
fn mismatched_overlapping_and_incomplete_partials() {
    let Some((prepared, options)) = setup() else {
        return;
    };
    let a = part(&prepared, &options, |o| o.sample_end = Some(6));
    let other_seed = part(&prepared, &options, |o| {
        o.settings.seed = 77;
        o.first_sample = 6;
    });
    let err = merge(&[a.clone(), other_seed], &[])
        .err()
        .expect("mismatched partials merged")
        .to_string();
    // The message says what differs, not only that something does.
    assert!(
        err.contains("another render") && err.contains("seed 0 in part 0, seed 77 in part 1"),
        "{err}"
    );
    let overlapping = part(&prepared, &options, |o| {
        o.first_sample = 4;
        o.sample_end = Some(9);
    });
    let err = merge(&[a.clone(), overlapping], &[])
        .err()
        .expect("overlap merged")
        .to_string();
    assert!(err.contains("overlap") && err.contains("4..6"), "{err}");
    let merged = merge(&[a], &[]).unwrap();
    assert_eq!(merged.gaps.len(), 1);
    assert!(
        merged.gaps[0].contains("1008 of 1008 pixels") && merged.gaps[0].contains("fewest: 6"),
        "{:?}",
        merged.gaps
    );
}

/// A tile's film holds the tile only: a 32×32 tile of a 16384² image (whose whole film,
/// 4 GiB per buffer, no device here binds) renders, and its pixels equal the same pixels
/// of a larger tile around it, bit for bit (the film's origin and width map each pixel).
#[test]
fn a_tile_of_a_huge_image_allocates_the_tile() {
    let Some((prepared, options)) = setup() else {
        return;
    };
    let huge = RenderOptions {
        settings: RenderSettings {
            width: 16384,
            height: 16384,
            spp: 2,
            ..options.settings.clone()
        },
        ..options
    };
    let render = |region: [u32; 4]| {
        prepared
            .render(
                gpu().unwrap(),
                &RenderOptions {
                    region: Some(region),
                    ..huge.clone()
                },
                &mut |_, _| {},
            )
            .unwrap()
    };
    let small = render([8200, 8100, 32, 32]);
    assert_eq!(small.sum.len(), 32 * 32);
    assert_eq!(small.film_size(), (32, 32));
    let large = render([8180, 8090, 64, 48]);
    assert_eq!(large.sum.len(), 64 * 48);
    for y in 0..32 {
        for x in 0..32 {
            let inside = (y + 10) * 64 + x + 20;
            assert_eq!(small.sum[y * 32 + x], large.sum[inside], "pixel {x},{y}");
            assert_eq!(
                small.sum_sq[y * 32 + x],
                large.sum_sq[inside],
                "pixel {x},{y}"
            );
        }
    }
    // Some of the tile is lit: the comparison is not between two black images.
    assert!(small.mean().iter().any(|p| p[0] > 0.01));

    // The adaptive sampler's list holds film indices: every pixel of an offset tile gets
    // at least its minimum samples, none lands outside.
    let adaptive = prepared
        .render(
            gpu().unwrap(),
            &RenderOptions {
                settings: RenderSettings {
                    sampler: prism::scene::SamplerKind::Adaptive,
                    spp: 64,
                    ..huge.settings.clone()
                },
                region: Some([8200, 8100, 24, 16]),
                ..huge.clone()
            },
            &mut |_, _| {},
        )
        .unwrap();
    assert_eq!(adaptive.sum.len(), 24 * 16);
    let least = adaptive.sum.iter().map(|s| s[3]).fold(f32::MAX, f32::min);
    assert!(
        least >= huge.settings.adaptive_min_spp as f32,
        "a pixel has {least} samples"
    );
}
