//! Probe kernels: run one WGSL function of the shader library over an index range and read
//! the results back, so tests can compare shader code with its CPU formula directly.

use super::buffers::{entry, read_back, storage};
use super::device::Gpu;
use crate::error::Result;
use crate::gpu::GpuScene;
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
        let module = gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("probe"),
                source: wgpu::ShaderSource::Wgsl(wgsl.into()),
            });
        let pipeline = gpu
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("probe"),
                layout: None,
                module: &module,
                entry_point: Some("probe_main"),
                compilation_options: Default::default(),
                cache: None,
            });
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
