//! Bad scene input: each case gets its expected message (with file:line:column where the
//! file has one) and exit code 2 from the CLI, before any GPU is touched.

mod common;

use common::{RunBounded, scratch_dir};
use std::path::PathBuf;
use std::process::Command;

struct Case {
    name: &'static str,
    scene: &'static str,
    /// Extra files beside the scene: (name, contents).
    files: &'static [(&'static str, &'static str)],
    /// Substrings the error must contain, the location first.
    expect: &'static [&'static str],
}

const CASES: &[Case] = &[
    Case {
        name: "near-miss field name",
        scene: "[[lights]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensty = 2\n",
        files: &[],
        expect: &[
            "scene.toml:4:1",
            "unknown field `intensty`",
            "did you mean `intensity`?",
        ],
    },
    Case {
        name: "duplicate key",
        scene: "[camera]\nfov_deg = 40\nfov_deg = 50\n",
        files: &[],
        expect: &["scene.toml:3:1", "duplicate key `fov_deg`"],
    },
    Case {
        name: "fraction for a whole number",
        scene: "[render]\nspp = 2.5\n",
        files: &[],
        expect: &["scene.toml:2:7", "expected a whole number ≥ 0"],
    },
    Case {
        name: "keyframe looking at itself",
        scene: "[animation]\nframes = 2\n[[animation.camera]]\nframe = 0\nposition = [0, 1, 5]\nlook_at = [0, 1, 5]\n",
        files: &[],
        expect: &[
            "scene.toml:6:11",
            "animation.camera[0]: look_at must differ from position",
        ],
    },
    Case {
        name: "mtllib naming a folder",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n",
        files: &[
            ("m.obj", "mtllib sub\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
            ("sub/keep", ""),
        ],
        expect: &[
            "sub: named by `mtllib` in",
            "is a folder; expected an .mtl file",
        ],
    },
    Case {
        name: "MTL colour past f32",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n",
        files: &[
            (
                "m.obj",
                "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
            ),
            ("m.mtl", "newmtl a\nKd 1e300 0 0\n"),
        ],
        expect: &["m.mtl: line 2: `Kd` 1e300 is past ±1e15"],
    },
    Case {
        name: "colour with a fourth number",
        scene: "[materials.red]\ndiffuse = [0.8, 0.15, 0.1, 0.5]\n",
        files: &[],
        expect: &["scene.toml:2:11", "expected an array of 3 numbers", "got 4"],
    },
    Case {
        name: "colour with a string in it",
        scene: "[[lights]]\ntype = \"point\"\nposition = [0, 5, 0]\ncolor = [1, 1, 1, \"alpha\"]\n",
        files: &[],
        expect: &[
            "scene.toml:4:19",
            "invalid type: string \"alpha\", expected a number",
        ],
    },
    Case {
        name: "normal with four numbers",
        scene: "[[objects]]\ntype = \"plane\"\nnormal = [0, 0, 0, 1]\n",
        files: &[],
        expect: &["scene.toml:3:10", "expected an array of 3 numbers", "got 4"],
    },
    Case {
        name: "position with two numbers",
        scene: "[[objects]]\ntype = \"sphere\"\ncenter = [1, 0]\n",
        files: &[],
        expect: &["scene.toml:3:10", "expected an array of 3 numbers", "got 2"],
    },
    Case {
        name: "texture repeat with three numbers",
        scene: "[materials.t]\ntexture = { type = \"checker\", repeat = [1, 2, 3] }\n",
        files: &[],
        expect: &["scene.toml:2:40", "expected an array of 2 numbers", "got 3"],
    },
    Case {
        name: "attenuation that divides by 1e-30",
        scene: "[[lights]]\ntype = \"point\"\nposition = [0, 5, 0]\nattenuation = [0, 0, 1e-30]\n",
        files: &[],
        expect: &[
            "scene.toml:4:15",
            "lights[0].attenuation: [0, 0, 1e-30] divides the light's colour × intensity (1) by 1e-30 at distance 1, giving 1e30, past 1e15",
        ],
    },
    Case {
        name: "colour × intensity past f32",
        scene: "[[lights]]\ntype = \"point\"\nposition = [0, 5, 0]\ncolor = [1e10, 1, 1]\nintensity = 1e10\n",
        files: &[],
        expect: &[
            "scene.toml:5:13",
            "lights[0].intensity: colour × intensity = 1e20, past 1e15",
        ],
    },
    Case {
        name: "colour past the brightest sample",
        scene: "[materials.m]\ndiffuse = [1e20, 0, 0]\n",
        files: &[],
        expect: &[
            "scene.toml:2:11",
            "materials.m.diffuse: 1e20 is past 1e15, the brightest value a sample may carry",
        ],
    },
    Case {
        name: "colour beyond f32",
        scene: "[[lights]]\ntype = \"point\"\nposition = [0, 5, 0]\ncolor = [1e38, 1, 1]\nintensity = 1e38\n",
        files: &[],
        expect: &["scene.toml:4:9", "lights[0].color: 1e38 is beyond ±1e30"],
    },
    Case {
        name: "reflectivity compounding past f32",
        scene: "[render]\nmax_depth = 16\n[materials.m]\nreflectivity = [1e30, 0, 0]\n",
        files: &[],
        expect: &[
            "scene.toml:4:16",
            "materials.m.reflectivity: 1e30 over render.max_depth = 16 bounces",
            "keep it at most 8.659643",
        ],
    },
    Case {
        name: "too many bounces",
        scene: "[render]\nmax_depth = 17\n",
        files: &[],
        expect: &[
            "scene.toml:2:13",
            "render.max_depth: expected 0..=16 with the whitted integrator, got 17",
        ],
    },
    Case {
        name: "transmission compounding past f32",
        scene: "[materials.m]\ntransmission = [1e30, 1, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:2:16",
            "materials.m.transmission: 1e30 over render.max_depth = 3 bounces multiplies a sample by up to 1e90",
        ],
    },
    Case {
        name: "wood frequency past the lattice",
        scene: "[materials.m]\ntexture = { type = \"wood\", frequency = 1e30 }\n",
        files: &[],
        expect: &[
            "scene.toml:2:40",
            "materials.m.texture.frequency: expected a number in (0, 1e6]",
            "got 1e30",
        ],
    },
    Case {
        name: "bump frequency past the lattice",
        scene: "[materials.m]\nbump = { frequency = 1e7 }\n",
        files: &[],
        expect: &[
            "scene.toml:2:22",
            "materials.m.bump.frequency: expected a number in (0, 1e6]",
            "got 1e7",
        ],
    },
    Case {
        name: "scale beyond f32",
        scene: "[[objects]]\ntype = \"sphere\"\nscale = [1e300, 1, 1]\n",
        files: &[],
        expect: &["scene.toml:3:9", "got [1e300, 1, 1]"],
    },
    Case {
        name: "position beyond f32",
        scene: "[[objects]]\ntype = \"sphere\"\ncenter = [1e35, 0, 0]\n",
        files: &[],
        expect: &[
            "scene.toml:3:10",
            "objects[0] (sphere).center: 1e35 is beyond ±1e30",
        ],
    },
    Case {
        name: "unknown field",
        scene: "[camera]\nposition = [0, 0, 5]\nzoom = 2\n",
        files: &[],
        expect: &["scene.toml:3:1", "unknown field `zoom`", "expected one of"],
    },
    Case {
        name: "wrong type",
        scene: "[camera]\nfov_deg = \"wide\"\n",
        files: &[],
        expect: &[
            "scene.toml:2:11",
            "invalid type: string \"wide\", expected a number",
        ],
    },
    Case {
        name: "malformed TOML",
        scene: "[camera\nfov_deg = 40\n",
        files: &[],
        expect: &["scene.toml:1:8"],
    },
    Case {
        name: "NaN",
        scene: "[[objects]]\ntype = \"sphere\"\ncenter = [0, nan, 0]\n",
        files: &[],
        expect: &[
            "scene.toml:3:10",
            "objects[0] (sphere).center: expected finite numbers",
        ],
    },
    Case {
        name: "torus tube wider than its ring",
        scene: "[[objects]]\ntype = \"torus\"\nmajor_radius = 1\nminor_radius = 1.5\n",
        files: &[],
        expect: &[
            "scene.toml:4:16",
            "minor_radius: expected a tube radius in [0.001 × major_radius, major_radius] = [0.001, 1], got 1.5",
        ],
    },
    Case {
        name: "ground sphere beyond the largest size",
        scene: "[[objects]]\ntype = \"sphere\"\ncenter = [0, -1e20, 0]\nradius = 1e20\n",
        files: &[],
        expect: &[
            "scene.toml:4:10",
            "objects[0] (sphere).radius: the shape's size in the world (radius × scale, per axis) is 1e20; its f32 geometry holds sizes in [1e-30, 1e18]",
        ],
    },
    Case {
        name: "box scaled beyond the largest size",
        scene: "[[objects]]\ntype = \"box\"\nscale = [1, 2e18, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:3:9",
            "objects[0] (box).scale: the shape's size in the world (radius × scale, per axis) is 2e18",
        ],
    },
    Case {
        name: "sphere below the smallest size",
        scene: "[[objects]]\ntype = \"sphere\"\nradius = 1e-20\nscale = 1e-20\n",
        files: &[],
        expect: &[
            "scene.toml:3:10",
            "is 1e-40; its f32 geometry holds sizes in [1e-30, 1e18]",
        ],
    },
    Case {
        name: "torus field on a sphere",
        scene: "[[objects]]\ntype = \"sphere\"\nminor_radius = 0.2\n",
        files: &[],
        expect: &[
            "scene.toml:3:16",
            "field `minor_radius` does not apply to this type",
        ],
    },
    Case {
        name: "unknown texture type",
        scene: "[materials.m.texture]\ntype = \"plaid\"\n",
        files: &[],
        expect: &["scene.toml:2:8", "unknown variant `plaid`", "checker"],
    },
    Case {
        name: "texture octaves out of range",
        scene: "[materials.m.texture]\ntype = \"marble\"\noctaves = 40\n",
        files: &[],
        expect: &["scene.toml:3:11", "octaves: expected 1 to 8, got 40"],
    },
    Case {
        name: "ambient beside a texture",
        scene: "[materials.m]\nambient = [1, 0, 0]\n[materials.m.texture]\ntype = \"checker\"\n",
        files: &[],
        expect: &[
            "scene.toml:2:11",
            "takes its ambient colour from the texture",
        ],
    },
    Case {
        name: "missing image file",
        scene: "[materials.m.texture]\ntype = \"image\"\nfile = \"nope.png\"\n",
        files: &[],
        expect: &[
            "scene.toml:3:8",
            "materials.m.texture.file: cannot read",
            "nope.png",
        ],
    },
    Case {
        name: "image that is not an image",
        scene: "[materials.m.texture]\ntype = \"image\"\nfile = \"bad.png\"\n",
        files: &[("bad.png", "hello")],
        expect: &["scene.toml:3:8", "bad.png: not a readable PNG/JPEG image"],
    },
    Case {
        name: "image texture without a file",
        scene: "[materials.m.texture]\ntype = \"image\"\n",
        files: &[],
        expect: &["scene.toml:1:1", "an image texture needs `file`"],
    },
    Case {
        name: "file on a procedural texture",
        scene: "[materials.m.texture]\ntype = \"checker\"\nfile = \"a.png\"\n",
        files: &[],
        expect: &[
            "scene.toml:3:8",
            "only image textures (type = \"image\") read files",
        ],
    },
    Case {
        name: "procedural normal map",
        scene: "[materials.m.normal_map]\ntype = \"checker\"\n",
        files: &[],
        expect: &["scene.toml:1:1", "a normal map is an image"],
    },
    Case {
        name: "strength on a colour texture",
        scene: "[materials.m.texture]\ntype = \"checker\"\nstrength = 2\n",
        files: &[],
        expect: &["scene.toml:3:12", "only normal maps have a strength"],
    },
    Case {
        name: "bumps and a normal map",
        scene: "[materials.m.bump]\nfrequency = 2\n[materials.m.normal_map]\ntype = \"image\"\nfile = \"n.png\"\n",
        files: &[],
        expect: &["scene.toml:3:1", "either bumps or a normal map, not both"],
    },
    Case {
        name: "negative radius",
        scene: "[[objects]]\ntype = \"sphere\"\nradius = -1.5\n",
        files: &[],
        expect: &["scene.toml:3:10", "radius: expected a radius > 0, got -1.5"],
    },
    Case {
        name: "field of another type",
        scene: "[[objects]]\ntype = \"box\"\nradius = 2\n",
        files: &[],
        expect: &[
            "scene.toml:3:10",
            "field `radius` does not apply to this type",
        ],
    },
    Case {
        name: "plane field on a quad",
        scene: "[[objects]]\ntype = \"quad\"\nnormal = [0, 0, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:3:10",
            "field `normal` does not apply to this type (its own fields: none",
        ],
    },
    Case {
        name: "quad scaled to zero",
        scene: "[[objects]]\ntype = \"quad\"\nscale = [1, 0, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:3:9",
            "(quad).scale",
            "a zero factor makes the transform singular",
        ],
    },
    Case {
        name: "unknown object type",
        scene: "[[objects]]\ntype = \"cone\"\n",
        files: &[],
        expect: &["scene.toml:2:8", "unknown variant `cone`"],
    },
    Case {
        name: "unknown material",
        scene: "[materials.red]\n[[objects]]\ntype = \"sphere\"\nmaterial = \"blue\"\n",
        files: &[],
        expect: &[
            "scene.toml:4:12",
            "unknown material \"blue\" (defined: red)",
        ],
    },
    Case {
        name: "zero spp",
        scene: "[render]\nspp = 0\n",
        files: &[],
        expect: &["scene.toml:2:7", "render.spp: expected at least 1"],
    },
    Case {
        name: "zero image size",
        scene: "[camera]\nheight = 0\n",
        files: &[],
        expect: &[
            "scene.toml:2:10",
            "camera.height: expected 1..=16384, got 0",
        ],
    },
    Case {
        name: "negative image size",
        scene: "[camera]\nwidth = -4\n",
        files: &[],
        expect: &["scene.toml:2:9", "expected a whole number ≥ 0"],
    },
    Case {
        name: "singular transform",
        scene: "[[objects]]\ntype = \"box\"\nscale = [1, 0, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:3:9",
            "scale: expected factors of magnitude 1e-30 ..= 1e30 (a zero factor makes the transform singular",
        ],
    },
    Case {
        name: "degenerate camera",
        scene: "[camera]\nposition = [0, 5, 0]\nlook_at = [0, 0, 0]\n",
        files: &[],
        expect: &["camera.up: must not be parallel to the view direction"],
    },
    Case {
        name: "missing mesh file",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"nothere.obj\"\n",
        files: &[],
        expect: &["scene.toml:3:8", "cannot read", "nothere.obj"],
    },
    Case {
        name: "OBJ with no faces",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"empty.obj\"\n",
        files: &[("empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n")],
        expect: &["empty.obj: the OBJ file has no faces"],
    },
    Case {
        name: "OBJ with only degenerate faces",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"flat.obj\"\n",
        files: &[("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")],
        expect: &["flat.obj: all 1 faces are degenerate"],
    },
    Case {
        // Found by tests/fuzz.rs: tobj panicked on a colour line with one number.
        name: "MTL colour with too few numbers",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"m.obj\"\n",
        files: &[
            (
                "m.obj",
                "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
            ),
            ("m.mtl", "newmtl a\nKd 0.5\n"),
        ],
        expect: &["m.mtl: line 2: `Kd` needs three numbers (r g b)"],
    },
    Case {
        name: "OBJ with a NaN vertex",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"nan.obj\"\n",
        files: &[("nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n")],
        expect: &["nan.obj: vertex 2 is not finite (1 NaN 0)"],
    },
    Case {
        name: "OBJ index out of range",
        scene: "[[objects]]\ntype = \"mesh\"\nfile = \"bad.obj\"\n",
        files: &[("bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")],
        expect: &["bad.obj: not a valid OBJ file"],
    },
    Case {
        name: "environment beside a background",
        scene: "[render]\nbackground = [1, 1, 1]\n[environment]\ncolor = [1, 1, 1]\n",
        files: &[],
        expect: &[
            "scene.toml:2:14",
            "render.background: the scene has an [environment]",
        ],
    },
    Case {
        name: "environment colour and image",
        scene: "[environment]\ncolor = [1, 1, 1]\nimage = \"sky.hdr\"\n",
        files: &[],
        expect: &["scene.toml:3:9", "give a colour or an image, not both"],
    },
    Case {
        name: "empty environment",
        scene: "[environment]\nintensity = 2\n",
        files: &[],
        expect: &["scene.toml:1:1", "expected `color = [r, g, b]` or `image"],
    },
    Case {
        name: "environment image missing",
        scene: "[environment]\nimage = \"nowhere.exr\"\n",
        files: &[],
        expect: &[
            "scene.toml:2:9",
            "environment.image: cannot read",
            "nowhere.exr",
        ],
    },
    Case {
        name: "environment image not an image",
        scene: "[environment]\nimage = \"sky.exr\"\n",
        files: &[("sky.exr", "plain text")],
        expect: &[
            "scene.toml:2:9",
            "sky.exr: not an EXR or Radiance HDR image",
        ],
    },
    Case {
        name: "environment negative intensity",
        scene: "[environment]\ncolor = [1, 1, 1]\nintensity = -1\n",
        files: &[],
        expect: &[
            "scene.toml:3:13",
            "environment.intensity: expected a number ≥ 0",
        ],
    },
    Case {
        name: "turning a constant environment",
        scene: "[environment]\ncolor = [1, 1, 1]\nrotation_deg = 30\n",
        files: &[],
        expect: &["environment.rotation_deg: a constant colour looks the same turned"],
    },
    Case {
        name: "path sampling without the path integrator",
        scene: "[render]\npath_sampling = \"light\"\n",
        files: &[],
        expect: &[
            "scene.toml:2:17",
            "render.path_sampling: only the path integrator",
        ],
    },
];

fn case_dir(name: &str) -> PathBuf {
    scratch_dir("scene-errors", name)
}

#[test]
fn bad_scenes_fail_with_location_message_and_exit_code_2() {
    let mut failures = Vec::new();
    for case in CASES {
        let dir = case_dir(case.name);
        std::fs::write(dir.join("scene.toml"), case.scene).unwrap();
        for (name, text) in case.files {
            let path = dir.join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, text).unwrap();
        }
        let out_png = dir.join("out.png");
        let out = Command::new(env!("CARGO_BIN_EXE_prism"))
            .args(["render", "scene.toml", "-o", "out.png"])
            .current_dir(&dir)
            .output_within(120);
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.code() != Some(2) {
            failures.push(format!(
                "{}: exit {:?}, stderr: {stderr}",
                case.name,
                out.status.code()
            ));
        }
        for e in case.expect {
            if !stderr.contains(e) {
                failures.push(format!("{}: stderr lacks {e:?}: {stderr}", case.name));
            }
        }
        if stderr.contains("panicked") {
            failures.push(format!("{}: panicked: {stderr}", case.name));
        }
        if out_png.exists() {
            failures.push(format!("{}: an output file was written", case.name));
        }
        std::fs::remove_dir_all(&dir).ok();
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn missing_scene_file_is_reported() {
    let out = Command::new(env!("CARGO_BIN_EXE_prism"))
        .args(["render", "/nonexistent/scene.toml", "-o", "/tmp/x.png"])
        .output_within(120);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("/nonexistent/scene.toml") && stderr.contains("No such file"),
        "{stderr}"
    );
}

#[test]
fn every_scene_in_scenes_folder_loads() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            prism::scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 2);
}

#[test]
fn the_no_lights_warning_knows_what_else_lights_a_path_traced_scene() {
    let dir = case_dir("lit without lights");
    image::Rgb32FImage::from_pixel(4, 2, image::Rgb([1.0, 1.0, 1.0]))
        .save(dir.join("sky.exr"))
        .unwrap();
    let warnings = |render: &str, environment: &str| {
        let text = format!("[render]\n{render}\n{environment}\n[[objects]]\ntype = \"sphere\"\n");
        prism::scene::parse_str(&text, &dir.join("scene.toml"), &dir)
            .unwrap_or_else(|e| panic!("{e}"))
            .warnings
            .join("; ")
    };
    let sky = "[environment]\nimage = \"sky.exr\"";
    assert!(
        warnings("", sky).contains("no lights"),
        "Whitted: the image lights nothing"
    );
    assert_eq!(warnings("integrator = \"path\"", sky), "");
    assert_eq!(
        warnings("integrator = \"path\"\nbackground = [1, 1, 1]", ""),
        ""
    );
    assert!(warnings("integrator = \"path\"", "").contains("no lights"));
    assert!(
        warnings("integrator = \"path\"\nmax_depth = 0", sky).contains("render.max_depth = 0"),
        "at depth 0 the image lights nothing"
    );
    std::fs::remove_dir_all(&dir).ok();
}
