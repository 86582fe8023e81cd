// Point, sphere and spot lights (GpuLight). Ambient light is a constant in SceneInfo.
// A sphere light is seen as its cross-section disk facing the shading point: N shadow rays
// go to stratified points of that disk and the light is scaled by unblocked / fired (the
// lecture's soft-shadow model); radius 0 is exactly a point light's hard shadow. With
// `sampling = "solid_angle"` the rays go in uniform directions of the cone the sphere
// subtends instead, and the light is scaled by the unblocked share of that solid angle.

struct Light {
    position: vec3f,
    flags: u32,
    radiance: vec3f,
    radius: f32,
    attenuation: vec3f,
    shadow_rays: u32,
    spot_direction: vec3f,
    spot_exponent: f32,
    spot_cos_outer: f32,
    spot_cos_inner: f32,
    strata_x: u32,
    _pad: u32,
}

@group(SCENE_GROUP) @binding(LIGHTS_BINDING) var light_records: texture_2d<u32>;

// Light `i`: five texels, its words in GpuLight's order.
fn light_record(i: u32) -> Light {
    let a = record_texel(light_records, 5u * i);
    let b = record_texel(light_records, 5u * i + 1u);
    let c = record_texel(light_records, 5u * i + 2u);
    let d = record_texel(light_records, 5u * i + 3u);
    let e = record_texel(light_records, 5u * i + 4u);
    return Light(bitcast<vec3f>(a.xyz), a.w, bitcast<vec3f>(b.xyz), bitcast<f32>(b.w), bitcast<vec3f>(c.xyz), c.w, bitcast<vec3f>(d.xyz), bitcast<f32>(d.w), bitcast<f32>(e.x), bitcast<f32>(e.y), e.z, e.w);
}

// Classic 1 / (constant + linear d + quadratic d^2) falloff.
fn light_attenuation(light: Light, distance: f32) -> f32 {
    let a = light.attenuation;
    return 1.0 / (a.x + distance * (a.y + distance * a.z));
}

//#if spot_lights
// max(L.S, 0)^m, or for a hard cone 1 inside and 0 outside with an optional soft rim;
// `from_light` is the unit direction from the light to the shaded point.
fn spot_factor(light: Light, from_light: vec3f) -> f32 {
    let c = dot(from_light, light.spot_direction);
    if (light.flags & LIGHT_HARD_CONE) != 0u {
        if light.spot_cos_inner <= light.spot_cos_outer {
            return select(0.0, 1.0, c >= light.spot_cos_outer);
        }
        return smoothstep(light.spot_cos_outer, light.spot_cos_inner, c);
    }
    if c <= 0.0 {
        return 0.0;
    }
    return select(pow(c, light.spot_exponent), 1.0, light.spot_exponent == 0.0);
}
//#endif

// Fraction of the light seen from `origin`, per channel (1 or 0 for an opaque hard shadow).
// The N shadow rays of a camera sample with sequence index j take points j·N … j·N + N − 1
// of the light's dimension pair `pair`, so all of a pixel's shadow rays to this light are
// stratified together; the lecture's samplers instead jitter N strata of the disk per test.
fn light_visibility(light: Light, origin: vec3f, l: vec3f, distance: f32, state: SampleState, pair: u32, counts: ptr<function, RayCounts>) -> vec3f {
    // One shadow_transmittance call for every kind of shadow ray: each call site inlines
    // a whole traversal, which is most of what the driver compiles.
    var rays = 1u;
//#if soft_shadows
    let soft = light.radius > 0.0;
    // Orthonormal basis of the plane facing the shading point (Duff et al., JCGT 6(1) 2017).
    let sign = select(-1.0, 1.0, l.z >= 0.0);
    let a = -1.0 / (sign + l.z);
    let b = l.x * l.y * a;
    let t1 = vec3f(1.0 + sign * l.x * l.x * a, sign * b, -sign * l.x);
    let t2 = vec3f(b, sign + l.y * l.y * a, -l.y);
    let nx = max(light.strata_x, 1u);
    let ny = light.shadow_rays / nx;
    let first = state.index * light.shadow_rays;
    let key = pair_key(state, pair);
    if soft {
        rays = light.shadow_rays;
    }
//#if solid_angle_lights
    // Uniform directions in the cone the sphere subtends (pbrt-v4's Sphere::Sample);
    // inside the sphere, or nearly so, the disk is used.
    let sin2_max = light.radius * light.radius / (distance * distance);
    let cone = (light.flags & LIGHT_SOLID_ANGLE) != 0u && sin2_max < 0.999;
    // 1 − cos θmax, by its Taylor form below 1.5° where the difference cancels.
    let one_minus_cos_max = select(1.0 - sqrt(1.0 - sin2_max), 0.5 * sin2_max, sin2_max < 0.00068523);
//#endif
//#endif
    var seen = vec3f(0.0);
    for (var i = 0u; i < rays; i++) {
        var dir = l;
        var reach = distance;
//#if soft_shadows
        if soft {
            var u = pair_point(key, first + i);
            if !uses_sequence() {
                u = (vec2f(f32(i % nx), f32(i / nx)) + u) / vec2f(f32(nx), f32(ny));
            }
            let d = light.radius * concentric_disk(u);
            let to_target = light.position + d.x * t1 + d.y * t2 - origin;
            reach = length(to_target);
            dir = to_target / reach;
//#if solid_angle_lights
            if cone {
                let one_minus_cos = u.x * one_minus_cos_max;
                let cos_theta = 1.0 - one_minus_cos;
                let sin_theta = sqrt(max(one_minus_cos * (2.0 - one_minus_cos), 0.0));
                let phi = 6.2831853 * u.y;
                dir = cos_theta * l + sin_theta * (cos(phi) * t1 + sin(phi) * t2);
                // The near side of the sphere along dir; the shadow ray stops there.
                let chord = sqrt(max(light.radius * light.radius - distance * distance * sin_theta * sin_theta, 0.0));
                reach = max(distance * cos_theta - chord, 0.0);
            }
//#endif
        }
//#endif
        (*counts).n[COUNT_SHADOW] += 1u;
        seen += shadow_transmittance(origin, dir, reach);
    }
    return seen / f32(rays);
}
