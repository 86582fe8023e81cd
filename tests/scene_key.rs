//! The scene key checkpoints and partials carry (`RenderIdentity::scene_key`) hashes the
//! bytes the loader read (the scene file, its OBJ and MTL files, its images), plus the
//! camera and render settings as they stand. Editing any file changes it, loading the same
//! bytes again (from any folder) gives the same key, and it is of bytes, not of what they
//! mean. No GPU needed.

mod common;

use common::*;
use prism::render::RenderOptions;
use prism::scene::Scene;
use std::path::{Path, PathBuf};

const SCENE: &str = r#"
[camera]
width = 8
height = 8

[materials.picture.texture]
type = "image"
file = "picture.png"

[[objects]]
type = "sphere"
radius = 0.5
material = "picture"

[[objects]]
type = "mesh"
file = "triangle.obj"

[[lights]]
type = "point"
position = [0, 3, 3]
"#;

const OBJ: &str = "mtllib triangle.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
const MTL: &str = "newmtl red\nKd 0.8 0.1 0.1\n";

/// A folder holding the scene and its three assets.
fn scene_folder(name: &str) -> PathBuf {
    let dir = scratch_dir("key", name);
    std::fs::write(dir.join("scene.toml"), SCENE).unwrap();
    std::fs::write(dir.join("triangle.obj"), OBJ).unwrap();
    std::fs::write(dir.join("triangle.mtl"), MTL).unwrap();
    write_picture(&dir, 0.5);
    dir
}

fn write_picture(dir: &Path, grey: f32) {
    let texels = vec![[grey, 0.25, 0.75]; 4];
    prism::output::write_image(&dir.join("picture.png"), 2, 2, &texels).unwrap();
}

fn load(dir: &Path) -> Scene {
    prism::scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn scene_key(scene: &Scene) -> u64 {
    RenderOptions::from_scene(scene).identity(scene).scene_key
}

#[test]
fn the_same_bytes_give_the_same_key_from_any_folder() {
    let dir = scene_folder("same");
    let first = load(&dir);
    let again = load(&dir);
    assert_eq!(scene_key(&first), scene_key(&again));
    let options = RenderOptions::from_scene(&first);
    assert_eq!(options.identity(&first), options.identity(&again));

    // Shards rendered on machines that keep the files elsewhere still merge.
    let elsewhere = scene_folder("same-elsewhere");
    assert_eq!(scene_key(&load(&elsewhere)), scene_key(&first));
    // A scene written in code is keyed like the same text in a file.
    let in_code = prism::scene::parse_str(SCENE, Path::new("<code>"), &dir).unwrap();
    assert_eq!(scene_key(&in_code), scene_key(&first));
    for d in [dir, elsewhere] {
        std::fs::remove_dir_all(d).ok();
    }
}

#[test]
fn editing_the_scene_or_any_asset_changes_the_key() {
    let dir = scene_folder("edits");
    let original = scene_key(&load(&dir));
    // (file, its text, a value in it, the value it becomes)
    let edits = [
        ("scene.toml", SCENE, "radius = 0.5", "radius = 0.6"),
        ("triangle.obj", OBJ, "v 1 0 0", "v 1 0.5 0"),
        ("triangle.mtl", MTL, "Kd 0.8", "Kd 0.7"),
    ];
    for (file, text, from, to) in edits {
        std::fs::write(dir.join(file), text.replace(from, to)).unwrap();
        assert_ne!(scene_key(&load(&dir)), original, "{file}: {from} -> {to}");
        std::fs::write(dir.join(file), text).unwrap();
    }
    write_picture(&dir, 0.75);
    assert_ne!(scene_key(&load(&dir)), original, "picture.png edited");
    write_picture(&dir, 0.5);
    assert_eq!(scene_key(&load(&dir)), original, "every file restored");
    std::fs::remove_dir_all(dir).ok();
}

/// A comment loads to the very same scene, yet changes the key: the key is of the files'
/// bytes, not of the loaded scene (which an earlier key printed whole at every use).
#[test]
fn the_key_is_of_bytes_not_of_the_loaded_scene() {
    let dir = scene_folder("bytes");
    let plain = load(&dir);
    std::fs::write(dir.join("scene.toml"), format!("# a comment\n{SCENE}")).unwrap();
    let commented = load(&dir);
    let same_content = Scene {
        content_hash: plain.content_hash,
        ..commented.clone()
    };
    assert_eq!(same_content, plain, "a comment changed the loaded scene");
    assert_ne!(scene_key(&commented), scene_key(&plain));
    std::fs::remove_dir_all(dir).ok();
}

/// What code changes after loading is keyed as it stands: the camera (`--frames`), the
/// render settings (`--bvh`) and, through `Scene::note_edit`, anything else.
#[test]
fn changes_made_after_loading_change_the_key() {
    let dir = scene_folder("after");
    let scene = load(&dir);
    let original = scene_key(&scene);
    let mut moved = scene.clone();
    moved.camera.look_at.x += 0.1;
    let mut wide = scene.clone();
    wide.render.bvh = prism::scene::BvhKind::Wide;
    let mut edited = scene.clone();
    edited.note_edit("no lights");
    edited.lights.clear();
    for (what, changed) in [("camera", moved), ("bvh", wide), ("lights", edited)] {
        assert_ne!(scene_key(&changed), original, "{what}");
    }
    std::fs::remove_dir_all(dir).ok();
}
