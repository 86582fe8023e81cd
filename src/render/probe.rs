//! Probe kernels: run one WGSL function of the shader library over an index range and read
//! the results back, so tests can compare shader code with its CPU formula directly.

use super::buffers::{entry, read_back, record_texture, storage};
use super::device::Gpu;
use crate::error::Result;
use crate::gpu::GpuScene;
use crate::gpu::bindings::Binding;
use crate::gpu::flatten::{frame_info, scene_info};
use crate::gpu::layout::{GpuFrameInfo, GpuSceneInfo};
use crate::gpu::{Feature, Features};
use crate::scene::{RenderSettings, Scene};
use wgpu::util::DeviceExt;

/// What a probe kernel reads: the render's constants, and a Poisson-disk table where the
/// features have that sampler.
pub struct ProbeConstants {
    pub scene: GpuSceneInfo,
    pub frame: GpuFrameInfo,
    pub poisson: Vec<[f32; 2]>,
}

impl ProbeConstants {
    /// The constants a render of `scene` with `settings` has (without a Poisson table).
    pub fn new(scene: &Scene, gpu_scene: &GpuScene, settings: &RenderSettings) -> Self {
        ProbeConstants {
            scene: scene_info(scene, gpu_scene, settings),
            frame: frame_info(&scene.camera, settings),
            poisson: Vec::new(),
        }
    }
}

/// Evaluates `body`'s `fn probe(i: u32) -> vec4f` for i in 0..n with `constants`.
pub fn probe(
    gpu: &Gpu,
    features: Features,
    constants: &ProbeConstants,
    body: &str,
    n: u32,
) -> Result<Vec<[f32; 4]>> {
    let poisson = &constants.poisson[..];
    let wgsl = crate::shader::assemble_probe(features, body);
    crate::shader::validate(&wgsl)?;
    let out = gpu.scoped("running a probe kernel", || -> Result<wgpu::Buffer> {
        let pipeline = test_pipeline(gpu, wgsl, "probe_main");
        let constant = |label: &str, contents: &[u8]| {
            gpu.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage: wgpu::BufferUsages::STORAGE,
                })
        };
        let info_buf = constant("scene info", bytemuck::bytes_of(&constants.scene));
        let frame_buf = constant("frame info", bytemuck::bytes_of(&constants.frame));
        let out = storage(
            gpu,
            "probe output",
            &vec![[0f32; 4]; n.max(1) as usize],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        let poisson_buf = if features.contains(Feature::SamplerPoisson) {
            Some(storage(
                gpu,
                "poisson table",
                poisson,
                wgpu::BufferUsages::empty(),
            )?)
        } else {
            None
        };
        use crate::gpu::bindings::{FRAME_INFO, POISSON_POINTS, PROBE_OUT, SCENE_INFO};
        let mut entries = vec![
            entry(SCENE_INFO.index, &info_buf),
            entry(FRAME_INFO.index, &frame_buf),
            entry(PROBE_OUT.index, &out),
        ];
        if let Some(p) = &poisson_buf {
            entries.push(entry(POISSON_POINTS.index, p));
        }
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(n.div_ceil(64).max(1), 1, 1);
        }
        gpu.queue.submit([encoder.finish()]);
        Ok(out)
    })??;
    Ok(bytemuck::pod_collect_to_vec(&read_back(gpu, &out)?))
}

/// Reads `count` records from the record texture `records` holds the bytes of, through the
/// shader's decoder expression `decode` (WGSL over the record index `i`, e.g.
/// `bvh_node(i)`, giving a `wgsl_type`) in the shader for `features`, and stores each into
/// an `array<wgsl_type>` storage buffer of `stride`-byte elements. What comes back is each
/// record as the shader sees it, in the storage layout `tests/layout.rs` holds to Rust's:
/// equal to the uploaded bytes when the decoder reads every word where the host put it.
#[allow(clippy::too_many_arguments)]
pub fn decode_records(
    gpu: &Gpu,
    features: Features,
    binding: &Binding,
    decode: &str,
    wgsl_type: &str,
    records: &[u8],
    count: u32,
    stride: usize,
) -> Result<Vec<u8>> {
    let mut wgsl = crate::shader::assemble(features, crate::shader::Kernel::Render);
    wgsl.push_str(&format!(
        "\n@group(FRAME_GROUP) @binding(PROBE_OUT_BINDING) var<storage, read_write> decoded: array<{wgsl_type}>;\n\
         @compute @workgroup_size(64, 1, 1)\n\
         fn decode_main(@builtin(global_invocation_id) gid: vec3u) {{\n\
         \x20   let i = gid.x;\n\
         \x20   if i < arrayLength(&decoded) {{\n\
         \x20       decoded[i] = {decode};\n\
         \x20   }}\n\
         }}\n"
    ));
    crate::shader::validate(&wgsl)?;
    let view = record_texture(gpu, "decoded records", records)?;
    let out = gpu.scoped("running a decoding kernel", || -> Result<wgpu::Buffer> {
        let pipeline = test_pipeline(gpu, wgsl, "decode_main");
        let out = storage(
            gpu,
            "decoded records",
            &vec![0u8; count as usize * stride],
            wgpu::BufferUsages::COPY_SRC,
        )?;
        use crate::gpu::bindings::{FRAME_GROUP, PROBE_OUT};
        let out_bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("decoded"),
            layout: &pipeline.get_bind_group_layout(FRAME_GROUP),
            entries: &[entry(PROBE_OUT.index, &out)],
        });
        let records_bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("records"),
            layout: &pipeline.get_bind_group_layout(binding.group),
            entries: &[wgpu::BindGroupEntry {
                binding: binding.index,
                resource: wgpu::BindingResource::TextureView(&view),
            }],
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(FRAME_GROUP, &out_bind, &[]);
            pass.set_bind_group(binding.group, &records_bind, &[]);
            pass.dispatch_workgroups(count.div_ceil(64).max(1), 1, 1);
        }
        gpu.queue.submit([encoder.finish()]);
        Ok(out)
    })??;
    read_back(gpu, &out)
}

/// A pipeline of `wgsl`'s `entry` with its layout taken from the shader (no disk cache:
/// these kernels are made for one test).
fn test_pipeline(gpu: &Gpu, wgsl: String, entry: &str) -> wgpu::ComputePipeline {
    let module = gpu
        .device
        .create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(entry),
            source: wgpu::ShaderSource::Wgsl(wgsl.into()),
        });
    gpu.device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: None,
            module: &module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
}
