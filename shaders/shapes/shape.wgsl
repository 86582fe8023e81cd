// Dispatch over the analytic shapes (their record and frame are in shapes/frame.wgsl,
// each kind's intersection, surface and derivatives in its own file).

// Tests shape `index`; on a hit nearer than (*hit).t records it and returns true.
fn intersect_shape(index: u32, ray: Ray, t_min: f32, hit: ptr<function, Hit>) -> bool {
    let shape = shape_record(index);
    let o = affine_point(shape.frame_from_render, ray.origin);
    let d = affine_vector(shape.frame_from_render, ray.direction);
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
//#if quads
    if shape.kind == SHAPE_QUAD {
        t = intersect_unit_quad(o, d, shape.anchor, shape.frame_exponent, t_min, (*hit).t);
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
    let shape = shape_record(index);
    let o = affine_point(shape.frame_from_render, ray.origin);
    let d = affine_vector(shape.frame_from_render, ray.direction);
    let e = shape.frame_exponent;
    let p_hit = o + t * d;
    // The plane's surface is where the ray meets it; the others replace it.
    var u = UnitSurface(p_hit, p_hit, vec3f(0.0, 1.0, 0.0), vec2f(0.0), 0.0);
//#if spheres
    if shape.kind == SHAPE_SPHERE {
        u = unit_sphere_surface(p_hit, shape.anchor, e);
    }
//#endif
//#if boxes
    if shape.kind == SHAPE_BOX {
        u = unit_box_surface(p_hit, shape.anchor, e);
    }
//#endif
//#if planes
    if shape.kind == SHAPE_PLANE {
        u = unit_plane_surface(p_hit, shape.anchor, e);
    }
//#endif
//#if quads
    if shape.kind == SHAPE_QUAD {
        u = unit_quad_surface(p_hit, shape.anchor, e);
    }
//#endif
//#if tori
    if shape.kind == SHAPE_TORUS {
        u = unit_torus_surface_at(p_hit, shape.param);
    }
//#endif
    let p = u.p;
    let q = u.q;
    let n = u.n;
    let uv = u.uv;
    let frame_error = u.frame_error;
    var s: Surface;
    s.p = affine_point(shape.render_from_frame, p);
    s.error = affine_point_error(shape.render_from_frame, p) + affine_vector_bound(shape.render_from_frame, frame_error);
    s.solid_point = q;
    s.solid_in_render_space = false;
//#if anisotropic || image_textures
    // Object-space derivatives; render_from_frame maps frame vectors, 2^e of object ones.
    let dp = unit_shape_dp_duv(shape.kind, q, n);
//#endif
//#if anisotropic
    var dp_du = dp[0];
    if dot(dp_du, dp_du) == 0.0 {
        dp_du = vec3f(1.0, 0.0, 0.0);
    }
    s.tangent = normalize(affine_vector(shape.render_from_frame, dp_du));
//#endif
//#if image_textures
    s.dp_du = affine_vector(shape.render_from_frame, ldexp(dp[0], vec3i(e)));
    s.dp_dv = affine_vector(shape.render_from_frame, ldexp(dp[1], vec3i(e)));
    // The ray cone's spread changes by the curvature where it reflects: 1/radius for
    // spheres and the tube of a torus (their uniform scale), flat elsewhere.
    let w = shape.render_from_frame;
    let scale = ldexp(pow(abs(dot(w.r0.xyz, cross(w.r1.xyz, w.r2.xyz))), 1.0 / 3.0), e);
    if shape.kind == SHAPE_SPHERE {
        s.curvature = 1.0 / scale;
    }
    if shape.kind == SHAPE_TORUS {
        s.curvature = 1.0 / (shape.param * scale);
    }
//#endif
    s.ng = affine_normal(shape.frame_from_render, n);
    s.ns = s.ng;
    s.uv = uv;
    s.material = shape.material;
    return s;
}

//#if anisotropic || image_textures
// Object-space dp/du and dp/dv of the kind's uv map at q (normal n); zero where the map is
// singular (dp/du at the sphere's poles).
fn unit_shape_dp_duv(kind: u32, q: vec3f, n: vec3f) -> array<vec3f, 2> {
//#if spheres
    if kind == SHAPE_SPHERE {
        return unit_sphere_dp_duv(q);
    }
//#endif
//#if tori
    if kind == SHAPE_TORUS {
        return unit_torus_dp_duv(q);
    }
//#endif
//#if planes
    if kind == SHAPE_PLANE {
        return unit_plane_dp_duv();
    }
//#endif
//#if quads
    if kind == SHAPE_QUAD {
        return unit_quad_dp_duv();
    }
//#endif
//#if boxes
    return unit_box_dp_duv(n);
//#else
    return array<vec3f, 2>(vec3f(0.0), vec3f(0.0));
//#endif
}
//#endif
