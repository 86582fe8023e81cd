// The preview's image, drawn straight from the render's accumulation with one full-screen
// triangle: the full-resolution mean where a sample has landed, else the quarter-resolution
// first look. It is encoded to 8-bit sRGB as PNG output is, by a search over the same code
// boundaries the host computes, so a screenshot equals the headless render.

struct Sizes {
    full: vec2u,
    low: vec2u,
}

// Per pixel: sum of r, g, b and the sample count (the sessions' films).
@group(0) @binding(0) var<storage, read> full: array<vec4f>;
@group(0) @binding(1) var<storage, read> low: array<vec4f>;
@group(0) @binding(2) var<storage, read> sizes: Sizes;
// The linear values where the 8-bit sRGB codes k + 1 begin (codes k + ½), ascending: the
// host's own table.
@group(0) @binding(3) var<storage, read> bounds: array<f32, 255>;

@vertex
fn fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let uv = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(uv * 2.0 - 1.0, 0.0, 1.0);
}

fn mean(s: vec4f) -> vec3f {
    if s.w > 0.0 {
        return s.rgb / s.w;
    }
    return vec3f(0.0);
}

// The linear colour shown at pixel p.
fn shown(p: vec2u) -> vec3f {
    let s = full[p.y * sizes.full.x + p.x];
    if s.w > 0.0 {
        return mean(s);
    }
    let l = min(p * sizes.low / sizes.full, sizes.low - 1u);
    return mean(low[l.y * sizes.low.x + l.x]);
}

// The 8-bit sRGB code of a linear value: how many boundaries lie at or below it. Code k
// begins at the linear value of sRGB (k − ½)/255, so the count is ⌊255 · sRGB(v) + ½⌋ but
// for rounding in the curve, which is far below a hundredth of a code: away from a
// boundary the curve decides, and near one (2 % of values) the two neighbouring
// boundaries do, so the code is the host's exactly.
fn srgb_code(v: f32) -> u32 {
    if !(v > 0.0) {
        return 0u;
    }
    let x = min(v, 1.0);
    let curve = select(1.055 * pow(x, 1.0 / 2.4) - 0.055, 12.92 * x, x <= 0.0031308);
    let scaled = curve * 255.0;
    let k = u32(clamp(floor(scaled + 0.5), 0.0, 255.0));
    if abs(fract(scaled) - 0.5) > 0.01 {
        return k;
    }
    let too_high = k > 0u && bounds[max(k, 1u) - 1u] > v;
    let too_low = k < 255u && bounds[min(k, 254u)] <= v;
    return k - u32(too_high) + u32(too_low);
}

fn codes(pos: vec4f) -> vec3f {
    let c = shown(vec2u(pos.xy));
    return vec3f(f32(srgb_code(c.r)), f32(srgb_code(c.g)), f32(srgb_code(c.b))) / 255.0;
}

// For a non-sRGB surface: the codes as they are.
@fragment
fn show(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    return vec4f(codes(pos), 1.0);
}

// For an sRGB surface, which encodes on write: decode first so it is encoded once.
@fragment
fn show_decoded(@builtin(position) pos: vec4f) -> @location(0) vec4f {
    let c = codes(pos);
    let linear = select(pow((c + 0.055) / 1.055, vec3f(2.4)), c / 12.92, c <= vec3f(0.04045));
    return vec4f(linear, 1.0);
}
