//! Emitting surfaces sampled by shadow rays in the path integrator: the light a small
//! emitting sphere and an emitting square (two mesh triangles) cast on a diffuse floor
//! against an f64 quadrature of their irradiance, under every `render.path_sampling`
//! mode; and MIS agreeing pixel by pixel with shadow-ray-only and material-only sampling
//! on a scene with a small and a large emitter and glossy and diffuse surfaces.

use crate::common::{repo_path, scratch_dir};
use crate::{gpu, mean_and_error, pixel_channels_past_z3};
use glam::DVec3;
use prism::Prepared;
use prism::render::{Accumulation, RenderOptions};
use std::f64::consts::PI;

/// A square panel of two triangles at height `y`, x in [x0, x1], z in [z0, z1], as an OBJ
/// in the test's scratch folder.
fn panel(name: &str, y: f64, [x0, x1, z0, z1]: [f64; 4]) -> std::path::PathBuf {
    let path = scratch_dir("emitters", name).join("panel.obj");
    std::fs::write(
        &path,
        format!(
            "v {x0} {y} {z0}\nv {x1} {y} {z0}\nv {x1} {y} {z1}\nv {x0} {y} {z1}\nf 1 2 3\nf 1 3 4\n"
        ),
    )
    .unwrap();
    path
}

fn render(text: &str) -> Accumulation {
    let gpu = gpu().expect("checked by the caller");
    let dir = repo_path("scenes");
    let scene = prism::scene::parse_str(text, &dir.join("emitters-test.toml"), &dir)
        .unwrap_or_else(|e| panic!("{e}"));
    let prepared = Prepared::new(scene);
    let options = RenderOptions::from_scene(&prepared.scene);
    prepared.render(gpu, &options, &mut |_, _| {}).unwrap()
}

#[test]
fn a_floor_under_a_sphere_and_a_panel_reflects_their_irradiance_in_every_mode() {
    if gpu().is_none() {
        return;
    }
    // The floor point at the origin, seen through a 0.2° camera (its footprint changes the
    // irradiance by ~1e-4). Above it a sphere of radius 0.2 at height 1 and radiance L_s:
    // irradiance π L_s (r/h)², the sphere wholly above the horizon. Beside that, a square
    // panel at height 1.5, x ∈ [0.5, 1.5], z ∈ [-0.5, 0.5], radiance L_p: irradiance
    // L_p ∫ h²/d⁴ dA by the midpoint rule. The two do not overlap as seen from the point.
    let (ls, lp, albedo) = (30.0, 2.0, 0.5);
    let (r, h) = (0.2, 1.0);
    let (ph, rect) = (1.5, [0.5, 1.5, -0.5, 0.5]);
    let file = panel("irradiance", ph, rect);
    let panel_irradiance = parallelogram_irradiance(
        DVec3::new(rect[0], ph, rect[2]),
        DVec3::new(rect[1] - rect[0], 0.0, 0.0),
        DVec3::new(0.0, 0.0, rect[3] - rect[2]),
        2000,
    );
    let irradiance = PI * ls * (r / h) * (r / h) + lp * panel_irradiance;
    let want = albedo / PI * irradiance;
    let objects = format!(
        r#"
        [materials.bulb]
        diffuse = [0, 0, 0]
        emission = [{ls}, {ls}, {ls}]
        [materials.panel]
        diffuse = [0, 0, 0]
        emission = [{lp}, {lp}, {lp}]
        [[objects]]
        type = "sphere"
        center = [0, {h}, 0]
        radius = {r}
        material = "bulb"
        [[objects]]
        type = "mesh"
        file = "{}"
        material = "panel"
        "#,
        file.display()
    );
    for mode in ["mis", "light", "bsdf"] {
        let (mean, error) = floor_point(&objects, mode, albedo);
        let z = (mean - want) / error;
        eprintln!("{mode}: {mean} against {want}, z = {z:.2}, standard error {error:.2e}");
        assert!(
            error < 0.01 * want,
            "{mode}: standard error {error} of {want}"
        );
        assert!(z.abs() < 4.0, "{mode}: {mean} against {want} (z = {z:.2})");
    }
}

/// The irradiance at the origin (normal +y) from a parallelogram of radiance 1 with this
/// corner and edges, L ∫ cos θ cos θ' / d² dA by the midpoint rule on an n × n grid.
fn parallelogram_irradiance(corner: DVec3, edge_u: DVec3, edge_v: DVec3, n: usize) -> f64 {
    let normal = edge_u.cross(edge_v).normalize();
    let cell = edge_u.cross(edge_v).length() / (n * n) as f64;
    let mut sum = 0.0;
    for i in 0..n {
        for k in 0..n {
            let p = corner
                + edge_u * ((i as f64 + 0.5) / n as f64)
                + edge_v * ((k as f64 + 0.5) / n as f64);
            let d2 = p.length_squared();
            sum += p.y * normal.dot(p).abs() / (d2 * d2) * cell;
        }
    }
    sum
}

/// The mean of a render of the floor point at the origin (albedo `albedo`, one bounce)
/// lit by `objects`, with its standard error.
fn floor_point(objects: &str, mode: &str, albedo: f64) -> (f64, f64) {
    let acc = render(&format!(
        r#"
        [camera]
        position = [-3, 0.8, 0.3]
        look_at = [0, 0, 0]
        fov_deg = 0.2
        width = 8
        height = 8
        [render]
        integrator = "path"
        path_sampling = "{mode}"
        max_depth = 1
        spp = 8192
        [materials.floor]
        diffuse = [{albedo}, {albedo}, {albedo}]
        [[objects]]
        type = "plane"
        material = "floor"
        {objects}
        "#
    ));
    let pixels = acc.sum.len();
    let (mut mean, mut var) = (0.0, 0.0);
    for i in 0..pixels {
        let (m, e) = mean_and_error(&acc, i, 1);
        mean += m / pixels as f64;
        var += e * e / (pixels * pixels) as f64;
    }
    (mean, var.sqrt())
}

#[test]
fn a_floor_under_quads_reflects_their_irradiance_by_solid_angle_and_by_area() {
    if gpu().is_none() {
        return;
    }
    // A tilted quad of 1 × 0.8 about 1.5 away, 0.2 sr as the floor point sees it: drawn
    // as a spherical rectangle. A quad of 0.08 × 0.06 2.7 away, 6e-4 sr: below
    // MIN_SPHERICAL_RECTANGLE, drawn by area. Each against the quadrature of its
    // irradiance; material-only sampling finds the small one too rarely to be measured
    // to 1 %, so it is checked where shadow rays are cast.
    let albedo = 0.5;
    let turn = 25f64.to_radians();
    let big_u = DVec3::new(turn.cos(), turn.sin(), 0.0);
    let big_v = DVec3::new(0.0, 0.0, 0.8);
    let big_corner = DVec3::new(-1.0, 1.2, 0.2) - 0.5 * (big_u + big_v);
    let small_u = DVec3::new(0.08, 0.0, 0.0);
    let small_v = DVec3::new(0.0, 0.0, 0.06);
    let small_corner = DVec3::new(0.8, 2.5, -0.6) - 0.5 * (small_u + small_v);
    let (l_big, l_small) = (2.0, 400.0);
    let cases = [
        (
            "large",
            format!(
                "[materials.light]\ndiffuse = [0, 0, 0]\nemission = [{l_big}, {l_big}, {l_big}]\n\
                 [[objects]]\ntype = \"quad\"\ntranslate = [-1, 1.2, 0.2]\nrotate = [0, 0, 25]\n\
                 scale = [0.5, 1, 0.4]\nmaterial = \"light\""
            ),
            l_big * parallelogram_irradiance(big_corner, big_u, big_v, 2000),
            &["mis", "light", "bsdf"][..],
        ),
        (
            "small",
            format!(
                "[materials.light]\ndiffuse = [0, 0, 0]\nemission = [{l_small}, {l_small}, {l_small}]\n\
                 [[objects]]\ntype = \"quad\"\ntranslate = [0.8, 2.5, -0.6]\n\
                 scale = [0.04, 1, 0.03]\nmaterial = \"light\""
            ),
            l_small * parallelogram_irradiance(small_corner, small_u, small_v, 200),
            &["mis", "light"][..],
        ),
    ];
    for (name, objects, irradiance, modes) in cases {
        let want = albedo / PI * irradiance;
        for mode in modes {
            let (mean, error) = floor_point(&objects, mode, albedo);
            let z = (mean - want) / error;
            eprintln!(
                "{name} quad, {mode}: {mean} against {want}, z = {z:.2}, standard error {error:.2e}"
            );
            assert!(
                error < 0.01 * want,
                "{name}, {mode}: standard error {error} of {want}"
            );
            assert!(
                z.abs() < 4.0,
                "{name}, {mode}: {mean} against {want} (z = {z:.2})"
            );
        }
    }
}

#[test]
fn mis_light_only_and_material_only_sampling_of_emitters_converge_to_one_image() {
    if gpu().is_none() {
        return;
    }
    // A small bright sphere (a bulb), a large dim panel and a tilted quad lamp over a
    // floor, a glossy sphere and a diffuse one; two bounces. Each one-technique image against MIS's, per pixel
    // and channel. The camera looks down, keeping the floor near the emitters: towards
    // the horizon, a bounced ray meets them so rarely that material-only sampling sees
    // none in most pixels, and a mean of rare hits is too skewed for a Z-test.
    let file = panel("mis", 2.0, [-1.0, 1.0, -1.0, 1.0]);
    let scene = |mode: &str| {
        format!(
            r#"
            [camera]
            position = [0, 1.6, 2.0]
            look_at = [0, 0, 0]
            fov_deg = 40
            width = 20
            height = 20
            [render]
            integrator = "path"
            path_sampling = "{mode}"
            max_depth = 2
            spp = 4096
            [materials.floor]
            diffuse = [0.6, 0.6, 0.6]
            [materials.glossy]
            diffuse = [0.1, 0.05, 0.02]
            specular = [0.7, 0.7, 0.7]
            shininess = 30
            [materials.matte]
            diffuse = [0.2, 0.5, 0.7]
            [materials.bulb]
            diffuse = [0, 0, 0]
            emission = [40, 36, 30]
            [materials.panel]
            diffuse = [0, 0, 0]
            emission = [1.5, 1.6, 2.0]
            [[objects]]
            type = "plane"
            material = "floor"
            [[objects]]
            type = "sphere"
            center = [-0.6, 0.5, 0]
            radius = 0.5
            material = "glossy"
            [[objects]]
            type = "sphere"
            center = [0.5, 0.3, 0.8]
            radius = 0.3
            material = "matte"
            [[objects]]
            type = "sphere"
            center = [0.8, 1.0, 0.0]
            radius = 0.12
            material = "bulb"
            [[objects]]
            type = "mesh"
            file = "{}"
            material = "panel"
            [materials.lamp]
            diffuse = [0, 0, 0]
            emission = [6, 4, 2]
            [[objects]]
            type = "quad"
            translate = [-1.3, 0.7, -0.5]
            rotate = [0, 30, 70]
            scale = [0.3, 1, 0.4]
            material = "lamp"
            "#,
            file.display()
        )
    };
    let mis = render(&scene("mis"));
    for mode in ["light", "bsdf"] {
        let other = render(&scene(mode));
        let (past, count) = pixel_channels_past_z3(&mis, &other);
        eprintln!("{mode} against mis: {past} of {count} pixel channels past |z| = 3");
        assert!(
            (past as f64) < 0.015 * count as f64,
            "{mode} against mis: {past} of {count} pixel channels past |z| = 3"
        );
    }
}
