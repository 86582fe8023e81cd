// Per-render constants (GpuSceneInfo): camera, image size, counts of each buffer. A
// read-only storage buffer rather than a uniform one: lavapipe inlines small uniform
// buffers into the shader and recompiles it whenever their values change, which cost
// seconds per dispatch (and per frame) for the larger kernels.

struct SceneInfo {
    camera_position: vec3f,
    tan_half_fov_y: f32,
    camera_right: vec3f,
    aspect: f32,
    camera_up: vec3f,
    _pad0: f32,
    camera_forward: vec3f,
    _pad1: f32,
    background: vec3f,
    _pad2: f32,
    ambient: vec3f,
    _pad3: f32,
    width: u32,
    height: u32,
    seed: u32,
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
    aperture: f32,
    focus_distance: f32,
    max_depth: u32,
    min_weight: f32,
    camera_medium: u32,
    ray_stack_limit: u32,
    light_selection: u32,
}

@group(FRAME_GROUP) @binding(SCENE_INFO_BINDING) var<storage, read> scene_info: SceneInfo;
