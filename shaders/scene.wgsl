// The render's constants, in two read-only storage buffers by how often they change:
// SceneInfo (GpuSceneInfo) once per render session, FrameInfo (GpuFrameInfo) with each
// frame. Storage rather than uniform buffers: lavapipe inlines small uniform buffers into
// the shader and recompiles it whenever their values change, which cost seconds per
// dispatch (and per frame) for the larger kernels.

// The scene's buffer counts and what the render settings ask of each sample.
struct SceneInfo {
    background: vec3f,
    _pad0: f32,
    ambient: vec3f,
    _pad1: f32,
    width: u32,
    height: u32,
    light_count: u32,
    bounded_shape_count: u32,
    plane_count: u32,
    bvh_node_count: u32,
    spp: u32,
    pixel_sampler: u32,
    pixel_filter: u32,
    strata_x: u32,
    strata_y: u32,
    adaptive_min_spp: u32,
    adaptive_threshold: f32,
    max_depth: u32,
    min_weight: f32,
    ray_stack_limit: u32,
    light_selection: u32,
    environment_width: u32,
    environment_height: u32,
    environment_mean_weight: f32,
    environment_rotation: vec2f,
    path_sampling: u32,
    emitter_count: u32,
}

// The camera and the seed: what an animation's frame or the preview's moving camera change.
struct FrameInfo {
    camera_position: vec3f,
    tan_half_fov_y: f32,
    camera_right: vec3f,
    aspect: f32,
    camera_up: vec3f,
    aperture: f32,
    camera_forward: vec3f,
    focus_distance: f32,
    seed: u32,
    camera_medium: u32,
}

@group(FRAME_GROUP) @binding(SCENE_INFO_BINDING) var<storage, read> scene_info: SceneInfo;
@group(FRAME_GROUP) @binding(FRAME_INFO_BINDING) var<storage, read> frame_info: FrameInfo;
