// What a ray that leaves the scene sees: render.background, or an equirectangular HDR
// image ([environment] image; GpuScene::environment holds it with its sampling tables).
// Texel (i, j) of a width × height image covers φ ∈ 2π·[i, i+1)/width from −z towards +x
// and θ ∈ π·[j, j+1)/height from +y, after the image's turn about +y. Radiance is read
// bilinearly between texel centres (wrapping in φ, clamped at the poles); directions are
// drawn texel by texel in proportion to each texel's weight (its 3×3 block's brightest
// radiance times sin θ: gpu::flatten::environment_tables), and the pdf is that
// piecewise-constant density exactly.

//#if environment_map
@group(SCENE_GROUP) @binding(ENVIRONMENT_BINDING) var environment_records: texture_2d<u32>;

// Word `i` of the image and its tables.
fn environment_value(i: u32) -> f32 {
    return bitcast<f32>(record_word(environment_records, i));
}

fn has_environment_image() -> bool {
    return scene_info.environment_width > 0u;
}

// The image frame's direction for a world direction, and back: turns by ∓ the rotation.
fn environment_local(d: vec3f) -> vec3f {
    let r = scene_info.environment_rotation;
    return vec3f(r.x * d.x - r.y * d.z, d.y, r.y * d.x + r.x * d.z);
}

fn environment_world(l: vec3f) -> vec3f {
    let r = scene_info.environment_rotation;
    return vec3f(r.x * l.x + r.y * l.z, l.y, -r.y * l.x + r.x * l.z);
}

// The image coordinates (u, v) ∈ [0, 1]² of the world direction d.
fn environment_uv(d: vec3f) -> vec2f {
    let l = environment_local(d);
    var u = atan2(l.x, -l.z) * INV_TWO_PI;
    u = select(u, u + 1.0, u < 0.0);
    // θ by atan2 rather than acos: lavapipe's acos is a polynomial good to about 1e-4 rad,
    // its atan2 to about 1e-7, and atan2 keeps its precision near the poles.
    return vec2f(u, atan2(length(l.xz), l.y) * INV_PI);
}

// The texel (column, row) the world direction d falls in.
fn environment_texel(d: vec3f) -> vec2u {
    let size = vec2u(scene_info.environment_width, scene_info.environment_height);
    return min(vec2u(environment_uv(d) * vec2f(size)), size - 1u);
}

fn environment_texel_radiance(texel: vec2u) -> vec3f {
    let k = 3u * (texel.y * scene_info.environment_width + texel.x);
    return vec3f(environment_value(k), environment_value(k + 1u), environment_value(k + 2u));
}

// The radiance arriving along -d: the four nearest texel centres blended.
fn environment_radiance(d: vec3f) -> vec3f {
    let size = vec2u(scene_info.environment_width, scene_info.environment_height);
    let p = environment_uv(d) * vec2f(size) - 0.5;
    let corner = floor(p);
    let f = p - corner;
    let x0 = u32(i32(corner.x) + i32(size.x)) % size.x;
    let x1 = (x0 + 1u) % size.x;
    let y0 = u32(clamp(i32(corner.y), 0, i32(size.y) - 1));
    let y1 = u32(clamp(i32(corner.y) + 1, 0, i32(size.y) - 1));
    let top = mix(environment_texel_radiance(vec2u(x0, y0)), environment_texel_radiance(vec2u(x1, y0)), f.x);
    let bottom = mix(environment_texel_radiance(vec2u(x0, y1)), environment_texel_radiance(vec2u(x1, y1)), f.x);
    return mix(top, bottom, f.y);
}

// The density per steradian with which sample_environment draws direction d (which falls
// in `texel`): the texel's weight over the mean weight per unit of (u, v), over the
// 2π²·sin θ steradians a unit of (u, v) covers there (the direction's own θ; the weight's
// is its row centre's).
fn environment_pdf(d: vec3f, texel: vec2u) -> f32 {
    let w = scene_info.environment_width;
    let weight = environment_value(3u * w * scene_info.environment_height + texel.y * w + texel.x);
    let l = environment_local(d);
    let sin_theta = sqrt(max(1.0 - l.y * l.y, 0.0));
    if sin_theta <= 0.0 || scene_info.environment_mean_weight <= 0.0 {
        return 0.0;
    }
    return weight / (scene_info.environment_mean_weight * 2.0 * PI * PI * sin_theta);
}

// The last i in [0, n) with cdf[first + i] ≤ x (the CDF has n + 1 entries from 0 to 1).
fn environment_cdf_find(first: u32, n: u32, x: f32) -> u32 {
    var lo = 0u;
    var hi = n;
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if environment_value(first + mid) <= x {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

// Where x falls within bin i of the CDF at `first`, in [0, 1).
fn environment_cdf_offset(first: u32, i: u32, x: f32) -> f32 {
    let below = environment_value(first + i);
    let width = environment_value(first + i + 1u) - below;
    return select(0.5, clamp((x - below) / width, 0.0, 0.99999994), width > 0.0);
}

struct EnvironmentSample {
    direction: vec3f,
    radiance: vec3f,
    // Per steradian; 0 when nothing could be drawn.
    pdf: f32,
}

// A direction drawn with density ∝ radiance per solid angle: a row from the marginal CDF,
// then a column from the row's conditional one, each inverted continuously so the two
// numbers' stratification carries over to the sphere.
fn sample_environment(u: vec2f) -> EnvironmentSample {
    let w = scene_info.environment_width;
    let h = scene_info.environment_height;
    let marginal = 4u * w * h;
    let row = environment_cdf_find(marginal, h, u.y);
    let v = (f32(row) + environment_cdf_offset(marginal, row, u.y)) / f32(h);
    let conditional = marginal + h + 1u + row * (w + 1u);
    let column = environment_cdf_find(conditional, w, u.x);
    let x = (f32(column) + environment_cdf_offset(conditional, column, u.x)) / f32(w);
    let theta = PI * v;
    let phi = 2.0 * PI * x;
    let local = vec3f(sin(theta) * sin(phi), cos(theta), -sin(theta) * cos(phi));
    let d = environment_world(local);
    return EnvironmentSample(d, environment_radiance(d), environment_pdf(d, vec2u(column, row)));
}
//#endif

// The radiance arriving along -d from beyond the scene.
fn background_radiance(d: vec3f) -> vec3f {
//#if environment_map
    if has_environment_image() {
        return environment_radiance(d);
    }
//#endif
    return scene_info.background;
}
