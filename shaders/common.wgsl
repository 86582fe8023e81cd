// Shared types and numerics: rays, affine maps, robust ray offsets, finiteness checks.
// Constants shared with Rust (NONE, SHAPE_REF_BIT, BVH_STACK_SIZE, SHAPE_*) are generated
// by the host at the top of the assembled shader, from the Rust definitions.

// Largest finite f32; WGSL has no reliable infinity.
const F32_MAX: f32 = 3.402823e38;

const PI: f32 = 3.14159265;
const INV_PI: f32 = 0.31830989;
const INV_TWO_PI: f32 = 0.15915494;

struct Ray {
    origin: vec3f,
    direction: vec3f,
}

// 3x4 row-major affine map (GpuAffine).
struct Affine {
    r0: vec4f,
    r1: vec4f,
    r2: vec4f,
}

fn affine_point(m: Affine, p: vec3f) -> vec3f {
    return vec3f(dot(m.r0.xyz, p) + m.r0.w, dot(m.r1.xyz, p) + m.r1.w, dot(m.r2.xyz, p) + m.r2.w);
}

fn affine_vector(m: Affine, v: vec3f) -> vec3f {
    return vec3f(dot(m.r0.xyz, v), dot(m.r1.xyz, v), dot(m.r2.xyz, v));
}

// Normals map with the inverse transpose: given object_from_render, that is its transpose.
fn affine_normal(object_from_render: Affine, n: vec3f) -> vec3f {
    return normalize(object_from_render.r0.xyz * n.x + object_from_render.r1.xyz * n.y + object_from_render.r2.xyz * n.z);
}

// Relative rounding error of a computed hit point, per unit of the magnitudes it was
// computed from: 8 units of f32 roundoff (2^-24), enough for the reprojection and the
// object-to-world map (pbrt-v4 bounds them by gamma(5) and gamma(3)), with margin for GPU
// arithmetic that is not correctly rounded.
const HIT_ERROR: f32 = 4.7683716e-7;

// Error bound of affine_point(m, p): the magnitudes it sums, per output component, times
// HIT_ERROR; the largest component, so the bound holds along any normal.
fn affine_point_error(m: Affine, p: vec3f) -> f32 {
    let a = abs(p);
    let e = vec3f(
        dot(abs(m.r0.xyz), a) + abs(m.r0.w),
        dot(abs(m.r1.xyz), a) + abs(m.r1.w),
        dot(abs(m.r2.xyz), a) + abs(m.r2.w),
    );
    return HIT_ERROR * max(max(e.x, e.y), e.z);
}

// Largest component of m's linear part applied to a vector of components up to `e` in
// size: how far an error of `e` per component moves affine_point(m, p).
fn affine_vector_bound(m: Affine, e: f32) -> f32 {
    let row = vec3f(dot(abs(m.r0.xyz), vec3f(1.0)), dot(abs(m.r1.xyz), vec3f(1.0)), dot(abs(m.r2.xyz), vec3f(1.0)));
    return e * max(max(row.x, row.y), row.z);
}

// The next representable f32 above x (below for next_float_down); WGSL has no nextafter.
fn next_float_up(x: f32) -> f32 {
    if x == 0.0 {
        return 1.17549435e-38;
    }
    let bits = bitcast<u32>(x);
    return bitcast<f32>(select(bits - 1u, bits + 1u, x > 0.0));
}

fn next_float_down(x: f32) -> f32 {
    return -next_float_up(-x);
}

// Moves a hit point off its surface along the geometric normal `n` (on the side the new
// ray leaves from) by the hit point's own error bound `error`, then one more ulp away per
// component, so the new origin is on the right side however the point was rounded. No
// fixed epsilon: the offset follows the magnitudes the point was computed from, which is
// what keeps both acne and light leaks away from 1e-3 to 1e5 and far off the origin.
// pbrt-v4, OffsetRayOrigin (Pharr, Jakob, Humphreys, "Physically Based Rendering", 4th
// ed., section 6.8.6).
fn offset_ray_origin(p: vec3f, error: f32, n: vec3f) -> vec3f {
    let d = error * (abs(n.x) + abs(n.y) + abs(n.z));
    let offset = d * n;
    var po = p + offset;
    for (var i = 0; i < 3; i++) {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    return po;
}

// NaN/Inf test on the bit pattern: WGSL leaves isNan out and may optimise x != x away.
fn is_finite3(v: vec3f) -> bool {
    let exponent = bitcast<vec3u>(v) & vec3u(0x7f800000u);
    return all(exponent != vec3u(0x7f800000u));
}

// 1/d kept finite for axis-parallel rays: Aila & Laine's "ooeps" clamp (2^-80).
fn safe_inverse(d: vec3f) -> vec3f {
    let eps = 8.271806e-25;
    return 1.0 / select(d, select(vec3f(-eps), vec3f(eps), d >= vec3f(0.0)), abs(d) < vec3f(eps));
}

fn max3(v: vec3f) -> f32 {
    return max(max(v.x, v.y), v.z);
}

// Every read-only scene record (nodes, triangles, shapes, materials, lights, textures,
// images, ...) lives in a 2D rgba32uint texture, RECORD_ROW_TEXELS texels a row, a
// record's words in consecutive texels (src/render/buffers.rs, record_texture); each is
// read only through its decoder beside its struct (tests/gpu/records.rs holds them). On lavapipe a texel fetch is one call
// that loads all 8 lanes' four words, where a storage-buffer load becomes a bounds-checked
// scalar load per lane and word: a traversal inlined from texel fetches compiles in a
// fraction of the time and runs faster (README, Performance).
fn record_texel(records: texture_2d<u32>, i: u32) -> vec4u {
    return textureLoad(records, vec2u(i % RECORD_ROW_TEXELS, i / RECORD_ROW_TEXELS), 0);
}

// Word `i` of a record texture: arrays of u32 or f32, and records not a whole number of
// texels long.
fn record_word(records: texture_2d<u32>, i: u32) -> u32 {
    return record_texel(records, i / 4u)[i % 4u];
}
