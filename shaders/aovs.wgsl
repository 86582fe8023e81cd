// Output layers beside the beauty (AOVs): what each camera ray hit first. Per pixel they
// are summed over the samples that hit something, with the count of those samples in the
// last component, so the host's mean over them is filtered as the beauty is (the same
// film positions, each weighted one). Only the layers a render asks for are compiled in.

//#if aov_albedo
// (sum of the diffuse colour, hits)
@group(FRAME_GROUP) @binding(AOV_ALBEDO_BINDING) var<storage, read_write> aov_albedo: array<vec4f>;
//#endif
//#if aov_normal
// (sum of the shading normal, turned to face the camera, hits)
@group(FRAME_GROUP) @binding(AOV_NORMAL_BINDING) var<storage, read_write> aov_normal: array<vec4f>;
//#endif
//#if aov_depth
// (sum of the distance along the camera ray, hits)
@group(FRAME_GROUP) @binding(AOV_DEPTH_BINDING) var<storage, read_write> aov_depth: array<vec2f>;
//#endif
//#if aov_position
// (sum of the hit point in render space, hits)
@group(FRAME_GROUP) @binding(AOV_POSITION_BINDING) var<storage, read_write> aov_position: array<vec4f>;
//#endif
//#if aov_primitive
// 1 + the primitive id (primitive_id) the pixel's first hitting sample found; 0: none yet.
@group(FRAME_GROUP) @binding(AOV_PRIMITIVE_BINDING) var<storage, read_write> aov_primitive: array<u32>;
//#endif

// The current sample's first hit, as the integrator notes it (camera_hit_noted).
struct CameraHit {
    hit: bool,
    t: f32,
    p: vec3f,
    n: vec3f,
    albedo: vec3f,
    prim: u32,
}

var<private> camera_hit: CameraHit;

// Called once per sample, before its camera ray is traced.
fn camera_hit_reset() {
    camera_hit.hit = false;
}

// Called by the integrator with the camera ray's hit and its shading surface.
fn camera_hit_noted(ray: Ray, hit: Hit, s: Surface) {
    camera_hit.hit = true;
    camera_hit.t = hit.t;
    camera_hit.p = s.p;
    camera_hit.n = select(s.ns, -s.ns, dot(s.ng, ray.direction) > 0.0);
//#if aov_albedo
//#if textures
    camera_hit.albedo = textured(material_record(s.material), s).diffuse;
//#else
    camera_hit.albedo = material_record(s.material).diffuse;
//#endif
//#endif
    camera_hit.prim = primitive_id(hit);
}

// The pixel's layer sums while its samples are taken, in registers like the beauty's.
struct LayerSums {
    albedo: vec4f,
    normal: vec4f,
    depth: vec2f,
    position: vec4f,
    primitive: u32,
}

fn layer_sums_load(index: u32) -> LayerSums {
    var l: LayerSums;
//#if aov_albedo
    l.albedo = aov_albedo[index];
//#endif
//#if aov_normal
    l.normal = aov_normal[index];
//#endif
//#if aov_depth
    l.depth = aov_depth[index];
//#endif
//#if aov_position
    l.position = aov_position[index];
//#endif
//#if aov_primitive
    l.primitive = aov_primitive[index];
//#endif
    return l;
}

// Adds the sample's first hit, if it had one whose values are finite (a NaN is dropped
// here as it is from the beauty).
fn layer_sums_add(l: ptr<function, LayerSums>) {
    let c = camera_hit;
    if !c.hit || !is_finite3(c.p) || !is_finite3(c.n) || !is_finite3(c.albedo) {
        return;
    }
    (*l).albedo += vec4f(c.albedo, 1.0);
    (*l).normal += vec4f(c.n, 1.0);
    (*l).depth += vec2f(c.t, 1.0);
    (*l).position += vec4f(c.p, 1.0);
    if (*l).primitive == 0u {
        (*l).primitive = c.prim + 1u;
    }
}

fn layer_sums_store(index: u32, l: LayerSums) {
//#if aov_albedo
    aov_albedo[index] = l.albedo;
//#endif
//#if aov_normal
    aov_normal[index] = l.normal;
//#endif
//#if aov_depth
    aov_depth[index] = l.depth;
//#endif
//#if aov_position
    aov_position[index] = l.position;
//#endif
//#if aov_primitive
    aov_primitive[index] = l.primitive;
//#endif
}
