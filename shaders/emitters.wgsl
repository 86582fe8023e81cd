// Emitting surfaces the path integrator samples by shadow rays (GpuEmitter on the host):
// spheres of a material with `emission`, drawn by the cone of directions they subtend,
// and the triangles of meshes placed once, drawn uniformly by area; one chosen per
// shaded point with probability in proportion to its power. A hit on a surface in the
// list finds its record by binary search, to weigh the bounced ray that found it against
// this technique (multiple importance sampling, path.wgsl).

struct Emitter {
    // The hit's primitive ref: a triangle index, or SHAPE_REF_BIT | shape index.
    key: u32,
    probability: f32,
    // The probabilities summed up to and including this one.
    cdf: f32,
    // A sphere's radius, or a triangle's area.
    size: f32,
    center: vec3f,
    material: u32,
}

@group(SCENE_GROUP) @binding(EMITTERS_BINDING) var<storage, read> emitters: array<Emitter>;

// The emitter chosen by x ∈ [0, 1): the first whose cdf passes x.
fn choose_emitter(x: f32) -> u32 {
    var lo = 0u;
    var hi = scene_info.emitter_count - 1u;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if emitters[mid].cdf > x {
            hi = mid;
        } else {
            lo = mid + 1u;
        }
    }
    return lo;
}

// The record of the primitive a ray hit, or NONE when it is not in the list.
fn emitter_of(prim: u32) -> u32 {
    var lo = 0u;
    var hi = scene_info.emitter_count;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        let key = emitters[mid].key;
        if key == prim {
            return mid;
        }
        if key < prim {
            lo = mid + 1u;
        } else {
            hi = mid;
        }
    }
    return NONE;
}

// 1 − cos θmax of the cone a sphere of radius r subtends at distance d > r (by its Taylor
// form below 1.5°, where the difference cancels); 0 from inside or on it.
fn sphere_cone(r: f32, d: f32) -> f32 {
    let sin2 = r * r / (d * d);
    if d <= r * 1.0001 {
        return 0.0;
    }
    return select(1.0 - sqrt(1.0 - sin2), 0.5 * sin2, sin2 < 0.00068523);
}

struct EmitterSample {
    direction: vec3f,
    // How far the shadow ray may go: just short of the emitter.
    distance: f32,
    // Per steradian at `origin`, the choice of the emitter left out; 0: nothing drawn.
    pdf: f32,
}

fn sample_emitter(e: Emitter, origin: vec3f, u: vec2f) -> EmitterSample {
    var out = EmitterSample(vec3f(0.0, 0.0, 1.0), 0.0, 0.0);
    if (e.key & SHAPE_REF_BIT) != 0u {
        let to_center = e.center - origin;
        let d = length(to_center);
        let cone = sphere_cone(e.size, d);
        if cone <= 0.0 {
            return out;
        }
        // Uniform in the cone (pbrt-v4's Sphere::Sample), and the near side along it.
        let axis = to_center / d;
        let one_minus_cos = u.x * cone;
        let cos_t = 1.0 - one_minus_cos;
        let sin_t = sqrt(max(one_minus_cos * (2.0 - one_minus_cos), 0.0));
        let phi = 2.0 * PI * u.y;
        out.direction = basis_around(axis) * vec3f(sin_t * cos(phi), sin_t * sin(phi), cos_t);
        let chord = sqrt(max(e.size * e.size - d * d * sin_t * sin_t, 0.0));
        out.distance = max(d * cos_t - chord, 0.0) * 0.9999;
        out.pdf = 1.0 / (2.0 * PI * cone);
        return out;
    }
//#if triangles
    let tri = triangles[e.key];
    // Uniform on the triangle: barycentrics by the square-root warp.
    let s = sqrt(u.x);
    let p = tri.p0 * (1.0 - s) + tri.p1 * (s * (1.0 - u.y)) + tri.p2 * (s * u.y);
    let to_point = p - origin;
    let d2 = dot(to_point, to_point);
    let d = sqrt(d2);
    out.direction = to_point / d;
    out.distance = d * 0.9999;
    out.pdf = triangle_solid_angle_pdf(e, tri, out.direction, d2);
//#endif
    return out;
}

//#if triangles
// Area sampling's density per steradian: d²/(area·|cos|) at the point seen along l.
fn triangle_solid_angle_pdf(e: Emitter, tri: Triangle, l: vec3f, d2: f32) -> f32 {
    let n = normalize(cross(tri.p1 - tri.p0, tri.p2 - tri.p0));
    let cos_l = abs(dot(n, l));
    if cos_l <= 1e-7 {
        return 0.0;
    }
    return d2 / (e.size * cos_l);
}
//#endif

// The density per steradian with which sample_emitter draws the point a ray from `origin`
// along unit l meets at distance t on emitter e (the choice of e left out).
fn emitter_pdf(e: Emitter, origin: vec3f, l: vec3f, t: f32) -> f32 {
    if (e.key & SHAPE_REF_BIT) != 0u {
        let cone = sphere_cone(e.size, length(e.center - origin));
        return select(0.0, 1.0 / (2.0 * PI * cone), cone > 0.0);
    }
//#if triangles
    return triangle_solid_angle_pdf(e, triangles[e.key], l, t * t);
//#else
    return 0.0;
//#endif
}
