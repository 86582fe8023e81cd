//! Numerical stress: self-shadowing and light leaks at scene scales from 1e-3 to 1e5 and far
//! from the origin, the torus at extreme scales, cracks in fine meshes, and the stress
//! scenes of scenes/stress/ rendering without a NaN.

use crate::common::*;
use crate::{gpu, render_exact};
use glam::DVec3;
use prism::Prepared;
use prism::gpu::layout::{GpuRay, NONE};
use prism::render::RenderOptions;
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

/// The blue background of the acne and leak scenes: pixels that hit nothing.
const BACKGROUND: [f32; 3] = [0.0, 0.0, 1.0];

/// Renders `scene_at` at every placement and counts the object pixels `bad` flags; the
/// scene must fill at least half the view, so an empty image cannot pass. Returns the
/// placements with bad pixels.
fn bad_pixels_at_every_placement(
    what: &str,
    size: u32,
    scene_at: impl Fn(&Placement) -> prism::scene::Scene,
    bad: impl Fn(&[f32; 3]) -> bool,
) -> Vec<(Placement, usize)> {
    let mut failures = Vec::new();
    for p in PLACEMENTS {
        let image = render_exact(&scene_at(&p), size).unwrap().mean();
        let objects: Vec<&[f32; 3]> = image.iter().filter(|c| **c != BACKGROUND).collect();
        let count = objects.iter().filter(|c| bad(c)).count();
        eprintln!(
            "{what} at {p:?}: {count} of {} object pixels",
            objects.len()
        );
        assert!(
            objects.len() > image.len() / 2,
            "the scene must fill the view: {}",
            objects.len()
        );
        if count > 0 {
            failures.push((p, count));
        }
    }
    failures
}

#[test]
fn no_self_shadowing_at_any_scale_or_offset() {
    if gpu().is_none() {
        return;
    }
    let dir = temp_dir("acne");
    let failures = bad_pixels_at_every_placement(
        "black (acne)",
        96,
        |p| acne_scene(&dir, p),
        |c| *c == [0.0, 0.0, 0.0],
    );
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
    let failures = bad_pixels_at_every_placement(
        "lit (leak)",
        64,
        |p| parse_in(&dir, &leak_scene(p)),
        |c| c.iter().any(|&v| v != 0.0),
    );
    assert!(failures.is_empty(), "light leaked: {failures:?}");
}

/// A NaN that reaches the radiance (here planted in a material on the GPU side, which the
/// loader would refuse) is dropped, counted, and located: the first pixel reported is the
/// first pixel, in row-major order, that sees the poisoned sphere.
#[test]
fn nan_samples_are_dropped_counted_and_located() {
    let Some(gpu) = gpu() else { return };
    let text = r#"
        [camera]
        position = [0, 0, 5]
        look_at = [0, 0, 0]
        fov_deg = 30
        [materials.poisoned]
        diffuse = [0.5, 0.5, 0.5]
        [[objects]]
        type = "sphere"
        center = [0.4, 0.2, 0]
        radius = 0.5
        material = "poisoned"
        [[lights]]
        type = "point"
        position = [0, 0, 5]
    "#;
    let scene = parse_in(&repo_path("scenes"), text);
    let options = RenderOptions {
        width: 48,
        height: 48,
        spp: 4,
        ..RenderOptions::from_scene(&scene)
    };
    let clean = Prepared::new(scene.clone())
        .render(gpu, &options, &mut |_, _| {})
        .unwrap();
    assert_eq!(clean.rays.nan_samples, 0);
    assert_eq!(clean.rays.first_nan_pixel, None);
    let mut poisoned = Prepared::new(scene);
    poisoned.gpu.materials[1].diffuse = [f32::NAN, 0.5, 0.5];
    let acc = poisoned.render(gpu, &options, &mut |_, _| {}).unwrap();
    let mean = acc.mean();
    let first = clean
        .mean()
        .iter()
        .position(|c| c[0] > 0.0)
        .expect("sphere visible");
    assert!(acc.rays.nan_samples > 0);
    assert_eq!(
        acc.rays.first_nan_pixel,
        Some([first as u32 % 48, first as u32 / 48])
    );
    assert!(
        mean.iter().flatten().all(|v| v.is_finite()),
        "a NaN reached the image"
    );
}

/// A fine mesh (jittered vertices, so edges run at every angle) traced at its own vertices
/// and along its shared edges: watertight intersection must hit one of the neighbours,
/// never slip between them.
#[test]
fn rays_at_shared_edges_and_vertices_never_slip_through() {
    let Some(gpu) = gpu() else { return };
    let n = 60;
    let mut rng = TestRng::new(7);
    let mut grid = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let jitter = |rng: &mut TestRng, k: usize| {
                if k == 0 || k == n {
                    0.0
                } else {
                    rng.range(-0.3, 0.3)
                }
            };
            let x = (i as f64 + jitter(&mut rng, i)) / n as f64 * 2.0 - 1.0;
            let z = (j as f64 + jitter(&mut rng, j)) / n as f64 * 2.0 - 1.0;
            let y = 0.2 * (3.0 * x).sin() * (2.0 * z).cos();
            grid.push(DVec3::new(x, y, z).as_vec3().as_dvec3());
        }
    }
    let at = |i: usize, j: usize| i * (n + 1) + j;
    let mut obj: String = grid
        .iter()
        .map(|p| format!("v {} {} {}\n", p.x, p.y, p.z))
        .collect();
    let mut edges = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
            obj.push_str(&format!(
                "f {} {} {}\nf {} {} {}\n",
                a + 1,
                b + 1,
                d + 1,
                a + 1,
                d + 1,
                c + 1
            ));
            edges.extend([(a, d), (b, d), (c, d)]);
        }
    }
    let dir = temp_dir("cracks");
    std::fs::write(dir.join("grid.obj"), obj).unwrap();
    let scene = parse_in(&dir, "[[objects]]\ntype = \"mesh\"\nfile = \"grid.obj\"\n");
    let interior = |p: DVec3| p.x.abs() < 0.99 && p.z.abs() < 0.99;
    let mut targets: Vec<DVec3> = grid.iter().copied().filter(|&p| interior(p)).collect();
    for &(a, b) in &edges {
        let t = rng.f64();
        let p = grid[a].lerp(grid[b], t);
        if interior(p) {
            targets.push(p);
        }
    }
    let rays: Vec<GpuRay> = targets
        .iter()
        .map(|&p| {
            // Within 35° of vertical, steeper than any slope of the surface (31°): a ray
            // aimed at a ridge cannot graze past it as at a silhouette.
            let up = DVec3::new(rng.range(-0.5, 0.5), 1.0, rng.range(-0.5, 0.5));
            let o = p + up.normalize() * 3.0;
            GpuRay {
                origin: o.as_vec3().to_array(),
                t_min: 0.0,
                direction: (p - o).normalize().as_vec3().to_array(),
                t_max: f32::MAX,
            }
        })
        .collect();
    let oracle = prism::reference::Oracle::new(&scene);
    let hits = Prepared::new(scene).trace(gpu, &rays, false).unwrap();
    let missed = hits.iter().filter(|h| h.prim == NONE).count();
    for (r, h) in rays
        .iter()
        .zip(&hits)
        .filter(|(_, h)| h.prim == NONE)
        .take(4)
    {
        let o = glam::Vec3::from_array(r.origin).as_dvec3();
        let d = glam::Vec3::from_array(r.direction).as_dvec3();
        eprintln!(
            "missed {r:?} {h:?} oracle {:?}",
            oracle.closest_brute_force(o, d, 0.0, f64::INFINITY)
        );
    }
    eprintln!(
        "cracks: {missed} of {} rays at vertices and shared edges missed",
        rays.len()
    );
    std::fs::remove_dir_all(dir).ok();
    assert!(rays.len() > 10_000);
    assert_eq!(missed, 0, "rays slipped between triangles");
}

/// 10⁶ tiny triangles tiling a square render exactly like the same square as two
/// triangles: no crack, no lost triangle, a deep BVH traversed right.
#[test]
fn a_million_tiny_triangles_render_like_two() {
    if gpu().is_none() {
        return;
    }
    let dir = temp_dir("million");
    let square = |cells: usize| -> String {
        let mut obj = String::with_capacity(cells * cells * 40);
        for i in 0..=cells {
            for j in 0..=cells {
                let (x, z) = (i as f64 / cells as f64 - 0.5, j as f64 / cells as f64 - 0.5);
                obj.push_str(&format!("v {x} 0 {z}\n"));
            }
        }
        let at = |i: usize, j: usize| i * (cells + 1) + j + 1;
        for i in 0..cells {
            for j in 0..cells {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1));
                obj.push_str(&format!("f {a} {d} {b}\nf {a} {c} {d}\n"));
            }
        }
        obj
    };
    std::fs::write(dir.join("fine.obj"), square(708)).unwrap();
    std::fs::write(dir.join("coarse.obj"), square(1)).unwrap();
    let scene = |file: &str| {
        parse_in(
            &dir,
            &format!(
                "[camera]\nposition = [0.1, 1.2, 0.3]\nlook_at = [0, 0, 0]\nfov_deg = 50\n\
                 [render]\nbackground = [0, 0, 1]\n\
                 [[objects]]\ntype = \"mesh\"\nfile = \"{file}\"\n\
                 [[lights]]\ntype = \"point\"\nposition = [0.1, 1.2, 0.3]\n"
            ),
        )
    };
    let fine_scene = scene("fine.obj");
    assert!(fine_scene.triangle_count() >= 1_000_000);
    let fine = render_exact(&fine_scene, 96).unwrap().mean();
    let coarse = render_exact(&scene("coarse.obj"), 96).unwrap().mean();
    std::fs::remove_dir_all(dir).ok();
    let background = |c: &[f32; 3]| c == &[0.0, 0.0, 1.0];
    let cracks = fine
        .iter()
        .zip(&coarse)
        .filter(|(f, c)| background(f) != background(c))
        .count();
    let worst = fine
        .iter()
        .zip(&coarse)
        .flat_map(|(f, c)| (0..3).map(move |k| (f[k] - c[k]).abs()))
        .fold(0.0, f32::max);
    eprintln!(
        "10^6 triangles vs 2: {cracks} pixels differ in coverage, largest difference {worst:.2e}"
    );
    assert!(coarse.iter().filter(|c| !background(c)).count() > 96 * 96 / 2);
    assert_eq!(cracks, 0);
    assert!(worst < 1e-4, "shading differs by {worst}");
}

/// The torus scene at scale 1e-3 and 1e4 (camera and light scaled alike) renders the image
/// it renders at scale 1.
#[test]
fn torus_renders_alike_at_every_scale() {
    if gpu().is_none() {
        return;
    }
    let text = |p: &Placement| {
        format!(
            r#"
            [camera]
            position = {eye}
            look_at = {look}
            fov_deg = 40
            [render]
            background = [0.1, 0.2, 0.3]
            [materials.gold]
            diffuse = [0.8, 0.6, 0.2]
            specular = [0.5, 0.5, 0.5]
            shininess = 40
            [[objects]]
            type = "torus"
            translate = {c}
            rotate = [25, 0, 10]
            major_radius = {major}
            minor_radius = {minor}
            material = "gold"
            [[objects]]
            type = "torus"
            translate = {c2}
            rotate = [90, 0, 0]
            major_radius = {major}
            minor_radius = {thin}
            material = "gold"
            [[lights]]
            type = "point"
            position = {light}
            "#,
            eye = p.point(0.0, 2.0, 5.0),
            look = p.point(0.0, 0.0, 0.0),
            c = p.point(-0.6, 0.0, 0.0),
            c2 = p.point(1.2, 0.3, -0.5),
            major = p.length(1.0),
            minor = p.length(0.35),
            thin = p.length(0.02),
            light = p.point(3.0, 5.0, 4.0),
        )
    };
    let dir = repo_path("scenes");
    let render = |p: Placement| render_exact(&parse_in(&dir, &text(&p)), 64).unwrap().mean();
    let reference = render(Placement {
        scale: 1.0,
        offset: DVec3::ZERO,
    });
    for scale in [1e-3, 1e4] {
        let image = render(Placement {
            scale,
            offset: DVec3::ZERO,
        });
        let rmse = prism::metrics::rmse(&image, &reference);
        let differing = prism::metrics::fraction_differing(&image, &reference, 0.01);
        eprintln!(
            "torus at scale {scale}: RMSE {rmse:.2e}, {:.3}% pixels differ by > 0.01",
            100.0 * differing
        );
        assert!(rmse < 2e-3, "RMSE {rmse} at scale {scale}");
        assert!(
            differing < 0.005,
            "{differing} of pixels differ at scale {scale}"
        );
    }
}

/// Every scene in scenes/stress/ renders without a NaN/Inf sample, with a finite image
/// that shows more than its background.
#[test]
fn stress_scenes_render_without_nan() {
    let Some(gpu) = gpu() else { return };
    let mut paths: Vec<_> = std::fs::read_dir(repo_path("scenes/stress"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 8, "stress scenes missing");
    for path in paths {
        let scene = prism::scene::load(&path).unwrap();
        let background = scene.render.background.to_array();
        let prepared = Prepared::new(scene);
        let options = RenderOptions {
            width: 48,
            height: 48,
            ..RenderOptions::from_scene(&prepared.scene)
        };
        let acc = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        let image = acc.mean();
        let shown = image.iter().filter(|c| **c != background).count();
        eprintln!(
            "{}: {} NaN samples, {shown} pixels not background",
            path.display(),
            acc.rays.nan_samples
        );
        assert_eq!(acc.rays.nan_samples, 0, "{}", path.display());
        assert!(
            image.iter().flatten().all(|v| v.is_finite()),
            "{}",
            path.display()
        );
        assert!(shown > image.len() / 4, "{}: little to see", path.display());
    }
}
