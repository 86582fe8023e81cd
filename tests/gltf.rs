//! glTF 2.0 meshes through the scene loader, against files written here (a writer that
//! shares nothing with the reader): the bunny as .gltf + .bin and as .glb loads exactly as
//! the same f32 vertices from a PLY file; node transforms compose as the scene file's
//! transforms do; strips and fans, materials, and bad files.

mod common;

use common::*;
use std::path::Path;

/// A mesh to write: f32 vertices, optional f32 normals, u32 indices.
struct Source {
    positions: Vec<[f32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    /// TEXCOORD_0 as glTF has it: v grows downwards.
    texcoords: Option<Vec<[f32; 2]>>,
    indices: Vec<u32>,
}

fn bunny() -> Source {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj(repo_path("scenes/assets/bunny.obj"), &options).unwrap();
    let m = &models[0].mesh;
    Source {
        positions: m
            .positions
            .chunks(3)
            .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
            .collect(),
        normals: None,
        texcoords: None,
        indices: m.indices.clone(),
    }
}

/// `source` as PLY with `float` coordinates.
fn ply(source: &Source) -> Vec<u8> {
    let mut out = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        source.positions.len(),
        source.indices.len() / 3
    )
    .into_bytes();
    for p in &source.positions {
        for c in p {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in source.indices.chunks(3) {
        out.push(3);
        for i in f {
            out.extend_from_slice(&i.to_le_bytes());
        }
    }
    out
}

/// The glTF JSON and its binary buffer for `source`, drawn with `mode` by the node tree
/// `nodes` (JSON, the mesh is mesh 0) and with `materials` (JSON array; primitive uses
/// material 0 when there is one).
fn gltf(
    source: &Source,
    mode: u32,
    nodes: &str,
    materials: &str,
    buffer_uri: Option<&str>,
) -> (String, Vec<u8>) {
    let mut bin = Vec::new();
    for p in &source.positions {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let positions_bytes = bin.len();
    if let Some(normals) = &source.normals {
        for n in normals {
            for c in n {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let normals_bytes = bin.len() - positions_bytes;
    let uv_offset = bin.len();
    if let Some(uvs) = &source.texcoords {
        for t in uvs {
            for c in t {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    let uv_bytes = bin.len() - uv_offset;
    let indices_offset = bin.len();
    for i in &source.indices {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in &source.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let n = source.positions.len();
    let normal_attribute = if normals_bytes > 0 {
        ", \"NORMAL\": 2"
    } else {
        ""
    };
    // Texture coordinates get the last view and accessor: 2 without normals, else 3.
    let uv_index = if normals_bytes > 0 { 3 } else { 2 };
    let (uv_attribute, uv_view, uv_accessor) = if uv_bytes > 0 {
        (
            format!(", \"TEXCOORD_0\": {uv_index}"),
            format!(", {{\"buffer\": 0, \"byteOffset\": {uv_offset}, \"byteLength\": {uv_bytes}}}"),
            format!(
                ", {{\"bufferView\": {uv_index}, \"componentType\": 5126, \"count\": {n}, \"type\": \"VEC2\"}}"
            ),
        )
    } else {
        Default::default()
    };
    let normal_view = if normals_bytes > 0 {
        format!(
            ", {{\"buffer\": 0, \"byteOffset\": {positions_bytes}, \"byteLength\": {normals_bytes}}}"
        )
    } else {
        String::new()
    };
    let normal_accessor = if normals_bytes > 0 {
        format!(
            ", {{\"bufferView\": 2, \"componentType\": 5126, \"count\": {n}, \"type\": \"VEC3\"}}"
        )
    } else {
        String::new()
    };
    let material = if materials == "[]" {
        ""
    } else {
        ", \"material\": 0"
    };
    let uri = buffer_uri.map_or(String::new(), |u| format!("\"uri\": \"{u}\", "));
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0", "generator": "tests/gltf.rs"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": {nodes},
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0{normal_attribute}{uv_attribute}}}, "indices": 1, "mode": {mode}{material}}}]}}],
  "materials": {materials},
  "buffers": [{{{uri}"byteLength": {}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": {positions_bytes}}},
    {{"buffer": 0, "byteOffset": {indices_offset}, "byteLength": {}}}{normal_view}{uv_view}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {n}, "type": "VEC3", "min": [{}, {}, {}], "max": [{}, {}, {}]}},
    {{"bufferView": 1, "componentType": 5125, "count": {}, "type": "SCALAR"}}{normal_accessor}{uv_accessor}
  ]
}}"#,
        bin.len(),
        4 * source.indices.len(),
        lo[0],
        lo[1],
        lo[2],
        hi[0],
        hi[1],
        hi[2],
        source.indices.len()
    );
    (json, bin)
}

/// The binary container: a 12-byte header, the JSON chunk padded with spaces and the BIN
/// chunk padded with zeros to 4 bytes (glTF 2.0 §4.4).
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

/// RFC 4648 base64 with padding, for a `data:` URI.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn load(dir: &Path, objects: &str) -> Result<prism::scene::Scene, prism::Error> {
    let text = format!("[materials.m]\ndiffuse = [0.5, 0.5, 0.5]\n{objects}");
    prism::scene::parse_str(&text, &dir.join("s.toml"), dir)
}

fn object(file: &str, extra: &str) -> String {
    format!("[[objects]]\ntype = \"mesh\"\nfile = \"{file}\"\n{extra}\n")
}

const IDENTITY_NODE: &str = r#"[{"mesh": 0}]"#;

#[test]
fn the_bunny_as_gltf_and_glb_loads_as_the_same_vertices_from_ply() {
    let dir = scratch_dir("gltf", "bunny");
    let source = bunny();
    std::fs::write(dir.join("bunny.ply"), ply(&source)).unwrap();
    let (json, bin) = gltf(&source, 4, IDENTITY_NODE, "[]", Some("bunny.bin"));
    std::fs::write(dir.join("bunny.gltf"), &json).unwrap();
    std::fs::write(dir.join("bunny.bin"), &bin).unwrap();
    let (json, bin) = gltf(&source, 4, IDENTITY_NODE, "[]", None);
    std::fs::write(dir.join("bunny.glb"), glb(&json, &bin)).unwrap();
    let uri = format!("data:application/octet-stream;base64,{}", base64(&bin));
    let (json, _) = gltf(&source, 4, IDENTITY_NODE, "[]", Some(&uri));
    std::fs::write(dir.join("bunny_embedded.gltf"), &json).unwrap();
    for transform in [
        "",
        "scale = 0.3\ntranslate = [1, 2, 3]\nrotate = [10, 20, 30]",
    ] {
        let extra = format!("material = \"m\"\n{transform}");
        let want = load(&dir, &object("bunny.ply", &extra)).unwrap();
        for file in ["bunny.gltf", "bunny.glb", "bunny_embedded.gltf"] {
            let got = load(&dir, &object(file, &extra)).unwrap();
            assert_eq!(got.meshes, want.meshes, "{file} with {transform:?}");
            assert_eq!(got.meshes[0].triangles.len(), 3674);
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A node tree (translate, then a child with a quaternion rotation and a scale) places the
/// mesh as the scene file's `translate`, `rotate` and `scale` do: T · R · S.
#[test]
fn node_transforms_compose_as_the_scene_files_transforms() {
    let dir = scratch_dir("gltf", "nodes");
    let source = Source {
        normals: Some(vec![[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [1.0, 0.0, 0.0]]),
        positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]],
        texcoords: None,
        indices: vec![0, 1, 2],
    };
    let half = 15f64.to_radians();
    let nodes = format!(
        r#"[{{"translation": [1, 0, -2], "children": [1]}}, {{"rotation": [0, {}, 0, {}], "scale": [1, 2, 0.5], "mesh": 0}}]"#,
        half.sin(),
        half.cos()
    );
    let (json, bin) = gltf(&source, 4, &nodes, "[]", None);
    std::fs::write(dir.join("tree.glb"), glb(&json, &bin)).unwrap();
    let got = load(&dir, &object("tree.glb", "material = \"m\"")).unwrap();
    // The same triangle, placed by the scene file.
    let mut obj = String::new();
    for p in &source.positions {
        obj.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for n in source.normals.as_ref().unwrap() {
        obj.push_str(&format!("vn {} {} {}\n", n[0], n[1], n[2]));
    }
    obj.push_str("f 1//1 2//2 3//3\n");
    std::fs::write(dir.join("tree.obj"), obj).unwrap();
    let want = load(
        &dir,
        &object(
            "tree.obj",
            "material = \"m\"\ntranslate = [1, 0, -2]\nrotate = [0, 30, 0]\nscale = [1, 2, 0.5]",
        ),
    )
    .unwrap();
    let (g, w) = (&got.meshes[0], &want.meshes[0]);
    for (a, b) in g.positions.iter().zip(&w.positions) {
        assert!((*a - *b).abs().max_element() < 1e-6, "position {a} vs {b}");
    }
    for (a, b) in g
        .normals
        .as_ref()
        .unwrap()
        .iter()
        .zip(w.normals.as_ref().unwrap())
    {
        assert!((*a - *b).abs().max_element() < 1e-6, "normal {a} vs {b}");
    }
    assert_eq!(g.triangles, w.triangles);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn strips_fans_and_materials_follow_the_spec() {
    let dir = scratch_dir("gltf", "modes");
    let quad = |indices: Vec<u32>| Source {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ],
        normals: None,
        // The image's top left at the quad's top left (glTF's v downwards).
        texcoords: Some(vec![[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [0.3, 0.125]]),
        indices,
    };
    // glTF 2.0 §3.7.2.1. Mode 5, TRIANGLE_STRIP: (0 1 2), then (1 3 2), the winding kept;
    // mode 6, TRIANGLE_FAN: (1 3 0), (3 2 0).
    for (mode, indices, want) in [
        (5, vec![0, 1, 2, 3], vec![[0, 1, 2], [1, 3, 2]]),
        (6, vec![0, 1, 3, 2], vec![[1, 3, 0], [3, 2, 0]]),
    ] {
        let (json, bin) = gltf(&quad(indices), mode, IDENTITY_NODE, "[]", None);
        std::fs::write(dir.join("q.glb"), glb(&json, &bin)).unwrap();
        let scene = load(&dir, &object("q.glb", "material = \"m\"")).unwrap();
        assert_eq!(scene.meshes[0].triangles, want, "mode {mode}");
        // prism's uv has v downwards too: glTF's texture coordinates arrive unchanged.
        let uvs: Vec<[f32; 2]> = scene.meshes[0]
            .uvs
            .as_ref()
            .unwrap()
            .iter()
            .map(glam::Vec2::to_array)
            .collect();
        assert_eq!(
            uvs,
            vec![[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [0.3, 0.125]],
            "mode {mode}"
        );
        // prism's uv has v downwards too: glTF's texture coordinates arrive unchanged.
        let uvs: Vec<[f32; 2]> = scene.meshes[0]
            .uvs
            .as_ref()
            .unwrap()
            .iter()
            .map(glam::Vec2::to_array)
            .collect();
        assert_eq!(
            uvs,
            vec![[0.0, 1.0], [1.0, 1.0], [0.0, 0.0], [0.3, 0.125]],
            "mode {mode}"
        );
    }
    // Materials: a blended rough dielectric, then a smooth metal.
    let materials = r#"[{"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.2, 0.1, 0.5], "metallicFactor": 0, "roughnessFactor": 0.5}, "alphaMode": "BLEND"}]"#;
    let (json, bin) = gltf(&quad(vec![0, 1, 2]), 4, IDENTITY_NODE, materials, None);
    std::fs::write(dir.join("m.glb"), glb(&json, &bin)).unwrap();
    let scene = load(&dir, &object("m.glb", "")).unwrap();
    let m = &scene.materials[scene.meshes[0].materials[0] as usize];
    assert_eq!(m.diffuse.to_array(), [0.8, 0.2, 0.1]);
    assert_eq!(m.alpha, 0.5);
    // α = roughness² = 0.25: shininess 2/α² − 2 = 30.
    assert!((m.shininess - 30.0).abs() < 1e-4, "{}", m.shininess);
    assert_eq!(m.specular.to_array(), [0.04; 3]);
    assert_eq!(m.reflectivity.to_array(), [0.0; 3]);
    let metal = r#"[{"pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.6, 0.2, 1], "metallicFactor": 1, "roughnessFactor": 0}}]"#;
    let (json, bin) = gltf(&quad(vec![0, 1, 2]), 4, IDENTITY_NODE, metal, None);
    std::fs::write(dir.join("metal.glb"), glb(&json, &bin)).unwrap();
    let scene = load(&dir, &object("metal.glb", "")).unwrap();
    let m = &scene.materials[scene.meshes[0].materials[0] as usize];
    assert_eq!(m.diffuse.to_array(), [0.0; 3]);
    assert_eq!(m.specular.to_array(), [0.9, 0.6, 0.2]);
    assert_eq!(m.reflectivity.to_array(), [0.9, 0.6, 0.2]);
    assert_eq!(m.alpha, 1.0);
    assert_eq!(m.emission.to_array(), [0.0; 3]);
    // Emission: the emissive factor times KHR_materials_emissive_strength.
    let glow = r#"[{"emissiveFactor": [1, 0.5, 0.25], "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 8}}}]"#;
    let (json, bin) = gltf(&quad(vec![0, 1, 2]), 4, IDENTITY_NODE, glow, None);
    std::fs::write(dir.join("glow.glb"), glb(&json, &bin)).unwrap();
    let scene = load(&dir, &object("glow.glb", "")).unwrap();
    let m = &scene.materials[scene.meshes[0].materials[0] as usize];
    assert_eq!(m.emission.to_array(), [8.0, 4.0, 2.0]);
    std::fs::remove_dir_all(dir).ok();
}

/// Bad files: each an error naming the file (exit status 2), none a panic.
#[test]
fn bad_gltf_files_are_refused() {
    let dir = scratch_dir("gltf", "bad");
    let source = Source {
        positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        normals: None,
        texcoords: None,
        indices: vec![0, 1, 2],
    };
    let (json, bin) = gltf(&source, 4, IDENTITY_NODE, "[]", None);
    let good = glb(&json, &bin);
    let out_of_range = Source {
        positions: source.positions.clone(),
        normals: None,
        texcoords: None,
        indices: vec![0, 1, 7],
    };
    let (oj, ob) = gltf(&out_of_range, 4, IDENTITY_NODE, "[]", None);
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "truncated.glb",
            good[..good.len() - 6].to_vec(),
            "not a valid glTF 2.0 file",
        ),
        (
            "not_json.gltf",
            b"{\"asset\": ".to_vec(),
            "not a valid glTF 2.0 file",
        ),
        (
            "no_buffer.gltf",
            json.replace(
                "\"byteLength\": 48}]",
                "\"byteLength\": 48, \"uri\": \"missing.bin\"}]",
            )
            .into_bytes(),
            "not a valid glTF 2.0 file",
        ),
        ("range.glb", glb(&oj, &ob), "face index 8 out of range"),
        (
            "bad_accessor.glb",
            glb(
                &json.replace("\"bufferView\": 1,", "\"bufferView\": 9,"),
                &bin,
            ),
            "not a valid glTF 2.0 file",
        ),
    ];
    for (name, bytes, message) in cases {
        std::fs::write(dir.join(name), bytes).unwrap();
        let e = load(&dir, &object(name, "")).expect_err(name);
        let shown = e.to_string();
        assert!(
            shown.contains(name) && shown.contains(message),
            "{name}: {shown}"
        );
        assert_eq!(e.exit_code(), 2, "{name}");
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Mutated glTF JSON (numbers, brackets, indices) never panics the loader.
#[test]
fn mutated_gltf_files_never_panic() {
    let dir = scratch_dir("gltf", "fuzz");
    let (json, bin) = gltf(
        &bunny(),
        4,
        r#"[{"children": [1]}, {"mesh": 0, "scale": [1, 1, 1]}]"#,
        r#"[{"pbrMetallicRoughness": {"roughnessFactor": 0.3}}]"#,
        Some("b.bin"),
    );
    std::fs::write(dir.join("b.bin"), &bin).unwrap();
    let mut rng = TestRng::new(0x617f);
    let (mut ok, mut errors) = (0, 0);
    for i in 0..400 {
        let mut text: Vec<char> = json.chars().collect();
        for _ in 0..1 + rng.next_u64() % 3 {
            let at = (rng.next_u64() % text.len() as u64) as usize;
            let piece = [
                "0",
                "1",
                "-1",
                "99",
                "4294967295",
                "[",
                "]",
                "{",
                "}",
                ",",
                "\"",
                "1e40",
                "null",
            ][(rng.next_u64() % 13) as usize];
            match rng.next_u64() % 3 {
                0 => {
                    text.remove(at);
                }
                1 => text.splice(at..at, piece.chars()).for_each(drop),
                _ => text
                    .splice(at..(at + 1).min(text.len()), piece.chars())
                    .for_each(drop),
            }
        }
        let text: String = text.into_iter().collect();
        std::fs::write(dir.join("f.gltf"), &text).unwrap();
        let result = std::panic::catch_unwind(|| load(&dir, &object("f.gltf", "")));
        match result {
            Ok(Ok(_)) => ok += 1,
            Ok(Err(e)) => {
                errors += 1;
                assert!(e.to_string().contains("f.gltf"), "{e}");
            }
            Err(_) => panic!("the glTF path panicked on input {i}:\n{text}"),
        }
    }
    eprintln!("glTF fuzz: 400 inputs, {ok} loaded, {errors} rejected");
    assert!(ok > 0 && errors > 0);
    std::fs::remove_dir_all(dir).ok();
}

/// A one-triangle file whose material's base colour texture reads `image_uri` through
/// TEXCOORD_`tex_coord`.
fn textured_triangle(dir: &Path, image_uri: &str, tex_coord: u32) {
    let floats: [f32; 15] = [
        0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0,
    ];
    let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    std::fs::write(dir.join("t.bin"), &bin).unwrap();
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}], "nodes": [{{"mesh": 0}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 1}}, "material": 0}}]}}],
        "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0, "texCoord": {tex_coord}}}}}}}],
        "textures": [{{"source": 0}}], "images": [{{"uri": "{image_uri}"}}],
        "buffers": [{{"uri": "t.bin", "byteLength": 60}}],
        "bufferViews": [{{"buffer": 0, "byteLength": 36}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 24}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
                      {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}}]}}"#
    );
    std::fs::write(dir.join("t.gltf"), json).unwrap();
}

#[test]
fn base_colour_textures_load_as_tinted_srgb_image_textures_or_say_why_not() {
    let dir = common::scratch_dir("gltf", "base_colour");
    image::RgbImage::from_pixel(2, 2, image::Rgb([255, 128, 0]))
        .save(dir.join("orange.png"))
        .unwrap();
    textured_triangle(&dir, "orange.png", 0);
    let scene = load(&dir, &object("t.gltf", "")).unwrap();
    let m = scene.materials.last().unwrap();
    let t = m.texture.as_ref().expect("the base colour texture");
    assert_eq!(t.kind, prism::scene::TextureKind::Image);
    assert_eq!(
        t.color, m.diffuse,
        "tinted by the base colour factor (default 1)"
    );
    let image = &scene.images[t.image.unwrap().image];
    assert_eq!(image.color_space, prism::scene::ColorSpace::Srgb);
    assert_eq!(image.levels[0].texels, vec![[255, 128, 0, 255]; 4]);
    // An object material replaces the file's, texture and all.
    let plain = load(&dir, &object("t.gltf", "material = \"m\"")).unwrap();
    assert!(plain.materials.iter().all(|m| m.texture.is_none()) && plain.images.is_empty());
    // Another texture coordinate set: left out, with a warning.
    textured_triangle(&dir, "orange.png", 1);
    let scene = load(&dir, &object("t.gltf", "")).unwrap();
    assert!(scene.materials.last().unwrap().texture.is_none());
    assert!(
        scene.warnings.iter().any(|w| w.contains("TEXCOORD_1")),
        "{:?}",
        scene.warnings
    );
    // A missing image is an error about the file.
    textured_triangle(&dir, "missing.png", 0);
    let e = load(&dir, &object("t.gltf", "")).unwrap_err().to_string();
    assert!(
        e.contains("t.gltf") && e.contains("not a valid glTF 2.0 file"),
        "{e}"
    );
}

/// A mesh that several nodes name is held once and instanced at each node's placement
/// (where the scene file does not instance the whole file); the instances put its
/// vertices where the flattened file would.
#[test]
fn a_mesh_named_by_several_nodes_is_instanced_at_each_placement() {
    let dir = scratch_dir("gltf", "instances");
    let source = Source {
        normals: None,
        positions: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]],
        texcoords: None,
        indices: vec![0, 1, 2],
    };
    let nodes = r#"[{"translation": [0, 0, -3], "children": [1, 2, 3]},
        {"mesh": 0, "translation": [5, 0, 0]},
        {"mesh": 0, "translation": [0, 5, 0]},
        {"mesh": 0, "translation": [0, 0, 5], "scale": [2, 2, 2]}]"#;
    let (json, bin) = gltf(&source, 4, nodes, "[]", None);
    std::fs::write(dir.join("three.glb"), glb(&json, &bin)).unwrap();
    let scene = load(&dir, &object("three.glb", "translate = [1, 1, 1]")).unwrap();
    assert!(scene.meshes.is_empty(), "every triangle is instanced");
    assert_eq!(scene.instanced_meshes.len(), 1, "held once");
    assert_eq!(scene.instanced_meshes[0].triangles.len(), 1);
    let placed: Vec<Vec<glam::DVec3>> = scene
        .mesh_instances
        .iter()
        .map(|inst| {
            let mesh = &scene.instanced_meshes[inst.mesh as usize];
            mesh.positions
                .iter()
                .map(|p| {
                    inst.render_from_object.transform_point3(p.as_dvec3()) + scene.render_origin
                })
                .collect()
        })
        .collect();
    // By hand: object translate (1, 1, 1), root (0, 0, -3), then each node's own.
    let expect = |offset: [f64; 3], scale: f64| -> Vec<glam::DVec3> {
        source
            .positions
            .iter()
            .map(|p| {
                glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * scale
                    + glam::DVec3::from_array(offset)
                    + glam::DVec3::new(1.0, 1.0, -2.0)
            })
            .collect()
    };
    let wanted = [
        expect([5.0, 0.0, 0.0], 1.0),
        expect([0.0, 5.0, 0.0], 1.0),
        expect([0.0, 0.0, 5.0], 2.0),
    ];
    assert_eq!(placed.len(), 3);
    for want in &wanted {
        let found = placed.iter().any(|got| {
            got.iter()
                .zip(want)
                .all(|(a, b)| (*a - *b).abs().max_element() < 1e-5)
        });
        assert!(found, "no instance at {want:?}: {placed:?}");
    }
    // A file the scene itself instances keeps its own repeats flattened (instances are one
    // level deep): one instanced mesh of three triangles, twice.
    let twice = format!(
        "{}{}",
        object("three.glb", ""),
        object("three.glb", "translate = [10, 0, 0]")
    );
    let scene = load(&dir, &twice).unwrap();
    assert_eq!(scene.instanced_meshes.len(), 1);
    assert_eq!(scene.instanced_meshes[0].triangles.len(), 3);
    assert_eq!(scene.mesh_instances.len(), 2);
}

#[test]
fn the_camera_can_come_from_a_gltf_file() {
    let dir = scratch_dir("gltf", "camera");
    let write = |name: &str, cameras: &str| {
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0]}}],
            "nodes": [{{"translation": [0, 1, 0], "children": [1]}},
                      {{"camera": 0, "translation": [1, 2, 3], "rotation": [0, 0.70710678, 0, 0.70710678]}}],
            "cameras": [{cameras}]}}"#
        );
        std::fs::write(dir.join(name), json).unwrap();
    };
    write(
        "cam.gltf",
        r#"{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}"#,
    );
    let parse = |camera: &str| {
        let text = format!(
            "[camera]\n{camera}\nwidth = 64\nheight = 32\n[[objects]]\ntype = \"sphere\"\n"
        );
        prism::scene::parse_str(&text, &dir.join("s.toml"), &dir)
    };
    let scene = parse("gltf = \"cam.gltf\"").unwrap();
    // By hand: the parent's (0, 1, 0) plus the node's (1, 2, 3); glTF cameras look down
    // their −z, here turned 90° about +y: towards −x, +y up.
    assert!((scene.render_origin - glam::DVec3::new(1.0, 3.0, 3.0)).length() < 1e-12);
    let (_, up, forward) = scene.camera.basis();
    assert!((forward - glam::DVec3::NEG_X).length() < 1e-6, "{forward}");
    assert!((up - glam::DVec3::Y).length() < 1e-6, "{up}");
    assert!((scene.camera.fov_y_deg - 0.5f64.to_degrees()).abs() < 1e-9);
    assert_eq!((scene.render.width, scene.render.height), (64, 32));
    // Both ways at once, or a file without a usable camera: refused, located.
    let e = parse("gltf = \"cam.gltf\"\nposition = [0, 0, 5]")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("s.toml:3:12:")
            && e.contains("camera.position: the camera comes from camera.gltf"),
        "{e}"
    );
    write(
        "ortho.gltf",
        r#"{"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "zfar": 10, "znear": 0.1}}"#,
    );
    let e = parse("gltf = \"ortho.gltf\"").unwrap_err().to_string();
    assert!(
        e.contains("ortho.gltf") && e.contains("orthographic"),
        "{e}"
    );
    let e = parse("gltf = \"missing.gltf\"").unwrap_err().to_string();
    assert!(
        e.contains("s.toml:2:") && e.contains("cannot read it"),
        "{e}"
    );
}
