// Mesh instances: a placement of a mesh whose triangles are traced through the mesh's own
// BVH (a BLAS) with the ray moved into the mesh's object space. The tree walks themselves
// are in bvh.wgsl or wide_bvh.wgsl (`intersect_instance`); this file holds what both share.

struct Instance {
    object_from_render: Affine,
    render_from_object: Affine,
    root: u32,
}

@group(SCENE_GROUP) @binding(INSTANCES_BINDING) var instance_records: texture_2d<u32>;

// Instance `i`: seven texels, its words in GpuInstance's order.
fn instance_record(i: u32) -> Instance {
    let object_from_render = Affine(bitcast<vec4f>(record_texel(instance_records, 7u * i)), bitcast<vec4f>(record_texel(instance_records, 7u * i + 1u)), bitcast<vec4f>(record_texel(instance_records, 7u * i + 2u)));
    let render_from_object = Affine(bitcast<vec4f>(record_texel(instance_records, 7u * i + 3u)), bitcast<vec4f>(record_texel(instance_records, 7u * i + 4u)), bitcast<vec4f>(record_texel(instance_records, 7u * i + 5u)));
    return Instance(object_from_render, render_from_object, record_texel(instance_records, 7u * i + 6u).x);
}

// A triangle's surface, computed in its mesh's object space, moved to the instance's place.
// 3D textures see the object-space point, so they move with the instance.
fn instanced_surface(object: Surface, inst: Instance) -> Surface {
    var s = object;
    let m = inst.render_from_object;
    s.p = affine_point(m, object.p);
    // The object-space error, scaled by the map's largest row sum, plus the map's own.
    let gain = max(max(dot(abs(m.r0.xyz), vec3f(1.0)), dot(abs(m.r1.xyz), vec3f(1.0))), dot(abs(m.r2.xyz), vec3f(1.0)));
    s.error = affine_point_error(m, object.p) + gain * object.error;
    // Normals map by the inverse transpose, which keeps them on the side they face even
    // under a mirroring map (placed meshes swap two vertices there for the same result).
    s.ng = affine_normal(inst.object_from_render, object.ng);
    s.ns = affine_normal(inst.object_from_render, object.ns);
    s.solid_in_render_space = false;
//#if anisotropic
    s.tangent = lathe_tangent(s.ng);
//#endif
//#if image_textures
    s.dp_du = affine_vector(m, object.dp_du);
    s.dp_dv = affine_vector(m, object.dp_dv);
//#endif
    return s;
}
