//! Every feature combination of a covering set assembles to WGSL that naga validates (no GPU
//! needed), and a scene's shader holds only the code its features need.

use prism::gpu::{Feature, Features};
use prism::shader::{Kernel, assemble, validate};

/// Each feature on alone (with what it requires), each one off with all others on, all on,
/// and none.
fn covering_set() -> Vec<Features> {
    let mut sets = vec![Features::default(), Features::all()];
    for f in Feature::ALL {
        // The feature with what it builds on, and everything but the feature.
        let mut alone = Features::default().with(f);
        let mut need = f.requires();
        while let Some(r) = need {
            alone.insert(r);
            need = r.requires();
        }
        sets.push(alone);
        // Leaving f out leaves out everything that builds on it, however indirectly.
        let builds_on_f = |g: Feature| {
            let mut need = Some(g);
            while let Some(r) = need {
                if r == f {
                    return true;
                }
                need = r.requires();
            }
            false
        };
        let without: Features = Feature::ALL
            .into_iter()
            .filter(|g| !builds_on_f(*g))
            .collect();
        sets.push(without);
    }
    assert!(sets.iter().all(|s| s.is_consistent()));
    sets
}

#[test]
fn covering_set_validates_for_both_kernels() {
    for features in covering_set() {
        for kernel in [Kernel::Render, Kernel::Trace] {
            let wgsl = assemble(features, kernel);
            if let Err(e) = validate(&wgsl) {
                panic!("{kernel:?} with {:?} failed:\n{e}", features.names());
            }
        }
    }
}

#[test]
fn minimal_scene_shader_leaves_out_unused_code() {
    let features = Features::default()
        .with(Feature::Spheres)
        .with(Feature::PointLights);
    let wgsl = assemble(features, Kernel::Render);
    for absent in [
        "intersect_triangle",
        "intersect_unit_box",
        "intersect_unit_plane",
        "triangle_normals",
    ] {
        assert!(!wgsl.contains(absent), "minimal shader contains {absent}");
    }
    assert!(wgsl.contains("intersect_unit_sphere"));
}
