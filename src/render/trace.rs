//! The `trace` API: casts caller-given rays through the renderer's own WGSL traversal.

use super::buffers::{SceneBuffers, entry, read_back, storage};
use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::GpuScene;
use crate::gpu::flatten::{FrameSettings, scene_info};
use crate::gpu::layout::{GpuHit, GpuRay, GpuTraceParams};
use crate::scene::Scene;
use crate::shader::Kernel;
use wgpu::util::DeviceExt;

/// Rays per dispatch: 32 MiB of rays, within every device's binding limit.
const CHUNK: usize = 1 << 20;
/// Threads per row of the 2D dispatch grid (workgroups of 64 along x).
const ROW_WORKGROUPS: u32 = 1024;

/// Closest hit, or (with `any_hit`) any hit in (t_min, t_max) as for shadow rays.
pub fn trace(
    gpu: &Gpu,
    scene: &Scene,
    gpu_scene: &GpuScene,
    rays: &[GpuRay],
    any_hit: bool,
) -> Result<Vec<GpuHit>> {
    if rays.is_empty() {
        return Ok(Vec::new());
    }
    let pipeline = gpu.pipeline(gpu_scene.features, Kernel::Trace)?;
    let buffers = SceneBuffers::upload(gpu, gpu_scene, gpu_scene.features)?;
    let bind1 = gpu.scoped("binding the scene", || {
        buffers.bind_group(gpu, &pipeline, Kernel::Trace)
    })?;
    let info = scene_info(scene, gpu_scene, &FrameSettings::single_pixel());
    let mut hits = Vec::with_capacity(rays.len());
    for chunk in rays.chunks(CHUNK) {
        let groups = (chunk.len() as u32).div_ceil(64);
        let params = GpuTraceParams {
            ray_count: chunk.len() as u32,
            any_hit: any_hit as u32,
            row_stride: ROW_WORKGROUPS * 64,
            _pad: 0,
        };
        let out = gpu.scoped("tracing rays", || -> Result<wgpu::Buffer> {
            let info_buf = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("scene info"),
                    contents: bytemuck::bytes_of(&info),
                    usage: wgpu::BufferUsages::STORAGE,
                });
            let params_buf = gpu
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("trace params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::STORAGE,
                });
            let ray_buf = storage(gpu, "rays", chunk, wgpu::BufferUsages::empty())?;
            let hit_buf = storage(
                gpu,
                "hits",
                &vec![GpuHit::default_miss(); chunk.len()],
                wgpu::BufferUsages::COPY_SRC,
            )?;
            let bind0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("trace"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    entry(0, &info_buf),
                    entry(5, &params_buf),
                    entry(6, &ray_buf),
                    entry(7, &hit_buf),
                ],
            });
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, &bind0, &[]);
                pass.set_bind_group(1, &bind1, &[]);
                pass.dispatch_workgroups(
                    groups.min(ROW_WORKGROUPS),
                    groups.div_ceil(ROW_WORKGROUPS),
                    1,
                );
            }
            gpu.queue.submit([encoder.finish()]);
            Ok(hit_buf)
        })??;
        let bytes = read_back(gpu, &out)?;
        hits.extend(bytemuck::pod_collect_to_vec::<u8, GpuHit>(&bytes));
    }
    if hits.len() != rays.len() {
        return Err(Error::Gpu("trace returned the wrong number of hits".into()));
    }
    Ok(hits)
}
