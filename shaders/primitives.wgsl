// The primitive dispatch: a BVH leaf slot refers either to a triangle or, with
// SHAPE_REF_BIT set, to an analytic shape. Only the kinds a scene has are compiled in.

// A candidate hit during traversal; the full Surface is built once, after traversal.
struct Hit {
    t: f32,
    // Primitive ref (triangle index or SHAPE_REF_BIT | shape index); NONE for a miss.
    prim: u32,
    // Triangle barycentrics (b1, b2).
    uv: vec2f,
    // The mesh instance a triangle was hit through, or NONE.
    instance: u32,
}

// What shading needs to know about a hit point.
struct Surface {
    p: vec3f,
    // Bound on the rounding error of p, per component, in world units: how far a new ray
    // must start from p to be surely off the surface (offset_ray_origin).
    error: f32,
    // Geometric normal, unit length: the side the surface faces by its winding/shape.
    ng: vec3f,
    // Shading normal (interpolated vertex normals, later normal maps).
    ns: vec3f,
    uv: vec2f,
    material: u32,
    // The point 3D textures see: object space for analytic shapes, render space for
    // triangles (a texture adds the render origin to make it world space).
    solid_point: vec3f,
    solid_in_render_space: bool,
    // A unit tangent (the direction of increasing u where the shape has one): orients
    // anisotropic highlights; computed only in shaders with the anisotropic feature.
    tangent: vec3f,
    // World-space derivatives of the point along u and v (unnormalised): the frame of
    // normal maps and, with the ray cone, the texture footprint. Image textures only.
    dp_du: vec3f,
    dp_dv: vec3f,
    // Signed curvature (1/radius) the ray cone's spread changes by at a reflection.
    curvature: f32,
    // How (u, v) changes across the ray cone's footprint, one column per axis of the
    // ellipse it cuts from the surface (set by shading_surface).
    duv: mat2x2f,
}

// Ray constants computed once per traversal.
struct PreparedRay {
    inv_direction: vec3f,
//#if triangles
    tri: TriangleRay,
//#endif
}

fn prepare_ray(ray: Ray) -> PreparedRay {
    var p: PreparedRay;
    p.inv_direction = safe_inverse(ray.direction);
//#if triangles
    p.tri = triangle_ray(ray);
//#endif
    return p;
}

//#if planes
// The unbounded planes, which no tree holds: tested before the tree so their hit distance
// prunes it. True when `any_hit` asks and one was hit.
fn intersect_planes(ray: Ray, t_min: f32, hit: ptr<function, Hit>, any_hit: bool) -> bool {
    for (var i = 0u; i < scene_info.plane_count; i++) {
        if intersect_shape(scene_info.bounded_shape_count + i, ray, t_min, hit) && any_hit {
            return true;
        }
    }
    return false;
}
//#endif

fn intersect_ref(prim: u32, ray: Ray, pre: PreparedRay, t_min: f32, hit: ptr<function, Hit>, any_hit: bool) -> bool {
    var found = false;
    if (prim & SHAPE_REF_BIT) != 0u {
//#if spheres || boxes || quads || tori
        found = intersect_shape(prim & ~SHAPE_REF_BIT, ray, t_min, hit);
//#endif
    } else {
//#if instances
        if (prim & INSTANCE_REF_BIT) != 0u {
            return intersect_instance(prim & ~INSTANCE_REF_BIT, ray, t_min, hit, any_hit);
        }
//#endif
//#if triangles
        found = intersect_triangle(prim, pre.tri, t_min, hit);
        if found {
            (*hit).instance = NONE;
        }
//#endif
    }
    return found;
}

fn surface_at(ray: Ray, hit: Hit) -> Surface {
    var s: Surface;
//#if spheres || boxes || planes || quads || tori
    if (hit.prim & SHAPE_REF_BIT) != 0u {
        s = shape_surface(hit.prim & ~SHAPE_REF_BIT, ray, hit.t);
    }
//#endif
//#if triangles
    if (hit.prim & SHAPE_REF_BIT) == 0u {
        s = triangle_surface(hit.prim, hit.uv);
//#if instances
        if hit.instance != NONE {
            s = instanced_surface(s, instance_record(hit.instance));
        }
//#endif
    }
//#endif
    return s;
}

// The number a hit primitive goes by outside the shader (the trace API's `prim`, the
// primitive output layer): a shape's index in the scene file's order, then the triangles
// after every shape, in mesh order (an instance's triangles count once, as its mesh's).
fn primitive_id(hit: Hit) -> u32 {
    if (hit.prim & SHAPE_REF_BIT) != 0u {
//#if spheres || boxes || planes || quads || tori
        return shape_record(hit.prim & ~SHAPE_REF_BIT).id;
//#else
        return NONE;
//#endif
    }
    return scene_info.bounded_shape_count + scene_info.plane_count + hit.prim;
}
