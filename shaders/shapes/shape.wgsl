// Analytic shapes (GpuShape): each is intersected in its own object space, where it is a
// unit sphere, the cube [-1, 1]^3, the plane y = 0 or a torus of major radius 1 (minor
// radius `param`). The object-space direction is not
// renormalised, so the ray parameter t is the same in both spaces.

struct Shape {
    object_from_world: Affine,
    world_from_object: Affine,
    kind: u32,
    material: u32,
    id: u32,
    param: f32,
}

@group(1) @binding(4) var<storage, read> shapes: array<Shape>;

// Tests shape `index`; on a hit nearer than (*hit).t records it and returns true.
fn intersect_shape(index: u32, ray: Ray, t_min: f32, hit: ptr<function, Hit>) -> bool {
    let shape = shapes[index];
    let o = affine_point(shape.object_from_world, ray.origin);
    let d = affine_vector(shape.object_from_world, ray.direction);
    var t = -1.0;
//#if spheres
    if shape.kind == SHAPE_SPHERE {
        t = intersect_unit_sphere(o, d, t_min, (*hit).t);
    }
//#endif
//#if boxes
    if shape.kind == SHAPE_BOX {
        t = intersect_unit_box(o, d, t_min, (*hit).t);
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

// Position, normals and uv of a hit on shape `index`.
fn shape_surface(index: u32, ray: Ray, t: f32) -> Surface {
    let shape = shapes[index];
    let o = affine_point(shape.object_from_world, ray.origin);
    let d = affine_vector(shape.object_from_world, ray.direction);
    var p = o + t * d;
    var n = vec3f(0.0, 1.0, 0.0);
    var uv = vec2f(0.0);
//#if spheres
    if shape.kind == SHAPE_SPHERE {
        // Reproject onto the sphere: removes the error of o + t d.
        n = normalize(p);
        p = n;
        uv = unit_sphere_uv(n);
    }
//#endif
//#if boxes
    if shape.kind == SHAPE_BOX {
        n = unit_box_normal(p);
        // Reproject onto the face: o + t d has an error that grows with t.
        p = select(p, n, n != vec3f(0.0));
        uv = unit_box_uv(p, n);
    }
//#endif
//#if planes
    if shape.kind == SHAPE_PLANE {
        p.y = 0.0;
        uv = p.xz;
    }
//#endif
//#if tori
    if shape.kind == SHAPE_TORUS {
        let surface = unit_torus_surface(p, shape.param);
        p = surface[0];
        n = surface[1];
        uv = unit_torus_uv(p);
    }
//#endif
    var s: Surface;
    s.p = affine_point(shape.world_from_object, p);
    s.error = affine_point_error(shape.world_from_object, p);
    s.solid_point = p;
    s.solid_in_render_space = false;
//#if anisotropic
    // dp/du: around the y axis for sphere and torus, the face's u axis for box and plane.
    var dp_du = vec3f(-p.z, 0.0, p.x);
    if shape.kind == SHAPE_BOX || shape.kind == SHAPE_PLANE {
        dp_du = select(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0), abs(n.x) > 0.5);
    }
    if dot(dp_du, dp_du) == 0.0 {
        dp_du = vec3f(1.0, 0.0, 0.0);
    }
    s.tangent = normalize(affine_vector(shape.world_from_object, dp_du));
//#endif
    s.ng = affine_normal(shape.object_from_world, n);
    s.ns = s.ng;
    s.uv = uv;
    s.material = shape.material;
    return s;
}
