//! Shader assembly: the WGSL a scene gets is the concatenation of the `shaders/` files its
//! features need, each filtered by `//#if EXPR` … `//#else` … `//#endif` line directives
//! (EXPR: feature names joined by `||`, `&&`, with `!`), behind a generated header of the
//! constants Rust and WGSL share. Files stay plain WGSL, readable on their own.

use crate::bvh;
use crate::error::{Error, Result};
use crate::gpu::layout::{INSTANCE_REF_BIT, NONE, SHAPE_REF_BIT};
use crate::gpu::{Feature, Features};

/// Which kernel a module is assembled for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// The progressive renderer (`render` entry point).
    Render,
    /// The ray-casting API (`trace_rays` entry point).
    Trace,
    /// The error estimate (and adaptive pixel list) between render passes.
    Estimate,
}

impl Kernel {
    pub fn entry_point(self) -> &'static str {
        match self {
            Kernel::Render => "render",
            Kernel::Trace => "trace_rays",
            Kernel::Estimate => "estimate",
        }
    }
}

/// The shader files, embedded so the binary needs no files beside it.
const SOURCES: &[(&str, &str)] = &[
    ("common.wgsl", include_str!("../shaders/common.wgsl")),
    ("rng.wgsl", include_str!("../shaders/rng.wgsl")),
    ("scene.wgsl", include_str!("../shaders/scene.wgsl")),
    (
        "shapes/frame.wgsl",
        include_str!("../shaders/shapes/frame.wgsl"),
    ),
    (
        "shapes/shape.wgsl",
        include_str!("../shaders/shapes/shape.wgsl"),
    ),
    (
        "shapes/sphere.wgsl",
        include_str!("../shaders/shapes/sphere.wgsl"),
    ),
    (
        "shapes/box.wgsl",
        include_str!("../shaders/shapes/box.wgsl"),
    ),
    (
        "shapes/quad.wgsl",
        include_str!("../shaders/shapes/quad.wgsl"),
    ),
    (
        "shapes/plane.wgsl",
        include_str!("../shaders/shapes/plane.wgsl"),
    ),
    (
        "shapes/torus.wgsl",
        include_str!("../shaders/shapes/torus.wgsl"),
    ),
    ("noise.wgsl", include_str!("../shaders/noise.wgsl")),
    (
        "materials/ward.wgsl",
        include_str!("../shaders/materials/ward.wgsl"),
    ),
    ("textures.wgsl", include_str!("../shaders/textures.wgsl")),
    (
        "shapes/triangle.wgsl",
        include_str!("../shaders/shapes/triangle.wgsl"),
    ),
    (
        "primitives.wgsl",
        include_str!("../shaders/primitives.wgsl"),
    ),
    ("instances.wgsl", include_str!("../shaders/instances.wgsl")),
    ("bvh.wgsl", include_str!("../shaders/bvh.wgsl")),
    ("wide_bvh.wgsl", include_str!("../shaders/wide_bvh.wgsl")),
    ("sobol.wgsl", include_str!("../shaders/sobol.wgsl")),
    ("samplers.wgsl", include_str!("../shaders/samplers.wgsl")),
    ("film.wgsl", include_str!("../shaders/film.wgsl")),
    ("estimate.wgsl", include_str!("../shaders/estimate.wgsl")),
    ("camera.wgsl", include_str!("../shaders/camera.wgsl")),
    ("counters.wgsl", include_str!("../shaders/counters.wgsl")),
    (
        "materials/material.wgsl",
        include_str!("../shaders/materials/material.wgsl"),
    ),
    ("media.wgsl", include_str!("../shaders/media.wgsl")),
    ("lights.wgsl", include_str!("../shaders/lights.wgsl")),
    ("shadows.wgsl", include_str!("../shaders/shadows.wgsl")),
    ("emitters.wgsl", include_str!("../shaders/emitters.wgsl")),
    (
        "environment.wgsl",
        include_str!("../shaders/environment.wgsl"),
    ),
    (
        "materials/lobes.wgsl",
        include_str!("../shaders/materials/lobes.wgsl"),
    ),
    (
        "materials/path_bsdf.wgsl",
        include_str!("../shaders/materials/path_bsdf.wgsl"),
    ),
    (
        "materials/phong.wgsl",
        include_str!("../shaders/materials/phong.wgsl"),
    ),
    (
        "materials/dielectric.wgsl",
        include_str!("../shaders/materials/dielectric.wgsl"),
    ),
    (
        "integrator.wgsl",
        include_str!("../shaders/integrator.wgsl"),
    ),
    ("aovs.wgsl", include_str!("../shaders/aovs.wgsl")),
    ("path.wgsl", include_str!("../shaders/path.wgsl")),
    ("trace_api.wgsl", include_str!("../shaders/trace_api.wgsl")),
];

fn source(name: &str) -> &'static str {
    SOURCES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| *s)
        .unwrap_or_else(|| panic!("shader file {name} is not in SOURCES"))
}

/// The files a kernel needs for a feature set, in dependency order.
fn files(features: Features, kernel: Kernel) -> Vec<&'static str> {
    let has = |f| features.contains(f);
    let shapes = features.has_shapes();
    let mut list = vec!["common.wgsl", "rng.wgsl", "scene.wgsl"];
    let sequence = has(Feature::SamplerSobol) || has(Feature::SamplerAdaptive);
    if kernel == Kernel::Estimate {
        if sequence {
            list.push("sobol.wgsl");
        }
        list.extend(["samplers.wgsl", "film.wgsl", "estimate.wgsl"]);
        return list;
    }
    // The shape record and frame, each kind, then the dispatch over them.
    let optional = [
        ("shapes/frame.wgsl", shapes),
        ("shapes/sphere.wgsl", has(Feature::Spheres)),
        ("shapes/box.wgsl", has(Feature::Boxes)),
        ("shapes/plane.wgsl", has(Feature::Planes)),
        ("shapes/quad.wgsl", has(Feature::Quads)),
        ("shapes/torus.wgsl", has(Feature::Tori)),
        ("shapes/shape.wgsl", shapes),
        ("shapes/triangle.wgsl", has(Feature::Triangles)),
    ];
    list.extend(optional.iter().filter(|(_, on)| *on).map(|(f, _)| *f));
    list.push("primitives.wgsl");
    if has(Feature::Instances) {
        list.push("instances.wgsl");
    }
    list.push(if has(Feature::WideBvh) {
        "wide_bvh.wgsl"
    } else {
        "bvh.wgsl"
    });
    match kernel {
        Kernel::Render => {
            if sequence {
                list.push("sobol.wgsl");
            }
            list.extend([
                "samplers.wgsl",
                "film.wgsl",
                "camera.wgsl",
                "counters.wgsl",
                "materials/material.wgsl",
            ]);
            list.push("environment.wgsl");
            if has(Feature::PointLights) || has(Feature::Path) {
                list.push("shadows.wgsl");
            }
            if has(Feature::PointLights) {
                list.push("lights.wgsl");
            }
            list.push("materials/phong.wgsl");
            if has(Feature::Anisotropic) {
                list.push("materials/ward.wgsl");
            }
            if has(Feature::Noise) {
                list.push("noise.wgsl");
            }
            if has(Feature::Textures) {
                list.push("textures.wgsl");
            }
            if has(Feature::Refraction) || has(Feature::Fresnel) {
                list.push("materials/dielectric.wgsl");
            }
            if has(Feature::Reflection) || has(Feature::Transparency) || has(Feature::Path) {
                list.push("media.wgsl");
            }
            if features.has_aovs() {
                list.push("aovs.wgsl");
            }
            if has(Feature::Path) {
                list.extend(["materials/lobes.wgsl", "materials/path_bsdf.wgsl"]);
                if has(Feature::Emission) {
                    list.push("emitters.wgsl");
                }
                list.push("path.wgsl");
            }
            list.push("integrator.wgsl");
        }
        Kernel::Trace => list.push("trace_api.wgsl"),
        Kernel::Estimate => unreachable!("returned above"),
    }
    list
}

/// Constants whose one true definition is on the Rust side.
fn header(features: Features, kernel: Kernel) -> String {
    format!(
        "// prism assembled shader: kernel {kernel:?}, features [{}]\n\
         const NONE: u32 = {NONE}u;\n\
         const SHAPE_REF_BIT: u32 = {SHAPE_REF_BIT}u;\n\
         const INSTANCE_REF_BIT: u32 = {INSTANCE_REF_BIT}u;\n\
         const BVH_STACK_SIZE: u32 = {}u;\n\
         const WIDE_STACK_SIZE: u32 = {}u;\n\
         const RECORD_ROW_TEXELS: u32 = {}u;\n",
        features.names().join(", "),
        bvh::MAX_BVH_DEPTH,
        crate::gpu::layout::WIDE_STACK_SIZE,
        crate::gpu::layout::RECORD_ROW_TEXELS,
    ) + &shared_codes()
        + &crate::gpu::bindings::wgsl_constants()
}

/// The code enums' values and the other shared constants, from their Rust definitions.
fn shared_codes() -> String {
    use crate::gpu::layout::{
        ADAPTIVE_STEP_DIVISOR, ADAPTIVE_STEP_MIN, COUNT_CAMERA, COUNT_DROPPED, COUNT_NAN,
        COUNT_PRUNED, COUNT_SECONDARY, COUNT_SHADOW, COUNT_SLOTS, COUNTER_FIRST_NAN_PIXEL,
        COUNTER_MAX_BRANCH_WEIGHT, COUNTER_MAX_WEIGHT_SUM, COUNTER_WORDS, LIGHT_HARD_CONE,
        LIGHT_SOLID_ANGLE, LIGHT_SPOT, MATERIAL_TRANSMISSIVE_SHADOWS, MEDIA_DEPTH, RAY_STACK_SIZE,
        code_constants,
    };
    let mut out = String::new();
    for (name, value) in code_constants() {
        out.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    for (name, value) in [
        ("LIGHT_SPOT", LIGHT_SPOT),
        ("LIGHT_HARD_CONE", LIGHT_HARD_CONE),
        ("LIGHT_SOLID_ANGLE", LIGHT_SOLID_ANGLE),
        (
            "MATERIAL_TRANSMISSIVE_SHADOWS",
            MATERIAL_TRANSMISSIVE_SHADOWS,
        ),
        ("RAY_STACK_SIZE", RAY_STACK_SIZE),
        ("MEDIA_DEPTH", MEDIA_DEPTH),
        ("COUNTER_WORDS", COUNTER_WORDS as u32),
        ("COUNT_CAMERA", COUNT_CAMERA),
        ("COUNT_SHADOW", COUNT_SHADOW),
        ("COUNT_SECONDARY", COUNT_SECONDARY),
        ("COUNT_NAN", COUNT_NAN),
        ("COUNT_PRUNED", COUNT_PRUNED),
        ("COUNT_DROPPED", COUNT_DROPPED),
        ("COUNTS", COUNT_SLOTS as u32),
        ("COUNTER_MAX_BRANCH_WEIGHT", COUNTER_MAX_BRANCH_WEIGHT),
        ("COUNTER_MAX_WEIGHT_SUM", COUNTER_MAX_WEIGHT_SUM),
        ("COUNTER_FIRST_NAN_PIXEL", COUNTER_FIRST_NAN_PIXEL),
        ("ADAPTIVE_STEP_DIVISOR", ADAPTIVE_STEP_DIVISOR),
        ("ADAPTIVE_STEP_MIN", ADAPTIVE_STEP_MIN),
    ] {
        out.push_str(&format!("const {name}: u32 = {value}u;\n"));
    }
    out
}

/// The WGSL for `kernel` with exactly the code `features` needs.
pub fn assemble(features: Features, kernel: Kernel) -> String {
    let mut out = header(features, kernel);
    for name in files(features, kernel) {
        out.push_str(&format!("\n// ---- {name} ----\n"));
        out.push_str(&preprocess(source(name), name, features));
    }
    out
}

/// A probe module: the sampling, numerics and material files plus `body`, which defines
/// `fn probe(i: u32) -> vec4f`; the entry point `probe_main` stores `probe(i)` for every i.
/// Tests use it to hold single shader functions to their CPU formulas.
pub fn assemble_probe(features: Features, body: &str) -> String {
    let mut out = header(features, Kernel::Render);
    for name in [
        "common.wgsl",
        "rng.wgsl",
        "scene.wgsl",
        "sobol.wgsl",
        "samplers.wgsl",
        "materials/dielectric.wgsl",
        "materials/material.wgsl",
        "media.wgsl",
        "materials/ward.wgsl",
        "materials/lobes.wgsl",
        "materials/path_bsdf.wgsl",
    ] {
        out.push_str(&format!("\n// ---- {name} ----\n"));
        out.push_str(&preprocess(source(name), name, features));
    }
    out.push_str("\n// ---- probe ----\n");
    out.push_str(body);
    out.push_str(
        "\n@group(FRAME_GROUP) @binding(PROBE_OUT_BINDING) var<storage, read_write> probe_out: array<vec4f>;\n\
         @compute @workgroup_size(64, 1, 1)\n\
         fn probe_main(@builtin(global_invocation_id) gid: vec3u) {\n\
         \x20   _ = scene_info.width;\n\
         \x20   _ = frame_info.seed;\n\
         \x20   if gid.x < arrayLength(&probe_out) {\n\
         \x20       probe_out[gid.x] = probe(gid.x);\n\
         \x20   }\n\
         }\n",
    );
    out
}

/// Evaluates `a || !b && c` over feature names. Unknown names are a bug in a shader file.
fn eval(expr: &str, features: Features, file: &str) -> bool {
    expr.split("||").any(|term| {
        term.split("&&").all(|atom| {
            let atom = atom.trim();
            let (negate, name) = match atom.strip_prefix('!') {
                Some(rest) => (true, rest.trim()),
                None => (false, atom),
            };
            let f = Feature::from_name(name)
                .unwrap_or_else(|| panic!("{file}: unknown feature `{name}` in //#if"));
            features.contains(f) != negate
        })
    })
}

/// Keeps the lines whose enclosing `//#if` conditions hold.
fn preprocess(src: &str, file: &str, features: Features) -> String {
    let mut out = String::with_capacity(src.len());
    // One entry per open block: (this branch active, some branch of the block taken).
    let mut stack: Vec<(bool, bool)> = Vec::new();
    for line in src.lines() {
        let t = line.trim_start();
        let parent_active = stack.iter().all(|(active, _)| *active);
        if let Some(expr) = t.strip_prefix("//#if ") {
            let on = parent_active && eval(expr, features, file);
            stack.push((on, on));
        } else if t.starts_with("//#else") {
            let (_, taken) = stack
                .pop()
                .unwrap_or_else(|| panic!("{file}: //#else without //#if"));
            let parent_active = stack.iter().all(|(active, _)| *active);
            stack.push((parent_active && !taken, true));
        } else if t.starts_with("//#endif") {
            stack
                .pop()
                .unwrap_or_else(|| panic!("{file}: //#endif without //#if"));
        } else if parent_active {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(stack.is_empty(), "{file}: unterminated //#if");
    out
}

/// Parses and validates WGSL with naga, so a broken assembly is reported with its source
/// position instead of as a driver failure.
pub fn validate(wgsl: &str) -> Result<naga::Module> {
    Ok(validate_with_info(wgsl)?.0)
}

/// [`validate`], with naga's analysis of the module (which globals each entry point uses).
pub fn validate_with_info(wgsl: &str) -> Result<(naga::Module, naga::valid::ModuleInfo)> {
    let module =
        naga::front::wgsl::parse_str(wgsl).map_err(|e| Error::Shader(e.emit_to_string(wgsl)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map_err(|e| Error::Shader(e.emit_to_string(wgsl)))?;
    Ok((module, info))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directives_select_lines() {
        let src = "a\n//#if triangles\nb\n//#else\nc\n//#endif\n//#if !triangles && spheres\nd\n//#endif\n";
        let tri = Features::default().with(Feature::Triangles);
        let sph = Features::default().with(Feature::Spheres);
        assert_eq!(preprocess(src, "t", tri), "a\nb\n");
        assert_eq!(preprocess(src, "t", sph), "a\nc\nd\n");
    }
}
