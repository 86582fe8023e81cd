//! Secondary rays: Snell's law and total internal reflection through probe kernels of the
//! shader's own refraction code, a mirror sphere against an f64 CPU computation, and the
//! ray tree's bookkeeping (depth 0, Fresnel weights, IOR 1, a full stack).

use crate::common::image_compare::{Producer, Tolerance, assert_images_match};
use crate::common::*;
use crate::{gpu, pixel_centre_ray};
use glam::DVec3;
use prism::Prepared;
use prism::gpu::{Feature, Features};
use prism::reference::Oracle;
use prism::render::probe::ProbeConstants;
use prism::render::{Accumulation, RenderOptions};

fn parse(text: &str) -> prism::scene::Scene {
    let dir = repo_path("scenes");
    prism::scene::parse_str(text, &dir.join("test.toml"), &dir).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs `body` (defining `fn probe(i: u32) -> vec4f`) with the refraction code compiled in.
fn probe(body: &str, n: u32) -> Option<Vec<[f32; 4]>> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse("[camera]\nwidth = 1\nheight = 1\n"));
    let constants = ProbeConstants::new(&prepared.scene, &prepared.gpu, &crate::single_pixel());
    let features = Features::default()
        .with(Feature::Transparency)
        .with(Feature::Refraction);
    Some(prism::render::probe::probe(gpu, features, &constants, body, n).expect("probe"))
}

#[test]
fn slab_shifts_a_ray_laterally_by_the_snell_formula() {
    // Entry into glass (eta = 1/1.5) and exit (eta = 1.5) for 64 incidence angles, both
    // computed by the shader's refract_direction.
    let n = 64;
    let body = format!(
        "fn probe(i: u32) -> vec4f {{
            let theta = 1.4 * f32(i) / {n}.0;
            let d = vec3f(sin(theta), -cos(theta), 0.0);
            let inside = refract_direction(d, vec3f(0.0, 1.0, 0.0), 1.0 / 1.5);
            let out = refract_direction(inside.xyz, vec3f(0.0, 1.0, 0.0), 1.5);
            return vec4f(inside.x, inside.y, out.x, out.y);
        }}"
    );
    let Some(out) = probe(&body, n) else { return };
    let thickness = 1.0;
    let mut worst: f64 = 0.0;
    for (i, o) in out.iter().enumerate() {
        let theta = (1.4f32 * i as f32 / n as f32) as f64;
        let d = DVec3::new(theta.sin(), -theta.cos(), 0.0);
        // Leaves parallel to itself.
        let exit = DVec3::new(o[2] as f64, o[3] as f64, 0.0);
        assert!(
            exit.cross(d).length() < 2e-6,
            "θ {theta}: exit {exit} not parallel to {d}"
        );
        // Lateral shift of the path through the slab vs d · sin(θ − θt) / cos θt.
        let inside = DVec3::new(o[0] as f64, o[1] as f64, 0.0);
        let p = inside * (thickness / -inside.y);
        let q = d * (thickness / -d.y);
        let shift = (p - q - (p - q).dot(d) * d).length();
        let theta_t = (theta.sin() / 1.5).asin();
        let expected = thickness * (theta - theta_t).sin() / theta_t.cos();
        worst = worst.max((shift - expected).abs());
    }
    eprintln!("slab: largest |shift − d·sin(θ−θt)/cos θt| = {worst:.2e} (d = 1)");
    assert!(worst < 2e-6, "{worst}");
}

#[test]
fn total_internal_reflection_starts_at_the_critical_angle() {
    // From glass (n1 = 1.5) into air: scan 4001 angles within ±2e-3 rad of asin(1/1.5).
    let critical = (1.0f64 / 1.5).asin();
    let n = 4001;
    let body = format!(
        "fn probe(i: u32) -> vec4f {{
            let theta = {critical:.9} + (f32(i) - 2000.0) * 1e-6;
            let d = vec3f(sin(theta), -cos(theta), 0.0);
            let r = refract_direction(d, vec3f(0.0, 1.0, 0.0), 1.5);
            return vec4f(theta, r.w, 0.0, 0.0);
        }}"
    );
    let Some(out) = probe(&body, n) else { return };
    let first_tir = out
        .iter()
        .find(|o| o[1] < 0.0)
        .expect("no total internal reflection in the scan");
    // Below it every angle refracts, above it every angle reflects.
    let onset = first_tir[0] as f64;
    assert!(out.iter().all(|o| (o[1] < 0.0) == (o[0] as f64 >= onset)));
    eprintln!(
        "TIR onset {onset:.7} rad vs asin(n2/n1) = {critical:.7} (difference {:.1e})",
        onset - critical
    );
    assert!(
        (onset - critical).abs() < 2e-5,
        "onset {onset}, critical {critical}"
    );
}

const MIRROR: &str = r#"
    [camera]
    position = [0, 1, 6]
    look_at = [0, 1, 0]
    fov_deg = 40
    width = 48
    height = 48
    [render]
    sampler = "center"
    spp = 1
    max_depth = 1
    background = [0.2, 0.3, 0.4]
    [materials.mirror]
    diffuse = [0, 0, 0]
    ambient = [0, 0, 0]
    reflectivity = [1, 1, 1]
    [materials.red]
    ambient = [0.9, 0.1, 0.1]
    [materials.green]
    ambient = [0.1, 0.8, 0.2]
    [materials.floor]
    ambient = [0.5, 0.5, 0.45]
    [[objects]]
    type = "sphere"
    center = [0, 1, 0]
    radius = 1.2
    material = "mirror"
    [[objects]]
    type = "plane"
    material = "floor"
    [[objects]]
    type = "box"
    translate = [-2.5, 1, 2]
    scale = 0.8
    material = "red"
    [[objects]]
    type = "box"
    translate = [2.5, 1.5, 3]
    rotate = [0, 30, 0]
    scale = 0.7
    material = "green"
    [[lights]]
    type = "ambient"
"#;

#[test]
fn mirror_sphere_reflection_matches_f64_cpu_rays() {
    let Some(gpu) = gpu() else { return };
    let scene = parse(MIRROR);
    let oracle = Oracle::new(&scene);
    let prepared = Prepared::new(scene.clone());
    let image = prepared
        .render(gpu, &RenderOptions::from_scene(&scene), &mut |_, _| {})
        .unwrap()
        .mean();
    // What a ray sees with ambient light 1: the material's ambient colour, or the background.
    let seen = |o: DVec3, d: DVec3| -> Option<(DVec3, prism::reference::RefHit)> {
        oracle
            .closest_brute_force(o, d, 1e-6, f64::INFINITY)
            .map(|h| {
                let m = &scene.materials[scene.shapes[h.prim as usize].material as usize];
                (m.ambient.as_dvec3(), h)
            })
    };
    let background = scene.render.background.as_dvec3();
    let (mut checked, mut mirrored, mut mismatched) = (0, 0, 0);
    for y in 0..48 {
        for x in 0..48 {
            // The oracle takes world-space rays; the scene's camera is in render space.
            let (o, d) = pixel_centre_ray(&scene, 48, x, y);
            let expected = match seen(o, d) {
                None => background,
                Some((colour, hit)) if hit.prim != 0 => colour,
                Some((_, hit)) => {
                    mirrored += 1;
                    let p = o + hit.t * d;
                    let r = d - 2.0 * d.dot(hit.normal) * hit.normal;
                    seen(p, r).map_or(background, |(c, _)| c)
                }
            };
            let got = image[(y * 48 + x) as usize];
            checked += 1;
            if (0..3).any(|c| (got[c] as f64 - expected[c]).abs() > 1e-5) {
                mismatched += 1;
            }
        }
    }
    eprintln!(
        "mirror sphere: {mirrored} mirrored pixels, {mismatched} of {checked} differ from the f64 rays"
    );
    assert!(mirrored > 300);
    // Only pixels whose reflected ray grazes an edge may differ.
    assert!(
        mismatched * 100 <= checked,
        "{mismatched} mismatched pixels"
    );
}

fn render(text: &str, f: impl FnOnce(&mut RenderOptions)) -> Option<Accumulation> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse(text));
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.width = 40;
    options.settings.height = 30;
    f(&mut options);
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}

fn glass_scene() -> String {
    std::fs::read_to_string(repo_path("scenes/glass_sphere.toml")).unwrap()
}

#[test]
fn depth_zero_equals_the_direct_lighting_render() {
    // Opaque, non-reflective copies of the materials give the direct-only shader.
    let text = glass_scene().replace("transmissive_shadows = true\n", "");
    let opaque = text
        .replace("alpha = 0.0\n", "")
        .replace("fresnel = \"exact\"\n", "");
    let Some(depth0) = render(&text, |o| o.settings.max_depth = 0) else {
        return;
    };
    let direct = render(&opaque, |o| o.settings.max_depth = 0).unwrap();
    assert_eq!(depth0.sum, direct.sum);
    assert_eq!(depth0.rays.secondary, 0);
}

#[test]
fn fresnel_weights_never_exceed_one() {
    let Some(acc) = render(&glass_scene(), |o| o.settings.max_depth = 8) else {
        return;
    };
    eprintln!(
        "glass, depth 8: {} secondary rays, largest branch weight {}, largest leaf-weight sum {}, {} pruned",
        acc.rays.secondary,
        acc.rays.max_branch_weight,
        acc.rays.max_weight_sum,
        acc.rays.pruned_branches
    );
    assert!(acc.rays.secondary > 1000);
    assert!(acc.rays.max_branch_weight <= 1.0 + 1e-6);
    assert!(acc.rays.max_weight_sum <= 1.0 + 1e-5);
    assert!(
        acc.rays.max_weight_sum > 0.9,
        "the sum is not being tracked"
    );
}

#[test]
fn ior_one_without_absorption_renders_as_if_absent() {
    let base = MIRROR
        .replace("reflectivity = [1, 1, 1]", "")
        .replace("ambient = [0, 0, 0]", "ambient = [0.3, 0.3, 0.3]");
    let with_ghost = base.clone()
        + r#"
    [materials.ghost]
    alpha = 0.0
    ior = 1.0
    transmissive_shadows = true
    [[objects]]
    type = "sphere"
    center = [-0.8, 0.6, 2.5]
    radius = 0.5
    material = "ghost"
    [[lights]]
    type = "point"
    position = [2, 5, 4]
"#;
    let without = base + "\n    [[lights]]\n    type = \"point\"\n    position = [2, 5, 4]\n";
    let Some(a) = render(&with_ghost, |o| o.settings.max_depth = 4) else {
        return;
    };
    let b = render(&without, |o| o.settings.max_depth = 4).unwrap();
    let d = assert_images_match(
        "ior-one-sphere",
        &Producer::of(gpu().unwrap()),
        a.width,
        a.height,
        &a.mean(),
        &b.mean(),
        // Measured 2.4e-7: the straight-through ray restarts at each surface, so the path
        // is summed in other pieces.
        Tolerance::MaxAbs(1e-6),
    );
    eprintln!("IOR 1 sphere: largest pixel difference {:.2e}", d.max_abs);
}

#[test]
fn a_full_stack_drops_the_lightest_branch_and_stays_clean() {
    let text = std::fs::read_to_string(repo_path("scenes/glass_of_water.toml")).unwrap();
    let Some(full) = render(&text, |o| o.settings.max_depth = 8) else {
        return;
    };
    let small = render(&text, |o| {
        o.settings.max_depth = 8;
        o.settings.ray_stack_limit = Some(2);
    })
    .unwrap();
    eprintln!(
        "stack 2: {} dropped, {} secondary rays (vs {} with the full stack)",
        small.rays.dropped_branches, small.rays.secondary, full.rays.secondary
    );
    assert!(small.rays.dropped_branches > 0);
    assert_eq!(full.rays.dropped_branches, 0);
    assert_eq!(small.rays.nan_samples, 0);
    let (a, b) = (small.mean(), full.mean());
    assert!(a.iter().flatten().all(|x| x.is_finite() && *x >= 0.0));
    // Dropping only removes light, and what it removes is the least important part.
    let sum = |v: &[[f32; 3]]| v.iter().flatten().map(|&x| x as f64).sum::<f64>();
    assert!(sum(&a) <= sum(&b) * (1.0 + 1e-4));
    assert!(
        prism::metrics::rmse(&a, &b) < 0.05,
        "{}",
        prism::metrics::rmse(&a, &b)
    );
}
