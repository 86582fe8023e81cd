//! libFuzzer target: any OBJ file (with an MTL beside it) must load or fail with an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("prism-fuzz-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    // The first half is the OBJ, the second the MTL it may name as m.mtl.
    let (obj, mtl) = data.split_at(data.len() / 2);
    std::fs::write(dir.join("f.obj"), obj).expect("write obj");
    std::fs::write(dir.join("m.mtl"), mtl).expect("write mtl");
    let scene = "[[objects]]\ntype = \"mesh\"\nfile = \"f.obj\"\n";
    let _ = prism::scene::parse_str(scene, &dir.join("s.toml"), &dir);
});
