// Analytic shapes (GpuShape): each is intersected in its own frame, object space (where it
// is a unit sphere, the cube [-1, 1]^3, the plane y = 0 or a torus of major radius 1, minor
// radius `param`) moved so that `anchor` is the origin and scaled by 2^frame_exponent:
// p_frame = 2^e (p_object - anchor). The host puts the anchor at the point of the shape
// nearest the camera (flatten.rs, shape_frame), so near the camera frame coordinates are
// small and finely resolved however large the shape is; the scale keeps them about world
// size. The torus keeps its object space (anchor 0, e = 0). The frame direction is not
// renormalised, so the ray parameter t is the same in every space.

struct Shape {
    frame_from_world: Affine,
    world_from_frame: Affine,
    kind: u32,
    material: u32,
    id: u32,
    param: f32,
    anchor: vec3f,
    frame_exponent: i32,
}

@group(SCENE_GROUP) @binding(SHAPES_BINDING) var<storage, read> shapes: array<Shape>;

// Tests shape `index`; on a hit nearer than (*hit).t records it and returns true.
fn intersect_shape(index: u32, ray: Ray, t_min: f32, hit: ptr<function, Hit>) -> bool {
    let shape = shapes[index];
    let o = affine_point(shape.frame_from_world, ray.origin);
    let d = affine_vector(shape.frame_from_world, ray.direction);
    var t = -1.0;
//#if spheres
    if shape.kind == SHAPE_SPHERE {
        t = intersect_unit_sphere(o, d, shape.anchor, shape.frame_exponent, t_min, (*hit).t);
    }
//#endif
//#if boxes
    if shape.kind == SHAPE_BOX {
        let slabs = unit_box_slabs(shape.anchor, shape.frame_exponent);
        t = intersect_unit_box(o, d, slabs[0], slabs[1], t_min, (*hit).t);
    }
//#endif
//#if planes
    if shape.kind == SHAPE_PLANE {
        t = intersect_unit_plane(o, d, t_min, (*hit).t);
    }
//#endif
//#if tori
    if shape.kind == SHAPE_TORUS {
        t = intersect_unit_torus(o, d, shape.param, t_min, (*hit).t);
    }
//#endif
    if t < 0.0 {
        return false;
    }
    (*hit).t = t;
    (*hit).prim = SHAPE_REF_BIT | index;
    return true;
}

// Position, normals and uv of a hit on shape `index`. `p` is the hit in the frame (what
// the world position and its error bound come from); `q` is the same point in object
// space (what normals, uv, their derivatives and 3D textures are functions of).
fn shape_surface(index: u32, ray: Ray, t: f32) -> Surface {
    let shape = shapes[index];
    let o = affine_point(shape.frame_from_world, ray.origin);
    let d = affine_vector(shape.frame_from_world, ray.direction);
    let e = shape.frame_exponent;
    var p = o + t * d;
    var q = p;
    var n = vec3f(0.0, 1.0, 0.0);
    var uv = vec2f(0.0);
    // The error of p beyond what affine_point_error counts (the sphere's reprojection).
    var frame_error = 0.0;
//#if spheres
    if shape.kind == SHAPE_SPHERE {
        // Reproject onto the sphere: removes the error of o + t d.
        p = unit_sphere_reproject(p, shape.anchor, e);
        frame_error = SPHERE_REPROJECT_ERROR * length(p);
        n = normalize(ldexp(p, vec3i(-e)) + shape.anchor);
        q = n;
        uv = unit_sphere_uv(n);
    }
//#endif
//#if boxes
    if shape.kind == SHAPE_BOX {
        let slabs = unit_box_slabs(shape.anchor, e);
        n = unit_box_normal(p, slabs[0], slabs[1]);
        // Reproject onto the face: o + t d has an error that grows with t.
        p = select(p, select(slabs[0], slabs[1], n > vec3f(0.0)), n != vec3f(0.0));
        q = select(ldexp(p, vec3i(-e)) + shape.anchor, n, n != vec3f(0.0));
        uv = unit_box_uv(q, n);
    }
//#endif
//#if planes
    if shape.kind == SHAPE_PLANE {
        // The anchor is on the plane (anchor.y = 0): it shifts only uv.
        p.y = 0.0;
        q = ldexp(p, vec3i(-e)) + shape.anchor;
        uv = q.xz;
    }
//#endif
//#if tori
    if shape.kind == SHAPE_TORUS {
        let surface = unit_torus_surface(p, shape.param);
        p = surface[0];
        n = surface[1];
        q = p;
        uv = unit_torus_uv(p);
    }
//#endif
    var s: Surface;
    s.p = affine_point(shape.world_from_frame, p);
    s.error = affine_point_error(shape.world_from_frame, p) + affine_vector_bound(shape.world_from_frame, frame_error);
    s.solid_point = q;
    s.solid_in_render_space = false;
//#if anisotropic || image_textures
    // Object-space derivatives; world_from_frame maps frame vectors, 2^e of object ones.
    let dp = unit_shape_dp_duv(shape.kind, q, n);
//#endif
//#if anisotropic
    var dp_du = dp[0];
    if dot(dp_du, dp_du) == 0.0 {
        dp_du = vec3f(1.0, 0.0, 0.0);
    }
    s.tangent = normalize(affine_vector(shape.world_from_frame, dp_du));
//#endif
//#if image_textures
    s.dp_du = affine_vector(shape.world_from_frame, ldexp(dp[0], vec3i(e)));
    s.dp_dv = affine_vector(shape.world_from_frame, ldexp(dp[1], vec3i(e)));
    // The ray cone's spread changes by the curvature where it reflects: 1/radius for
    // spheres and the tube of a torus (their uniform scale), flat elsewhere.
    let w = shape.world_from_frame;
    let scale = ldexp(pow(abs(dot(w.r0.xyz, cross(w.r1.xyz, w.r2.xyz))), 1.0 / 3.0), e);
    if shape.kind == SHAPE_SPHERE {
        s.curvature = 1.0 / scale;
    }
    if shape.kind == SHAPE_TORUS {
        s.curvature = 1.0 / (shape.param * scale);
    }
//#endif
    s.ng = affine_normal(shape.frame_from_world, n);
    s.ns = s.ng;
    s.uv = uv;
    s.material = shape.material;
    return s;
}

//#if anisotropic || image_textures
// Object-space dp/du and dp/dv of the uv maps above (the derivatives of the lecture's
// formulas); zero where the map is singular (dp/du at the sphere's poles).
fn unit_shape_dp_duv(kind: u32, p: vec3f, n: vec3f) -> array<vec3f, 2> {
    let two_pi = 6.2831853;
    let around = two_pi * vec3f(-p.z, 0.0, p.x);
    let rho = length(p.xz);
    let radial = select(vec3f(0.0), vec3f(p.x, 0.0, p.z) / rho, rho > 0.0);
    if kind == SHAPE_SPHERE {
        // v = 1/2 - asin(y)/pi: dp/dv = -pi dp/dtheta.
        return array<vec3f, 2>(around, -3.14159265 * (vec3f(0.0, rho, 0.0) - p.y * radial));
    }
    if kind == SHAPE_TORUS {
        // v = 1/2 + psi/2pi around the tube: dp/dpsi = (rho - 1) y-hat - y radial.
        return array<vec3f, 2>(around, two_pi * (vec3f(0.0, rho - 1.0, 0.0) - p.y * radial));
    }
    if kind == SHAPE_PLANE {
        return array<vec3f, 2>(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0));
    }
    // Box faces: uv = (q.zy | q.xz | q.xy) with q = (p + 1) / 2.
    if n.x != 0.0 {
        return array<vec3f, 2>(vec3f(0.0, 0.0, 2.0), vec3f(0.0, 2.0, 0.0));
    }
    if n.y != 0.0 {
        return array<vec3f, 2>(vec3f(2.0, 0.0, 0.0), vec3f(0.0, 0.0, 2.0));
    }
    return array<vec3f, 2>(vec3f(2.0, 0.0, 0.0), vec3f(0.0, 2.0, 0.0));
}
//#endif
