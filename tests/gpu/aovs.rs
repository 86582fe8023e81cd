//! Output layers (AOVs): each first-hit layer against the trace API along the same camera
//! rays and against the scene's own numbers, the means over samples, and the beauty left
//! exactly as it is without them.

use crate::{gpu, pixel_centre_ray};
use prism::Prepared;
use prism::gpu::layout::{GpuRay, NONE};
use prism::output::{Layer, Samples};
use prism::render::aov::{self, Aov};
use prism::render::{Accumulation, RenderOptions};
use prism::scene::{RenderSettings, SamplerKind};

/// A plane, a sphere and a box with three diffuse colours; ids 0, 1, 2 in file order. The
/// sky above the horizon shows the background.
const SCENE: &str = r#"
    [camera]
    position = [0.0, 1.5, 6.0]
    look_at = [0.0, 0.6, 0.0]
    fov_deg = 40
    [render]
    background = [0.3, 0.4, 0.5]
    [materials.floor]
    diffuse = [0.2, 0.5, 0.7]
    [materials.red]
    diffuse = [0.8, 0.15, 0.1]
    [materials.green]
    diffuse = [0.1, 0.6, 0.3]
    [[objects]]
    type = "plane"
    material = "floor"
    [[objects]]
    type = "sphere"
    center = [-0.8, 0.7, 0.0]
    radius = 0.7
    material = "red"
    [[objects]]
    type = "box"
    translate = [0.9, 0.5, 0.3]
    scale = 0.5
    rotate = [0, 30, 0]
    material = "green"
    [[lights]]
    type = "point"
    position = [3.0, 5.0, 4.0]
"#;

/// The diffuse colour of each id, as written above.
const DIFFUSE: [[f32; 3]; 3] = [[0.2, 0.5, 0.7], [0.8, 0.15, 0.1], [0.1, 0.6, 0.3]];

const FIRST_HIT: [Aov; 5] = [
    Aov::Albedo,
    Aov::Normal,
    Aov::Depth,
    Aov::Position,
    Aov::Primitive,
];

fn parse(text: &str) -> prism::scene::Scene {
    let dir = std::env::temp_dir();
    prism::scene::parse_str(text, &dir.join("aovs.toml"), &dir).unwrap()
}

fn render(prepared: &Prepared, settings: RenderSettings, aovs: &[Aov]) -> Option<Accumulation> {
    let mut options = RenderOptions::new(settings);
    options.aovs = aovs.to_vec();
    Some(
        prepared
            .render(gpu()?, &options, &mut |_, _| {})
            .expect("render"),
    )
}

fn settings(prepared: &Prepared, size: u32, spp: u32, sampler: SamplerKind) -> RenderSettings {
    RenderSettings {
        width: size,
        height: size,
        spp,
        sampler,
        ..prepared.scene.render.clone()
    }
}

/// Layer `aov`'s channels, planar.
fn planes(acc: &Accumulation, prepared: &Prepared, aov: Aov) -> Layer {
    aov::layer(acc, aov, prepared.scene.render_origin).expect("the layer was rendered")
}

fn floats(layer: &Layer) -> Vec<&[f32]> {
    layer
        .channels
        .iter()
        .map(|c| match &c.samples {
            Samples::F32(v) => v.as_slice(),
            Samples::U32(_) => panic!("{} is not a float channel", c.name),
        })
        .collect()
}

fn ids(layer: &Layer) -> &[u32] {
    match &layer.channels[0].samples {
        Samples::U32(v) => v,
        Samples::F32(_) => panic!("primitive ids are UINT"),
    }
}

#[test]
fn first_hit_layers_match_the_trace_api_along_camera_rays() {
    let prepared = Prepared::new(parse(SCENE));
    let size = 48;
    // One sample through each pixel centre: each layer is exactly one ray's first hit.
    let Some(acc) = render(
        &prepared,
        settings(&prepared, size, 1, SamplerKind::Center),
        &FIRST_HIT,
    ) else {
        return;
    };
    let rays: Vec<(glam::DVec3, glam::DVec3)> = (0..size * size)
        .map(|i| pixel_centre_ray(&prepared.scene, size, i % size, i / size))
        .collect();
    let gpu_rays: Vec<GpuRay> = rays
        .iter()
        .map(|(o, d)| GpuRay {
            origin: o.as_vec3().to_array(),
            t_min: 0.0,
            direction: d.as_vec3().to_array(),
            t_max: f32::MAX,
        })
        .collect();
    let hits = prepared.trace(gpu().unwrap(), &gpu_rays, false).unwrap();
    let albedo = planes(&acc, &prepared, Aov::Albedo);
    let normal = planes(&acc, &prepared, Aov::Normal);
    let depth = planes(&acc, &prepared, Aov::Depth);
    let position = planes(&acc, &prepared, Aov::Position);
    let primitive = planes(&acc, &prepared, Aov::Primitive);
    let (albedo, normal, position) = (floats(&albedo), floats(&normal), floats(&position));
    let (depth, primitive) = (floats(&depth)[0], ids(&primitive));
    let mut differing = Vec::new();
    let mut seen = [0usize; 4];
    for (i, (h, (o, d))) in hits.iter().zip(&rays).enumerate() {
        let at = format!("pixel {}, {}", i as u32 % size, i as u32 / size);
        if primitive[i] != h.prim {
            // The render's ray and the test's f64 one differ by f32 rounding: only a ray
            // that grazes an edge can part them.
            differing.push(format!("{at}: layer {} vs trace {}", primitive[i], h.prim));
            continue;
        }
        let channel = |c: &[&[f32]]| [c[0][i], c[1][i], c[2][i]];
        if h.prim == NONE {
            seen[3] += 1;
            assert_eq!(depth[i], f32::INFINITY, "{at}: a miss is infinitely far");
            assert_eq!(channel(&albedo), [0.0; 3], "{at}");
            assert_eq!(channel(&normal), [0.0; 3], "{at}");
            continue;
        }
        seen[h.prim as usize] += 1;
        let t = h.t as f64;
        assert!(
            (depth[i] as f64 - t).abs() <= 1e-5 * t,
            "{at}: depth {} vs trace t {t}",
            depth[i]
        );
        let p = o + d * t;
        let q = channel(&position).map(|x| x as f64);
        let off = (glam::DVec3::from_array(q) - p).length();
        assert!(off <= 1e-5 * t.max(1.0), "{at}: position {q:?} vs {p}");
        assert_eq!(channel(&albedo), DIFFUSE[h.prim as usize], "{at}: albedo");
        // Flat shapes: the shading normal is the geometric one, on the camera's side.
        let n = glam::Vec3::from_array(channel(&normal));
        let ng = glam::Vec3::from_array(h.normal);
        let facing = if ng.dot(d.as_vec3()) > 0.0 { -ng } else { ng };
        assert!(
            (n.length() - 1.0).abs() < 1e-5,
            "{at}: |normal| {}",
            n.length()
        );
        assert!(n.dot(facing) > 1.0 - 1e-5, "{at}: normal {n} vs {facing}");
    }
    assert!(differing.len() <= 2, "{differing:#?}");
    assert!(
        seen.iter().all(|&n| n >= 20),
        "every kind of pixel is checked: {seen:?} (plane, sphere, box, sky)"
    );
}

#[test]
fn layers_are_means_over_the_samples_that_hit() {
    let prepared = Prepared::new(parse(SCENE));
    let size = 32;
    let Some(acc) = render(
        &prepared,
        settings(&prepared, size, 16, SamplerKind::Sobol),
        &[
            Aov::Albedo,
            Aov::Normal,
            Aov::Depth,
            Aov::Primitive,
            Aov::Spp,
        ],
    ) else {
        return;
    };
    let albedo = planes(&acc, &prepared, Aov::Albedo);
    let normal = planes(&acc, &prepared, Aov::Normal);
    let depth = planes(&acc, &prepared, Aov::Depth);
    let primitive = planes(&acc, &prepared, Aov::Primitive);
    let spp = planes(&acc, &prepared, Aov::Spp);
    let (albedo, normal) = (floats(&albedo), floats(&normal));
    let (depth, primitive, spp) = (floats(&depth)[0], ids(&primitive), floats(&spp)[0]);
    assert!(
        spp.iter().all(|&n| n == 16.0),
        "every pixel took 16 samples"
    );
    // The bottom row sees only the floor: every sample hit it.
    let y = size - 1;
    for x in 0..size {
        let i = (y * size + x) as usize;
        assert_eq!(primitive[i], 0, "pixel {x}, {y}");
        assert_eq!([normal[0][i], normal[1][i], normal[2][i]], [0.0, 1.0, 0.0]);
        for (c, want) in DIFFUSE[0].iter().enumerate() {
            assert!((albedo[c][i] - want).abs() <= 1e-6, "pixel {x}, {y}: {c}");
        }
    }
    // The top row sees only the sky.
    for x in 0..size as usize {
        assert_eq!(
            (primitive[x], depth[x]),
            (NONE, f32::INFINITY),
            "pixel {x}, 0"
        );
    }
    // The id is the first hitting sample's: where sample 0 (the whole of a one-sample
    // render, the sobol points not depending on spp) hit, the same primitive.
    let first = render(
        &prepared,
        settings(&prepared, size, 1, SamplerKind::Sobol),
        &[Aov::Primitive],
    )
    .unwrap();
    let first = planes(&first, &prepared, Aov::Primitive);
    let first = ids(&first);
    let hit_first: Vec<usize> = (0..first.len()).filter(|&i| first[i] != NONE).collect();
    assert!(hit_first.len() > first.len() / 2);
    for i in hit_first {
        assert_eq!(primitive[i], first[i], "pixel {i}");
    }
}

#[test]
fn depth_at_an_outline_is_the_mean_over_the_hits_alone() {
    // A sphere against the sky: where a pixel's samples hit it and miss it, its depth is
    // the sphere's (between its nearest and farthest visible points), neither pulled
    // towards 0 nor made infinite by the misses.
    let prepared = Prepared::new(parse(
        r#"
        [camera]
        position = [0.0, 0.0, 5.0]
        look_at = [0.0, 0.0, 0.0]
        fov_deg = 30
        [[objects]]
        type = "sphere"
        center = [0, 0, 0]
        radius = 1
        "#,
    ));
    let size = 32;
    let Some(acc) = render(
        &prepared,
        settings(&prepared, size, 16, SamplerKind::Sobol),
        &[Aov::Depth],
    ) else {
        return;
    };
    let layer = planes(&acc, &prepared, Aov::Depth);
    let depth = floats(&layer)[0];
    let (near, far) = (4.0, (25.0f64 - 1.0).sqrt());
    let sky = |x: i64, y: i64| {
        (0..size as i64).contains(&x)
            && (0..size as i64).contains(&y)
            && depth[(y * size as i64 + x) as usize] == f32::INFINITY
    };
    let mut outline = 0;
    for y in 0..size as i64 {
        for x in 0..size as i64 {
            let d = depth[(y * size as i64 + x) as usize] as f64;
            if d.is_infinite() {
                continue;
            }
            assert!(
                d >= near - 1e-4 && d <= far + 1e-4,
                "pixel {x}, {y}: depth {d}"
            );
            if (-1..=1).any(|dy| (-1..=1).any(|dx| sky(x + dx, y + dy))) {
                outline += 1;
            }
        }
    }
    assert!(outline >= 20, "{outline} outline pixels");
}

#[test]
fn normals_face_the_camera_seen_from_inside_a_sphere() {
    let prepared = Prepared::new(parse(
        r#"
        [camera]
        position = [0.5, 0.2, 0.0]
        look_at = [0.0, 0.0, -1.0]
        [[objects]]
        type = "sphere"
        center = [0, 0, 0]
        radius = 10
        "#,
    ));
    let size = 16;
    let Some(acc) = render(
        &prepared,
        settings(&prepared, size, 1, SamplerKind::Center),
        &[Aov::Normal],
    ) else {
        return;
    };
    let layer = planes(&acc, &prepared, Aov::Normal);
    let n = floats(&layer);
    for (i, ((nx, ny), nz)) in n[0].iter().zip(n[1]).zip(n[2]).enumerate() {
        let (x, y) = (i as u32 % size, i as u32 / size);
        let (_, d) = pixel_centre_ray(&prepared.scene, size, x, y);
        let normal = glam::DVec3::new(*nx as f64, *ny as f64, *nz as f64);
        // The sphere's outward normal points away from the camera; the layer's towards it.
        assert!(
            normal.dot(d) < -0.9,
            "pixel {x}, {y}: normal {normal} along {d}"
        );
    }
}

#[test]
fn asking_for_layers_leaves_the_beauty_unchanged() {
    let prepared = Prepared::new(crate::common::load_scene("scenes/showcase.toml"));
    let settings = RenderSettings {
        width: 40,
        height: 30,
        spp: 4,
        ..prepared.scene.render.clone()
    };
    let Some(plain) = render(&prepared, settings.clone(), &[]) else {
        return;
    };
    let all = render(&prepared, settings, &Aov::ALL).unwrap();
    assert!(plain.sum == all.sum && plain.sum_sq == all.sum_sq && plain.sum_odd == all.sum_odd);
    assert!(all.layers.albedo.is_some() && plain.layers.albedo.is_none());
}

#[test]
fn the_variance_layer_is_the_error_estimates_per_pixel_term() {
    let prepared = Prepared::new(parse(SCENE));
    for sampler in [SamplerKind::Sobol, SamplerKind::Random] {
        let Some(acc) = render(
            &prepared,
            settings(&prepared, 24, 8, sampler),
            &[Aov::Variance],
        ) else {
            return;
        };
        let layer = planes(&acc, &prepared, Aov::Variance);
        let v = floats(&layer)[0];
        assert!(
            v.iter().all(|x| x.is_finite() && *x >= 0.0),
            "8 samples tell"
        );
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
        let rmse = acc.estimated_rmse;
        assert!(
            (mean.sqrt() - rmse).abs() <= 1e-5 * rmse,
            "{sampler:?}: sqrt(mean variance) {} vs estimated RMSE {rmse}",
            mean.sqrt()
        );
    }
}
