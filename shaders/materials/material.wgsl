// The scene's materials (GpuMaterial on the host), read by the lights (transmissive
// shadows), the shading models and the integrator.

struct Material {
    diffuse: vec3f,
    shininess: f32,
    specular: vec3f,
    ior: f32,
    ambient: vec3f,
    alpha: f32,
    reflectivity: vec3f,
    fresnel: u32,
    transmission: vec3f,
    flags: u32,
    absorption: vec3f,
    // Index into `textures`, or NONE.
    texture: u32,
    // Index of the bump record in `textures`, or NONE.
    bump: u32,
    // Index of the specular-colour texture, or NONE.
    specular_map: u32,
    // Ward roughness (along, across the tangent); (0, 0) keeps the Phong lobe.
    anisotropy: vec2f,
    // Radiance emitted from both sides (the path and Whitted integrators add it).
    emission: vec3f,
    _pad: f32,
}

@group(SCENE_GROUP) @binding(MATERIALS_BINDING) var<storage, read> materials: array<Material>;

