// Phong materials (GpuMaterial): ambient + diffuse + specular for the local term;
// reflectivity, alpha, ior, transmission, absorption and fresnel drive the secondary rays
// (integrator.wgsl, materials/dielectric.wgsl).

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
}

@group(SCENE_GROUP) @binding(MATERIALS_BINDING) var<storage, read> materials: array<Material>;

// kd (N.L) + ks (R.V)^n for unit vectors towards the light (l) and the viewer (v), with
// N.L > 0 already checked by the caller; an anisotropic material swaps the Phong lobe for
// Ward's, oriented by the surface tangent t.
fn phong_reflectance(m: Material, n: vec3f, l: vec3f, v: vec3f, t: vec3f) -> vec3f {
//#if anisotropic
    if m.anisotropy.x > 0.0 {
        return m.diffuse * dot(n, l) + m.specular * ward_lobe(m.anisotropy, n, t, l, v);
    }
//#endif
    let r = reflect(-l, n);
    let rv = dot(r, v);
    // max(R.V, 0)^shininess, with pow only on a positive base (WGSL leaves pow(0, y)
    // undefined) and shininess 0 the documented constant term.
    let lobe = select(0.0, pow(max(rv, 0.0), m.shininess), rv > 0.0);
    let spec = select(lobe, 1.0, m.shininess == 0.0);
    return m.diffuse * dot(n, l) + m.specular * spec;
}
