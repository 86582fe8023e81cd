// Emitting surfaces the path integrator samples by shadow rays (GpuEmitter on the host):
// spheres of a material with `emission`, drawn by the cone of directions they subtend;
// quads, drawn uniformly in the solid angle they subtend (a spherical rectangle) or, seen
// too small for that in f32, by area; and the triangles of meshes placed once, drawn
// uniformly by area. One is chosen per shaded point with probability in proportion to
// its power. A hit on a surface in the
// list finds its record by binary search, to weigh the bounced ray that found it against
// this technique (multiple importance sampling, path.wgsl).

struct Emitter {
    // The hit's primitive ref: a triangle index, or SHAPE_REF_BIT | shape index.
    key: u32,
    probability: f32,
    // The probabilities summed up to and including this one.
    cdf: f32,
    // A sphere's radius, or a quad's or triangle's area.
    size: f32,
    // A sphere's centre or a quad's corner.
    point: vec3f,
    material: u32,
    // A quad's perpendicular edges from its corner.
    edge_u: vec3f,
    // EMITTER_SPHERE, EMITTER_QUAD or EMITTER_TRIANGLE.
    kind: u32,
    edge_v: vec3f,
    _pad: u32,
}

@group(SCENE_GROUP) @binding(EMITTERS_BINDING) var emitter_records: texture_2d<u32>;

// Emitter `i`: four texels, its words in GpuEmitter's order.
fn emitter_record(i: u32) -> Emitter {
    let a = record_texel(emitter_records, 4u * i);
    let b = record_texel(emitter_records, 4u * i + 1u);
    let c = record_texel(emitter_records, 4u * i + 2u);
    let d = record_texel(emitter_records, 4u * i + 3u);
    return Emitter(a.x, bitcast<f32>(a.y), bitcast<f32>(a.z), bitcast<f32>(a.w), bitcast<vec3f>(b.xyz), b.w, bitcast<vec3f>(c.xyz), c.w, bitcast<vec3f>(d.xyz), d.w);
}

// The emitter chosen by x ∈ [0, 1): the first whose cdf passes x.
fn choose_emitter(x: f32) -> u32 {
    var lo = 0u;
    var hi = scene_info.emitter_count - 1u;
    while lo < hi {
        let mid = (lo + hi) / 2u;
        if emitter_record(mid).cdf > x {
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
        let key = emitter_record(mid).key;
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
//#if quads
    if e.kind == EMITTER_QUAD {
        return sample_quad(e, origin, u);
    }
//#endif
    if e.kind == EMITTER_SPHERE {
        let to_center = e.point - origin;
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
    let tri = triangle_record(e.key);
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
fn triangle_solid_angle_pdf(e: Emitter, tri: Triangle, l: vec3f, d2: f32) -> f32 {
    return area_pdf(e.size, cross(tri.p1 - tri.p0, tri.p2 - tri.p0), l, d2);
}
//#endif

// Area sampling's density per steradian: d²/(area·|cos|) at the point seen along l at
// squared distance d2, on a surface of this area and normal (any length).
fn area_pdf(area: f32, normal: vec3f, l: vec3f, d2: f32) -> f32 {
    let cos_l = abs(dot(normalize(normal), l));
    if cos_l <= 1e-7 {
        return 0.0;
    }
    return d2 / (area * cos_l);
}

//#if quads
// Below this solid angle (sr) a quad is drawn by area. The spherical rectangle's solid
// angle is four angles near π/2 summed less 2π, and its draw inverts sines of angles near
// π: both lose digits in f32 as the rectangle shrinks (about 1e-6 sr absolute; pbrt-v4
// switches at 3e-4 in f32 too).
const MIN_SPHERICAL_RECTANGLE: f32 = 1e-3;

// The angle between two unit vectors, by atan2 of sine and cosine: acos of the cosine
// alone loses digits near 0 and π (and lavapipe's acos is good to only ~1e-4 rad).
fn angle_between(a: vec3f, b: vec3f) -> f32 {
    return atan2(length(cross(a, b)), dot(a, b));
}

// A quad seen from `origin` as a spherical rectangle (Ureña, Fajardo and King, "An
// Area-Preserving Parametrization for Spherical Rectangles", EGSR 2013, section 3): the
// frame of its edges with z away from the origin's side, the quad's bounds in it, and
// the constants its draw needs.
struct SphericalRectangle {
    x: vec3f,
    y: vec3f,
    z: vec3f,
    // The quad spans [x0, x1] × [y0, y1] at depth z0 < 0 in the frame about `origin`.
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    z0: f32,
    b0: f32,
    b1: f32,
    k: f32,
    solid_angle: f32,
}

fn spherical_rectangle(e: Emitter, origin: vec3f) -> SphericalRectangle {
    var r: SphericalRectangle;
    let width = length(e.edge_u);
    let height = length(e.edge_v);
    r.x = e.edge_u / width;
    r.y = e.edge_v / height;
    r.z = cross(r.x, r.y);
    let d = e.point - origin;
    r.z0 = dot(d, r.z);
    if r.z0 > 0.0 {
        r.z = -r.z;
        r.z0 = -r.z0;
    }
    r.x0 = dot(d, r.x);
    r.y0 = dot(d, r.y);
    r.x1 = r.x0 + width;
    r.y1 = r.y0 + height;
    // In the plane of the quad (or nearly) it subtends nothing.
    if r.z0 > -1e-7 * max(width, height) {
        r.solid_angle = 0.0;
        return r;
    }
    // The normals of the planes through the origin and each edge (the paper's n0..n3,
    // their cross products written out), and the rectangle's interior angles.
    let n0 = normalize(vec3f(0.0, r.z0, -r.y0));
    let n1 = normalize(vec3f(-r.z0, 0.0, r.x1));
    let n2 = normalize(vec3f(0.0, -r.z0, r.y1));
    let n3 = normalize(vec3f(r.z0, 0.0, -r.x0));
    let g0 = angle_between(-n0, n1);
    let g1 = angle_between(-n1, n2);
    let g2 = angle_between(-n2, n3);
    let g3 = angle_between(-n3, n0);
    r.b0 = n0.z;
    r.b1 = n2.z;
    r.k = 2.0 * PI - g2 - g3;
    r.solid_angle = max(g0 + g1 - r.k, 0.0);
    return r;
}

// A direction uniform in the solid angle of the quad (the paper's section 4), or by area
// where that is too small for f32; the distance is just short of the quad.
fn sample_quad(e: Emitter, origin: vec3f, u: vec2f) -> EmitterSample {
    var out = EmitterSample(vec3f(0.0, 0.0, 1.0), 0.0, 0.0);
    let r = spherical_rectangle(e, origin);
    var to_point: vec3f;
    if r.solid_angle >= MIN_SPHERICAL_RECTANGLE {
        // u.x picks the column x by the solid angle to its left, u.y the height along it.
        let au = u.x * r.solid_angle + r.k;
        let sin_au = sin(au);
        var cu = 0.0;
        if abs(sin_au) > 1e-7 {
            let fu = (cos(au) * r.b0 - r.b1) / sin_au;
            cu = clamp(select(-1.0, 1.0, fu > 0.0) / sqrt(fu * fu + r.b0 * r.b0), -1.0, 1.0);
        }
        let xu = clamp(-(cu * r.z0) / max(sqrt(1.0 - cu * cu), 1e-7), r.x0, r.x1);
        let dist = sqrt(xu * xu + r.z0 * r.z0);
        let h0 = r.y0 / sqrt(dist * dist + r.y0 * r.y0);
        let h1 = r.y1 / sqrt(dist * dist + r.y1 * r.y1);
        let hv = h0 + u.y * (h1 - h0);
        let hv2 = hv * hv;
        let yv = select(r.y1, hv * dist / sqrt(1.0 - hv2), hv2 < 1.0 - 1e-6);
        to_point = xu * r.x + yv * r.y + r.z0 * r.z;
        out.pdf = 1.0 / r.solid_angle;
    } else {
        to_point = e.point + u.x * e.edge_u + u.y * e.edge_v - origin;
    }
    let d2 = dot(to_point, to_point);
    let d = sqrt(d2);
    out.direction = to_point / d;
    out.distance = d * 0.9999;
    if r.solid_angle < MIN_SPHERICAL_RECTANGLE {
        out.pdf = area_pdf(e.size, cross(e.edge_u, e.edge_v), out.direction, d2);
    }
    return out;
}
//#endif

// The density per steradian with which sample_emitter draws the point a ray from `origin`
// along unit l meets at distance t on emitter e (the choice of e left out).
fn emitter_pdf(e: Emitter, origin: vec3f, l: vec3f, t: f32) -> f32 {
//#if quads
    if e.kind == EMITTER_QUAD {
        let r = spherical_rectangle(e, origin);
        if r.solid_angle >= MIN_SPHERICAL_RECTANGLE {
            return 1.0 / r.solid_angle;
        }
        return area_pdf(e.size, cross(e.edge_u, e.edge_v), l, t * t);
    }
//#endif
    if e.kind == EMITTER_SPHERE {
        let cone = sphere_cone(e.size, length(e.point - origin));
        return select(0.0, 1.0 / (2.0 * PI * cone), cone > 0.0);
    }
//#if triangles
    return triangle_solid_angle_pdf(e, triangle_record(e.key), l, t * t);
//#else
    return 0.0;
//#endif
}
