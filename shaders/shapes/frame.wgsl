// Analytic shapes (GpuShape, the record below): each is intersected in its own frame,
// object space (where it is a unit sphere, the cube [-1, 1]^3, the plane y = 0 or a torus
// of major radius 1, minor radius `param`) moved so that `anchor` is the origin and scaled
// by 2^frame_exponent: p_frame = 2^e (p_object - anchor). The host puts the anchor at the
// point of the shape nearest the camera (flatten.rs, shape_frame), so near the camera
// frame coordinates are small and finely resolved however large the shape is; the scale
// keeps them about world size. The torus keeps its object space (anchor 0, e = 0). The
// frame direction is not renormalised, so the ray parameter t is the same in every space.

struct Shape {
    frame_from_render: Affine,
    render_from_frame: Affine,
    kind: u32,
    material: u32,
    id: u32,
    param: f32,
    anchor: vec3f,
    frame_exponent: i32,
}

@group(SCENE_GROUP) @binding(SHAPES_BINDING) var shape_records: texture_2d<u32>;

fn record_affine(a: vec4u, b: vec4u, c: vec4u) -> Affine {
    return Affine(bitcast<vec4f>(a), bitcast<vec4f>(b), bitcast<vec4f>(c));
}

// Shape `i`: eight texels, its words in GpuShape's order.
fn shape_record(i: u32) -> Shape {
    let frame_from_render = record_affine(record_texel(shape_records, 8u * i), record_texel(shape_records, 8u * i + 1u), record_texel(shape_records, 8u * i + 2u));
    let render_from_frame = record_affine(record_texel(shape_records, 8u * i + 3u), record_texel(shape_records, 8u * i + 4u), record_texel(shape_records, 8u * i + 5u));
    let g = record_texel(shape_records, 8u * i + 6u);
    let h = record_texel(shape_records, 8u * i + 7u);
    return Shape(frame_from_render, render_from_frame, g.x, g.y, g.z, bitcast<f32>(g.w), bitcast<vec3f>(h.xyz), bitcast<i32>(h.w));
}

// A hit on a shape as its kind's file (sphere, box, plane, torus) works it out: the point
// in the frame `p` (reprojected onto the surface where the kind can), the same point in
// object space `q` (what normals, uv, their derivatives and 3D textures are functions
// of), the object-space normal `n`, the uv, and the error of p beyond what
// affine_point_error counts.
struct UnitSurface {
    p: vec3f,
    q: vec3f,
    n: vec3f,
    uv: vec2f,
    frame_error: f32,
}
