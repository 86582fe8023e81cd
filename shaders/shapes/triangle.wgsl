// Triangles (GpuTriangle), world space. Watertight intersection of Woop, Benthin & Wald,
// "Watertight Ray/Triangle Intersection", JCGT 2(1), 2013: the ray is sheared to +z once
// per ray (TriangleRay); a point on a shared edge hits at least one of the two triangles.

struct Triangle {
    p0: vec3f,
    material: u32,
    p1: vec3f,
    normals: u32,
    p2: vec3f,
    uvs: u32,
}

@group(SCENE_GROUP) @binding(TRIANGLES_BINDING) var triangle_records: texture_2d<u32>;

// Triangle `i`: three texels, its words in GpuTriangle's order.
fn triangle_record(i: u32) -> Triangle {
    let a = record_texel(triangle_records, 3u * i);
    let b = record_texel(triangle_records, 3u * i + 1u);
    let c = record_texel(triangle_records, 3u * i + 2u);
    return Triangle(bitcast<vec3f>(a.xyz), a.w, bitcast<vec3f>(b.xyz), b.w, bitcast<vec3f>(c.xyz), c.w);
}

//#if vertex_normals
// Octahedron-encoded unit normals, two snorm16 each (layout.rs `encode_octahedral`).
struct TriangleNormals {
    n0: u32,
    n1: u32,
    n2: u32,
}

fn decode_octahedral(code: u32) -> vec3f {
    let v = unpack2x16snorm(code);
    var n = vec3f(v, 1.0 - abs(v.x) - abs(v.y));
    let t = max(-n.z, 0.0);
    n.x -= select(-t, t, n.x >= 0.0);
    n.y -= select(-t, t, n.y >= 0.0);
    return normalize(n);
}

@group(SCENE_GROUP) @binding(TRIANGLE_NORMALS_BINDING) var triangle_normal_records: texture_2d<u32>;

// The normals of triangle record `i`: three words in GpuTriangleNormals's order.
fn triangle_normals_record(i: u32) -> TriangleNormals {
    let w = 3u * i;
    return TriangleNormals(record_word(triangle_normal_records, w), record_word(triangle_normal_records, w + 1u), record_word(triangle_normal_records, w + 2u));
}
//#endif

//#if mesh_uvs
struct TriangleUvs {
    uv0: vec2f,
    uv1: vec2f,
    uv2: vec2f,
}

@group(SCENE_GROUP) @binding(TRIANGLE_UVS_BINDING) var triangle_uv_records: texture_2d<u32>;

// The uvs of triangle record `i`: six words in GpuTriangleUvs's order.
fn triangle_uvs_record(i: u32) -> TriangleUvs {
    let w = 6u * i;
    let uv0 = vec2u(record_word(triangle_uv_records, w), record_word(triangle_uv_records, w + 1u));
    let uv1 = vec2u(record_word(triangle_uv_records, w + 2u), record_word(triangle_uv_records, w + 3u));
    let uv2 = vec2u(record_word(triangle_uv_records, w + 4u), record_word(triangle_uv_records, w + 5u));
    return TriangleUvs(bitcast<vec2f>(uv0), bitcast<vec2f>(uv1), bitcast<vec2f>(uv2));
}
//#endif

// Per-ray constants of the watertight test.
struct TriangleRay {
    origin: vec3f,
    kx: u32,
    shear: vec3f,
    ky: u32,
    kz: u32,
}

fn triangle_ray(ray: Ray) -> TriangleRay {
    let a = abs(ray.direction);
    var kz = 2u;
    if a.x > a.y && a.x > a.z {
        kz = 0u;
    } else if a.y > a.z {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    // Swapping keeps the winding, so the sign of the edge functions stays meaningful.
    if ray.direction[kz] < 0.0 {
        let k = kx;
        kx = ky;
        ky = k;
    }
    let dz = ray.direction[kz];
    let shear = vec3f(ray.direction[kx] / dz, ray.direction[ky] / dz, 1.0 / dz);
    return TriangleRay(ray.origin, kx, shear, ky, kz);
}

// The 2D edge function p.x q.y - p.y q.x, always evaluated with its vertices in one
// canonical order. The two triangles sharing an edge then compute bit-identical values of
// opposite sign for it, even where the shader compiler fuses the products into an fma
// (which is not antisymmetric and would open cracks along shared edges). lavapipe does not
// fuse these (the crack test passes either way there); other drivers' compilers may.
fn edge_function(p: vec2f, q: vec2f) -> f32 {
    if p.x < q.x || (p.x == q.x && p.y < q.y) {
        return p.x * q.y - p.y * q.x;
    }
    return -(q.x * p.y - q.y * p.x);
}

fn intersect_triangle(index: u32, r: TriangleRay, t_min: f32, hit: ptr<function, Hit>) -> bool {
    let tri = triangle_record(index);
    let a = tri.p0 - r.origin;
    let b = tri.p1 - r.origin;
    let c = tri.p2 - r.origin;
    let ax = a[r.kx] - r.shear.x * a[r.kz];
    let ay = a[r.ky] - r.shear.y * a[r.kz];
    let bx = b[r.kx] - r.shear.x * b[r.kz];
    let by = b[r.ky] - r.shear.y * b[r.kz];
    let cx = c[r.kx] - r.shear.x * c[r.kz];
    let cy = c[r.ky] - r.shear.y * c[r.kz];
    let u = edge_function(vec2f(cx, cy), vec2f(bx, by));
    let v = edge_function(vec2f(ax, ay), vec2f(cx, cy));
    let w = edge_function(vec2f(bx, by), vec2f(ax, ay));
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return false;
    }
    let det = u + v + w;
    if det == 0.0 {
        return false;
    }
    let t_scaled = (u * a[r.kz] + v * b[r.kz] + w * c[r.kz]) * r.shear.z;
    let t = t_scaled / det;
    if !(t > t_min && t < (*hit).t) {
        return false;
    }
    (*hit).t = t;
    (*hit).prim = index;
    (*hit).uv = vec2f(v, w) / det;
    return true;
}

// Hit point from barycentrics (its error does not grow with t), geometric normal from the
// winding, shading normal interpolated where the mesh has vertex normals.
fn triangle_surface(index: u32, b: vec2f) -> Surface {
    let tri = triangle_record(index);
    let b0 = 1.0 - b.x - b.y;
    var s: Surface;
    s.p = b0 * tri.p0 + b.x * tri.p1 + b.y * tri.p2;
    // pbrt-v4's bound gamma(7) * sum |b_i p_i|, with HIT_ERROR's margin.
    let m = abs(b0 * tri.p0) + abs(b.x * tri.p1) + abs(b.y * tri.p2);
    s.error = HIT_ERROR * max(max(m.x, m.y), m.z);
    s.solid_point = s.p;
    s.solid_in_render_space = true;
    s.ng = normalize(cross(tri.p1 - tri.p0, tri.p2 - tri.p0));
//#if anisotropic
    s.tangent = lathe_tangent(s.ng);
//#endif
    s.ns = s.ng;
//#if vertex_normals
    if tri.normals != NONE {
        let n = triangle_normals_record(tri.normals);
        let ns = b0 * decode_octahedral(n.n0) + b.x * decode_octahedral(n.n1) + b.y * decode_octahedral(n.n2);
        if dot(ns, ns) > 0.0 {
            s.ns = normalize(ns);
        }
    }
//#endif
    s.uv = b;
//#if image_textures
    // Without texture coordinates uv are the barycentrics (b1, b2): dp/du = p1 - p0, ...
    s.dp_du = tri.p1 - tri.p0;
    s.dp_dv = tri.p2 - tri.p0;
//#endif
//#if mesh_uvs
    if tri.uvs != NONE {
        let t = triangle_uvs_record(tri.uvs);
        s.uv = b0 * t.uv0 + b.x * t.uv1 + b.y * t.uv2;
//#if image_textures
        // Solve [dp/du dp/dv] [duv1 duv2] = [e1 e2] for the derivatives (pbrt-v4's
        // Triangle::InteractionFromIntersection); a degenerate uv map keeps barycentrics'.
        let duv1 = t.uv1 - t.uv0;
        let duv2 = t.uv2 - t.uv0;
        let det = duv1.x * duv2.y - duv1.y * duv2.x;
        if abs(det) > 1e-12 {
            let e1 = tri.p1 - tri.p0;
            let e2 = tri.p2 - tri.p0;
            s.dp_du = (duv2.y * e1 - duv1.y * e2) / det;
            s.dp_dv = (duv1.x * e2 - duv2.x * e1) / det;
        }
//#endif
    }
//#endif
    s.material = tri.material;
    return s;
}

//#if anisotropic
// Ward's tangents on meshes run around the world y axis, as on a lathe.
fn lathe_tangent(n: vec3f) -> vec3f {
    let around = cross(vec3f(0.0, 1.0, 0.0), n);
    return select(vec3f(1.0, 0.0, 0.0), normalize(around), dot(around, around) > 1e-12);
}
//#endif
