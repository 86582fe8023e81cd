// Shadow rays: how much of the light leaving a point along a direction arrives a given
// distance away. Shared by the lights (lights.wgsl) and the path integrator's emitters
// and environment.

// Transmittance of a shadow ray: 0 or 1, or with transmissive shadows the product of the
// transmission filters of the surfaces it passes (refraction does not bend shadow rays).
fn shadow_transmittance(origin: vec3f, dir: vec3f, distance: f32) -> vec3f {
//#if transmissive_shadows
    var t = vec3f(1.0);
    var o = origin;
    var remaining = distance;
    for (var i = 0u; i < 16u; i++) {
        let ray = Ray(o, dir);
        let hit = traverse(ray, 0.0, remaining, false);
        if hit.prim == NONE {
            return t;
        }
        let s = surface_at(ray, hit);
        let m = material_record(s.material);
        if (m.flags & MATERIAL_TRANSMISSIVE_SHADOWS) == 0u {
            return vec3f(0.0);
        }
        t *= (1.0 - m.alpha) * m.transmission;
        if max(max(t.x, t.y), t.z) <= 0.0 {
            return t;
        }
        let behind = select(s.ng, -s.ng, dot(s.ng, dir) < 0.0);
        o = offset_ray_origin(s.p, s.error, behind);
        remaining = length(origin + dir * distance - o);
    }
    return vec3f(0.0);
//#else
    return select(vec3f(0.0), vec3f(1.0), traverse(Ray(origin, dir), 0.0, distance, true).prim == NONE);
//#endif
}
