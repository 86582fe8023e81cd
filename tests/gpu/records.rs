//! The record textures: every decoder in shaders/ reads each word of its record where the
//! host's `#[repr(C)]` struct put it (src/gpu/layout.rs). Records of distinct words go up
//! as a record texture; each comes back through its decoder, stored as the WGSL struct in a
//! storage buffer (whose layout tests/layout.rs holds to Rust's), and must equal the bytes
//! that went up, word for word. 5,000 records span several texture rows.

use super::gpu;
use prism::gpu::bindings::{self, Binding};
use prism::gpu::layout::*;
use prism::gpu::{Feature, Features};
use prism::render::probe::decode_records;
use std::mem::size_of;

const COUNT: u32 = 5_000;

/// Distinct words that are also finite floats, so an f32 field passes them unchanged:
/// word w is the float 1 + w / 2^22 (w < 2^22).
fn words(n: usize) -> Vec<u32> {
    (0..n as u32)
        .map(|w| (1.0f32 + w as f32 / 4_194_304.0).to_bits())
        .collect()
}

/// Uploads `COUNT` records of `record_bytes`, decodes them with `decode` and compares the
/// first `compared` bytes of each (the rest is padding the decoder need not fill).
fn round_trip(
    features: Features,
    binding: &Binding,
    decode: &str,
    wgsl_type: &str,
    record_bytes: usize,
    compared: usize,
) {
    let Some(gpu) = gpu() else { return };
    let sent = words(COUNT as usize * record_bytes / 4);
    let bytes: &[u8] = bytemuck::cast_slice(&sent);
    let back = decode_records(
        gpu,
        features,
        binding,
        decode,
        wgsl_type,
        bytes,
        COUNT,
        record_bytes,
    )
    .unwrap_or_else(|e| panic!("{decode}: {e}"));
    let back: Vec<u32> = bytemuck::pod_collect_to_vec(&back);
    let per = record_bytes / 4;
    for r in 0..COUNT as usize {
        for w in 0..compared / 4 {
            let k = r * per + w;
            assert_eq!(
                back[k],
                sent[k],
                "{decode}: record {r}, word {w} (byte {}) reads the uploaded word {}",
                4 * w,
                sent.iter()
                    .position(|&s| s == back[k])
                    .map_or("none".into(), |p| format!(
                        "{} of record {}",
                        p % per,
                        p / per
                    ))
            );
        }
    }
}

fn whitted() -> Features {
    Features::full_for(Features::default())
}

fn wide_path() -> Features {
    Features::full_for(
        Features::default()
            .with(Feature::WideBvh)
            .with(Feature::Path),
    )
}

#[test]
fn every_record_decoder_reads_each_word_where_the_host_put_it() {
    let cases: [(Features, &Binding, &str, &str, usize, usize); 13] = [
        (
            whitted(),
            &bindings::NODES,
            "bvh_node(i)",
            "BvhNode",
            size_of::<GpuBvhNode>(),
            size_of::<GpuBvhNode>(),
        ),
        (
            wide_path(),
            &bindings::NODES,
            "wide_node(i)",
            "WideNode",
            size_of::<GpuWideNode>(),
            size_of::<GpuWideNode>(),
        ),
        (whitted(), &bindings::PRIM_REFS, "prim_ref(i)", "u32", 4, 4),
        (
            whitted(),
            &bindings::TRIANGLES,
            "triangle_record(i)",
            "Triangle",
            size_of::<GpuTriangle>(),
            size_of::<GpuTriangle>(),
        ),
        (
            whitted(),
            &bindings::TRIANGLE_NORMALS,
            "triangle_normals_record(i)",
            "TriangleNormals",
            size_of::<GpuTriangleNormals>(),
            size_of::<GpuTriangleNormals>(),
        ),
        (
            whitted(),
            &bindings::TRIANGLE_UVS,
            "triangle_uvs_record(i)",
            "TriangleUvs",
            size_of::<GpuTriangleUvs>(),
            size_of::<GpuTriangleUvs>(),
        ),
        (
            whitted(),
            &bindings::SHAPES,
            "shape_record(i)",
            "Shape",
            size_of::<GpuShape>(),
            size_of::<GpuShape>(),
        ),
        (
            whitted(),
            &bindings::MATERIALS,
            "material_record(i)",
            "Material",
            size_of::<GpuMaterial>(),
            size_of::<GpuMaterial>(),
        ),
        (
            whitted(),
            &bindings::LIGHTS,
            "light_record(i)",
            "Light",
            size_of::<GpuLight>(),
            size_of::<GpuLight>(),
        ),
        (
            whitted(),
            &bindings::TEXTURES,
            "texture_record(i)",
            "Texture",
            size_of::<GpuTexture>(),
            size_of::<GpuTexture>(),
        ),
        // The WGSL Instance ends at `root`; the rest of its 112 bytes is padding.
        (
            whitted(),
            &bindings::INSTANCES,
            "instance_record(i)",
            "Instance",
            size_of::<GpuInstance>(),
            100,
        ),
        (
            wide_path(),
            &bindings::EMITTERS,
            "emitter_record(i)",
            "Emitter",
            size_of::<GpuEmitter>(),
            size_of::<GpuEmitter>(),
        ),
        (
            whitted(),
            &bindings::ENVIRONMENT,
            "environment_value(i)",
            "f32",
            4,
            4,
        ),
    ];
    for (features, binding, decode, wgsl_type, record_bytes, compared) in cases {
        round_trip(features, binding, decode, wgsl_type, record_bytes, compared);
    }
}
