//! Numerical stress: self-shadowing and light leaks (with their positive control) at scene
//! scales from 1e-3 to 1e5 and far from the origin, a scene 10⁷ off the origin against the
//! same scene at the origin, the torus at extreme scales, ground spheres and boxes up to the
//! largest accepted size and a tilted plane named by a far point against the plane y = 0,
//! cracks in fine meshes, the stress scenes of scenes/stress/ rendering without a NaN, and
//! the specialised shader against the full one on every scene of scenes/.

use crate::common::image_compare::{Producer, Tolerance, assert_images_match};
use crate::common::*;
use crate::{gpu, render_exact};
use glam::DVec3;
use prism::Prepared;
use prism::gpu::layout::{GpuRay, NONE};
use prism::render::RenderOptions;
use prism::scene::RenderSettings;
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
/// black. The blue background shows that the objects are there to be seen. With
/// `enclosed = false` the box and the sphere are left out, and `lights` picks which of
/// the two lights (0: the point light in the box, 1: the sphere light in the sphere) shine.
fn leak_scene(p: &Placement, enclosed: bool, lights: &[usize]) -> String {
    let enclosures = format!(
        r#"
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
        "#,
        boxc = p.point(-1.0, 0.5, 0.0),
        half = p.length(0.5),
        ball = p.point(1.0, 0.6, 0.0),
        r = p.length(0.6),
    );
    let light = [
        format!(
            "[[lights]]\ntype = \"point\"\nposition = {}\nintensity = 50\n",
            p.point(-1.0, 0.5, 0.0)
        ),
        format!(
            "[[lights]]\ntype = \"sphere\"\nposition = {}\nradius = {}\nrays = 4\nintensity = 50\n",
            p.point(1.0, 0.6, 0.0),
            p.length(0.3)
        ),
    ];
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
        {enclosures}
        {lights}
        "#,
        eye = p.point(0.5, 2.5, 5.0),
        look = p.point(0.0, 0.5, 0.0),
        floor = p.point(0.0, 0.0, 0.0),
        enclosures = if enclosed { enclosures.as_str() } else { "" },
        lights = lights
            .iter()
            .map(|&i| light[i].as_str())
            .collect::<String>(),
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
        |p| parse_in(&dir, &leak_scene(p, true, &[0, 1])),
        |c| c.iter().any(|&v| v != 0.0),
    );
    assert!(failures.is_empty(), "light leaked: {failures:?}");
}

/// The positive control of the leak test: its lights, each alone, at every placement, with
/// the box and sphere around them taken away, light the floor. A light that never shone
/// (wrong position, radius or intensity at some scale) would pass the leak test; it fails
/// this one.
#[test]
fn leak_test_lights_shine_without_their_enclosures() {
    if gpu().is_none() {
        return;
    }
    let dir = repo_path("scenes");
    // Without falloff (attenuation [1, 0, 0]) the image is the same at every scale: each
    // light's mean over the floor (measured 8.707460 for the point light, 10.495982 for the
    // sphere light) is held to its value at scale 1 (measured spread over the nine
    // placements at most 4.6e-7 relative) and to within 2x of the measured value.
    let mut means = [Vec::new(), Vec::new()];
    for p in PLACEMENTS {
        for light in [0, 1] {
            let image = render_exact(&parse_in(&dir, &leak_scene(&p, false, &[light])), 64)
                .unwrap()
                .mean();
            let floor: Vec<f32> = image
                .iter()
                .filter(|c| **c != BACKGROUND)
                .map(|c| c[0])
                .collect();
            let lit = floor.iter().filter(|&&v| v > 0.1).count();
            let mean = floor.iter().map(|&v| v as f64).sum::<f64>() / floor.len().max(1) as f64;
            eprintln!(
                "light {light} at {p:?}: {lit} of {} floor pixels lit above 0.1, mean {mean:.6}",
                floor.len()
            );
            assert!(
                floor.len() > image.len() / 2,
                "the floor must fill the view: {}",
                floor.len()
            );
            assert_eq!(lit, floor.len(), "light {light} at {p:?}: unlit floor");
            means[light].push((p, mean));
        }
    }
    for (light, measured) in [(0, 8.707460), (1, 10.495982)] {
        let (_, at_scale_1) = *means[light]
            .iter()
            .find(|(p, _)| p.scale == 1.0 && p.offset == DVec3::ZERO)
            .unwrap();
        assert!(
            at_scale_1 > 0.5 * measured && at_scale_1 < 2.0 * measured,
            "light {light}: mean {at_scale_1} at scale 1, measured {measured}"
        );
        for (p, mean) in &means[light] {
            assert!(
                (mean / at_scale_1 - 1.0).abs() < 1e-6,
                "light {light} at {p:?}: mean {mean}, {at_scale_1} at scale 1"
            );
        }
    }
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
    let options = RenderOptions::new(RenderSettings {
        width: 48,
        height: 48,
        spp: 4,
        ..scene.render.clone()
    });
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
    assert_images_match(
        "million-vs-two-triangles",
        &Producer::of(crate::gpu().unwrap()),
        96,
        96,
        &fine,
        &coarse,
        Tolerance::MaxAbs(1e-4),
    );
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
        // Measured RMSE 7.0e-7 (1e-3) and 8.6e-7 (1e4), largest difference 2.8e-5 and
        // 4.1e-5: f32 rounding of the scaled quartic, not a lost or moved surface.
        let d = assert_images_match(
            &format!("torus-scale-{scale}"),
            &Producer::of(crate::gpu().unwrap()),
            64,
            64,
            &image,
            &reference,
            Tolerance::Close {
                rmse: 2e-6,
                max_abs: 1e-4,
            },
        );
        eprintln!("torus at scale {scale}: {d:?}");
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
        let options = RenderOptions::new(RenderSettings {
            width: 48,
            height: 48,
            ..prepared.scene.render.clone()
        });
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

/// Two of each kind of shape, the teapot (placed by a transform) and a sphere mesh (its
/// vertices placed in the OBJ file), diffuse, glossy, mirror and glass materials, point,
/// sphere, spot and ambient light, and a camera, all moved by `p`.
fn offset_scene(dir: &Path, p: &Placement) -> prism::scene::Scene {
    std::fs::write(
        dir.join("ball.obj"),
        sphere_obj(p, DVec3::new(1.6, 0.5, 1.2), 0.5, 16),
    )
    .unwrap();
    let teapot = repo_path("scenes/assets/teapot.obj").display().to_string();
    parse_in(
        dir,
        &format!(
            r#"
            [camera]
            position = {eye}
            look_at = {look}
            fov_deg = 50
            [render]
            max_depth = 3
            background = [0.1, 0.2, 0.4]
            [materials.white]
            diffuse = [0.8, 0.8, 0.8]
            [materials.gold]
            diffuse = [0.8, 0.6, 0.2]
            specular = [0.6, 0.6, 0.6]
            shininess = 40
            [materials.mirror]
            diffuse = [0.05, 0.05, 0.05]
            reflectivity = [0.8, 0.8, 0.8]
            [materials.glass]
            diffuse = [0, 0, 0]
            specular = [0.9, 0.9, 0.9]
            shininess = 300
            alpha = 0
            ior = 1.5
            transmission = [0.95, 0.95, 0.95]
            [[objects]]
            type = "plane"
            point = {floor}
            material = "white"
            [[objects]]
            type = "plane"
            point = {wall}
            normal = [0.2, 0, 1]
            material = "mirror"
            [[objects]]
            type = "sphere"
            center = {s1}
            radius = 0.6
            material = "gold"
            [[objects]]
            type = "sphere"
            center = {s2}
            radius = 0.4
            material = "glass"
            [[objects]]
            type = "box"
            translate = {b1}
            rotate = [0, 30, 0]
            scale = [0.4, 0.5, 0.4]
            material = "white"
            [[objects]]
            type = "box"
            translate = {b2}
            rotate = [20, 10, 35]
            scale = 0.3
            material = "gold"
            [[objects]]
            type = "torus"
            translate = {t1}
            rotate = [70, 0, 20]
            major_radius = 0.5
            minor_radius = 0.15
            material = "gold"
            [[objects]]
            type = "torus"
            translate = {t2}
            major_radius = 0.4
            minor_radius = 0.1
            material = "mirror"
            [[objects]]
            type = "mesh"
            file = {teapot:?}
            translate = {pot}
            rotate = [0, 20, 0]
            scale = 0.4
            material = "gold"
            [[objects]]
            type = "mesh"
            file = "ball.obj"
            material = "white"
            [[lights]]
            type = "point"
            position = {l1}
            intensity = 0.6
            [[lights]]
            type = "sphere"
            position = {l2}
            radius = 0.4
            rays = 4
            intensity = 0.5
            [[lights]]
            type = "spot"
            position = {l3}
            direction = [0.2, -1, -0.1]
            cone_deg = 25
            intensity = 0.7
            [[lights]]
            type = "ambient"
            intensity = 0.1
            "#,
            eye = p.point(0.4, 2.2, 6.0),
            look = p.point(0.0, 0.6, 0.0),
            floor = p.point(0.0, 0.0, 0.0),
            wall = p.point(0.0, 0.0, -2.5),
            s1 = p.point(-1.5, 0.6, 0.3),
            s2 = p.point(0.3, 0.4, 1.6),
            b1 = p.point(-0.2, 0.5, -1.2),
            b2 = p.point(1.2, 1.4, -0.6),
            t1 = p.point(-0.4, 1.5, 0.9),
            t2 = p.point(-1.8, 0.1, 1.7),
            pot = p.point(0.8, 0.0, 0.0),
            l1 = p.point(3.0, 5.0, 4.0),
            l2 = p.point(-3.0, 4.0, 2.0),
            l3 = p.point(0.5, 4.0, 1.0),
        ),
    )
}

/// The loader shifts the world so the camera sits at the render-space origin (in f64), so
/// a scene 10⁷ off the origin (camera, objects, mesh vertices and lights all moved)
/// renders the image it renders at the origin.
#[test]
fn far_offset_scene_renders_like_the_scene_at_the_origin() {
    if gpu().is_none() {
        return;
    }
    let dir = temp_dir("offset");
    let render = |offset: DVec3| {
        let scene = offset_scene(&dir, &Placement { scale: 1.0, offset });
        render_exact(&scene, 64).unwrap().mean()
    };
    let origin = render(DVec3::ZERO);
    let far = render(DVec3::new(1e7, -3e6, 2e7));
    std::fs::remove_dir_all(dir).ok();
    let background = [0.1f32, 0.2, 0.4];
    let shown = origin.iter().filter(|c| **c != background).count();
    let identical = far
        .iter()
        .flatten()
        .zip(origin.iter().flatten())
        .filter(|(a, b)| a.to_bits() == b.to_bits())
        .count();
    eprintln!(
        "scene 1e7 off vs at the origin: {identical} of {} values identical, {shown} pixels not background",
        3 * origin.len()
    );
    assert!(
        shown > origin.len() / 2,
        "the scene must fill the view: {shown}"
    );
    // Not bit for bit: (p + offset) − (camera + offset) in f64 rounds a few render-space
    // coordinates to a neighbouring f32. Measured RMSE 2.9e-8, largest difference 1.7e-6
    // (34 of 12,288 values differ); deterministic on lavapipe.
    let d = assert_images_match(
        "far-offset-vs-origin",
        &Producer::of(crate::gpu().unwrap()),
        64,
        64,
        &far,
        &origin,
        Tolerance::Close {
            rmse: 1e-7,
            max_abs: 5e-6,
        },
    );
    eprintln!("scene 1e7 off vs at the origin: {d:?}");
}

/// A unit ball resting on `ground` (one `[[objects]]` entry) at the origin, lit by a point
/// light that casts its shadow on the ground, seen from above at a slant so the ground
/// fills the view up to about 10 units away and no horizon shows.
fn ball_on_ground(ground: &str) -> prism::scene::Scene {
    parse_in(
        &repo_path("scenes"),
        &format!(
            r#"
            [camera]
            position = [0, 3, 4]
            look_at = [0, 0.3, 0]
            fov_deg = 50
            [render]
            background = [0.2, 0.3, 0.5]
            [materials.floor]
            diffuse = [0.8, 0.8, 0.8]
            [materials.ball]
            diffuse = [0.8, 0.3, 0.2]
            [[objects]]
            type = "sphere"
            center = [0, 1, 0]
            radius = 1
            material = "ball"
            [[objects]]
            {ground}
            material = "floor"
            [[lights]]
            type = "point"
            position = [3, 6, 4]
            intensity = 0.9
            [[lights]]
            type = "ambient"
            intensity = 0.1
            "#
        ),
    )
}

/// 48×32 at 4 spp (the scene's sobol sampler and seed, so every ground gets the same
/// camera rays).
fn render_ground(scene: &prism::scene::Scene) -> Vec<[f32; 3]> {
    let gpu = gpu().unwrap();
    let prepared = Prepared::new(scene.clone());
    let options = RenderOptions::new(RenderSettings {
        width: 48,
        height: 32,
        spp: 4,
        ..prepared.scene.render.clone()
    });
    let acc = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
    assert_eq!(acc.rays.nan_samples, 0);
    acc.mean()
}

/// Renders the ball on the ground of each size of `GROUND_SIZES` (`ground(size)` is its
/// TOML) and holds it to the ball on the plane y = 0 within `tolerance(size)`; every size
/// is measured and reported before the test fails.
fn grounds_render_like_a_plane(
    what: &str,
    ground: impl Fn(f64) -> String,
    tolerance: impl Fn(f64) -> Tolerance,
) {
    let plane = render_ground(&ball_on_ground("type = \"plane\""));
    let mut failures = Vec::new();
    for size in GROUND_SIZES {
        let image = render_ground(&ball_on_ground(&ground(size)));
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            assert_images_match(
                &format!("{what}-{size:e}"),
                &Producer::of(crate::gpu().unwrap()),
                48,
                32,
                &image,
                &plane,
                tolerance(size),
            )
        }));
        match result {
            Ok(d) => eprintln!("{what} {size:e} vs the plane: {d:?}"),
            Err(_) => failures.push(size),
        }
    }
    assert!(
        failures.is_empty(),
        "{what}: sizes {failures:?} differ from the plane"
    );
}

/// Ground sizes from small enough that a sphere's curvature shows (1e4: its sag x²/2R is
/// below 5e-3 where the view ends, 10 units away) to the largest the loader accepts.
const GROUND_SIZES: [f64; 8] = [
    1e4,
    1e6,
    1e7,
    1e8,
    1e10,
    1e12,
    1e15,
    prism::scene::MAX_SHAPE_SIZE,
];

/// A huge sphere as the ground (`center = [0, -R, 0]`, `radius = R`, the idiom for a
/// curved floor) renders like the plane y = 0 at every radius: intersected in a frame
/// anchored where the camera looks, its surface keeps f32 precision at the ball's foot.
/// Before the anchored frames the shadow moved at 1e6, the floor went black at 1e7 and
/// speckled from 1e8 (RMSE 0.10 to 0.46 against the plane).
#[test]
fn huge_ground_sphere_renders_like_a_plane() {
    if gpu().is_none() {
        return;
    }
    // What is left is the curvature, which falls as 1/R (measured RMSE 4.2e-4 at 1e4,
    // 4.3e-6 at 1e6, largest difference 1.8e-3 and 1.8e-5), over f32 rounding of the
    // shading (RMSE 2.1e-7 to 2.5e-7, largest 6.9e-7, from 1e8 to 1e18).
    grounds_render_like_a_plane(
        "ground-sphere",
        |r| {
            format!(
                "type = \"sphere\"\ncenter = [0, {:e}, 0]\nradius = {r:e}",
                -r
            )
        },
        |r| Tolerance::Close {
            rmse: 5e-7 + 5.0 / r,
            max_abs: (2e-6 + 20.0 / r) as f32,
        },
    );
}

/// The same with a box of half-size R whose top face is y = 0 (before: the same failures
/// as the sphere, and a largest difference of 4.9e-4 already at 1e4).
#[test]
fn huge_ground_box_renders_like_a_plane() {
    if gpu().is_none() {
        return;
    }
    // Flat, so only rounding is left: measured RMSE at most 2.2e-8, largest difference
    // 1.2e-7 (one ulp of 1) at every size.
    grounds_render_like_a_plane(
        "ground-box",
        |r| {
            format!(
                "type = \"box\"\ntranslate = [0, {:e}, 0]\nscale = {r:e}",
                -r
            )
        },
        |_| Tolerance::Close {
            rmse: 1e-7,
            max_abs: 5e-7,
        },
    );
}

/// A tilted plane through the origin renders the same whether its `point` is given at the
/// origin or 10⁴ or 10⁷ away along the plane: the plane's frame is anchored where the
/// camera looks, not at the point the file names (before: RMSE 6.0e-3 at 10⁴, and at 10⁷
/// the floor was black).
#[test]
fn tilted_plane_renders_alike_whatever_its_frame_point() {
    if gpu().is_none() {
        return;
    }
    let normal = DVec3::new(0.1, 1.0, 0.05);
    let tangent = normal.cross(DVec3::Z).normalize();
    let plane = |point: DVec3| {
        format!(
            "type = \"plane\"\npoint = [{:e}, {:e}, {:e}]\nnormal = [0.1, 1, 0.05]",
            point.x, point.y, point.z
        )
    };
    let reference = render_ground(&ball_on_ground(&plane(DVec3::ZERO)));
    for distance in [1e4, 1e7] {
        let image = render_ground(&ball_on_ground(&plane(tangent * distance)));
        let d = assert_images_match(
            &format!("tilted-plane-point-{distance:e}"),
            &Producer::of(crate::gpu().unwrap()),
            48,
            32,
            &image,
            &reference,
            // Measured RMSE 1.7e-8 and 2.3e-8, largest difference 1.2e-7 (one ulp of 1).
            Tolerance::Close {
                rmse: 1e-7,
                max_abs: 5e-7,
            },
        );
        eprintln!("tilted plane, point {distance:e} away: {d:?}");
    }
}
