//! The environment image against hand-written f64 oracles: what rays that leave the scene
//! see (the lat-long convention, the turn about +y, the bilinear blend), the light it casts
//! on a diffuse plane against a quadrature of its irradiance under every
//! `render.path_sampling` mode, and multiple importance sampling agreeing pixel by pixel
//! with shadow-ray-only and material-only sampling on glossy and diffuse surfaces.

use crate::common::{repo_path, scratch_dir};
use crate::{gpu, mean_and_error, pixel_centre_ray, pixel_channels_past_z3};
use glam::DVec3;
use prism::Prepared;
use prism::render::{Accumulation, RenderOptions};
use std::f64::consts::PI;
use std::path::PathBuf;

/// A `width`×`height` image of `radiance(column, row)` written as an EXR in the test's
/// scratch folder.
fn environment_file(
    name: &str,
    width: u32,
    height: u32,
    radiance: impl Fn(u32, u32) -> [f32; 3],
) -> PathBuf {
    let path = scratch_dir("environment", name).join("sky.exr");
    let image = image::Rgb32FImage::from_fn(width, height, |i, j| image::Rgb(radiance(i, j)));
    image.save(&path).unwrap();
    path
}

/// The oracle: radiance from world direction `d` of an image of `width`×`height` texels
/// `radiance`, turned by `rotation_deg` about +y. θ from +y picks the row (row 0 up), φ
/// from −z towards +x the column, and the four nearest texel centres are blended.
struct Sky {
    width: u32,
    height: u32,
    rotation_deg: f64,
    radiance: Box<dyn Fn(u32, u32) -> [f32; 3]>,
}

impl Sky {
    fn texel(&self, i: i64, j: i64) -> DVec3 {
        let i = i.rem_euclid(self.width as i64) as u32;
        let j = j.clamp(0, self.height as i64 - 1) as u32;
        DVec3::from((self.radiance)(i, j).map(f64::from))
    }

    fn radiance(&self, d: DVec3) -> DVec3 {
        // Turning the image by +a is turning the direction by -a.
        let a = -self.rotation_deg.to_radians();
        let local = DVec3::new(
            d.x * a.cos() + d.z * a.sin(),
            d.y,
            -d.x * a.sin() + d.z * a.cos(),
        );
        let u = (local.x.atan2(-local.z) / (2.0 * PI)).rem_euclid(1.0);
        let v = local.y.clamp(-1.0, 1.0).acos() / PI;
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (i, j) = (x.floor() as i64, y.floor() as i64);
        let (fx, fy) = (x - x.floor(), y - y.floor());
        let top = self.texel(i, j).lerp(self.texel(i + 1, j), fx);
        let bottom = self.texel(i, j + 1).lerp(self.texel(i + 1, j + 1), fx);
        top.lerp(bottom, fy)
    }

    /// ∫ L(ω) (ω·y) dω over the upper hemisphere: the irradiance of an upward plane, by
    /// the midpoint rule on a grid fine against the texels.
    fn irradiance_up(&self) -> DVec3 {
        let (n_phi, n_theta) = (2048, 1024);
        let mut e = DVec3::ZERO;
        for k in 0..n_theta {
            let theta = (k as f64 + 0.5) / n_theta as f64 * PI / 2.0;
            let weight =
                theta.cos() * theta.sin() * (PI / 2.0 / n_theta as f64) * (2.0 * PI / n_phi as f64);
            for l in 0..n_phi {
                let phi = (l as f64 + 0.5) / n_phi as f64 * 2.0 * PI;
                let d = DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                e += self.radiance(d) * weight;
            }
        }
        e
    }
}

/// A sky of 64×32 texels: a gradient over a dim ground with no two texels alike, and a
/// 2×2-texel sun of radiance 200 (about 0.04 sr, 6 times the rest of the sky's light).
fn sky_texel(i: u32, j: u32) -> [f32; 3] {
    if (40..42).contains(&i) && (9..11).contains(&j) {
        return [200.0, 180.0, 150.0];
    }
    let (u, v) = (i as f32 / 64.0, j as f32 / 32.0);
    if j < 16 {
        [0.3 + 0.5 * v, 0.4 + 0.3 * u, 0.9 - 0.4 * u * v]
    } else {
        [0.1 + 0.05 * u, 0.08, 0.05 + 0.02 * v]
    }
}

fn parse(text: &str) -> prism::scene::Scene {
    let dir = repo_path("scenes");
    prism::scene::parse_str(text, &dir.join("environment-test.toml"), &dir)
        .unwrap_or_else(|e| panic!("{e}"))
}

fn render(scene: prism::scene::Scene) -> Accumulation {
    let gpu = gpu().expect("checked by the caller");
    let prepared = Prepared::new(scene);
    let options = RenderOptions::from_scene(&prepared.scene);
    prepared.render(gpu, &options, &mut |_, _| {}).unwrap()
}

#[test]
fn rays_that_leave_the_scene_see_the_image_in_its_convention() {
    if gpu().is_none() {
        return;
    }
    // Texels that differ in every channel and along both axes, so a flipped row order, a
    // column counted from +z or a turn the wrong way show.
    let texel = |i: u32, j: u32| {
        [
            0.05 + i as f32 * 0.01,
            0.1 + j as f32 * 0.03,
            1.0 + ((i * 7 + j * 3) % 5) as f32 * 0.1,
        ]
    };
    let file = environment_file("lookup", 48, 24, texel);
    let size = 24;
    for integrator in ["whitted", "path"] {
        for (rotation, look) in [
            (0.0, [1.0, 0.4, 0.5]),
            (37.0, [-0.3, -0.6, -1.0]),
            (-120.0, [0.2, 0.9, -0.1]),
        ] {
            let scene = parse(&format!(
                r#"
                [camera]
                position = [0, 0, 0]
                look_at = [{}, {}, {}]
                fov_deg = 100
                width = {size}
                height = {size}
                [render]
                integrator = "{integrator}"
                sampler = "center"
                spp = 1
                [environment]
                image = "{}"
                rotation_deg = {rotation}
                "#,
                look[0],
                look[1],
                look[2],
                file.display()
            ));
            let sky = Sky {
                width: 48,
                height: 24,
                rotation_deg: rotation,
                radiance: Box::new(texel),
            };
            let acc = render(scene.clone());
            let mut worst: f64 = 0.0;
            for y in 0..size {
                for x in 0..size {
                    let (_, d) = pixel_centre_ray(&scene, size, x, y);
                    let want = sky.radiance(d);
                    let got = &acc.sum[(y * size + x) as usize];
                    for c in 0..3 {
                        let e = (got[c] as f64 - want[c]).abs() / want[c];
                        worst = worst.max(e);
                    }
                }
            }
            // Measured 4e-6 unturned and 8e-5 turned: lavapipe's atan2 is good to about
            // 5e-5 rad. A half-texel shift is 5e-2, a flipped axis far more.
            assert!(
                worst < 2e-4,
                "{integrator}, rotation {rotation}: worst relative error {worst:e}"
            );
        }
    }
}

/// The mean over the image of channel c, and its standard error from the pixels' sums.
fn image_mean(acc: &Accumulation, c: usize) -> (f64, f64) {
    let pixels = acc.sum.len();
    let (mut mean, mut var) = (0.0, 0.0);
    for i in 0..pixels {
        let (m, e) = mean_and_error(acc, i, c);
        mean += m;
        var += e * e;
    }
    (mean / pixels as f64, var.sqrt() / pixels as f64)
}

#[test]
fn a_diffuse_plane_under_the_image_reflects_its_irradiance_in_every_sampling_mode() {
    if gpu().is_none() {
        return;
    }
    // An infinite plane of albedo 0.5 seen from above: every pixel is 0.5·E/π, E the
    // image's irradiance of an upward surface. max_depth 1: light from the image after one
    // bounce, found by a shadow ray (light), the next ray (bsdf) or both (mis). A wrong
    // density in the image's sampling biases "light", wrong MIS weights bias "mis".
    let file = environment_file("plane", 64, 32, sky_texel);
    let sky = Sky {
        width: 64,
        height: 32,
        rotation_deg: 25.0,
        radiance: Box::new(sky_texel),
    };
    let want = sky.irradiance_up() * 0.5 / PI;
    for mode in ["mis", "light", "bsdf"] {
        let acc = render(parse(&format!(
            r#"
            [camera]
            position = [0, 3, 0]
            look_at = [0, 0, 0]
            up = [0, 0, -1]
            fov_deg = 30
            width = 32
            height = 32
            [render]
            integrator = "path"
            path_sampling = "{mode}"
            max_depth = 1
            spp = 4096
            [environment]
            image = "{}"
            rotation_deg = 25
            [materials.white]
            diffuse = [0.5, 0.5, 0.5]
            [[objects]]
            type = "plane"
            material = "white"
            "#,
            file.display()
        )));
        for c in 0..3 {
            let (mean, error) = image_mean(&acc, c);
            let z = (mean - want[c]) / error;
            // The test's power: its standard error stays below 0.5 % of the value.
            assert!(
                error < 0.005 * want[c],
                "{mode} channel {c}: standard error {error} of {}",
                want[c]
            );
            assert!(
                z.abs() < 4.0,
                "{mode} channel {c}: mean {mean} against {} (z = {z:.2})",
                want[c]
            );
        }
    }
}

#[test]
fn mis_light_only_and_material_only_sampling_converge_to_one_image() {
    if gpu().is_none() {
        return;
    }
    // A glossy sphere, a diffuse one and a floor under the sky with its small bright sun;
    // two bounces. Each mode's pixels against MIS's, per pixel and channel: a Z-score
    // from both standard errors. Agreement leaves about 0.27 % past |z| = 3 (more with the
    // material-only mode's heavy tail under the sun); a bias of a few per cent leaves far
    // more.
    let file = environment_file("mis", 64, 32, sky_texel);
    let scene = |mode: &str| {
        parse(&format!(
            r#"
            [camera]
            position = [0, 1.2, 4]
            look_at = [0, 0.6, 0]
            fov_deg = 40
            width = 20
            height = 20
            [render]
            integrator = "path"
            path_sampling = "{mode}"
            max_depth = 2
            spp = 4096
            [environment]
            image = "{}"
            rotation_deg = 200
            [materials.floor]
            diffuse = [0.5, 0.5, 0.5]
            [materials.glossy]
            diffuse = [0.1, 0.05, 0.02]
            specular = [0.7, 0.7, 0.7]
            shininess = 25
            [materials.matte]
            diffuse = [0.7, 0.3, 0.2]
            [[objects]]
            type = "plane"
            material = "floor"
            [[objects]]
            type = "sphere"
            translate = [-0.55, 0.5, 0]
            scale = 0.5
            material = "glossy"
            [[objects]]
            type = "sphere"
            translate = [0.6, 0.45, 0.2]
            scale = 0.45
            material = "matte"
            "#,
            file.display()
        ))
    };
    let mis = render(scene("mis"));
    for mode in ["light", "bsdf"] {
        let other = render(scene(mode));
        let (past, count) = pixel_channels_past_z3(&mis, &other);
        let rate = past as f64 / count as f64;
        assert!(
            rate < 0.015,
            "{mode} against mis: {past} of {count} pixel channels past |z| = 3"
        );
    }
}
