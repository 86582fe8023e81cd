//! Every `#[repr(C)]` struct that crosses to WGSL has the size and field offsets that naga
//! computes for its WGSL twin in the assembled shader.

use naga::proc::Layouter;
use prism::gpu::Features;
use prism::gpu::layout::*;
use prism::shader::{Kernel, assemble, validate};
use std::mem::{offset_of, size_of};

/// (WGSL struct name, Rust size, [(field, Rust offset)]).
type Expected = (&'static str, usize, Vec<(&'static str, usize)>);

macro_rules! fields {
    ($t:ty, $wgsl:literal, [$($f:ident),* $(,)?]) => {
        ($wgsl, size_of::<$t>(), vec![$((stringify!($f), offset_of!($t, $f))),*])
    };
}

fn expected() -> Vec<Expected> {
    vec![
        fields!(
            GpuBvhNode,
            "BvhNode",
            [bounds_min, left_or_first, bounds_max, count]
        ),
        fields!(
            GpuWideNode,
            "WideNode",
            [
                origin,
                exponents_imask,
                child_base,
                prim_base,
                slot_meta,
                q_lo_x,
                q_lo_y,
                q_lo_z,
                q_hi_x,
                q_hi_y,
                q_hi_z
            ]
        ),
        fields!(
            GpuTriangle,
            "Triangle",
            [p0, material, p1, normals, p2, uvs]
        ),
        fields!(GpuTriangleNormals, "TriangleNormals", [n0, n1, n2]),
        fields!(GpuTriangleUvs, "TriangleUvs", [uv0, uv1, uv2]),
        fields!(
            GpuInstance,
            "Instance",
            [object_from_render, render_from_object, root, _pad]
        ),
        fields!(GpuAffine, "Affine", [r0, r1, r2]),
        fields!(
            GpuShape,
            "Shape",
            [
                frame_from_render,
                render_from_frame,
                kind,
                material,
                id,
                param,
                anchor,
                frame_exponent
            ]
        ),
        fields!(
            GpuMaterial,
            "Material",
            [
                diffuse,
                shininess,
                specular,
                ior,
                ambient,
                alpha,
                reflectivity,
                fresnel,
                transmission,
                flags,
                absorption,
                texture,
                bump,
                specular_map,
                anisotropy,
                emission,
                _pad
            ]
        ),
        fields!(
            GpuTexture,
            "Texture",
            [
                kind,
                octaves,
                fade,
                seed,
                color,
                frequency,
                uv_u,
                noise_frequency,
                uv_v,
                noise_amplitude,
                world_from_render,
                image_filter,
                image_size,
                image_levels,
                image_offset,
                image_srgb,
                strength,
                _pad
            ]
        ),
        fields!(
            GpuEmitter,
            "Emitter",
            [
                key,
                probability,
                cdf,
                size,
                point,
                material,
                edge_u,
                kind,
                edge_v,
                _pad
            ]
        ),
        fields!(
            GpuLight,
            "Light",
            [
                position,
                flags,
                radiance,
                radius,
                attenuation,
                shadow_rays,
                spot_direction,
                spot_exponent,
                spot_cos_outer,
                spot_cos_inner,
                strata_x,
                _pad,
            ]
        ),
        fields!(
            GpuSceneInfo,
            "SceneInfo",
            [
                background,
                _pad0,
                ambient,
                _pad1,
                width,
                height,
                light_count,
                bounded_shape_count,
                plane_count,
                bvh_node_count,
                spp,
                pixel_sampler,
                pixel_filter,
                strata_x,
                strata_y,
                adaptive_min_spp,
                adaptive_threshold,
                max_depth,
                min_weight,
                ray_stack_limit,
                light_selection,
                environment_width,
                environment_height,
                environment_mean_weight,
                environment_rotation,
                path_sampling,
                emitter_count,
            ]
        ),
        fields!(
            GpuFrameInfo,
            "FrameInfo",
            [
                camera_position,
                tan_half_fov_y,
                camera_right,
                aspect,
                camera_up,
                aperture,
                camera_forward,
                focus_distance,
                seed,
                camera_medium,
            ]
        ),
        fields!(
            GpuDispatch,
            "Dispatch",
            [
                tile_origin,
                tile_size,
                sample_begin,
                sample_count,
                list_begin,
                list_count,
                film_origin,
                film_width,
                estimate_round
            ]
        ),
        fields!(GpuRay, "TraceRay", [origin, t_min, direction, t_max]),
        fields!(GpuHit, "TraceHit", [t, prim, uv, normal, _pad]),
        fields!(
            GpuTraceParams,
            "TraceParams",
            [ray_count, any_hit, row_stride, _pad]
        ),
    ]
}

#[test]
fn rust_and_wgsl_layouts_agree() {
    let mut checked = Vec::new();
    let wide = Features::all();
    let binary = wide.without(prism::gpu::Feature::WideBvh);
    for (features, kernel) in [
        (binary, Kernel::Render),
        (binary, Kernel::Trace),
        (wide, Kernel::Render),
        (wide, Kernel::Trace),
    ] {
        let module = validate(&assemble(features, kernel)).expect("full shader validates");
        let mut layouter = Layouter::default();
        layouter.update(module.to_ctx()).expect("layout");
        for (handle, ty) in module.types.iter() {
            let (Some(name), naga::TypeInner::Struct { members, span }) = (&ty.name, &ty.inner)
            else {
                continue;
            };
            let Some((_, size, fields)) = expected().into_iter().find(|(n, _, _)| n == name) else {
                continue;
            };
            assert_eq!(
                *span as usize, size,
                "{name}: WGSL size {span} vs Rust {size}"
            );
            assert_eq!(
                layouter[handle].size as usize, size,
                "{name}: layouter size"
            );
            // Rust pads vec3 + scalar pairs explicitly; WGSL may fold a pad into alignment.
            // Every Rust field that exists in WGSL must sit at the same offset.
            for (field, offset) in &fields {
                match members.iter().find(|m| m.name.as_deref() == Some(field)) {
                    Some(m) => assert_eq!(m.offset as usize, *offset, "{name}.{field}"),
                    None => assert!(field.starts_with("_pad"), "{name}.{field} missing in WGSL"),
                }
            }
            for m in members {
                let n = m.name.as_deref().unwrap_or("");
                assert!(
                    fields.iter().any(|(f, _)| *f == n),
                    "{name}.{n} exists in WGSL only"
                );
            }
            checked.push(name.clone());
        }
    }
    for (name, _, _) in expected() {
        assert!(
            checked.iter().any(|c| c == name),
            "{name} was not found in any assembled shader"
        );
    }
}
