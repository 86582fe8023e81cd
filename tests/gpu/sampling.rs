//! Distribution ray tracing: sample patterns (through probe kernels running the shader's own
//! sampling code), sampler error against a reference, soft shadows against the analytic
//! visible fraction of a sphere light, spotlight falloff, adaptive sampling.

use crate::common::*;
use crate::gpu;
use prism::Prepared;
use prism::gpu::flatten::sampling_features;
use prism::render::probe::ProbeConstants;
use prism::render::{Accumulation, RenderOptions};
use prism::scene::{FilterKind, RenderSettings, SamplerKind};
use std::sync::OnceLock;

fn parse(text: &str) -> prism::scene::Scene {
    let dir = repo_path("scenes");
    prism::scene::parse_str(text, &dir.join("test.toml"), &dir).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs the shader's `pattern_point` and `pixel_sample` for samples 0..n of one pixel.
fn pattern(
    sampler: SamplerKind,
    filter: FilterKind,
    spp: u32,
    pixel: (u32, u32),
    n: u32,
) -> Option<(Vec<[f32; 4]>, f32)> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse("[camera]\nwidth = 8\nheight = 8\n"));
    let settings = crate::probe_settings(8, 3, spp, sampler, filter);
    let (table, eps) = prism::sampling::poisson_disk(spp, 3);
    let constants = ProbeConstants {
        poisson: table,
        ..ProbeConstants::new(&prepared.scene, &prepared.gpu, &settings)
    };
    let body = format!(
        "fn probe(i: u32) -> vec4f {{
            let pixel = vec2u({}u, {}u);
            var state = sample_state(pixel, i);
            let u = sample_point(state, 0u, state.index);
            var again = sample_state(pixel, i);
            return vec4f(pattern_point(pixel, i, u), pixel_sample(&again));
        }}",
        pixel.0, pixel.1
    );
    let out = prism::render::probe::probe(
        gpu,
        sampling_features(sampler, filter),
        &constants,
        &body,
        n,
    )
    .expect("probe");
    Some((out, eps))
}

#[test]
fn center_sampler_hits_exactly_the_pixel_centre() {
    let Some((out, _)) = pattern(SamplerKind::Center, FilterKind::Gaussian, 16, (2, 7), 16) else {
        return;
    };
    assert!(out.iter().all(|p| p[2] == 0.5 && p[3] == 0.5), "{out:?}");
}

#[test]
fn jittered_puts_exactly_one_sample_in_each_stratum() {
    for spp in [16u32, 20, 7] {
        let Some((out, _)) = pattern(SamplerKind::Jittered, FilterKind::Box, spp, (3, 5), spp)
        else {
            return;
        };
        let (nx, ny) = prism::sampling::strata(spp);
        let mut seen = vec![0; spp as usize];
        for p in &out {
            assert!((0.0..1.0).contains(&p[0]) && (0.0..1.0).contains(&p[1]));
            let cell = (p[0] * nx as f32) as u32 + nx * (p[1] * ny as f32) as u32;
            seen[cell as usize] += 1;
        }
        assert!(seen.iter().all(|&s| s == 1), "spp {spp}: {seen:?}");
    }
}

#[test]
fn grid_sampler_uses_sub_pixel_centres() {
    let Some((out, _)) = pattern(SamplerKind::Grid, FilterKind::Box, 9, (1, 1), 9) else {
        return;
    };
    let mut cells: Vec<(u32, u32)> = out
        .iter()
        .map(|p| ((p[0] * 3.0) as u32, (p[1] * 3.0) as u32))
        .collect();
    for (p, c) in out.iter().zip(&cells) {
        assert_eq!(p[0], (c.0 as f32 + 0.5) / 3.0);
        assert_eq!(p[1], (c.1 as f32 + 0.5) / 3.0);
    }
    cells.sort();
    cells.dedup();
    assert_eq!(cells.len(), 9);
}

#[test]
fn poisson_pattern_in_the_shader_keeps_its_minimum_distance() {
    for spp in [16u32, 64] {
        for pixel in [(0, 0), (5, 2)] {
            let Some((out, eps)) = pattern(SamplerKind::Poisson, FilterKind::Box, spp, pixel, spp)
            else {
                return;
            };
            for i in 0..out.len() {
                for j in 0..i {
                    let d = prism::sampling::toroidal_distance(
                        [out[i][0], out[i][1]],
                        [out[j][0], out[j][1]],
                    );
                    // The per-pixel shift adds one rounding per coordinate.
                    assert!(d >= eps - 1e-6, "spp {spp} pixel {pixel:?}: {d} < {eps}");
                }
            }
        }
    }
}

#[test]
fn filters_have_their_stated_spread() {
    // Per-axis variance of the offset from the pixel centre: tent on [-1, 1] has 1/6; the
    // radial Gaussian (σ 0.5, truncated at 1.5) has E[r²]/2 = σ²(1 − 4.5 e^-4.5 / (1 − e^-4.5)).
    let n = 8192;
    let e = (-4.5f64).exp();
    for (filter, expected) in [
        (FilterKind::Tent, 1.0 / 6.0),
        (FilterKind::Gaussian, 0.25 * (1.0 - 4.5 * e / (1.0 - e))),
        (FilterKind::Box, 1.0 / 12.0),
    ] {
        let Some((out, _)) = pattern(SamplerKind::Random, filter, 16, (4, 4), n) else {
            return;
        };
        let var = out
            .iter()
            .map(|p| ((p[2] as f64 - 0.5).powi(2) + (p[3] as f64 - 0.5).powi(2)) / 2.0)
            .sum::<f64>()
            / n as f64;
        assert!(
            (var / expected - 1.0).abs() < 0.05,
            "{filter:?}: variance {var}, expected {expected}"
        );
    }
}

/// Edge-heavy and flat elsewhere: ambient light only, so every pixel's integrand is
/// piecewise constant and the error is pure edge aliasing.
const EDGES: &str = r#"
    [camera]
    position = [0, 0, 8]
    look_at = [0, 0, 0]
    fov_deg = 40
    [materials.a]
    ambient = [1.0, 0.9, 0.2]
    [materials.b]
    ambient = [0.1, 0.4, 1.0]
    [[objects]]
    type = "box"
    rotate = [10, 20, 35]
    scale = [0.9, 0.25, 0.5]
    material = "a"
    [[objects]]
    type = "sphere"
    center = [-1.6, 1.2, 0]
    radius = 0.7
    material = "b"
    [[objects]]
    type = "sphere"
    center = [1.5, -1.3, 0]
    radius = 0.5
    material = "b"
    [[objects]]
    type = "box"
    translate = [1.4, 1.4, -1]
    rotate = [0, 0, 17]
    scale = [0.6, 0.08, 0.3]
    material = "a"
    [[lights]]
    type = "ambient"
"#;

const EDGE_SIZE: u32 = 48;

fn render_edges(
    sampler: SamplerKind,
    spp: u32,
    seed: u32,
    adaptive_threshold: f32,
) -> Option<Accumulation> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse(EDGES));
    let options = RenderOptions::new(RenderSettings {
        width: EDGE_SIZE,
        height: EDGE_SIZE,
        spp,
        seed,
        sampler,
        adaptive_threshold,
        adaptive_min_spp: 8,
        ..prepared.scene.render.clone()
    });
    Some(
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .expect("render"),
    )
}

/// 1024 jittered samples per pixel: its error is far below the 16-spp errors compared.
fn reference() -> Option<&'static Vec<[f32; 3]>> {
    static REF: OnceLock<Option<Vec<[f32; 3]>>> = OnceLock::new();
    REF.get_or_init(|| render_edges(SamplerKind::Jittered, 1024, 999, 1.0).map(|a| a.mean()))
        .as_ref()
}

#[test]
fn stratified_samplers_beat_random_at_equal_spp() {
    let Some(reference) = reference() else { return };
    for seed in [1, 2, 3] {
        let rmse =
            |s| prism::metrics::rmse(&render_edges(s, 16, seed, 1.0).unwrap().mean(), reference);
        let (random, jittered, poisson, sobol) = (
            rmse(SamplerKind::Random),
            rmse(SamplerKind::Jittered),
            rmse(SamplerKind::Poisson),
            rmse(SamplerKind::Sobol),
        );
        eprintln!(
            "seed {seed}, 16 spp RMSE: random {random:.5}, jittered {jittered:.5}, poisson {poisson:.5}, sobol {sobol:.5}"
        );
        for (name, e) in [
            ("jittered", jittered),
            ("poisson", poisson),
            ("sobol", sobol),
        ] {
            assert!(
                e < 0.85 * random,
                "seed {seed}: {name} {e} vs random {random}"
            );
        }
    }
}

#[test]
fn adaptive_spends_rays_on_edges_and_beats_uniform_sobol_at_equal_rays() {
    let Some(reference) = reference() else { return };
    let adaptive = render_edges(SamplerKind::Adaptive, 1024, 4, 0.004).unwrap();
    let adaptive_rmse = prism::metrics::rmse(&adaptive.mean(), reference);

    // Edge pixels (a neighbour differs in the reference) against pixels at least three
    // pixels from any edge, past the adaptive neighbourhood's reach.
    let n = EDGE_SIZE as i64;
    let at = |x: i64, y: i64| reference[(y.clamp(0, n - 1) * n + x.clamp(0, n - 1)) as usize];
    let is_edge = |x: i64, y: i64| {
        [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .any(|(dx, dy)| at(x + dx, y + dy) != at(x, y))
    };
    let (mut far, mut edge) = (Vec::new(), Vec::new());
    for y in 0..n {
        for x in 0..n {
            let spp = adaptive.sum[(y * n + x) as usize][3] as f64;
            if is_edge(x, y) {
                edge.push(spp);
            } else if (-3..=3).all(|dy| (-3..=3).all(|dx| !is_edge(x + dx, y + dy))) {
                far.push(spp);
            }
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "adaptive: RMSE {adaptive_rmse:.5}, {} camera rays, mean spp far from edges {:.1} ({} pixels), on edges {:.1} ({})",
        adaptive.rays.camera,
        mean(&far),
        far.len(),
        mean(&edge),
        edge.len()
    );
    assert!(far.len() > 100 && edge.len() > 100);
    // Measured 11× (90 against 8.0 spp). A pixel stops when its next sample would gain
    // less than the others' (n ∝ σ), so the ratio follows the edges' noise σ, not σ² as
    // under the fixed threshold this replaced (62× then, whose square root is 7.9).
    assert!(
        mean(&edge) > 8.0 * mean(&far),
        "edges {:.1} spp against {:.1} far from them",
        mean(&edge),
        mean(&far)
    );

    // Uniform sobol with at least as many camera rays has the larger error.
    let pixels = (EDGE_SIZE * EDGE_SIZE) as u64;
    let spp = adaptive.rays.camera.div_ceil(pixels) as u32;
    let uniform = render_edges(SamplerKind::Sobol, spp, 4, 1.0).unwrap();
    let uniform_rmse = prism::metrics::rmse(&uniform.mean(), reference);
    eprintln!(
        "uniform sobol {spp} spp: RMSE {uniform_rmse:.5}, {} camera rays",
        uniform.rays.camera
    );
    assert!(uniform.rays.camera >= adaptive.rays.camera);
    // Measured 0.39 (0.00273 against 0.00702).
    assert!(
        adaptive_rmse < 0.5 * uniform_rmse,
        "adaptive {adaptive_rmse:.5} against uniform {uniform_rmse:.5} at equal rays"
    );
}

/// Light disk of radius 2 at height 10 above x = 0; a thin occluder covers x < 0 at
/// height 2; a camera under the occluder sees a row of ground points y = 0, z = 0.
const PENUMBRA: &str = r#"
    [camera]
    position = [0, 1, 0]
    look_at = [0, 0, 0]
    up = [0, 0, -1]
    fov_deg = 2.8
    width = 41
    height = 1
    [render]
    sampler = "center"
    [materials.ground]
    diffuse = [1, 1, 1]
    [[objects]]
    type = "plane"
    material = "ground"
    [[objects]]
    type = "box"
    translate = [-20, 2, 0]
    scale = [20, 0.0005, 20]
    [[lights]]
    type = "sphere"
    position = [0, 10, 0]
    radius = 2
    rays = 100
"#;

/// Fraction of the light's facing disk visible from ground point (x, 0, 0).
fn analytic_visible_fraction(x: f64) -> f64 {
    let (l, r, h) = (glam::DVec2::new(0.0, 10.0), 2.0, 2.0);
    let p = glam::DVec2::new(x, 0.0);
    let n = (l - p).normalize();
    let t = glam::DVec2::new(n.y, -n.x);
    // Where a ray from p through a disk point at coordinate a (along t) crosses y = h.
    let crossing = |a: f64| {
        let q = l + a * t;
        p.x + (q.x - p.x) * (h - p.y) / (q.y - p.y)
    };
    // The edge's image on the disk: solve crossing(a) = 0 (monotonic in a) by bisection.
    let (mut lo, mut hi) = (-10.0 * r, 10.0 * r);
    let increasing = crossing(hi) > crossing(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (crossing(mid) > 0.0) == increasing {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let c = 0.5 * (lo + hi) / r;
    // Visible: disk points whose crossing is at x > 0, the side of increasing a if `increasing`.
    let beyond = |d: f64| {
        let d = d.clamp(-1.0, 1.0);
        (d.acos() - d * (1.0 - d * d).sqrt()) / std::f64::consts::PI
    };
    if increasing {
        beyond(c)
    } else {
        1.0 - beyond(c)
    }
}

#[test]
fn soft_shadow_matches_analytic_visible_fraction() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(parse(PENUMBRA));
    let mut options = RenderOptions::from_scene(&prepared.scene);
    options.settings.spp = 64;
    let acc = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
    let mean = acc.mean();
    let tan_half = (2.8f64 / 2.0).to_radians().tan();
    let mut in_penumbra = 0;
    let mut worst: f64 = 0.0;
    for (i, pixel) in mean.iter().enumerate() {
        let x = (2.0 * (i as f64 + 0.5) / 41.0 - 1.0) * tan_half * 41.0;
        let to_light = glam::DVec3::new(-x, 10.0, 0.0);
        let unshadowed = to_light.y / to_light.length();
        let measured = pixel[0] as f64 / unshadowed;
        let expected = analytic_visible_fraction(x);
        // 6400 shadow rays per pixel: the binomial bound sqrt(f(1-f)/6400) is at most
        // 0.00625 (stratification only lowers it); 0.01 is 1.6 times that.
        worst = worst.max((measured - expected).abs());
        assert!(
            (measured - expected).abs() < 0.01,
            "x = {x:.3}: visible {measured:.4}, analytic {expected:.4}"
        );
        in_penumbra += (expected > 0.05 && expected < 0.95) as usize;
    }
    eprintln!(
        "penumbra: {in_penumbra} of 41 points inside, largest |visible − analytic| {worst:.4}"
    );
    assert!(
        in_penumbra >= 10,
        "only {in_penumbra} points in the penumbra"
    );
}

/// Share of the directions in the cone that the light sphere (centre (0, 10), radius 2)
/// subtends from ground point (x, 0, 0), uniform in solid angle, that pass y = 2 at x > 0
/// (beside the occluder): a 300 × 300 midpoint rule over (cos θ, φ).
fn visible_cone_fraction(x: f64) -> f64 {
    let p = glam::DVec3::new(x, 0.0, 0.0);
    let to_light = glam::DVec3::new(0.0, 10.0, 0.0) - p;
    let d = to_light.length();
    let axis = to_light / d;
    let b1 = glam::DVec3::new(axis.y, -axis.x, 0.0);
    let b2 = glam::DVec3::Z;
    let cos_max = (1.0 - (2.0 / d).powi(2)).sqrt();
    let n = 300;
    let mut seen = 0;
    for i in 0..n {
        let cos_t = 1.0 - (i as f64 + 0.5) / n as f64 * (1.0 - cos_max);
        let sin_t = (1.0 - cos_t * cos_t).sqrt();
        for j in 0..n {
            let phi = std::f64::consts::TAU * (j as f64 + 0.5) / n as f64;
            let dir = cos_t * axis + sin_t * (phi.cos() * b1 + phi.sin() * b2);
            seen += (p.x + dir.x * 2.0 / dir.y > 0.0) as usize;
        }
    }
    seen as f64 / (n * n) as f64
}

#[test]
fn solid_angle_soft_shadow_matches_the_visible_cone() {
    let Some(gpu) = gpu() else { return };
    let text = PENUMBRA.replace(
        "rays = 100\n",
        "rays = 100\n    sampling = \"solid_angle\"\n",
    );
    assert_ne!(text, PENUMBRA);
    let prepared = Prepared::new(parse(&text));
    assert!(
        prepared
            .gpu
            .features
            .contains(prism::gpu::Feature::SolidAngleLights)
    );
    for sampler in [SamplerKind::Center, SamplerKind::Sobol] {
        let mut options = RenderOptions::from_scene(&prepared.scene);
        options.settings.spp = 64;
        options.settings.sampler = sampler;
        let acc = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
        // Every sample taken, in dispatches of up to 48 samples × 100 shadow rays a pixel.
        assert_eq!(
            acc.rays.camera,
            41 * 64,
            "{sampler:?}: samples went missing"
        );
        let mean = acc.mean();
        let tan_half = (2.8f64 / 2.0).to_radians().tan();
        let (mut worst, mut differs_from_disk) = (0.0f64, 0.0f64);
        for (i, pixel) in mean.iter().enumerate() {
            let x = (2.0 * (i as f64 + 0.5) / 41.0 - 1.0) * tan_half * 41.0;
            let to_light = glam::DVec3::new(-x, 10.0, 0.0);
            let measured = pixel[0] as f64 / (to_light.y / to_light.length());
            // The sobol sampler spreads a pixel's samples over its footprint on the ground
            // (0.049 wide): average the cone over it.
            let expected = match sampler {
                SamplerKind::Center => visible_cone_fraction(x),
                _ => {
                    let width = 2.0 * tan_half;
                    (0..8)
                        .map(|k| visible_cone_fraction(x + ((k as f64 + 0.5) / 8.0 - 0.5) * width))
                        .sum::<f64>()
                        / 8.0
                }
            };
            worst = worst.max((measured - expected).abs());
            differs_from_disk =
                differs_from_disk.max((expected - analytic_visible_fraction(x)).abs());
            // 6400 shadow rays per pixel, as in the disk test: 0.01 is 1.6 binomial sigmas
            // at worst, and stratification only lowers the spread.
            assert!(
                (measured - expected).abs() < 0.01,
                "{sampler:?}, x = {x:.3}: visible {measured:.4}, cone {expected:.4}"
            );
        }
        eprintln!(
            "solid angle, {sampler:?}: largest |visible − cone| {worst:.4}; the cone and the disk differ by up to {differs_from_disk:.4}"
        );
    }
}

#[test]
fn sphere_light_of_radius_zero_is_the_point_light() {
    let Some(gpu) = gpu() else { return };
    let sphere = PENUMBRA.replace("radius = 2\n", "radius = 0\n");
    let point = PENUMBRA.replace(
        "type = \"sphere\"\n    position = [0, 10, 0]\n    radius = 2\n    rays = 100",
        "type = \"point\"\n    position = [0, 10, 0]",
    );
    assert_ne!(point, PENUMBRA);
    let render = |text: &str| {
        let prepared = Prepared::new(parse(text));
        prepared
            .render(
                gpu,
                &RenderOptions::from_scene(&prepared.scene),
                &mut |_, _| {},
            )
            .unwrap()
    };
    let (a, b) = (render(&sphere), render(&point));
    assert_eq!(a.sum, b.sum);
    assert_eq!(a.rays, b.rays);
}

fn spot_scene(light: &str) -> String {
    format!(
        r#"
        [camera]
        position = [0, 4, 0]
        look_at = [0, 0, 0]
        up = [0, 0, -1]
        fov_deg = 80
        width = 31
        height = 31
        [render]
        sampler = "center"
        spp = 1
        [materials.grey]
        diffuse = [0.5, 0.5, 0.5]
        [[objects]]
        type = "plane"
        material = "grey"
        [[lights]]
        type = "spot"
        position = [0, 4, 0]
        direction = [0, -1, 0]
        intensity = 2
        {light}
    "#
    )
}

/// cos of the angle from the vertical of the ground point under pixel (x, y).
fn pixel_cos(x: usize, y: usize) -> f64 {
    let tan_half = 40f64.to_radians().tan();
    let sx = (2.0 * (x as f64 + 0.5) / 31.0 - 1.0) * tan_half;
    let sy = (1.0 - 2.0 * (y as f64 + 0.5) / 31.0) * tan_half;
    1.0 / (1.0 + sx * sx + sy * sy).sqrt()
}

fn render_spot(light: &str) -> Option<Vec<[f32; 3]>> {
    let gpu = gpu()?;
    let prepared = Prepared::new(parse(&spot_scene(light)));
    Some(
        prepared
            .render(
                gpu,
                &RenderOptions::from_scene(&prepared.scene),
                &mut |_, _| {},
            )
            .unwrap()
            .mean(),
    )
}

#[test]
fn spotlight_falloff_is_cos_to_the_power_m() {
    let Some(img) = render_spot("exponent = 8") else {
        return;
    };
    let mut worst: f64 = 0.0;
    for y in 0..31 {
        for x in 0..31 {
            let c = pixel_cos(x, y);
            // Lambert (cos) times the spot term (L·S)^8, for a light at the camera.
            let expected = 0.5 * 2.0 * c * c.powi(8);
            worst = worst.max((img[y * 31 + x][0] as f64 - expected).abs() / expected);
        }
    }
    assert!(worst < 1e-4, "relative error {worst}");
}

#[test]
fn hard_cone_is_one_inside_and_zero_outside() {
    let Some(img) = render_spot("cone_deg = 15") else {
        return;
    };
    let (mut inside, mut outside) = (0, 0);
    for y in 0..31 {
        for x in 0..31 {
            let angle = pixel_cos(x, y).acos().to_degrees();
            let v = img[y * 31 + x][0] as f64;
            if angle < 14.5 {
                let expected = 0.5 * 2.0 * pixel_cos(x, y);
                assert!(
                    (v - expected).abs() / expected < 1e-4,
                    "inside at {angle}°: {v} vs {expected}"
                );
                inside += 1;
            } else if angle > 15.5 {
                assert_eq!(v, 0.0, "outside at {angle}°");
                outside += 1;
            }
        }
    }
    assert!(
        inside > 20 && outside > 100,
        "{inside} inside, {outside} outside"
    );
}

#[test]
fn light_selection_by_contribution_is_unbiased_and_tests_one_light() {
    let Some(gpu) = gpu() else { return };
    let mut scene = load_scene("scenes/many_lights.toml");
    let render = |scene: &prism::scene::Scene, spp: u32, seed: u32| {
        let prepared = Prepared::new(scene.clone());
        let options = RenderOptions::new(RenderSettings {
            width: 48,
            height: 36,
            spp,
            seed,
            ..prepared.scene.render.clone()
        });
        prepared.render(gpu, &options, &mut |_, _| {}).unwrap()
    };
    let all = render(&scene, 256, 1);
    scene.render.light_selection = prism::scene::LightSelection::Contribution;
    assert!(
        prism::gpu::flatten::scene_features(&scene).contains(prism::gpu::Feature::LightSelection)
    );
    let chosen = render(&scene, 1024, 2);
    // Independent unbiased estimates of one image differ by their errors in quadrature.
    let expected = (all.estimated_rmse.powi(2) + chosen.estimated_rmse.powi(2)).sqrt();
    let difference = prism::metrics::rmse(&all.mean(), &chosen.mean());
    eprintln!(
        "all lights {:.5}, one by contribution {:.5}: difference {difference:.5}, expected {expected:.5}; shadow rays per camera ray {:.2} and {:.2}",
        all.estimated_rmse,
        chosen.estimated_rmse,
        all.rays.shadow as f64 / all.rays.camera as f64,
        chosen.rays.shadow as f64 / chosen.rays.camera as f64
    );
    assert!(
        (0.7..1.4).contains(&(difference / expected)),
        "difference {difference:.5} against the errors' {expected:.5}"
    );
    // One shadow ray (point lights) per shaded point, against up to thirteen.
    assert!(chosen.rays.shadow <= chosen.rays.camera);
    assert!(all.rays.shadow > 5 * all.rays.camera);
}

/// After an adaptive round the estimate visits only the tiles within reach of the pixels
/// that went on (shaders/estimate.wgsl); its figures and its list of pixels must be those of
/// an estimate over every tile, round after round, on a region that starts off the tile grid
/// and ends in part-tiles.
#[test]
fn adaptive_estimates_over_listed_tiles_equal_those_over_every_tile() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(parse(EDGES));
    let cap = 256;
    let mut options = RenderOptions::new(RenderSettings {
        width: 160,
        height: 120,
        spp: cap,
        seed: 5,
        sampler: SamplerKind::Adaptive,
        adaptive_threshold: 0.004,
        adaptive_min_spp: 8,
        ..prepared.scene.render.clone()
    });
    let region = [13, 7, 141, 101];
    options.region = Some(region);
    let tiles = 141u32.div_ceil(8) * 101u32.div_ceil(8);
    let session =
        prism::render::Session::new(gpu, &prepared.scene, &prepared.gpu, &options, true).unwrap();
    session.add_samples(region, 0, 8, &mut |_| {}).unwrap();
    assert_eq!(
        session.tiles_listed(),
        None,
        "after uniform samples every tile is visited"
    );
    let counts = |session: &prism::render::Session| -> Vec<u32> {
        let sums = session.read().unwrap().sum;
        sums.iter().map(|p| p[3] as u32).collect()
    };
    let (mut n, mut fewest, mut rounds) = (8, tiles, 0);
    loop {
        let listed = session.tiles_listed();
        let (estimate, active) = session.estimate().unwrap();
        let (estimate_all, active_all) = session.estimate_every_tile().unwrap();
        eprintln!(
            "{n} spp: {listed:?} of {tiles} tiles, {active} pixels go on, RMSE {estimate:.6}"
        );
        assert_eq!(
            (estimate.to_bits(), active),
            (estimate_all.to_bits(), active_all),
            "at {n} spp the estimate over {listed:?} listed tiles differs from every tile's"
        );
        if let Some(listed) = listed {
            fewest = fewest.min(listed);
        }
        if active == 0 || n >= cap {
            break;
        }
        let before = counts(&session);
        let step = prism::render::progressive::adaptive_step(n).min(cap - n);
        session.add_adaptive_round(active, step).unwrap();
        n += step;
        rounds += 1;
        // The shader steps each pixel by its own count by the host's rule, never past
        // the cap, and exactly `active` pixels took samples.
        let after = counts(&session);
        let mut went_on = 0;
        for (&b, &a) in before.iter().zip(&after) {
            if a != b {
                let own = prism::render::progressive::adaptive_step(b).min(cap - b);
                assert_eq!(a, b + own, "round {rounds}: a pixel at {b} spp");
                went_on += 1;
            }
        }
        assert_eq!(went_on, active, "round {rounds}");
    }
    // The lists were used: measured 131 of the 234 tiles in the last rounds.
    assert!(rounds >= 8, "{rounds} rounds");
    assert!(
        fewest < tiles * 2 / 3,
        "fewest tiles listed {fewest} of {tiles}"
    );
}

/// The adaptive decision (shaders/estimate.wgsl): a pixel with n samples and variance of
/// its mean v goes on while v > threshold² · n / adaptive_min_spp, so its next sample
/// would lower v (by about v/n) more than threshold² / adaptive_min_spp. Films made by hand
/// (every pixel alike, its replicates' estimate equal to its s²/n, so the decision error
/// is v exactly) are resumed and estimated once: all pixels go on or none do.
#[test]
fn adaptive_pixels_go_on_while_their_next_sample_gains_more_than_the_bar() {
    let Some(gpu) = gpu() else { return };
    let prepared = Prepared::new(parse(EDGES));
    let (side, threshold, min_spp) = (16u32, 0.01f32, 8u32);
    let goes_on = |n: u32, v: f64| -> bool {
        let options = RenderOptions::new(RenderSettings {
            width: side,
            height: side,
            spp: 256,
            sampler: SamplerKind::Adaptive,
            adaptive_threshold: threshold,
            adaptive_min_spp: min_spp,
            ..prepared.scene.render.clone()
        });
        // n samples of mean 0.5 per channel, half of them in each replicate: replicate
        // means 0.5 ± √v give (A − B)²/4 = v, and the sum of squares gives s²/n = v.
        let (nf, mean, half) = (n as f64, 0.5, n as f64 / 2.0);
        let squares = (nf - 1.0) * v * nf + nf * mean * mean;
        let pixel = |x: f64| [x as f32, x as f32, x as f32, n as f32];
        let pixels = (side * side) as usize;
        let checkpoint = prism::render::checkpoint::Checkpoint {
            identity: options.identity(&prepared.scene),
            width: side,
            height: side,
            sample_begin: 0,
            samples_done: n,
            region: [0, 0, side, side],
            spp: 256,
            seconds: 0.0,
            rays: Default::default(),
            sum: vec![pixel(nf * mean); pixels],
            sum_sq: vec![pixel(squares); pixels],
            sum_odd: vec![
                {
                    let mut odd = pixel(half * (mean - v.sqrt()));
                    odd[3] = half as f32;
                    odd
                };
                pixels
            ],
            sequence: true,
        };
        let options = RenderOptions {
            resume: Some(std::sync::Arc::new(checkpoint)),
            ..options
        };
        let session =
            prism::render::Session::new(gpu, &prepared.scene, &prepared.gpu, &options, true)
                .unwrap();
        let (estimate, active) = session.estimate().unwrap();
        assert!(
            (estimate / v.sqrt() - 1.0).abs() < 1e-3,
            "n {n}, v {v:e}: the film's estimated RMSE {estimate} is not √v"
        );
        assert!(
            active == 0 || active == side * side,
            "n {n}, v {v:e}: {active} pixels go on"
        );
        active > 0
    };
    let bar = |n: u32| (threshold as f64).powi(2) * n as f64 / min_spp as f64;
    for n in [8, 32, 128] {
        assert!(
            goes_on(n, 1.25 * bar(n)),
            "{n} spp, v 1.25× the bar stopped"
        );
        assert!(!goes_on(n, 0.8 * bar(n)), "{n} spp, v 0.8× the bar went on");
    }
    // Below the minimum every pixel goes on, however low its error.
    assert!(goes_on(4, 1e-8));
}
