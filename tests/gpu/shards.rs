//! Render shards: sample ranges and tiles rendered apart and merged equal the single
//! render; mismatched or overlapping partials are refused; gaps are reported.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::render::RenderOptions;
use prism::render::checkpoint::Checkpoint;
use prism::render::merge::merge;

fn setup() -> Option<(Prepared, RenderOptions)> {
    gpu()?;
    let prepared = Prepared::new(load_scene("scenes/soft_shadows_r1.toml"));
    let options = RenderOptions {
        width: 36,
        height: 28,
        spp: 12,
        ..RenderOptions::from_scene(&prepared.scene)
    };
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
        .checkpoint(o.key(&prepared.scene))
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
        o.seed = 77;
        o.first_sample = 6;
    });
    let err = merge(&[a.clone(), other_seed], &[])
        .err()
        .expect("mismatched partials merged")
        .to_string();
    assert!(err.contains("another scene or other settings"), "{err}");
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
