// Point lights (GpuLight). Ambient light is a constant in SceneInfo.

struct Light {
    position: vec3f,
    kind: u32,
    radiance: vec3f,
    _pad0: f32,
    attenuation: vec3f,
    _pad1: f32,
}

@group(1) @binding(6) var<storage, read> lights: array<Light>;

// Classic 1 / (constant + linear d + quadratic d^2) falloff.
fn light_attenuation(light: Light, distance: f32) -> f32 {
    let a = light.attenuation;
    return 1.0 / (a.x + distance * (a.y + distance * a.z));
}
