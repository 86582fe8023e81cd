// Shared types and numerics: rays, affine maps, robust ray offsets, finiteness checks.
// Constants shared with Rust (NONE, SHAPE_REF_BIT, BVH_STACK_SIZE, SHAPE_*) are generated
// by the host at the top of the assembled shader, from the Rust definitions.

// Largest finite f32; WGSL has no reliable infinity.
const F32_MAX: f32 = 3.402823e38;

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

// Normals map with the inverse transpose: given object_from_world, that is its transpose.
fn affine_normal(object_from_world: Affine, n: vec3f) -> vec3f {
    return normalize(object_from_world.r0.xyz * n.x + object_from_world.r1.xyz * n.y + object_from_world.r2.xyz * n.z);
}

// Moves a hit point off its surface along the geometric normal `n` (on the side the new
// ray leaves from) by a fixed number of ulps, so the offset scales with the magnitude of
// the point instead of using a fixed epsilon. Wächter & Binder, "A Fast and Robust Method
// for Avoiding Self-Intersection", Ray Tracing Gems ch. 6 (2019).
fn offset_ray_origin(p: vec3f, n: vec3f) -> vec3f {
    let origin = 1.0 / 32.0;
    let float_scale = 1.0 / 65536.0;
    let int_scale = 256.0;
    let of_i = vec3i(int_scale * n);
    let p_i = bitcast<vec3f>(bitcast<vec3i>(p) + select(of_i, -of_i, p < vec3f(0.0)));
    return select(p_i, p + float_scale * n, abs(p) < vec3f(origin));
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
