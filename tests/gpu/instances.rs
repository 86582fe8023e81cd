//! Mesh instancing: a mesh placed many times is one BLAS under the top-level BVH, costs
//! its triangles once, and renders as the same mesh placed copy by copy would.

use crate::common::image_compare::{Producer, Tolerance, assert_images_match};
use crate::common::repo_path;
use crate::render_exact;
use prism::gpu::flatten;

/// The teapot placed `n` times in a row; with `distinct` each placement gets its own
/// (identical) material, so none is shared and every copy is baked into the top level.
fn teapots(n: usize, distinct: bool) -> prism::scene::Scene {
    let file = repo_path("scenes/assets/teapot.obj");
    let mut text = String::from(
        "[camera]\nposition = [0, 6, 14]\nlook_at = [0, 0, 0]\n[[lights]]\ntype = \"point\"\nposition = [5, 9, 6]\n[[lights]]\ntype = \"ambient\"\nintensity = 0.2\n",
    );
    for i in 0..n {
        let material = if distinct { i } else { 0 };
        text += &format!(
            "[materials.m{i}]\ndiffuse = [0.8, 0.5, 0.3]\nspecular = [0.5, 0.5, 0.5]\n[[objects]]\ntype = \"mesh\"\nfile = {:?}\nmaterial = \"m{material}\"\ntranslate = [{}, 0, {}]\nrotate = [0, {}, 0]\nscale = 0.8\n",
            file.display().to_string(),
            ((i % 10) as f64 - (n.min(10) - 1) as f64 / 2.0) * 2.4,
            -2.0 * (i / 10) as f64,
            17 * i
        );
    }
    let dir = std::env::temp_dir();
    prism::scene::parse_str(&text, &dir.join("teapots.toml"), &dir).unwrap()
}

#[test]
fn a_mesh_placed_100_times_costs_one_blas() {
    let one = flatten(&teapots(1, false));
    let shared = teapots(100, false);
    assert_eq!(shared.mesh_instances.len(), 100);
    let instanced = flatten(&shared);
    let baked = flatten(&teapots(100, true));
    assert_eq!(instanced.triangles.len(), one.triangles.len());
    assert_eq!(baked.triangles.len(), 100 * one.triangles.len());
    // A placement adds an instance record (112 bytes), a top-level leaf and its share of
    // the tree: nothing that grows with the mesh, against a whole copy when baked.
    let per_placement = (instanced.buffer_bytes() - one.buffer_bytes()) as f64 / 99.0;
    let per_copy = (baked.buffer_bytes() - one.buffer_bytes()) as f64 / 99.0;
    eprintln!(
        "100 teapots: {} bytes instanced, {} baked ({:.0}x); {per_placement:.0} bytes per extra placement",
        instanced.buffer_bytes(),
        baked.buffer_bytes(),
        baked.buffer_bytes() as f64 / instanced.buffer_bytes() as f64
    );
    assert!(
        per_placement < 1e-3 * per_copy,
        "{per_placement} bytes per placement, {per_copy} per copy"
    );
}

#[test]
fn instances_render_like_copies() {
    let Some(a) = render_exact(&teapots(3, false), 96) else {
        return;
    };
    let b = render_exact(&teapots(3, true), 96).unwrap();
    let (a, b) = (a.mean(), b.mean());
    let lit = a.iter().filter(|c| c[0] > 0.05).count();
    assert!(
        lit > 500,
        "the teapots should fill part of the view ({lit} pixels)"
    );
    // Only f32 rounding differs (vertices moved on the GPU instead of in f64 on the host).
    // Measured RMSE 2.56e-6, largest difference 8.1e-5, no pixel off by more than 0.01.
    let d = assert_images_match(
        "instances-vs-copies",
        &Producer::of(crate::gpu().unwrap()),
        96,
        96,
        &a,
        &b,
        Tolerance::Close {
            rmse: 1e-5,
            max_abs: 3e-4,
        },
    );
    eprintln!("instanced vs copies: {d:?}");
}

/// The teapot written as a glTF file whose three nodes place it: naming one mesh three
/// times (`shared`, instanced) or three meshes over the same accessors (flattened).
fn gltf_teapots(shared: bool) -> prism::scene::Scene {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj(repo_path("scenes/assets/teapot.obj"), &options).unwrap();
    let (mut positions, mut indices) = (Vec::new(), Vec::new());
    for m in &models {
        let base = positions.len() as u32 / 3;
        positions.extend(m.mesh.positions.iter().map(|&p| p as f32));
        indices.extend(m.mesh.indices.iter().map(|i| i + base));
    }
    let (lo, hi) = positions
        .chunks(3)
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])],
                [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])],
            )
        });
    let mut bin: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    let index_offset = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let dir = crate::common::scratch_dir(
        "instances",
        if shared { "gltf_shared" } else { "gltf_flat" },
    );
    std::fs::write(dir.join("teapots.bin"), &bin).unwrap();
    let mesh = r#"{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}"#;
    let (meshes, ids) = if shared {
        (format!("[{mesh}]"), [0, 0, 0])
    } else {
        (format!("[{mesh}, {mesh}, {mesh}]"), [0, 1, 2])
    };
    let json = format!(
        r#"{{"asset": {{"version": "2.0"}}, "scenes": [{{"nodes": [0, 1, 2]}}],
        "nodes": [{{"mesh": {}, "translation": [-2.4, 0, 0]}}, {{"mesh": {}, "rotation": [0, 0.3826834, 0, 0.9238795]}},
                  {{"mesh": {}, "translation": [2.4, 0, -1], "scale": [0.8, 0.8, 0.8]}}],
        "meshes": {meshes},
        "buffers": [{{"uri": "teapots.bin", "byteLength": {}}}],
        "bufferViews": [{{"buffer": 0, "byteLength": {index_offset}}}, {{"buffer": 0, "byteOffset": {index_offset}, "byteLength": {}}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": {}, "type": "VEC3", "min": {lo:?}, "max": {hi:?}}},
                      {{"bufferView": 1, "componentType": 5125, "count": {}, "type": "SCALAR"}}]}}"#,
        ids[0],
        ids[1],
        ids[2],
        bin.len(),
        4 * indices.len(),
        positions.len() / 3,
        indices.len()
    );
    std::fs::write(dir.join("teapots.gltf"), json).unwrap();
    let text = "[camera]\nposition = [0, 6, 14]\nlook_at = [0, 0, 0]\n[[lights]]\ntype = \"point\"\nposition = [5, 9, 6]\n[[lights]]\ntype = \"ambient\"\nintensity = 0.2\n[[objects]]\ntype = \"mesh\"\nfile = \"teapots.gltf\"\nscale = 0.8\n";
    prism::scene::parse_str(text, &dir.join("scene.toml"), &dir).unwrap()
}

#[test]
fn a_gltf_mesh_named_by_several_nodes_renders_as_its_flattened_copies() {
    let (shared, flat) = (gltf_teapots(true), gltf_teapots(false));
    assert_eq!(
        (shared.instanced_meshes.len(), shared.mesh_instances.len()),
        (1, 3)
    );
    assert_eq!((flat.meshes.len(), flat.mesh_instances.len()), (1, 0));
    assert_eq!(
        shared.instanced_meshes[0].triangles.len() * 3,
        flat.meshes[0].triangles.len()
    );
    let Some(a) = render_exact(&shared, 96) else {
        return;
    };
    let b = render_exact(&flat, 96).unwrap();
    let (a, b) = (a.mean(), b.mean());
    let lit = a.iter().filter(|c| c[0] > 0.05).count();
    assert!(
        lit > 500,
        "the teapots fill part of the view ({lit} pixels)"
    );
    // The same f32 rounding as instances_render_like_copies, with the same bounds.
    assert_images_match(
        "gltf-instances-vs-flattened",
        &Producer::of(crate::gpu().unwrap()),
        96,
        96,
        &a,
        &b,
        Tolerance::Close {
            rmse: 1e-5,
            max_abs: 3e-4,
        },
    );
}
