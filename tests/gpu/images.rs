//! Image textures: texels where the uv maps put them (sRGB decoded, analytic shapes and
//! OBJ texture coordinates), mip filtering from the ray cone against a supersampled
//! reference, and normal maps that change shading but never geometry.

use crate::common::scratch_dir;
use crate::{gpu, pixel_centre_ray, render_exact};
use glam::{DVec3, Vec2, Vec3};
use prism::Prepared;
use prism::scene::RenderSettings;
use prism::scene::image::srgb_to_linear;
use std::path::PathBuf;

const SIZE: u32 = 64;

/// A fresh folder for a test's generated files.
fn scratch(name: &str) -> PathBuf {
    scratch_dir("images", name)
}

fn parse_in(dir: &std::path::Path, text: &str) -> prism::scene::Scene {
    prism::scene::parse_str(text, &dir.join("scene.toml"), dir).unwrap()
}

/// A 16×8 image of distinct colours (a hash of the texel position), written as PNG.
fn write_test_image(path: &std::path::Path) -> image::RgbImage {
    let img = image::RgbImage::from_fn(16, 8, |x, y| {
        let h = (x * 73 + y * 151 + 17).wrapping_mul(2_654_435_761);
        image::Rgb([(h >> 24) as u8, (h >> 16) as u8, (h >> 8) as u8])
    });
    img.save(path).unwrap();
    img
}

/// Looks straight down at y = 0 under ambient light 1: each pixel is its texel's colour.
fn top_down(material: &str, object: &str) -> String {
    format!(
        r#"
        [camera]
        position = [0.1, 3, 0.05]
        look_at = [0.1, 0, 0.05]
        up = [0, 0, -1]
        fov_deg = 60
        [render]
        background = [0, 0, 1]
        [materials.t]
        {material}
        {object}
        [[lights]]
        type = "ambient"
        "#
    )
}

/// The world point under pixel (x, y) of `top_down`'s camera, in f64.
fn ground_point(scene: &prism::scene::Scene, x: u32, y: u32) -> DVec3 {
    let (eye, d) = pixel_centre_ray(scene, SIZE, x, y);
    eye + d * (-eye.y / d.y)
}

/// Pixels off the expected texel colour by more than 0.01, the largest difference, and the
/// fraction of pixels checked: those at least 0.2 texel from a texel edge (where f32 and
/// f64 may round to different texels, a pixel is skipped).
fn texel_mismatch(
    scene: &prism::scene::Scene,
    img: &image::RgbImage,
    uv_of: impl Fn(DVec3) -> Option<Vec2>,
) -> Option<(usize, f32, f64)> {
    let t = scene.materials[1].texture.clone().unwrap();
    let image = render_exact(scene, SIZE)?.mean();
    let (w, h) = img.dimensions();
    let (mut wrong, mut worst, mut checked) = (0, 0.0f32, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let Some(uv) = uv_of(ground_point(scene, x, y)) else {
                continue;
            };
            let st = t.apply_uv(uv);
            let texel = (st - st.floor()) * Vec2::new(w as f32, h as f32);
            let f = texel - texel.floor();
            if f.min_element() < 0.2 || f.max_element() > 0.8 {
                continue;
            }
            checked += 1;
            let p = img.get_pixel(texel.x as u32 % w, texel.y as u32 % h).0;
            let expected = Vec3::from_array(p.map(|c| srgb_to_linear(c as f32 / 255.0)));
            let got = Vec3::from_array(image[(y * SIZE + x) as usize]);
            let error = (got - expected).abs().max_element();
            worst = worst.max(error);
            if error > 0.01 {
                wrong += 1;
            }
        }
    }
    Some((wrong, worst, checked as f64 / (SIZE * SIZE) as f64))
}

#[test]
fn image_texels_land_where_the_plane_uv_map_puts_them() {
    let dir = scratch("plane");
    let img = write_test_image(&dir.join("colours.png"));
    let scene = parse_in(
        &dir,
        &top_down(
            r#"[materials.t.texture]
            type = "image"
            file = "colours.png"
            filter = "nearest"
            repeat = [0.6, 0.9]
            rotation = 25
            offset = [0.3, -0.2]"#,
            "[[objects]]\ntype = \"plane\"\nmaterial = \"t\"",
        ),
    );
    // The plane's uv is its object-space (x, z) = world (x, z).
    let Some((wrong, worst, checked)) =
        texel_mismatch(&scene, &img, |p| Some(Vec2::new(p.x as f32, p.z as f32)))
    else {
        return;
    };
    eprintln!(
        "plane: {wrong} of {:.0} checked pixels off their texel, largest difference {worst:.2e}",
        checked * (SIZE * SIZE) as f64
    );
    assert!(checked > 0.3, "only {checked:.2} of the pixels checked");
    assert_eq!(wrong, 0, "{wrong} pixels off their texel");
    // Measured 0 pixels off, largest difference 1.8e-7 (f32 rounding of the sRGB decode).
    assert!(worst < 5e-7, "largest difference {worst}");
}

#[test]
fn obj_texture_coordinates_map_the_image() {
    let dir = scratch("obj");
    let img = write_test_image(&dir.join("colours.png"));
    // A quad over [-1, 1]² in (x, z) whose vt runs (x+1)/2, (z+1)/2; prism reads (u, 1 − v).
    std::fs::write(
        dir.join("quad.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 3/3 2/2\nf 1/1 4/4 3/3\n",
    )
    .unwrap();
    let scene = parse_in(
        &dir,
        &top_down(
            "[materials.t.texture]\ntype = \"image\"\nfile = \"colours.png\"\nfilter = \"nearest\"",
            "[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\nmaterial = \"t\"",
        ),
    );
    let Some((wrong, worst, checked)) = texel_mismatch(&scene, &img, |p| {
        (p.x.abs() < 0.98 && p.z.abs() < 0.98)
            .then(|| Vec2::new(((p.x + 1.0) / 2.0) as f32, 1.0 - ((p.z + 1.0) / 2.0) as f32))
    }) else {
        return;
    };
    eprintln!(
        "obj: {wrong} of {:.0} checked pixels off their texel, largest difference {worst:.2e}",
        checked * (SIZE * SIZE) as f64
    );
    assert!(checked > 0.1, "only {checked:.2} of the pixels checked");
    assert_eq!(wrong, 0, "{wrong} pixels off their texel");
    // Measured 0 pixels off, largest difference 1.8e-7 (f32 rounding of the sRGB decode).
    assert!(worst < 5e-7, "largest difference {worst}");
}

/// A checker plane running to the horizon, seen directly (`mirror = false`) or only in a
/// mirror (the ray cone goes through the reflection), with `filter`.
fn far_checker(dir: &std::path::Path, filter: &str, mirror: bool) -> prism::scene::Scene {
    let camera = if mirror {
        // Looking down at a mirror plane tilted so it reflects the checker towards the horizon.
        "position = [0, 3, 0]\nlook_at = [0, 0, -0.6]\n"
    } else {
        "position = [0, 0.6, 0]\nlook_at = [0, 0.35, -4]\n"
    };
    let mirror_object = if mirror {
        "[[objects]]\ntype = \"plane\"\npoint = [0, 2.0, 0]\nnormal = [0, -0.25, 1]\nmaterial = \"mirror\""
    } else {
        ""
    };
    parse_in(
        dir,
        &format!(
            r#"
            [camera]
            {camera}
            fov_deg = 50
            [render]
            max_depth = 1
            background = [0.5, 0.5, 0.5]
            [materials.floor.texture]
            type = "image"
            file = "checker.png"
            repeat = [0.5, 0.5]
            filter = "{filter}"
            [materials.mirror]
            diffuse = [0, 0, 0]
            reflectivity = [1, 1, 1]
            [[objects]]
            type = "plane"
            material = "floor"
            {mirror_object}
            [[lights]]
            type = "ambient"
            "#
        ),
    )
}

/// RMSE against a 256-spp box-filtered reference of one centre sample per pixel with each
/// filter, for the checker seen directly or in a mirror.
fn filter_errors(mirror: bool) -> Option<[f64; 3]> {
    let gpu = gpu()?;
    let dir = scratch(if mirror { "mirror" } else { "far" });
    image::RgbImage::from_fn(64, 64, |x, y| {
        image::Rgb([if (x / 8 + y / 8) % 2 == 0 { 255 } else { 0 }; 3])
    })
    .save(dir.join("checker.png"))
    .unwrap();
    let reference = {
        let prepared = Prepared::new(far_checker(&dir, "nearest", mirror));
        let options = prism::render::RenderOptions::new(RenderSettings {
            width: SIZE,
            height: SIZE,
            spp: 256,
            sampler: prism::scene::SamplerKind::Jittered,
            ..prepared.scene.render.clone()
        });
        prepared
            .render(gpu, &options, &mut |_, _| {})
            .unwrap()
            .mean()
    };
    let errors = ["nearest", "bilinear", "trilinear"].map(|filter| {
        let image = render_exact(&far_checker(&dir, filter, mirror), SIZE)
            .unwrap()
            .mean();
        prism::metrics::rmse(&image, &reference)
    });
    eprintln!(
        "far checker{}: RMSE nearest {:.4}, bilinear {:.4}, trilinear {:.4}",
        if mirror { " in a mirror" } else { "" },
        errors[0],
        errors[1],
        errors[2]
    );
    Some(errors)
}

#[test]
fn far_checker_trilinear_has_lower_error_than_nearest() {
    let Some([nearest, _, trilinear]) = filter_errors(false) else {
        return;
    };
    // One sample per pixel aliases the far checker; the mip level of the pixel's cone
    // filters it. Demand that filtering at least halves the error.
    assert!(
        trilinear < 0.5 * nearest,
        "trilinear {trilinear:.4} vs nearest {nearest:.4}"
    );
}

#[test]
fn ray_cones_filter_a_checker_seen_in_a_mirror() {
    let Some([nearest, bilinear, trilinear]) = filter_errors(true) else {
        return;
    };
    assert!(
        trilinear < 0.5 * nearest,
        "trilinear {trilinear:.4} vs nearest {nearest:.4}"
    );
    // Bilinear is trilinear at level 0: a cone lost at the mirror would make them equal.
    assert!(
        trilinear < 0.8 * bilinear,
        "trilinear {trilinear:.4} vs bilinear {bilinear:.4}"
    );
}

/// scenes/normal_map.toml with a uv-grid image as the colour of both materials (so a
/// moved uv or a changed texture lookup would show), with or without its normal maps,
/// under its own lights or under its ambient light alone.
fn tiles(with_map: bool, ambient_only: bool) -> prism::scene::Scene {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let path = root.join("normal_map.toml");
    let grid = "type = \"image\"\nfile = \"assets/textures/uv_grid.png\"\n";
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replace(
            "[materials.tiles.normal_map]",
            &format!("[materials.tiles.texture]\n{grid}\n[materials.tiles.normal_map]"),
        )
        .replace(
            "[materials.ball.normal_map]",
            &format!("[materials.ball.texture]\n{grid}\n[materials.ball.normal_map]"),
        );
    let mut scene = prism::scene::parse_str(&text, &path, &root).unwrap();
    let textured = scene.materials.iter().filter(|m| m.texture.is_some());
    assert_eq!(textured.count(), 2, "the grid is on both materials");
    if !with_map {
        for m in &mut scene.materials {
            m.normal_map = None;
        }
    }
    if ambient_only {
        scene
            .lights
            .retain(|l| matches!(l, prism::scene::Light::Ambient { .. }));
        assert_eq!(scene.lights.len(), 1);
    }
    scene
}

/// The normal map changes the lit image, but under ambient light alone (which ignores the
/// shading normal) the mapped and the flat scene render bit for bit alike: the map moves
/// no geometry, no uv and no texture lookup (as `bumps_change_shading_but_not_geometry`).
#[test]
fn normal_map_changes_shading_but_not_geometry() {
    if gpu().is_none() {
        return;
    }
    let render = |scene: prism::scene::Scene| render_exact(&scene, SIZE).unwrap().mean();
    let (mapped, flat) = (render(tiles(true, false)), render(tiles(false, false)));
    let changed = prism::metrics::fraction_differing(&mapped, &flat, 0.02);
    let rmse = prism::metrics::rmse(&mapped, &flat);
    let (mapped_ambient, flat_ambient) = (render(tiles(true, true)), render(tiles(false, true)));
    // The grid must show in the ambient image for the comparison to cover uv and texture.
    let mut colours: Vec<[u32; 3]> = flat_ambient.iter().map(|c| c.map(f32::to_bits)).collect();
    colours.sort();
    colours.dedup();
    let background = flat_ambient
        .iter()
        .filter(|c| **c == [0.15, 0.16, 0.2])
        .count();
    eprintln!(
        "normal map: lit RMSE {rmse:.4}, {:.0}% of pixels changed by > 0.02; ambient: {} colours, {background} background pixels",
        100.0 * changed,
        colours.len()
    );
    // Measured: RMSE 0.042, 30 % of the pixels changed.
    assert!(
        changed > 0.15,
        "only {changed} of the pixels shade differently"
    );
    assert!(rmse > 0.02, "the normal map barely shows: RMSE {rmse}");
    assert!(
        colours.len() > 100,
        "the texture does not show: {} colours",
        colours.len()
    );
    assert!(
        background < flat_ambient.len() / 2,
        "the scene should fill the view"
    );
    assert!(mapped.iter().flatten().all(|v| v.is_finite()));
    assert_eq!(
        mapped_ambient, flat_ambient,
        "the normal map moved geometry, uv or texture"
    );
}

/// A constant normal map tilted towards +u: on the plane (dp/du = +x) it turns the normal
/// towards +x, so a grazing light from +x lights it more than the same light from −x.
#[test]
fn normal_map_tilts_towards_its_tangent() {
    let dir = scratch("tilt");
    // (0.5, 0, 0.87) encoded: red 191, green 128 (no tilt along v), blue 238.
    image::RgbImage::from_pixel(4, 4, image::Rgb([191, 128, 238]))
        .save(dir.join("tilt.png"))
        .unwrap();
    let lit_from = |x: f64| {
        let text = format!(
            r#"
            [camera]
            position = [0, 3, 0]
            look_at = [0, 0, 0]
            up = [0, 0, -1]
            fov_deg = 10
            [materials.t]
            diffuse = [1, 1, 1]
            [materials.t.normal_map]
            type = "image"
            file = "tilt.png"
            [[objects]]
            type = "plane"
            material = "t"
            [[lights]]
            type = "point"
            position = [{x}, 1, 0]
            "#
        );
        let image = render_exact(&parse_in(&dir, &text), 8)?.mean();
        Some(image.iter().map(|c| c[0] as f64).sum::<f64>() / image.len() as f64)
    };
    let (Some(plus), Some(minus)) = (lit_from(4.0), lit_from(-4.0)) else {
        return;
    };
    // Flat: both cos = 0.24. Tilted 30° towards +x: 0.66 from +x, about 0 from -x.
    assert!(plus > 2.0 * minus + 0.1, "+x {plus:.3}, -x {minus:.3}");
}

/// One file read with and without a size limit is two images; read twice alike, one.
#[test]
fn each_image_is_decoded_once_per_colour_space_and_size_limit() {
    let dir = scratch("cache");
    write_test_image(&dir.join("colours.png"));
    let texture = |name: &str, extra: &str| {
        format!("[materials.{name}.texture]\ntype = \"image\"\nfile = \"colours.png\"\n{extra}\n")
    };
    // The limited one first: a full-size request must not take it.
    let text = [
        texture("a", "max_size = 4"),
        texture("b", ""),
        texture("c", "max_size = 4"),
        texture("d", ""),
    ]
    .concat();
    let scene = parse_in(&dir, &text);
    let sides: Vec<_> = scene
        .images
        .iter()
        .map(|i| (i.levels[0].width, i.levels[0].height))
        .collect();
    assert_eq!(sides, [(4, 2), (16, 8)]);
}

/// A specular map replaces the specular colour: a white map renders as specular 1, a black
/// one as specular 0, and the highlight between them is really there.
#[test]
fn specular_map_replaces_the_specular_colour() {
    let dir = scratch("specular");
    for (name, v) in [("white.png", 255), ("black.png", 0)] {
        image::RgbImage::from_pixel(4, 4, image::Rgb([v; 3]))
            .save(dir.join(name))
            .unwrap();
    }
    let render = |material: &str| {
        let text = format!(
            r#"
            [camera]
            position = [0, 3, 0]
            look_at = [0, 0, 0]
            up = [0, 0, -1]
            fov_deg = 40
            [materials.t]
            diffuse = [0.2, 0.2, 0.2]
            shininess = 30
            {material}
            [[objects]]
            type = "plane"
            material = "t"
            [[lights]]
            type = "point"
            position = [0, 3, 0]
            "#
        );
        render_exact(&parse_in(&dir, &text), 16).map(|a| a.mean())
    };
    let map = |file: &str| {
        format!(
            "specular = [0.3, 0.3, 0.3]\n[materials.t.specular_map]\ntype = \"image\"\nfile = \"{file}\""
        )
    };
    let (Some(white), Some(black)) = (render(&map("white.png")), render(&map("black.png"))) else {
        return;
    };
    let one = render("specular = [1, 1, 1]").unwrap();
    let zero = render("specular = [0, 0, 0]").unwrap();
    let worst = |a: &[[f32; 3]], b: &[[f32; 3]]| {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    assert!(
        worst(&white, &one) < 1e-5,
        "white map vs specular 1: {}",
        worst(&white, &one)
    );
    assert!(
        worst(&black, &zero) < 1e-5,
        "black map vs specular 0: {}",
        worst(&black, &zero)
    );
    assert!(worst(&one, &zero) > 0.3, "no highlight to replace");
}

/// A glTF quad whose material has a base colour texture (a 4×4 PNG of four 2×2 blocks)
/// and a base colour factor: the albedo layer holds texel × factor (× (1 − metallic)),
/// with glTF's uv origin at the image's top-left corner.
#[test]
fn a_gltf_base_colour_texture_is_tinted_by_its_factor_where_its_uv_maps_it() {
    use prism::render::aov::Aov;
    let dir = scratch("gltf_base_colour");
    let blocks = [
        [230u8, 40, 20],
        [20, 200, 60],
        [30, 60, 220],
        [240, 220, 30],
    ];
    // Block (bx, by): top-left, top-right, bottom-left, bottom-right of the image.
    image::RgbImage::from_fn(4, 4, |x, y| {
        image::Rgb(blocks[(y / 2 * 2 + x / 2) as usize])
    })
    .save(dir.join("blocks.png"))
    .unwrap();
    let material = r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 1.0, 0.8, 1.0], "metallicFactor": 0.25, "baseColorTexture": {"index": 0}}}"#;
    let size = 32;
    let Some((prepared, albedo)) = gltf_quad_layer(&dir, material, "blocks.png", size, Aov::Albedo)
    else {
        return;
    };
    // diffuse = base colour factor × (1 − metallic).
    let factor = [0.5 * 0.75, 0.75, 0.8 * 0.75];
    let mut checked = [0; 4];
    for y in 0..size {
        for x in 0..size {
            let (o, d) = pixel_centre_ray(&prepared.scene, size, x, y);
            let p = o + d * (-o.z / d.z);
            let (u, v) = ((p.x + 1.0) / 2.0, (1.0 - p.y) / 2.0);
            // Inside a block's inner half, bilinear filtering reads that block alone.
            let inner = |t: f64| (0.13..0.37).contains(&(t % 0.5));
            if !(inner(u) && inner(v) && u < 1.0 && v < 1.0) {
                continue;
            }
            let block = (v * 2.0).floor() as usize * 2 + (u * 2.0).floor() as usize;
            checked[block] += 1;
            let i = (y * size + x) as usize;
            for c in 0..3 {
                let want = srgb_to_linear(blocks[block][c] as f32 / 255.0) * factor[c];
                let got = albedo[c][i];
                assert!(
                    (got - want).abs() <= 1e-4 * want.max(0.01),
                    "pixel {x}, {y} (uv {u:.3}, {v:.3}) channel {c}: {got} vs {want}"
                );
            }
        }
    }
    assert!(checked.iter().all(|&n| n >= 4), "{checked:?}");
}

/// A glTF quad facing +z whose material has a normal texture of one texel colour: the
/// normal layer is that tangent-space normal in the frame (+x along u, +y up the image,
/// +z the surface's), scaled by the texture's `scale`: glTF's convention, which prism's
/// normal maps share.
#[test]
fn a_gltf_normal_texture_tilts_the_shading_normal_in_gltfs_frame() {
    use prism::render::aov::Aov;
    let dir = scratch("gltf_normal");
    let texel = [204u8, 180, 230];
    image::RgbImage::from_pixel(4, 4, image::Rgb(texel))
        .save(dir.join("normal.png"))
        .unwrap();
    let scale = 0.5f32;
    let material = format!(r#"{{"normalTexture": {{"index": 0, "scale": {scale}}}}}"#);
    let size = 16;
    let Some((_, n)) = gltf_quad_layer(&dir, &material, "normal.png", size, Aov::Normal) else {
        return;
    };
    // glTF 2.0 §3.9.3: normalize((2·texel − 1) · (scale, scale, 1)), here in world axes.
    let t = texel.map(|c| 2.0 * c as f32 / 255.0 - 1.0);
    let want = Vec3::new(t[0] * scale, t[1] * scale, t[2]).normalize();
    let centre = ((size / 2) * size + size / 2) as usize;
    let got = Vec3::new(n[0][centre], n[1][centre], n[2][centre]);
    assert!((got - want).length() < 1e-4, "normal {got} vs {want}");
}

/// A glTF quad facing +z (corners (-1, 1), (1, 1), (1, -1), (-1, -1) at uv (0, 0), (1, 0),
/// (1, 1), (0, 1)) with `material` (JSON) reading `image`, seen from (0, 0, 3) with a 60°
/// field of view: the planes of its layer `aov` in a one-centred-sample `size`² render, and
/// the scene, or None without a GPU.
fn gltf_quad_layer(
    dir: &std::path::Path,
    material: &str,
    image: &str,
    size: u32,
    aov: prism::render::aov::Aov,
) -> Option<(Prepared, Vec<Vec<f32>>)> {
    let floats: [f32; 20] = [
        -1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0, -1.0, 0.0, -1.0, -1.0, 0.0, //
        0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0,
    ];
    let mut bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend([0u16, 2, 1, 0, 3, 2].iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    let json = format!(
        r#"{{
      "asset": {{"version": "2.0"}},
      "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
      "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}}],
      "materials": [{material}],
      "textures": [{{"source": 0}}], "images": [{{"uri": "{image}"}}],
      "buffers": [{{"uri": "quad.bin", "byteLength": 92}}],
      "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 32}}, {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}],
      "accessors": [
        {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]}},
        {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
        {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
      ]
    }}"#
    );
    std::fs::write(dir.join("quad.gltf"), json).unwrap();
    let scene = parse_in(
        dir,
        "[camera]\nposition = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov_deg = 60\n[[objects]]\ntype = \"mesh\"\nfile = \"quad.gltf\"\n",
    );
    let gpu = gpu()?;
    let prepared = Prepared::new(scene);
    let mut options = prism::render::RenderOptions::new(RenderSettings {
        width: size,
        height: size,
        spp: 1,
        sampler: prism::scene::SamplerKind::Center,
        ..prepared.scene.render.clone()
    });
    options.aovs = vec![aov];
    let acc = prepared.render(gpu, &options, &mut |_, _| {}).unwrap();
    let layer = prism::render::aov::layer(&acc, aov, prepared.scene.render_origin).unwrap();
    let planes = layer
        .channels
        .into_iter()
        .map(|c| match c.samples {
            prism::output::Samples::F32(v) => v,
            prism::output::Samples::U32(_) => unreachable!("a float layer"),
        })
        .collect();
    Some((prepared, planes))
}
