//! PLY meshes through the scene loader: the bunny and the teapot written as PLY (ASCII,
//! binary little and big endian, by a writer here that shares nothing with the reader)
//! load exactly as their OBJ files do, placed, instanced and smoothed the same; bad PLY
//! files are refused with the file and the place in it.

mod common;

use common::*;
use std::path::Path;

/// `obj` (read by tobj as the loader reads it) as a PLY file in `format`, every number
/// as a double so each loads to the same bits as from the OBJ.
fn obj_as_ply(obj: &Path, format: &str) -> Vec<u8> {
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj(obj, &options).unwrap();
    // One vertex list: the models' vertices in order, their indices offset.
    let (mut positions, mut normals, mut faces) = (Vec::new(), Vec::new(), Vec::new());
    for m in &models {
        let base = (positions.len() / 3) as u32;
        positions.extend_from_slice(&m.mesh.positions);
        normals.extend_from_slice(&m.mesh.normals);
        faces.extend(
            m.mesh
                .indices
                .chunks(3)
                .map(|f| f.iter().map(|i| base + i).collect::<Vec<_>>()),
        );
    }
    let has_normals = normals.len() == positions.len();
    let vertex_count = positions.len() / 3;
    let mut out = format!(
        "ply\nformat {format} 1.0\ncomment written by tests/ply.rs from {}\nelement vertex {vertex_count}\nproperty double x\nproperty double y\nproperty double z\n{}element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        obj.display(),
        if has_normals {
            "property double nx\nproperty double ny\nproperty double nz\n"
        } else {
            ""
        },
        faces.len()
    )
    .into_bytes();
    let vertex = |i: usize| {
        let mut v = positions[3 * i..3 * i + 3].to_vec();
        if has_normals {
            v.extend_from_slice(&normals[3 * i..3 * i + 3]);
        }
        v
    };
    match format {
        "ascii" => {
            for i in 0..vertex_count {
                // Rust prints the shortest decimal that reads back to the same f64.
                let words: Vec<String> = vertex(i).iter().map(ToString::to_string).collect();
                out.extend_from_slice(format!("{}\n", words.join(" ")).as_bytes());
            }
            for f in &faces {
                let words: Vec<String> = f.iter().map(ToString::to_string).collect();
                out.extend_from_slice(format!("{} {}\n", f.len(), words.join(" ")).as_bytes());
            }
        }
        _ => {
            let big = format == "binary_big_endian";
            for i in 0..vertex_count {
                for x in vertex(i) {
                    out.extend_from_slice(&if big {
                        x.to_be_bytes()
                    } else {
                        x.to_le_bytes()
                    });
                }
            }
            for f in &faces {
                out.push(f.len() as u8);
                for i in f {
                    out.extend_from_slice(&if big {
                        i.to_be_bytes()
                    } else {
                        i.to_le_bytes()
                    });
                }
            }
        }
    }
    out
}

/// A scene placing `file` twice (instanced) and once more with another transform (so the
/// placed path is taken too), smooth or not.
fn scene(file: &str, smooth: bool) -> String {
    format!(
        "[materials.m]\ndiffuse = [0.7, 0.6, 0.5]\n\
         [[objects]]\ntype = \"mesh\"\nfile = \"{file}\"\nmaterial = \"m\"\nsmooth = {smooth}\nscale = 0.3\n\
         [[objects]]\ntype = \"mesh\"\nfile = \"{file}\"\nmaterial = \"m\"\nsmooth = {smooth}\ntranslate = [2, 0, 0]\n\
         [[objects]]\ntype = \"mesh\"\nfile = \"{file}\"\nmaterial = \"m\"\nsmooth = {}\nrotate = [0, 30, 0]\nscale = [1, 2, 0.5]\n",
        !smooth
    )
}

#[test]
fn bunny_and_teapot_as_ply_load_exactly_as_their_obj_files() {
    let dir = scratch_dir("ply", "same");
    for asset in ["bunny", "teapot"] {
        let obj = repo_path(&format!("scenes/assets/{asset}.obj"));
        std::fs::copy(&obj, dir.join(format!("{asset}.obj"))).unwrap();
        for smooth in [true, false] {
            let from_obj = prism::scene::parse_str(
                &scene(&format!("{asset}.obj"), smooth),
                &dir.join("s.toml"),
                &dir,
            )
            .unwrap();
            for format in ["ascii", "binary_little_endian", "binary_big_endian"] {
                let name = format!("{asset}_{format}.ply");
                std::fs::write(dir.join(&name), obj_as_ply(&obj, format)).unwrap();
                let from_ply =
                    prism::scene::parse_str(&scene(&name, smooth), &dir.join("s.toml"), &dir)
                        .unwrap();
                let what = format!("{asset} as {format}, smooth {smooth}");
                assert!(!from_obj.meshes.is_empty() && !from_obj.instanced_meshes.is_empty());
                assert_eq!(from_ply.meshes, from_obj.meshes, "{what}: placed meshes");
                assert_eq!(
                    from_ply.instanced_meshes, from_obj.instanced_meshes,
                    "{what}: instanced"
                );
                assert_eq!(
                    from_ply.mesh_instances, from_obj.mesh_instances,
                    "{what}: instances"
                );
                assert_eq!(
                    from_ply.dropped_triangles, from_obj.dropped_triangles,
                    "{what}"
                );
                assert_eq!(
                    from_ply.instanced_meshes[0].normals.is_some(),
                    smooth && asset == "teapot",
                    "{what}: the smooth flag keeps the file's normals"
                );
            }
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

/// A bad PLY file named by a scene fails to load with the file, where in it and what is
/// wrong; the CLI exits 2 with that message.
#[test]
fn bad_ply_files_are_refused_with_the_place() {
    let dir = scratch_dir("ply", "bad");
    let cases: &[(&[u8], &str)] = &[
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "13:7: face 0: vertex index 3 is out of range"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0", "byte 119: the file ends inside element vertex"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "the PLY file has no faces"),
        (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\nnan 1 0\n3 0 1 2\n", "vertex 3 is not finite"),
    ];
    for (i, (bytes, message)) in cases.iter().enumerate() {
        let name = format!("bad{i}.ply");
        std::fs::write(dir.join(&name), bytes).unwrap();
        let text = format!("[[objects]]\ntype = \"mesh\"\nfile = \"{name}\"\n");
        let e = prism::scene::parse_str(&text, &dir.join("s.toml"), &dir).unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.contains(&format!("{name}: {message}")),
            "case {i}: expected {name}: {message:?} in {shown}"
        );
        assert_eq!(e.exit_code(), 2, "case {i}");
    }
    // Through the command line: exit 2, the message on stderr, nothing written.
    std::fs::write(
        dir.join("s.toml"),
        "[[objects]]\ntype = \"mesh\"\nfile = \"bad0.ply\"\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_prism"))
        .arg("render")
        .arg(dir.join("s.toml"))
        .arg("-o")
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad0.ply: 13:7: face 0"), "{stderr}");
    assert!(!dir.join("x.png").exists());
    std::fs::remove_dir_all(dir).ok();
}
