//! A bounded mutation fuzzer for the scene parser and the OBJ/MTL and PLY paths (stable Rust; the
//! `cargo fuzz` route needs a nightly toolchain this project does not assume). Every
//! mutated input must load or fail with an error; a panic is a bug. The default run is
//! short; `PRISM_FUZZ_ITERATIONS=200000 cargo test --release --test fuzz` (tools/fuzz.sh)
//! runs longer. Inputs that ever crashed are kept below as regression cases.

mod common;

use common::*;
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Mutations that hit parsers where they break: numbers at the edges of f64/u32, broken
/// tokens, duplicated or dropped lines, and random bytes.
fn mutate(rng: &mut TestRng, text: &str) -> String {
    // Numbers at the edges of f64, u32 and f32, and finite ones that overflow f32 once
    // converted or multiplied (the classes a hostile test once found accepted).
    const EXTREME: &[&str] = &[
        "nan",
        "inf",
        "-inf",
        "1e309",
        "-1e-320",
        "0",
        "-0",
        "4294967296",
        "-1",
        "1e38",
        "1e30",
        "1e20",
        "1e16",
        "1e-30",
        "3.4e38",
        "1e300",
    ];
    const SPLICE: &[&str] = &[
        "[",
        "]",
        "=",
        "\"",
        "[[objects]]",
        "type = \"mesh\"",
        "[[lights]]",
        "{",
        "}",
        ",",
        "\n",
        "#",
        "0x",
        "9999999999999999999999",
        "[1, 2]",
        "[1, 2, 3, 4]",
        "\u{0}",
        "é",
        "[materials.x]",
        "scale = 0",
        "radius = 1e-45",
        "rays = 0",
        "file = \"/dev/null\"",
        // Arrays one too long: a class a hostile test once found accepted.
        ", 7]",
        ", 0.5",
    ];
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.next_u64() % 4 {
        let at = if s.is_empty() {
            0
        } else {
            (rng.next_u64() % s.len() as u64) as usize
        };
        match rng.next_u64() % 5 {
            0 => {
                let end = (at + 1 + (rng.next_u64() % 12) as usize).min(s.len());
                s.drain(at..end);
            }
            1 => {
                let k = (rng.next_u64() % (SPLICE.len() + EXTREME.len()) as u64) as usize;
                let w = SPLICE
                    .get(k)
                    .copied()
                    .unwrap_or_else(|| EXTREME[k - SPLICE.len()]);
                s.splice(at..at, w.chars());
            }
            2 => {
                let end = (at + (rng.next_u64() % 40) as usize).min(s.len());
                let copy: Vec<char> = s[at..end].to_vec();
                s.splice(at..at, copy);
            }
            3 => {
                if at < s.len() {
                    s[at] = char::from_u32((rng.next_u64() % 128) as u32).unwrap_or('?');
                }
            }
            _ => {
                // Replace a number with an extreme one.
                if let Some(p) = s[at..].iter().position(char::is_ascii_digit) {
                    let w = EXTREME[(rng.next_u64() % EXTREME.len() as u64) as usize];
                    s.splice(at + p..at + p + 1, w.chars());
                }
            }
        }
    }
    s.into_iter().collect()
}

/// What a scene that loads promises the GPU (docs/scene-format.md, "Numbers"): every number
/// finite in f32, no colour or light past `MAX_SAMPLE_VALUE`, no light whose radiance at
/// distance 1 is past it, and no material whose chain of `max_depth` bounces is.
fn assert_representable(scene: &prism::scene::Scene, input: &str) {
    use prism::scene::{Light, MAX_SAMPLE_VALUE};
    let limit = MAX_SAMPLE_VALUE as f32;
    let ok = |v: glam::Vec3| v.is_finite() && v.max_element() <= limit;
    for m in &scene.materials {
        for (name, c) in [
            ("diffuse", m.diffuse),
            ("specular", m.specular),
            ("ambient", m.ambient),
            ("reflectivity", m.reflectivity),
            ("transmission", m.transmission),
        ] {
            assert!(ok(c), "{name} {c} accepted in:\n{input}");
        }
        let k = m
            .reflectivity
            .max_element()
            .max(m.transmission.max_element()) as f64;
        assert!(
            k <= 1.0 || k.powi(scene.render.max_depth as i32) <= MAX_SAMPLE_VALUE,
            "a bounce gain {k} over {} bounces accepted in:\n{input}",
            scene.render.max_depth
        );
    }
    for light in &scene.lights {
        let (radiance, attenuation) = match light {
            Light::Point {
                radiance,
                attenuation,
                ..
            }
            | Light::Sphere {
                radiance,
                attenuation,
                ..
            } => (*radiance, *attenuation),
            Light::Ambient { radiance } => (*radiance, glam::Vec3::X),
        };
        assert!(
            ok(radiance),
            "light radiance {radiance} accepted in:\n{input}"
        );
        assert!(
            radiance.max_element() as f64 / attenuation.element_sum() as f64 <= MAX_SAMPLE_VALUE,
            "radiance {radiance} / attenuation {attenuation} accepted in:\n{input}"
        );
    }
    for shape in &scene.shapes {
        let m = shape.render_from_object.as_affine3a();
        assert!(
            m.matrix3.is_finite() && m.translation.is_finite(),
            "a transform that is not finite in f32 accepted in:\n{input}"
        );
    }
}

fn iterations() -> u64 {
    std::env::var("PRISM_FUZZ_ITERATIONS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20000)
}

#[test]
fn mutated_scene_files_never_panic() {
    let dir = std::env::temp_dir().join(format!("prism-fuzz-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let mut seeds: Vec<String> = std::fs::read_dir(repo_path("scenes"))
        .unwrap()
        .filter_map(std::result::Result::ok)
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .map(|e| {
            std::fs::read_to_string(e.path())
                .unwrap()
                .replace("assets/bunny.obj", "tri.obj")
        })
        .collect();
    seeds.sort();
    let mut rng = TestRng::new(0xf022);
    let (mut ok, mut errors) = (0, 0);
    for i in 0..iterations() {
        let input = mutate(&mut rng, &seeds[(i % seeds.len() as u64) as usize]);
        let result = catch_unwind(AssertUnwindSafe(|| {
            prism::scene::parse_str(&input, &dir.join("fuzz.toml"), &dir)
        }));
        match result {
            Ok(Ok(scene)) => {
                ok += 1;
                assert_representable(&scene, &input);
            }
            Ok(Err(e)) => {
                errors += 1;
                let text = e.to_string();
                assert!(!text.is_empty());
                if let prism::Error::Scene { line, column, .. } = e {
                    assert!(line >= 1 && column >= 1, "{text}");
                }
            }
            Err(_) => panic!("the scene parser panicked on input {i}:\n{input}"),
        }
    }
    eprintln!(
        "scene fuzz: {} inputs, {ok} loaded, {errors} rejected, 0 panics",
        iterations()
    );
    assert!(
        ok > 0 && errors > 0,
        "the mutations are too mild or too harsh"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn mutated_obj_and_mtl_files_never_panic() {
    let dir = std::env::temp_dir().join(format!("prism-fuzz-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bunny = std::fs::read_to_string(repo_path("scenes/assets/bunny.obj")).unwrap();
    // A small seed: a slice of the bunny plus normals, texture coordinates and a material.
    let mut seed = String::from("mtllib m.mtl\nusemtl red\n");
    seed.extend(
        bunny
            .lines()
            .filter(|l| l.starts_with("v "))
            .take(60)
            .map(|l| format!("{l}\n")),
    );
    seed.push_str("vn 0 0 1\nvt 0.5 0.5\nf 1/1/1 2/1/1 3/1/1\nf 4 5 6 7\nf 8//1 9//1 10//1\n");
    let mtl_seed = "newmtl red\nKd 0.8 0.1 0.1\nKs 0.5 0.5 0.5\nNs 40\nNi 1.5\nd 0.9\n";
    let scene = "[[objects]]\ntype = \"mesh\"\nfile = \"f.obj\"\n";
    let mut rng = TestRng::new(0x0b1);
    let (mut ok, mut errors) = (0, 0);
    for i in 0..iterations() / 2 {
        let obj = mutate(&mut rng, &seed);
        let mtl = if i % 3 == 0 {
            mutate(&mut rng, mtl_seed)
        } else {
            mtl_seed.to_string()
        };
        std::fs::write(dir.join("f.obj"), &obj).unwrap();
        std::fs::write(dir.join("m.mtl"), &mtl).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            prism::scene::parse_str(scene, &dir.join("s.toml"), &dir)
        }));
        match result {
            Ok(Ok(s)) => {
                ok += 1;
                // What loads must be finite: no NaN vertex survives into the scene.
                assert!(
                    s.meshes
                        .iter()
                        .flat_map(|m| &m.positions)
                        .all(|p| p.is_finite())
                        || s.dropped_triangles > 0
                );
            }
            Ok(Err(_)) => errors += 1,
            Err(_) => panic!("the OBJ path panicked on input {i}:\n{obj}\n--- mtl ---\n{mtl}"),
        }
    }
    eprintln!(
        "OBJ fuzz: {} inputs, {ok} loaded, {errors} rejected, 0 panics",
        iterations() / 2
    );
    assert!(ok > 0 && errors > 0);
    std::fs::remove_dir_all(dir).ok();
}

/// PLY files, ASCII mutated like the other text formats and binary damaged byte by byte
/// (flipped, dropped, duplicated, cut short), go through the whole mesh path: each loads
/// or fails with an error that says where (line:column or byte); nothing panics.
#[test]
fn mutated_ply_files_never_panic() {
    let dir = std::env::temp_dir().join(format!("prism-fuzz-ply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bunny = std::fs::read_to_string(repo_path("scenes/assets/bunny.obj")).unwrap();
    let vertices: Vec<&str> = bunny
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .take(40)
        .collect();
    let header = |format: &str, faces: usize| {
        format!(
            "ply\nformat {format} 1.0\ncomment fuzz seed\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float s\nproperty float t\nelement face {faces}\nproperty uchar flags\nproperty list uchar int vertex_indices\nend_header\n",
            vertices.len()
        )
    };
    let faces: Vec<Vec<i32>> = (0..12)
        .map(|k| (0..3 + k % 3).map(|j| (k * 3 + j) % 40).collect())
        .collect();
    let mut ascii = header("ascii", faces.len());
    for v in &vertices {
        ascii.push_str(&format!("{v} 0.25 0.75\n"));
    }
    for f in &faces {
        let list: Vec<String> = f.iter().map(ToString::to_string).collect();
        ascii.push_str(&format!("7 {} {}\n", f.len(), list.join(" ")));
    }
    let mut binary = header("binary_little_endian", faces.len()).into_bytes();
    for v in &vertices {
        for c in v
            .split_whitespace()
            .map(|c| c.parse::<f32>().unwrap())
            .chain([0.25, 0.75])
        {
            binary.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in &faces {
        binary.extend_from_slice(&[7, f.len() as u8]);
        for i in f {
            binary.extend_from_slice(&i.to_le_bytes());
        }
    }
    let scene = "[[objects]]\ntype = \"mesh\"\nfile = \"f.ply\"\n";
    // Both seeds load as they are.
    for seed in [ascii.as_bytes(), &binary[..]] {
        std::fs::write(dir.join("f.ply"), seed).unwrap();
        let s = prism::scene::parse_str(scene, &dir.join("s.toml"), &dir).unwrap();
        assert_eq!(s.meshes[0].triangles.len(), 12 + 4 * 2 + 4, "fanned faces");
    }
    let mut rng = TestRng::new(0x91e);
    let (mut ok, mut errors) = (0, 0);
    for i in 0..iterations() / 2 {
        let input: Vec<u8> = if i % 2 == 0 {
            mutate(&mut rng, &ascii).into_bytes()
        } else {
            let mut b = binary.clone();
            for _ in 0..1 + rng.next_u64() % 3 {
                if b.is_empty() {
                    break;
                }
                let at = (rng.next_u64() % b.len() as u64) as usize;
                match rng.next_u64() % 4 {
                    0 => b[at] ^= 1 << (rng.next_u64() % 8),
                    1 => {
                        b.remove(at);
                    }
                    2 => {
                        let end = (at + 1 + (rng.next_u64() % 16) as usize).min(b.len());
                        let span = b[at..end].to_vec();
                        b.splice(at..at, span);
                    }
                    _ => b.truncate(at),
                }
            }
            b
        };
        std::fs::write(dir.join("f.ply"), &input).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            prism::scene::parse_str(scene, &dir.join("s.toml"), &dir)
        }));
        match result {
            Ok(Ok(s)) => {
                ok += 1;
                assert!(
                    s.meshes
                        .iter()
                        .flat_map(|m| &m.positions)
                        .all(|p| p.is_finite())
                );
            }
            Ok(Err(e)) => {
                errors += 1;
                // The reader's errors say where; the mesh checks after it name the vertex
                // or say all faces were dropped.
                let text = e.to_string();
                let located = text.split("f.ply: ").nth(1).is_some_and(|m| {
                    let place = m.split(": ").next().unwrap_or("");
                    let numbers = place.strip_prefix("byte ").unwrap_or(place);
                    numbers.split(':').all(|n| n.parse::<u64>().is_ok())
                        || m.starts_with("vertex ")
                        || m.starts_with("a texture coordinate")
                        || m.starts_with("all ")
                        || m.starts_with("the PLY file has no faces")
                });
                assert!(located, "{text}");
            }
            Err(_) => panic!(
                "the PLY path panicked on input {i}:\n{}",
                String::from_utf8_lossy(&input)
            ),
        }
    }
    eprintln!(
        "PLY fuzz: {} inputs, {ok} loaded, {errors} rejected, 0 panics",
        iterations() / 2
    );
    assert!(ok > 0 && errors > 0);
    std::fs::remove_dir_all(dir).ok();
}

/// Checkpoints and partials damaged every way a copy or a disk can damage them (bits
/// flipped, bytes dropped, spans duplicated, the file cut short) never load: the CRC-32
/// over the whole file (src/render/checkpoint.rs) refuses them, and nothing panics.
#[test]
fn damaged_checkpoints_never_load() {
    use prism::render::checkpoint::{Checkpoint, RenderIdentity};
    let dir = std::env::temp_dir().join(format!("prism-fuzz-ck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = TestRng::new(0xc4ec);
    let pixels = 5 * 3;
    let original = Checkpoint {
        identity: RenderIdentity {
            key: 1,
            scene_key: 2,
            settings: "size 9x7|seed 3".into(),
        },
        width: 9,
        height: 7,
        sample_begin: 4,
        samples_done: 8,
        region: [2, 3, 5, 3],
        spp: 16,
        seconds: 1.5,
        rays: Default::default(),
        sum: (0..pixels).map(|i| [i as f32, 1.0, 2.0, 4.0]).collect(),
        sum_sq: vec![[1.0, 2.0, 3.0, 4.0]; pixels],
        sum_odd: vec![[0.5, 0.5, 1.0, 2.0]; pixels],
        sequence: true,
    };
    let path = dir.join("ck.prism");
    original.save(&path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    for i in 0..iterations() / 10 {
        let mut bad = bytes.clone();
        for _ in 0..1 + rng.next_u64() % 3 {
            let at = (rng.next_u64() % bad.len().max(1) as u64) as usize;
            match rng.next_u64() % 4 {
                0 => bad[at] ^= 1 << (rng.next_u64() % 8),
                1 => {
                    bad.remove(at);
                }
                2 => {
                    let end = (at + 1 + (rng.next_u64() % 16) as usize).min(bad.len());
                    let span = bad[at..end].to_vec();
                    bad.splice(at..at, span);
                }
                _ => bad.truncate(at),
            }
            if bad.is_empty() {
                break;
            }
        }
        if bad == bytes {
            continue;
        }
        let damaged = dir.join("damaged.prism");
        std::fs::write(&damaged, &bad).unwrap();
        let loaded = catch_unwind(|| Checkpoint::load(&damaged));
        match loaded {
            Err(_) => panic!("Checkpoint::load panicked on damaged input {i}"),
            Ok(Ok(c)) => panic!("damaged input {i} loaded: {c:?}"),
            Ok(Err(e)) => assert_eq!(e.exit_code(), 2, "{e}"),
        }
    }
    std::fs::remove_dir_all(dir).ok();
}
