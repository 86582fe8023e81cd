// The `trace` API kernel: the renderer's own traversal answering a buffer of rays, so users
// (and the tests) can cast rays on the GPU and get exactly what the renderer would see.

struct TraceRay {
    origin: vec3f,
    t_min: f32,
    direction: vec3f,
    t_max: f32,
}

struct TraceHit {
    t: f32,
    prim: u32,
    uv: vec2f,
    normal: vec3f,
    _pad: f32,
}

struct TraceParams {
    ray_count: u32,
    any_hit: u32,
    // Threads per row of the 2D dispatch (rays beyond 65535 workgroups wrap to rows).
    row_stride: u32,
    _pad: u32,
}

@group(FRAME_GROUP) @binding(TRACE_PARAMS_BINDING) var<storage, read> trace_params: TraceParams;
@group(FRAME_GROUP) @binding(TRACE_RAYS_BINDING) var<storage, read> trace_rays_in: array<TraceRay>;
@group(FRAME_GROUP) @binding(TRACE_HITS_BINDING) var<storage, read_write> trace_hits: array<TraceHit>;

// Threads per workgroup: a pipeline constant so `prism bench trace --workgroups` can sweep
// it without editing the shader; the host's 2D grid follows it (row_stride).
override trace_workgroup_size: u32 = 64u;

@compute @workgroup_size(trace_workgroup_size, 1, 1)
fn trace_rays(@builtin(global_invocation_id) gid: vec3u) {
    let i = gid.y * trace_params.row_stride + gid.x;
    if i >= trace_params.ray_count {
        return;
    }
    let r = trace_rays_in[i];
    let ray = Ray(r.origin, r.direction);
    let hit = traverse(ray, r.t_min, r.t_max, trace_params.any_hit != 0u);
    var out = TraceHit(-1.0, NONE, vec2f(0.0), vec3f(0.0), 0.0);
    if hit.prim != NONE {
        let s = surface_at(ray, hit);
        out.t = hit.t;
        out.normal = s.ng;
        out.prim = primitive_id(hit);
        // A shape's own (u, v); a triangle's barycentrics (b1, b2).
        out.uv = select(hit.uv, s.uv, (hit.prim & SHAPE_REF_BIT) != 0u);
    }
    trace_hits[i] = out;
}
