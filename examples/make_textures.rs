//! Writes the sample textures and the uv-mapped mesh the scenes use, so nothing is
//! downloaded: `cargo run --release --example make_textures` (into scenes/assets/).
//! Deterministic: the same files every run.

use std::f32::consts::TAU;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets/textures");
    std::fs::create_dir_all(&dir)?;
    for (name, image) in textures() {
        let path = dir.join(name);
        image.save(&path)?;
        println!("wrote {}", path.display());
    }
    let obj = dir.join("vase.obj");
    std::fs::write(&obj, vase_obj(48, 12))?;
    println!("wrote {}", obj.display());
    Ok(())
}

/// Every generated image with its file name.
fn textures() -> Vec<(&'static str, image::RgbImage)> {
    vec![
        ("checker.png", checker(256, 16)),
        ("uv_grid.png", uv_grid(256, 128)),
        ("tiles_normal.png", tiles_normal(256, 4)),
        ("tiles_specular.png", tiles_specular(256, 4)),
    ]
}

/// Black and white squares, `cells` per side.
fn checker(side: u32, cells: u32) -> image::RgbImage {
    image::RgbImage::from_fn(side, side, |x, y| {
        let on = (x * cells / side + y * cells / side).is_multiple_of(2);
        image::Rgb(if on { [235; 3] } else { [20; 3] })
    })
}

/// Hue around u, brightness down v, with grid lines every 1/16: shows how a uv map wraps a
/// shape (seams, poles, the direction of u and v).
fn uv_grid(width: u32, height: u32) -> image::RgbImage {
    image::RgbImage::from_fn(width, height, |x, y| {
        let (u, v) = (
            (x as f32 + 0.5) / width as f32,
            (y as f32 + 0.5) / height as f32,
        );
        let line = x % (width / 16) == 0 || y % (height / 8) == 0;
        if line {
            return image::Rgb([250, 250, 250]);
        }
        let light = 0.85 - 0.6 * v;
        let rgb = [0.0, 1.0 / 3.0, 2.0 / 3.0].map(|phase| {
            let c = 0.5 + 0.5 * (TAU * (u - phase)).cos();
            (255.0 * light * (0.25 + 0.75 * c)) as u8
        });
        image::Rgb(rgb)
    })
}

/// Height of a field of rounded tiles: 1 on the tile tops, falling to 0 in the grout.
fn tile_height(x: f32, y: f32, tiles: u32) -> f32 {
    let fx = (x * tiles as f32).fract();
    let fy = (y * tiles as f32).fract();
    let edge = fx.min(1.0 - fx).min(fy.min(1.0 - fy));
    let bevel = 0.08;
    if edge >= bevel {
        1.0
    } else {
        let t = edge / bevel;
        t * t * (3.0 - 2.0 * t)
    }
}

/// A tangent-space normal map ("OpenGL" convention: green is image-up) of the tile field,
/// from central differences of its height.
fn tiles_normal(side: u32, tiles: u32) -> image::RgbImage {
    let h = |x: i64, y: i64| {
        let s = side as i64;
        let (x, y) = (x.rem_euclid(s) as f32, y.rem_euclid(s) as f32);
        tile_height((x + 0.5) / side as f32, (y + 0.5) / side as f32, tiles)
    };
    let depth = 6.0;
    image::RgbImage::from_fn(side, side, |x, y| {
        let (x, y) = (x as i64, y as i64);
        let dx = (h(x + 1, y) - h(x - 1, y)) * 0.5 * depth;
        // Image rows grow downwards; the map's y axis points up.
        let dy = (h(x, y - 1) - h(x, y + 1)) * 0.5 * depth;
        let n = glam::Vec3::new(-dx, -dy, 1.0).normalize();
        let enc = (n * 0.5 + glam::Vec3::splat(0.5)) * 255.0 + glam::Vec3::splat(0.5);
        image::Rgb([enc.x as u8, enc.y as u8, enc.z as u8])
    })
}

/// Shiny tile tops, dull grout: the specular colour of the same tile field.
fn tiles_specular(side: u32, tiles: u32) -> image::RgbImage {
    image::RgbImage::from_fn(side, side, |x, y| {
        let t = tile_height(
            (x as f32 + 0.5) / side as f32,
            (y as f32 + 0.5) / side as f32,
            tiles,
        );
        let s = (20.0 + 200.0 * t * t) as u8;
        image::Rgb([s, s, s])
    })
}

/// A lathed vase with texture coordinates: u around, v along the profile (OBJ's v up).
fn vase_obj(around: u32, along: u32) -> String {
    let mut out =
        String::from("# A vase lathed about y, with texture coordinates (make_textures)\n");
    let radius = |t: f32| 0.55 + 0.25 * (TAU * (0.8 * t + 0.1)).sin() - 0.15 * t;
    for j in 0..=along {
        let t = j as f32 / along as f32;
        for i in 0..=around {
            let a = TAU * i as f32 / around as f32;
            let r = radius(t);
            out += &format!("v {:.5} {:.5} {:.5}\n", r * a.cos(), 2.0 * t, r * a.sin());
            out += &format!("vt {:.5} {:.5}\n", i as f32 / around as f32, t);
        }
    }
    let index = |i: u32, j: u32| j * (around + 1) + i + 1;
    for j in 0..along {
        for i in 0..around {
            let (a, b, c, d) = (
                index(i, j),
                index(i + 1, j),
                index(i + 1, j + 1),
                index(i, j + 1),
            );
            out += &format!("f {a}/{a} {c}/{c} {b}/{b}\nf {a}/{a} {d}/{d} {c}/{c}\n");
        }
    }
    out
}
