// The preview's image (sRGB-encoded RGBA8, one texel per window pixel) drawn with one
// full-screen triangle.

@group(0) @binding(0) var image: texture_2d<f32>;

@vertex
fn fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

// For a non-sRGB surface: the stored bytes are shown as they are.
@fragment
fn show(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return textureLoad(image, vec2i(pos.xy), 0);
}

// For an sRGB surface, which encodes on write: decode first so it is encoded once.
@fragment
fn show_decoded(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let c = textureLoad(image, vec2i(pos.xy), 0);
    let linear = select(pow((c.rgb + 0.055) / 1.055, vec3f(2.4)), c.rgb / 12.92, c.rgb <= vec3f(0.04045));
    return vec4f(linear, 1.0);
}
