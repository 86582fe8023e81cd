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

/// Rays over the whole line ahead: t in (0, f32::MAX).
fn unbounded(rays: &[(DVec3, DVec3)]) -> Vec<GpuRay> {
    rays.iter()
        .map(|(o, d)| GpuRay {
            origin: o.as_vec3().to_array(),
            t_min: 0.0,
            direction: d.as_vec3().to_array(),
            t_max: f32::MAX,
        })
        .collect()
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
    let gpu_rays = unbounded(&rays);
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
            let same_prim = g.prim == oracle.gpu_prim(r.prim);
            if gpu_hit && (same_prim || t_error < 1e-6) {
                a.same_surface += 1;
            }
            if gpu_hit && same_prim {
                a.max_rel_t_error = a.max_rel_t_error.max(t_error);
                let n = DVec3::from_array(g.normal.map(f64::from));
                a.min_normal_dot = a.min_normal_dot.min(n.dot(r.normal));
            }
        }
    }
    eprintln!(
        "trace vs oracle: {} rays, {} hits, hit/miss agree {:.4}%, same surface {:.4}% of hits, max rel t error {:.2e}, min normal dot 1 - {:.1e}",
        a.rays,
        a.hits,
        100.0 * a.same_hit_or_miss as f64 / a.rays as f64,
        100.0 * a.same_surface as f64 / a.hits.max(1) as f64,
        a.max_rel_t_error,
        1.0 - a.min_normal_dot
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

/// The bunny placed three times (turned, mirrored and squashed, far off) plus once more in
/// another material (placed once: baked), through the instance BLAS.
#[test]
fn instanced_meshes_match_the_f64_oracle() {
    let bunny = repo_path("scenes/assets/bunny.obj");
    let place = |t: &str, extra: &str| {
        format!(
            "[[objects]]\ntype = \"mesh\"\nfile = {:?}\nmaterial = \"a\"\n{t}\n{extra}\n",
            bunny.display().to_string()
        )
    };
    let text = format!(
        "[camera]\nposition = [0, 5, 30]\n[materials.a]\n[materials.b]\n{}{}{}{}",
        place("translate = [-8, 0, 0]", "rotate = [0, 40, 0]"),
        place("translate = [8, 0, 0]", "scale = [-1, 0.5, 1.5]"),
        place(
            "translate = [0, 3, -10]",
            "rotate = [20, 0, 10]\nscale = 1.3"
        ),
        place("translate = [0, 0, 6]", "").replace("\"a\"", "\"b\""),
    );
    let dir = std::env::temp_dir();
    let scene = prism::scene::parse_str(&text, &dir.join("instances.toml"), &dir).unwrap();
    assert_eq!((scene.mesh_instances.len(), scene.meshes.len()), (3, 1));
    if let Some(a) = compare(scene, DVec3::new(0.0, 4.0, -2.0), 14.0, 13, 20_000) {
        assert_agrees(&a);
        // Measured: every ray agrees on hit or miss and on the surface, relative t error
        // 1.33e-5, normals within 1 - dot = 1.2e-7 of the oracle's.
        assert_eq!(a.same_hit_or_miss, a.rays, "hit/miss differs");
        assert_eq!(a.same_surface, a.hits, "surface differs");
        assert!(a.max_rel_t_error < 3e-5, "t error {}", a.max_rel_t_error);
        assert!(
            a.min_normal_dot > 1.0 - 5e-7,
            "normal dot {}",
            a.min_normal_dot
        );
    }
}

/// Quads as the six faces of a cube (turned every way the common transform allows) and two
/// stretched, tilted ones inside it. The square's bounds are what a quad adds to its plane:
/// a ray that passes a face's edge meets the next face (or a tilted quad behind it), so a
/// bound off by a little changes which surface is hit.
const QUADS: &str = r#"
    [[objects]]
    type = "quad"
    translate = [0, 1, 0]
    [[objects]]
    type = "quad"
    translate = [0, -1, 0]
    rotate = [180, 0, 0]
    [[objects]]
    type = "quad"
    translate = [1, 0, 0]
    rotate = [0, 0, -90]
    [[objects]]
    type = "quad"
    translate = [-1, 0, 0]
    rotate = [0, 0, 90]
    [[objects]]
    type = "quad"
    translate = [0, 0, 1]
    rotate = [90, 0, 0]
    [[objects]]
    type = "quad"
    translate = [0, 0, -1]
    rotate = [-90, 0, 0]
    [[objects]]
    type = "quad"
    translate = [0.2, 0.1, -0.3]
    rotate = [30, 40, 50]
    scale = [0.6, 1, 0.15]
    [[objects]]
    type = "quad"
    translate = [-0.3, -0.2, 0.4]
    rotate = [-60, 10, 20]
    scale = [0.05, 3, 0.7]
"#;

#[test]
fn quads_match_the_f64_oracle() {
    let dir = std::env::temp_dir();
    let scene = prism::scene::parse_str(QUADS, &dir.join("quads.toml"), &dir).unwrap();
    if let Some(a) = compare(scene, DVec3::ZERO, 1.5, 17, 20_000) {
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

/// Tori that stress the quartic: an ordinary one, a thin ring (R = 100 r), a fat one
/// (r = 0.95 R) and a tilted, unevenly scaled one, far enough apart that each one's rays
/// start outside the others.
const TORI: &str = r#"
    [[objects]]
    type = "torus"
    major_radius = 1.0
    minor_radius = 0.3
    [[objects]]
    type = "torus"
    center = [10, 0, 0]
    major_radius = 1.0
    minor_radius = 0.01
    [[objects]]
    type = "torus"
    center = [20, 0, 0]
    major_radius = 1.0
    minor_radius = 0.95
    [[objects]]
    type = "torus"
    translate = [30, 0, 0]
    rotate = [30, 10, 50]
    scale = [1.0, 0.6, 1.3]
    minor_radius = 0.4
"#;

/// Rays at one torus (centre c, major radius 1, minor r, axis y): a third aimed anywhere
/// near it, a third grazing the tube (tangent at a random surface point, moved off it by
/// 10⁻⁴..10⁻² of r to either side), a third parallel to the axis through the hole.
fn torus_rays(rng: &mut TestRng, c: DVec3, r: f64, n: usize) -> Vec<(DVec3, DVec3)> {
    (0..n)
        .map(|i| match i % 3 {
            0 => {
                let o = c + rng.unit_vector() * 4.0;
                let target = c + rng.unit_vector() * (1.0 + r) * rng.f64();
                (o, (target - o).normalize())
            }
            1 => {
                let (phi, theta) = (
                    rng.range(0.0, std::f64::consts::TAU),
                    rng.range(0.0, std::f64::consts::TAU),
                );
                let ring = DVec3::new(phi.cos(), 0.0, phi.sin());
                let normal = ring * theta.cos() + DVec3::Y * theta.sin();
                let p = c + ring + normal * r;
                let tangent = normal.cross(rng.unit_vector()).normalize();
                let off = r * 10f64.powf(rng.range(-4.0, -2.0)) * rng.range(-1.0, 1.0).signum();
                let o = p + normal * off - tangent * 4.0;
                (o, tangent)
            }
            _ => {
                let radial = (1.0 - r) * rng.f64().sqrt() * 1.2;
                let phi = rng.range(0.0, std::f64::consts::TAU);
                let o = c + DVec3::new(radial * phi.cos(), 4.0, radial * phi.sin());
                (o, DVec3::new(rng.range(-1e-3, 1e-3), -1.0, 0.0).normalize())
            }
        })
        .map(|(o, d): (DVec3, DVec3)| (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3()))
        .collect()
}

#[test]
fn torus_matches_the_f64_oracle_on_grazing_and_axial_rays() {
    let Some(gpu) = gpu() else { return };
    let dir = std::env::temp_dir();
    let scene = prism::scene::parse_str(TORI, &dir.join("tori.toml"), &dir).unwrap();
    let oracle = Oracle::new(&scene);
    let prepared = Prepared::new(scene);
    let mut rng = TestRng::new(21);
    let mut rays = Vec::new();
    for (c, r) in [
        (DVec3::ZERO, 0.3),
        (DVec3::new(10.0, 0.0, 0.0), 0.01),
        (DVec3::new(20.0, 0.0, 0.0), 0.95),
        (DVec3::new(30.0, 0.0, 0.0), 0.4),
    ] {
        rays.extend(torus_rays(&mut rng, c, r, 25_000));
    }
    let gpu_rays = unbounded(&rays);
    let hits = prepared.trace(gpu, &gpu_rays, false).expect("trace");
    let (mut agree, mut both, mut oracle_hits, mut worst_t) = (0, 0, 0, 0.0f64);
    let mut first_disagreement = None;
    for (i, ((o, d), g)) in rays.iter().zip(&hits).enumerate() {
        let r = oracle.closest_brute_force(*o, *d, 0.0, f64::INFINITY);
        oracle_hits += r.is_some() as usize;
        if (g.prim != NONE) == r.is_some() {
            agree += 1;
        } else if first_disagreement.is_none() {
            first_disagreement = Some((i, *o, *d, r.map(|h| h.t), g.t));
        }
        if let Some(r) = r.filter(|r| g.prim == r.prim) {
            both += 1;
            // Relative to the distance, but not below 1 % of the torus's size (as above).
            let e = (g.t as f64 - r.t).abs() / r.t.max(0.01);
            if e > worst_t && e > 1e-4 {
                eprintln!(
                    "ray {i} ({}): {o:?} {d:?} gpu t {} oracle t {}",
                    i % 3,
                    g.t,
                    r.t
                );
            }
            worst_t = worst_t.max(e);
        }
    }
    let n = rays.len();
    eprintln!(
        "torus vs oracle: {n} rays, {oracle_hits} hits, hit/miss agree {:.4}% ({} differ), max rel t error {worst_t:.2e}; first difference {first_disagreement:?}",
        100.0 * agree as f64 / n as f64,
        n - agree
    );
    assert!(
        oracle_hits > n / 3 && oracle_hits < n * 9 / 10,
        "{oracle_hits} hits"
    );
    assert!(agree as f64 >= 0.9999 * n as f64, "hit/miss agreement");
    assert!(both as f64 >= 0.999 * oracle_hits as f64, "same torus");
    assert!(worst_t <= 1e-4, "t error {worst_t}");
}

/// The documented camera of our peers notes (the rays `prism bench trace` and the Embree
/// peer trace) reproduces its check values on the bunny at 512²: 89,576 hits, sum of hit t
/// 1,558,506.85 (Embree and a brute-force f64 test agree on them). A few rays may graze an
/// edge differently in f32; the sum must agree to 1e-5.
#[test]
fn documented_camera_reproduces_the_peers_check_values_on_the_bunny() {
    let Some(gpu) = gpu() else { return };
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/bunny.obj");
    let prepared = Prepared::new(prism::bench::trace::mesh_scene(&path).expect("bunny"));
    assert_eq!(prepared.scene.triangle_count(), 3674);
    let (lo, hi) = prism::bench::trace::mesh_bounds(&prepared.scene);
    let camera = prism::bench::rays::DocumentedCamera::new(lo, hi);
    let rays = camera.rays(512);
    let hits = prepared.trace(gpu, &rays, false).expect("trace");
    let (count, sum_t) = prism::bench::rays::check_values(&hits);
    eprintln!("documented camera on the bunny: {count} hits, sum t {sum_t:.2}");
    assert!(count.abs_diff(89_576) <= 5, "{count} hits, expected 89,576");
    let rel = (sum_t - 1_558_506.85).abs() / 1_558_506.85;
    assert!(rel < 1e-5, "sum of t {sum_t}, relative error {rel:.2e}");
    // Any-hit finds exactly the same rays blocked.
    let any = prepared.trace(gpu, &rays, true).expect("trace any");
    assert_eq!(prism::bench::rays::check_values(&any).0, count);
}

/// Thin, long triangles (slivers) in random orientations: boxes of almost no thickness,
/// where quantised child boxes are tightest.
fn sliver_scene(dir: &std::path::Path, n: usize) -> prism::scene::Scene {
    let mut rng = TestRng::new(29);
    let mut obj = String::new();
    for i in 0..n {
        let c = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let along = rng.unit_vector() * rng.range(0.05, 0.6);
        let across = rng.unit_vector() * rng.range(1e-3, 2e-2);
        for p in [c - along, c + along, c + across] {
            obj.push_str(&format!("v {} {} {}\n", p.x, p.y, p.z));
        }
        obj.push_str(&format!("f {} {} {}\n", 3 * i + 1, 3 * i + 2, 3 * i + 3));
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("slivers.obj"), obj).unwrap();
    let text = "[[objects]]\ntype = \"mesh\"\nfile = \"slivers.obj\"\n";
    prism::scene::parse_str(text, &dir.join("slivers.toml"), dir).unwrap()
}

/// The compressed wide tree finds exactly what the binary tree finds: the same t, bit for
/// bit (both test the same primitives with the same code; only the order and the boxes
/// that cull differ, and both cull conservatively), the same primitive and the same
/// any-hit answers, on random rays and on rays grazing the
/// scene's bounding sphere, for shapes, a mesh, instances and slivers.
#[test]
fn wide_bvh_finds_the_same_hits_as_the_binary_bvh() {
    use prism::scene::BvhKind;
    let Some(gpu) = gpu() else { return };
    let dir = std::env::temp_dir().join(format!("prism-wide-{}", std::process::id()));
    let scenes = [
        (
            "showcase",
            load_scene("scenes/showcase.toml"),
            DVec3::new(0.0, 1.0, 0.0),
            3.5,
        ),
        (
            "teapot field",
            load_scene("scenes/teapot_field.toml"),
            DVec3::ZERO,
            12.0,
        ),
        ("soup", triangle_soup_scene(&dir, 5000, 3), DVec3::ZERO, 1.5),
        ("slivers", sliver_scene(&dir, 20_000), DVec3::ZERO, 1.5),
    ];
    for (name, scene, center, radius) in scenes {
        let mut rng = TestRng::new(17);
        let mut rays = random_rays(&mut rng, center, radius, 10_000);
        // Grazing: aimed at points on the bounding sphere's surface.
        rays.extend((0..10_000).map(|_| {
            let o = center + rng.unit_vector() * radius * 1.5;
            let target = center + rng.unit_vector() * radius;
            let d = (target - o).normalize();
            (o.as_vec3().as_dvec3(), d.as_vec3().as_dvec3())
        }));
        let gpu_rays = unbounded(&rays);
        let traced = |kind: BvhKind, any: bool| {
            let mut s = scene.clone();
            s.render.bvh = kind;
            let prepared = Prepared::new(s);
            assert_eq!(
                prepared.gpu.features.contains(prism::gpu::Feature::WideBvh),
                kind == BvhKind::Wide,
                "{name}: the tree asked for is not the tree built"
            );
            prepared.trace(gpu, &gpu_rays, any).expect("trace")
        };
        let (binary, wide) = (traced(BvhKind::Binary, false), traced(BvhKind::Wide, false));
        let hits = binary.iter().filter(|h| h.prim != NONE).count();
        let t_differ = binary
            .iter()
            .zip(&wide)
            .filter(|(b, w)| b.t.to_bits() != w.t.to_bits())
            .count();
        let prim_differ = binary
            .iter()
            .zip(&wide)
            .filter(|(b, w)| b.prim != w.prim)
            .count();
        let any_differ = traced(BvhKind::Binary, true)
            .iter()
            .zip(&traced(BvhKind::Wide, true))
            .filter(|(b, w)| (b.prim == NONE) != (w.prim == NONE))
            .count();
        eprintln!(
            "{name}: {} rays, {hits} hits; wide vs binary: t differs on {t_differ}, primitive on {prim_differ}, any-hit on {any_differ}",
            rays.len()
        );
        assert!(hits > rays.len() / 5, "{name}: too few hits ({hits})");
        assert_eq!(t_differ, 0, "{name}: t differs");
        // Two surfaces at exactly the same t could be found in another order (the
        // showcase's box stands on its floor plane); measured: no ray here.
        assert_eq!(prim_differ, 0, "{name}: primitives differ");
        assert_eq!(any_differ, 0, "{name}: any-hit differs");
    }
    std::fs::remove_dir_all(dir).ok();
}
