// The Phong shading model: ambient + diffuse + specular for the local term of a material
// (materials/material.wgsl); its reflectivity, alpha, ior, transmission, absorption and
// fresnel drive the secondary rays (integrator.wgsl, materials/dielectric.wgsl).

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
