//! Numerical stress: self-shadowing and light leaks at scene scales from 1e-3 to 1e5 and far
//! from the origin, the torus at extreme scales, cracks in fine meshes, and the stress
//! scenes of scenes/stress/ rendering without a NaN.

use crate::common::*;
use crate::gpu;
use glam::DVec3;
use prism::Prepared;
use prism::gpu::layout::{GpuRay, NONE};
use prism::render::{Accumulation, RenderOptions};
use std::path::Path;

/// A scene placement: every position multiplied by `scale` and moved by `offset`, every
/// length multiplied by `scale`.
#[derive(Clone, Copy, Debug)]
struct Placement {
    scale: f64,
    offset: DVec3,
}

impl Placement {
    fn point(&self, x: f64, y: f64, z: f64) -> String {
        let p = DVec3::new(x, y, z) * self.scale + self.offset;
        format!("[{:e}, {:e}, {:e}]", p.x, p.y, p.z)
    }

    fn length(&self, l: f64) -> String {
        format!("{:e}", l * self.scale)
    }
}

/// The placements every scale-dependent test runs at: the issue asks for 1e-3 to 1e5 and
/// a scene 1e5 from the origin; the wider range shows the margin.
const PLACEMENTS: [Placement; 9] = [
    Placement {
        scale: 1e-6,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1e-3,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1.0,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1e3,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1e5,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1e7,
        offset: DVec3::ZERO,
    },
    Placement {
        scale: 1.0,
        offset: DVec3::new(1e5, 1e5, -1e5),
    },
    Placement {
        scale: 1.0,
        offset: DVec3::new(1e7, -1e7, 1e7),
    },
    Placement {
        scale: 1e-3,
        offset: DVec3::new(1e2, 0.0, 0.0),
    },
];

fn render_exact(scene: &prism::scene::Scene, size: u32) -> Option<Accumulation> {
    let gpu = gpu()?;
    let prepared = Prepared::new(scene.clone());
    let options = RenderOptions {
        width: size,
        height: size,
        spp: 1,
        sampler: prism::scene::SamplerKind::Center,
        ..RenderOptions::from_scene(&prepared.scene)
    };
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}

/// An icosphere-like UV sphere as OBJ text, already placed (so the mesh itself lies far
/// off the origin when the placement does).
fn sphere_obj(place: &Placement, center: DVec3, radius: f64, rings: usize) -> String {
    let mut obj = String::new();
    let segments = 2 * rings;
    for i in 0..=rings {
        let theta = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let phi = std::f64::consts::TAU * j as f64 / segments as f64;
            let p = center
                + radius
                    * DVec3::new(
                        theta.sin() * phi.cos(),
                        theta.cos(),
                        theta.sin() * phi.sin(),
                    );
            let w = p * place.scale + place.offset;
            obj.push_str(&format!("v {:e} {:e} {:e}\n", w.x, w.y, w.z));
        }
    }
    let at = |i: usize, j: usize| i * segments + j % segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
            if i > 0 {
                obj.push_str(&format!("f {a} {c} {b}\n"));
            }
            if i + 1 < rings {
                obj.push_str(&format!("f {b} {c} {d}\n"));
            }
        }
    }
    obj
}

fn parse_in(dir: &Path, text: &str) -> prism::scene::Scene {
    prism::scene::parse_str(text, &dir.join("stress.toml"), dir).unwrap()
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("prism-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Camera and point light at the same place: every surface point the camera sees is
/// directly lit, so a black object pixel can only be the surface shadowing itself (acne).
/// The scene has every kind of primitive, tilted so no surface is axis-aligned, and a
/// blue background marks the pixels that hit nothing.
fn acne_scene(dir: &Path, p: &Placement) -> prism::scene::Scene {
    std::fs::write(
        dir.join("ball.obj"),
        sphere_obj(p, DVec3::new(1.4, 0.7, 0.3), 0.6, 24),
    )
    .unwrap();
    let eye = p.point(0.3, 3.0, 6.0);
    parse_in(
        dir,
        &format!(
            r#"
            [camera]
            position = {eye}
            look_at = {look}
            fov_deg = 50
            [render]
            background = [0, 0, 1]
            [materials.white]
            diffuse = [1, 1, 1]
            [[objects]]
            type = "plane"
            point = {floor}
            normal = [0.05, 1, 0.08]
            material = "white"
            [[objects]]
            type = "sphere"
            center = {ball}
            radius = {r}
            material = "white"
            [[objects]]
            type = "box"
            translate = {boxc}
            rotate = [15, 30, 5]
            scale = {half}
            material = "white"
            [[objects]]
            type = "torus"
            translate = {torus}
            major_radius = {major}
            minor_radius = {minor}
            rotate = [60, 20, 0]
            material = "white"
            [[objects]]
            type = "mesh"
            file = "ball.obj"
            material = "white"
            [[lights]]
            type = "point"
            position = {eye}
            "#,
            look = p.point(0.0, 0.5, 0.0),
            floor = p.point(0.0, 0.0, 0.0),
            ball = p.point(-1.3, 0.8, 0.2),
            r = p.length(0.7),
            boxc = p.point(0.0, 0.6, -1.2),
            half = p.length(0.5),
            torus = p.point(0.1, 1.2, 1.6),
            major = p.length(0.6),
            minor = p.length(0.2),
        ),
    )
}

#[test]
fn no_self_shadowing_at_any_scale_or_offset() {
    if gpu().is_none() {
        return;
    }
    let dir = temp_dir("acne");
    let mut failures = Vec::new();
    for p in PLACEMENTS {
        let acc = render_exact(&acne_scene(&dir, &p), 96).unwrap();
        let image = acc.mean();
        let objects = image.iter().filter(|c| *c != &[0.0, 0.0, 1.0]).count();
        let black = image.iter().filter(|c| *c == &[0.0, 0.0, 0.0]).count();
        eprintln!("acne at {p:?}: {black} black of {objects} object pixels");

        assert!(
            objects > image.len() / 2,
            "the scene must fill the view: {objects}"
        );
        if black > 0 {
            failures.push((p, black));
        }
    }
    std::fs::remove_dir_all(dir).ok();
    assert!(failures.is_empty(), "self-shadowed pixels: {failures:?}");
}

/// Lights inside a closed box and a closed sphere, both resting on the floor (the box's
/// bottom face coincides with it): nothing outside is lit, so every object pixel must be
/// black. The blue background shows that the objects are there to be seen.
fn leak_scene(p: &Placement) -> String {
    format!(
        r#"
        [camera]
        position = {eye}
        look_at = {look}
        fov_deg = 55
        [render]
        background = [0, 0, 1]
        [materials.white]
        diffuse = [1, 1, 1]
        [[objects]]
        type = "plane"
        point = {floor}
        material = "white"
        [[objects]]
        type = "box"
        translate = {boxc}
        scale = {half}
        material = "white"
        [[objects]]
        type = "sphere"
        center = {ball}
        radius = {r}
        material = "white"
        [[lights]]
        type = "point"
        position = {boxc}
        intensity = 50
        [[lights]]
        type = "sphere"
        position = {ball}
        radius = {light_r}
        rays = 4
        intensity = 50
        "#,
        eye = p.point(0.5, 2.5, 5.0),
        look = p.point(0.0, 0.5, 0.0),
        floor = p.point(0.0, 0.0, 0.0),
        boxc = p.point(-1.0, 0.5, 0.0),
        half = p.length(0.5),
        ball = p.point(1.0, 0.6, 0.0),
        r = p.length(0.6),
        light_r = p.length(0.3),
    )
}

#[test]
fn no_light_leaks_at_any_scale_or_offset() {
    if gpu().is_none() {
        return;
    }
    let dir = repo_path("scenes");
    let mut failures = Vec::new();
    for p in PLACEMENTS {
        let acc = render_exact(&parse_in(&dir, &leak_scene(&p)), 64).unwrap();
        let image = acc.mean();
        let objects = image.iter().filter(|c| *c != &[0.0, 0.0, 1.0]).count();
        let lit = image
            .iter()
            .filter(|c| *c != &[0.0, 0.0, 1.0] && c.iter().any(|&v| v != 0.0))
            .count();
        eprintln!("leaks at {p:?}: {lit} lit of {objects} object pixels");
        assert!(
            objects > image.len() / 2,
            "the scene must fill the view: {objects}"
        );

        if lit > 0 {
            failures.push((p, lit));
        }
    }
    assert!(failures.is_empty(), "light leaked: {failures:?}");
}
