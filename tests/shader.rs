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

#[test]
fn each_integrator_compiles_only_its_own_code() {
    let scene = Features::default()
        .with(Feature::Spheres)
        .with(Feature::PointLights)
        .with(Feature::Reflection)
        .with(Feature::Transparency);
    let whitted = assemble(scene, Kernel::Render);
    let path = assemble(scene.with(Feature::Path), Kernel::Render);
    assert!(whitted.contains("fn push_branch(") && !whitted.contains("fn scatter("));
    assert!(path.contains("fn scatter(") && !path.contains("fn push_branch("));
    // Ambient light is Whitted's alone; emission only where a material emits.
    assert!(whitted.contains("scene_info.ambient") && !path.contains("scene_info.ambient"));
    assert!(!path.contains("m.emission"));
    assert!(
        assemble(
            scene.with(Feature::Path).with(Feature::Emission),
            Kernel::Render
        )
        .contains("m.emission * found_emission_weight(")
    );
}

#[test]
fn only_scenes_with_an_environment_image_compile_its_code() {
    let scene = Features::default()
        .with(Feature::Spheres)
        .with(Feature::Path);
    let plain = assemble(scene, Kernel::Render);
    let lit = assemble(scene.with(Feature::EnvironmentMap), Kernel::Render);
    let whitted = assemble(
        scene.without(Feature::Path).with(Feature::EnvironmentMap),
        Kernel::Render,
    );
    for code in [
        "fn sample_environment(",
        "fn draw_environment(",
        "ENVIRONMENT_BINDING)",
    ] {
        assert!(!plain.contains(code), "{code} without an environment image");
    }
    assert!(lit.contains("fn draw_environment(") && lit.contains("fn scatter_pdf("));
    // Whitted rays see the image but it lights nothing there: no shadow rays to it.
    assert!(
        whitted.contains("fn environment_radiance(") && !whitted.contains("fn draw_environment(")
    );
}

#[test]
fn only_the_output_layers_asked_for_are_compiled_in() {
    let scene = Features::default()
        .with(Feature::Spheres)
        .with(Feature::PointLights);
    let plain = assemble(scene, Kernel::Render);
    assert!(
        !plain.contains("camera_hit"),
        "no layers, no first-hit code"
    );
    let depth = assemble(scene.with(Feature::AovDepth), Kernel::Render);
    assert!(depth.contains("aov_depth[index] = l.depth"));
    for absent in [
        "aov_albedo",
        "aov_normal",
        "aov_position",
        "aov_primitive",
        "textured(",
    ] {
        assert!(
            !depth.contains(absent),
            "a depth-only shader contains {absent}"
        );
    }
    // Layers are outputs, not capabilities: the full shader has none.
    let full = Features::full_for(scene);
    assert!(!full.has_aovs() && full.contains(Feature::Textures));
}

/// The bindings each kernel's entry point uses, as naga finds them in the assembled WGSL,
/// are exactly those the bindings table (src/gpu/bindings.rs) lists for that kernel and
/// feature set, group by group, with the table's numbers: the host's bind groups are made
/// from the table, so they match the shader wherever this holds.
#[test]
fn shaders_use_exactly_the_bindings_of_the_table() {
    use prism::gpu::bindings::{self, FRAME_GROUP, SCENE_GROUP};
    use std::collections::BTreeSet;
    let mut feature_sets = covering_set();
    // Every scene's own features, with each pixel sampler.
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let scene = prism::scene::load(&path).unwrap();
            let features = prism::gpu::flatten::scene_features(&scene);
            for sampler in [
                prism::scene::SamplerKind::Sobol,
                prism::scene::SamplerKind::Poisson,
                prism::scene::SamplerKind::Adaptive,
            ] {
                let sampling = prism::gpu::flatten::sampling_features(sampler, scene.render.filter);
                feature_sets.push(features.union(sampling));
            }
        }
    }
    for features in feature_sets {
        for kernel in [Kernel::Render, Kernel::Trace, Kernel::Estimate] {
            let wgsl = assemble(features, kernel);
            let (module, info) = prism::shader::validate_with_info(&wgsl)
                .unwrap_or_else(|e| panic!("{kernel:?} {:?}: {e}", features.names()));
            let entry = module
                .entry_points
                .iter()
                .position(|e| e.name == kernel.entry_point())
                .expect("the kernel's entry point");
            let uses = info.get_entry_point(entry);
            let in_shader: BTreeSet<(u32, u32)> = module
                .global_variables
                .iter()
                .filter(|(handle, _)| !uses[*handle].is_empty())
                .filter_map(|(_, g)| g.binding.as_ref().map(|b| (b.group, b.binding)))
                .collect();
            let in_table: BTreeSet<(u32, u32)> = [FRAME_GROUP, SCENE_GROUP]
                .into_iter()
                .flat_map(|group| bindings::used(group, kernel, features))
                .map(|b| (b.group, b.index))
                .collect();
            assert_eq!(
                in_shader,
                in_table,
                "{kernel:?} with {:?}: (group, binding) used by the shader vs listed in the table",
                features.names()
            );
        }
    }
}
