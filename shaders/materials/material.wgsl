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

@group(SCENE_GROUP) @binding(MATERIALS_BINDING) var material_records: texture_2d<u32>;

// Material `i`: eight texels, its words in GpuMaterial's order.
fn material_record(i: u32) -> Material {
    let a = record_texel(material_records, 8u * i);
    let b = record_texel(material_records, 8u * i + 1u);
    let c = record_texel(material_records, 8u * i + 2u);
    let d = record_texel(material_records, 8u * i + 3u);
    let e = record_texel(material_records, 8u * i + 4u);
    let f = record_texel(material_records, 8u * i + 5u);
    let g = record_texel(material_records, 8u * i + 6u);
    let h = record_texel(material_records, 8u * i + 7u);
    return Material(
        bitcast<vec3f>(a.xyz), bitcast<f32>(a.w),
        bitcast<vec3f>(b.xyz), bitcast<f32>(b.w),
        bitcast<vec3f>(c.xyz), bitcast<f32>(c.w),
        bitcast<vec3f>(d.xyz), d.w,
        bitcast<vec3f>(e.xyz), e.w,
        bitcast<vec3f>(f.xyz), f.w,
        g.x, g.y, bitcast<vec2f>(g.zw),
        bitcast<vec3f>(h.xyz), bitcast<f32>(h.w),
    );
}

