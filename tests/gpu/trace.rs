//! The GPU `trace` API (the renderer's own WGSL traversal) against the f64 CPU oracle.

use crate::common::*;
use crate::gpu;
use glam::DVec3;
use prism::Prepared;
use prism::gpu::layout::{GpuRay, NONE};
use prism::reference::Oracle;

struct Agreement {
    rays: usize,
    hits: usize,
    same_hit_or_miss: usize,
    same_surface: usize,
    max_rel_t_error: f64,
    min_normal_dot: f64,
}

fn compare(
    scene: prism::scene::Scene,
    center: DVec3,
    radius: f64,
    seed: u64,
    n: usize,
) -> Option<Agreement> {
    let gpu = gpu()?;
    let oracle = Oracle::new(&scene);
    let prepared = Prepared::new(scene);
    let mut rng = TestRng::new(seed);
    let rays = random_rays(&mut rng, center, radius, n);
    let gpu_rays: Vec<GpuRay> = rays
        .iter()
        .map(|(o, d)| GpuRay {
            origin: o.as_vec3().to_array(),
            t_min: 0.0,
            direction: d.as_vec3().to_array(),
            t_max: f32::MAX,
        })
        .collect();
    let hits = prepared.trace(gpu, &gpu_rays, false).expect("trace");
    let mut a = Agreement {
        rays: n,
        hits: 0,
        same_hit_or_miss: 0,
        same_surface: 0,
        max_rel_t_error: 0.0,
        min_normal_dot: 1.0,
    };
    for ((o, d), g) in rays.iter().zip(&hits) {
        let r = oracle.closest_brute_force(*o, *d, 0.0, f64::INFINITY);
        let gpu_hit = g.prim != NONE;
        a.hits += r.is_some() as usize;
        if gpu_hit == r.is_some() {
            a.same_hit_or_miss += 1;
        }
        if let Some(r) = r {
            // t is compared relative to the hit distance, but not below 1 % of the scene's
            // size: an origin almost on a surface has a t of a few ulps of its coordinates.
            let scale = r.t.max(0.01 * radius);
            let t_error = (g.t as f64 - r.t).abs() / scale;
            // Coincident surfaces (the showcase box stands exactly on the floor plane) tie:
            // either primitive is a right answer at the same distance.
            if gpu_hit && (g.prim == r.prim || t_error < 1e-6) {
                a.same_surface += 1;
            }
            if gpu_hit && g.prim == r.prim {
                a.max_rel_t_error = a.max_rel_t_error.max(t_error);
                let n = DVec3::from_array(g.normal.map(f64::from));
                a.min_normal_dot = a.min_normal_dot.min(n.dot(r.normal));
            }
        }
    }
    eprintln!(
        "trace vs oracle: {} rays, {} hits, hit/miss agree {:.4}%, same surface {:.4}% of hits, max rel t error {:.2e}, min normal dot {:.6}",
        a.rays,
        a.hits,
        100.0 * a.same_hit_or_miss as f64 / a.rays as f64,
        100.0 * a.same_surface as f64 / a.hits.max(1) as f64,
        a.max_rel_t_error,
        a.min_normal_dot
    );
    Some(a)
}

fn assert_agrees(a: &Agreement) {
    assert!(
        a.hits > a.rays / 4,
        "too few hits ({}) for a meaningful test",
        a.hits
    );
    // Rays that graze an edge or silhouette within f32 rounding may legitimately differ.
    assert!(a.same_hit_or_miss as f64 >= 0.999 * a.rays as f64);
    assert!(a.same_surface as f64 >= 0.999 * a.hits as f64);
    assert!(a.max_rel_t_error < 1e-4, "t error {}", a.max_rel_t_error);
    assert!(a.min_normal_dot > 0.999, "normal dot {}", a.min_normal_dot);
}

#[test]
fn gpu_trace_matches_f64_oracle_on_showcase() {
    let scene = load_scene("scenes/showcase.toml");
    if let Some(a) = compare(scene, DVec3::new(0.0, 1.0, 0.0), 3.5, 11, 20_000) {
        assert_agrees(&a);
    }
}

#[test]
fn gpu_trace_matches_f64_oracle_on_triangle_soup() {
    let dir = std::env::temp_dir().join(format!("prism-trace-{}", std::process::id()));
    let scene = triangle_soup_scene(&dir, 3000, 5);
    if let Some(a) = compare(scene, DVec3::ZERO, 1.3, 12, 20_000) {
        assert_agrees(&a);
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn any_hit_agrees_with_closest_hit() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(load_scene("scenes/showcase.toml"));
    let mut rng = TestRng::new(3);
    let rays: Vec<GpuRay> = random_rays(&mut rng, DVec3::new(0.0, 1.0, 0.0), 3.5, 5000)
        .iter()
        .map(|(o, d)| GpuRay {
            origin: o.as_vec3().to_array(),
            t_min: 0.0,
            direction: d.as_vec3().to_array(),
            t_max: rng.range(1.0, 8.0) as f32,
        })
        .collect();
    let closest = prepared.trace(gpu, &rays, false).unwrap();
    let any = prepared.trace(gpu, &rays, true).unwrap();
    let mut occluded = 0;
    for (c, a) in closest.iter().zip(&any) {
        assert_eq!(c.prim != NONE, a.prim != NONE);
        if a.prim != NONE {
            occluded += 1;
            assert!(a.t >= c.t, "any-hit t below the closest t");
        }
    }
    assert!(
        occluded > 500 && occluded < 4500,
        "{occluded} occluded: the t_max range is not exercised"
    );
}
