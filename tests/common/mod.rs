//! Shared test helpers: a seeded RNG, scene loading, random rays, and the shared GPU.

#![allow(dead_code)]

use glam::DVec3;
use std::path::{Path, PathBuf};

/// SplitMix64: small, seeded, good enough for test inputs.
pub struct TestRng(u64);

impl TestRng {
    pub fn new(seed: u64) -> TestRng {
        TestRng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }

    pub fn unit_vector(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

pub fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

pub fn load_scene(rel: &str) -> prism::scene::Scene {
    prism::scene::load(&repo_path(rel)).unwrap_or_else(|e| panic!("{e}"))
}

/// Rays from a sphere around the scene towards random points inside it: origins and unit
/// directions in f32-representable f64 so GPU and oracle get the very same rays.
pub fn random_rays(rng: &mut TestRng, center: DVec3, radius: f64, n: usize) -> Vec<(DVec3, DVec3)> {
    (0..n)
        .map(|_| {
            let o = center + rng.unit_vector() * radius * 1.5;
            let target = center + rng.unit_vector() * radius * rng.f64();
            let d = (target - o).normalize();
            (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3())
        })
        .collect()
}

/// A scene string with `n` random triangles in the unit cube, plus one of each shape.
pub fn triangle_soup_scene(dir: &Path, n: usize, seed: u64) -> prism::scene::Scene {
    let mut rng = TestRng::new(seed);
    let mut obj = String::new();
    for i in 0..n {
        let c = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        for _ in 0..3 {
            let p = c + rng.unit_vector() * rng.range(0.02, 0.2);
            obj.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        obj.push_str(&format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3));
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("soup.obj"), obj).unwrap();
    let scene = r#"
        [[objects]]
        type = "mesh"
        file = "soup.obj"
        [[objects]]
        type = "sphere"
        center = [0.3, -0.2, 0.1]
        radius = 0.35
        [[objects]]
        type = "box"
        translate = [-0.5, 0.4, -0.3]
        rotate = [20, 35, -10]
        scale = [0.3, 0.15, 0.25]
        [[objects]]
        type = "plane"
        point = [0, -1.2, 0]
        normal = [0.1, 1, 0.05]
    "#;
    prism::scene::parse_str(scene, &dir.join("soup.toml"), dir).unwrap()
}
