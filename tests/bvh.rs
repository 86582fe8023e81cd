//! The BVH never changes the answer: closest hits through the flattened tree equal brute
//! force over every primitive (both in f64 on the CPU) on 10⁴ random rays.

mod common;

use common::*;
use glam::DVec3;
use prism::reference::Oracle;

fn check(scene: &prism::scene::Scene, center: DVec3, radius: f64, seed: u64) {
    let gpu_scene = prism::gpu::flatten(scene);
    let oracle = Oracle::new(scene);
    let mut rng = TestRng::new(seed);
    let rays = random_rays(&mut rng, center, radius, 10_000);
    let mut hits = 0;
    for (i, (o, d)) in rays.iter().enumerate() {
        let brute = oracle.closest_brute_force(*o, *d, 0.0, f64::INFINITY);
        let bvh = oracle.closest_bvh(&gpu_scene, *o, *d, 0.0, f64::INFINITY);
        assert_eq!(
            brute.map(|h| (h.prim, h.t)),
            bvh.map(|h| (h.prim, h.t)),
            "ray {i}: {o} {d}"
        );
        hits += brute.is_some() as usize;
    }
    // The rays aim into the scene: most of them must hit something for the test to mean much.
    assert!(hits > 3000, "only {hits} of 10000 rays hit");
}

#[test]
fn bvh_matches_brute_force_on_showcase() {
    let scene = load_scene("scenes/showcase.toml");
    check(&scene, DVec3::new(0.0, 1.0, 0.0), 3.5, 1);
}

#[test]
fn bvh_matches_brute_force_on_triangle_soup() {
    let dir = std::env::temp_dir().join(format!("prism-bvh-{}", std::process::id()));
    let scene = triangle_soup_scene(&dir, 5000, 7);
    check(&scene, DVec3::ZERO, 1.3, 2);
    std::fs::remove_dir_all(dir).ok();
}
