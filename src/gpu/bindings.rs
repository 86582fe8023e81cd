//! Every buffer binding the shaders use, written once. The shader header gives each its
//! number as a WGSL constant (`@group(SCENE_GROUP) @binding(TRIANGLES_BINDING)` in
//! shaders/shapes/triangle.wgsl), and the host makes its bind groups from the same entries,
//! so a kernel's shader and its bind groups cannot disagree on a number or on which
//! bindings a feature brings (tests/shader.rs holds the table to what naga finds used).

use super::{Feature, Features};
use crate::shader::Kernel;

/// Group 0: the render's constants, its film and its per-kernel buffers.
pub const FRAME_GROUP: u32 = 0;
/// Group 1: the scene.
pub const SCENE_GROUP: u32 = 1;

/// One binding: its WGSL constant is `{name}_BINDING`.
#[derive(Debug)]
pub struct Binding {
    pub name: &'static str,
    pub group: u32,
    pub index: u32,
    /// The kernels whose entry points use it (given `used`).
    pub kernels: &'static [Kernel],
    /// Whether a shader built for these features uses it.
    pub used: fn(Features) -> bool,
}

const ALL_KERNELS: &[Kernel] = &[Kernel::Render, Kernel::Trace, Kernel::Estimate];
const FILM_KERNELS: &[Kernel] = &[Kernel::Render, Kernel::Estimate];
const TRACING_KERNELS: &[Kernel] = &[Kernel::Render, Kernel::Trace];
const RENDER: &[Kernel] = &[Kernel::Render];

fn always(_: Features) -> bool {
    true
}

const fn binding(
    group: u32,
    name: &'static str,
    index: u32,
    kernels: &'static [Kernel],
    used: fn(Features) -> bool,
) -> Binding {
    Binding {
        name,
        group,
        index,
        kernels,
        used,
    }
}

pub const SCENE_INFO: Binding = binding(FRAME_GROUP, "SCENE_INFO", 0, ALL_KERNELS, always);
/// The per-frame constants (camera, seed): only the render kernel samples and looks.
pub const FRAME_INFO: Binding = binding(FRAME_GROUP, "FRAME_INFO", 13, RENDER, always);
pub const DISPATCH: Binding = binding(FRAME_GROUP, "DISPATCH", 1, FILM_KERNELS, always);
pub const ACCUM_SUM: Binding = binding(FRAME_GROUP, "ACCUM_SUM", 2, FILM_KERNELS, always);
pub const ACCUM_SQ: Binding = binding(FRAME_GROUP, "ACCUM_SQ", 3, FILM_KERNELS, always);
pub const COUNTERS: Binding = binding(FRAME_GROUP, "COUNTERS", 4, RENDER, always);
pub const ACCUM_ODD: Binding = binding(FRAME_GROUP, "ACCUM_ODD", 5, FILM_KERNELS, always);
pub const TRACE_PARAMS: Binding = binding(FRAME_GROUP, "TRACE_PARAMS", 5, &[Kernel::Trace], always);
pub const TRACE_RAYS: Binding = binding(FRAME_GROUP, "TRACE_RAYS", 6, &[Kernel::Trace], always);
pub const TRACE_HITS: Binding = binding(FRAME_GROUP, "TRACE_HITS", 7, &[Kernel::Trace], always);
pub const POISSON_POINTS: Binding = binding(FRAME_GROUP, "POISSON_POINTS", 8, RENDER, |f| {
    f.contains(Feature::SamplerPoisson)
});
/// The probe modules' output (tests; see `shader::assemble_probe`).
pub const PROBE_OUT: Binding = binding(FRAME_GROUP, "PROBE_OUT", 9, &[], always);
pub const ACTIVE_PIXELS: Binding = binding(FRAME_GROUP, "ACTIVE_PIXELS", 10, FILM_KERNELS, |f| {
    f.contains(Feature::SamplerAdaptive)
});
pub const ACTIVE_COUNT: Binding =
    binding(FRAME_GROUP, "ACTIVE_COUNT", 11, &[Kernel::Estimate], |f| {
        f.contains(Feature::SamplerAdaptive)
    });
pub const ERROR_PARTIALS: Binding = binding(
    FRAME_GROUP,
    "ERROR_PARTIALS",
    12,
    &[Kernel::Estimate],
    always,
);
/// The adaptive estimate's two tile lists and, per tile, the round that listed it
/// (shaders/estimate.wgsl).
pub const ESTIMATE_TILES: Binding = binding(
    FRAME_GROUP,
    "ESTIMATE_TILES",
    19,
    &[Kernel::Estimate],
    |f| f.contains(Feature::SamplerAdaptive),
);
pub const TILE_MARKS: Binding = binding(FRAME_GROUP, "TILE_MARKS", 20, &[Kernel::Estimate], |f| {
    f.contains(Feature::SamplerAdaptive)
});
/// The first-hit output layers' per-pixel sums (shaders/aovs.wgsl), each bound only when
/// the render asks for the layer.
pub const AOV_ALBEDO: Binding = binding(FRAME_GROUP, "AOV_ALBEDO", 14, RENDER, |f| {
    f.contains(Feature::AovAlbedo)
});
pub const AOV_NORMAL: Binding = binding(FRAME_GROUP, "AOV_NORMAL", 15, RENDER, |f| {
    f.contains(Feature::AovNormal)
});
pub const AOV_DEPTH: Binding = binding(FRAME_GROUP, "AOV_DEPTH", 16, RENDER, |f| {
    f.contains(Feature::AovDepth)
});
pub const AOV_POSITION: Binding = binding(FRAME_GROUP, "AOV_POSITION", 17, RENDER, |f| {
    f.contains(Feature::AovPosition)
});
pub const AOV_PRIMITIVE: Binding = binding(FRAME_GROUP, "AOV_PRIMITIVE", 18, RENDER, |f| {
    f.contains(Feature::AovPrimitive)
});

/// The BVH nodes of whichever tree the scene has (binary or wide).
pub const NODES: Binding = binding(SCENE_GROUP, "NODES", 0, TRACING_KERNELS, always);
pub const PRIM_REFS: Binding = binding(SCENE_GROUP, "PRIM_REFS", 1, TRACING_KERNELS, always);
pub const TRIANGLES: Binding = binding(SCENE_GROUP, "TRIANGLES", 2, TRACING_KERNELS, |f| {
    f.contains(Feature::Triangles)
});
pub const TRIANGLE_NORMALS: Binding =
    binding(SCENE_GROUP, "TRIANGLE_NORMALS", 3, TRACING_KERNELS, |f| {
        f.contains(Feature::VertexNormals)
    });
pub const SHAPES: Binding = binding(
    SCENE_GROUP,
    "SHAPES",
    4,
    TRACING_KERNELS,
    Features::has_shapes,
);
pub const MATERIALS: Binding = binding(SCENE_GROUP, "MATERIALS", 5, RENDER, always);
pub const LIGHTS: Binding = binding(SCENE_GROUP, "LIGHTS", 6, RENDER, |f| {
    f.contains(Feature::PointLights)
});
pub const TEXTURES: Binding = binding(SCENE_GROUP, "TEXTURES", 7, RENDER, |f| {
    f.contains(Feature::Textures)
});
pub const NOISE_PERMUTATION: Binding = binding(SCENE_GROUP, "NOISE_PERMUTATION", 8, RENDER, |f| {
    f.contains(Feature::Noise)
});
pub const TEXELS: Binding = binding(SCENE_GROUP, "TEXELS", 9, RENDER, |f| {
    f.contains(Feature::ImageTextures)
});
pub const TRIANGLE_UVS: Binding = binding(SCENE_GROUP, "TRIANGLE_UVS", 10, TRACING_KERNELS, |f| {
    f.contains(Feature::MeshUvs) && f.contains(Feature::Triangles)
});
pub const INSTANCES: Binding = binding(SCENE_GROUP, "INSTANCES", 11, TRACING_KERNELS, |f| {
    f.contains(Feature::Instances)
});
/// The environment image and its sampling tables (shaders/environment.wgsl).
pub const ENVIRONMENT: Binding = binding(SCENE_GROUP, "ENVIRONMENT", 12, RENDER, |f| {
    f.contains(Feature::EnvironmentMap)
});

/// The emitters the path integrator samples (shaders/emitters.wgsl).
pub const EMITTERS: Binding = binding(SCENE_GROUP, "EMITTERS", 13, RENDER, |f| {
    f.contains(Feature::Path) && f.contains(Feature::Emission)
});

/// The table.
pub const ALL: &[&Binding] = &[
    &SCENE_INFO,
    &FRAME_INFO,
    &DISPATCH,
    &ACCUM_SUM,
    &ACCUM_SQ,
    &COUNTERS,
    &ACCUM_ODD,
    &TRACE_PARAMS,
    &TRACE_RAYS,
    &TRACE_HITS,
    &POISSON_POINTS,
    &PROBE_OUT,
    &ACTIVE_PIXELS,
    &ACTIVE_COUNT,
    &ERROR_PARTIALS,
    &ESTIMATE_TILES,
    &TILE_MARKS,
    &AOV_ALBEDO,
    &AOV_NORMAL,
    &AOV_DEPTH,
    &AOV_POSITION,
    &AOV_PRIMITIVE,
    &NODES,
    &PRIM_REFS,
    &TRIANGLES,
    &TRIANGLE_NORMALS,
    &SHAPES,
    &MATERIALS,
    &LIGHTS,
    &TEXTURES,
    &NOISE_PERMUTATION,
    &TEXELS,
    &TRIANGLE_UVS,
    &INSTANCES,
    &ENVIRONMENT,
    &EMITTERS,
];

/// The bindings of `group` that `kernel`'s shader for `features` uses.
pub fn used(
    group: u32,
    kernel: Kernel,
    features: Features,
) -> impl Iterator<Item = &'static Binding> {
    ALL.iter()
        .copied()
        .filter(move |b| b.group == group && b.kernels.contains(&kernel) && (b.used)(features))
}

/// The header lines: the two group numbers and every binding's.
pub fn wgsl_constants() -> String {
    let mut out = format!(
        "const FRAME_GROUP: u32 = {FRAME_GROUP}u;\nconst SCENE_GROUP: u32 = {SCENE_GROUP}u;\n"
    );
    for b in ALL {
        out.push_str(&format!("const {}_BINDING: u32 = {}u;\n", b.name, b.index));
    }
    out
}
