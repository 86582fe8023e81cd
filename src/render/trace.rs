//! The `trace` API: casts caller-given rays through the renderer's own WGSL traversal.

use super::buffers::{SceneBuffers, bind_group, read_back, storage};
use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::GpuScene;
use crate::gpu::flatten::scene_info;
use crate::gpu::layout::{GpuHit, GpuRay, GpuSceneInfo, GpuTraceParams};
use crate::scene::Scene;
use crate::shader::Kernel;
use std::sync::Arc;
use wgpu::util::DeviceExt;

/// Rays per dispatch: 32 MiB of rays, within every device's binding limit.
const CHUNK: usize = 1 << 20;
/// Workgroups per row of the 2D dispatch grid (rays beyond wrap to the next row).
const ROW_WORKGROUPS: u32 = 1024;
/// The shader's default `trace_workgroup_size`.
pub const DEFAULT_WORKGROUP_SIZE: u32 = 64;

/// A scene uploaded once for many `trace` calls: the pipeline, the scene buffers and their
/// bind group. Benchmarks keep one so a call costs only the rays' upload, the dispatch and
/// the hits' readback.
pub struct Tracer<'a> {
    gpu: &'a Gpu,
    pipeline: Arc<wgpu::ComputePipeline>,
    bind1: wgpu::BindGroup,
    info: GpuSceneInfo,
    workgroup_size: u32,
    /// The features the trace shader was built for.
    features: crate::gpu::Features,
    /// Kept alive for `bind1`.
    _buffers: SceneBuffers,
}

impl<'a> Tracer<'a> {
    /// Uploads the scene and gets the (cached) trace pipeline.
    pub fn new(gpu: &'a Gpu, scene: &Scene, gpu_scene: &GpuScene) -> Result<Tracer<'a>> {
        let pipeline = gpu.pipeline(gpu_scene.features, Kernel::Trace)?;
        Tracer::with_pipeline(gpu, scene, gpu_scene, pipeline, DEFAULT_WORKGROUP_SIZE)
    }

    /// A tracer whose kernel runs `workgroup_size` threads per workgroup (compiled afresh,
    /// outside the pipeline caches), for the workgroup-size sweep.
    pub fn with_workgroup_size(
        gpu: &'a Gpu,
        scene: &Scene,
        gpu_scene: &GpuScene,
        workgroup_size: u32,
    ) -> Result<Tracer<'a>> {
        let limit = gpu.device.limits().max_compute_workgroup_size_x;
        if workgroup_size == 0 || workgroup_size > limit {
            return Err(Error::Usage(format!(
                "workgroup size {workgroup_size}: expected 1 to {limit} on this device"
            )));
        }
        let pipeline = gpu.compile_with(
            gpu_scene.features,
            Kernel::Trace,
            false,
            &[("trace_workgroup_size", workgroup_size as f64)],
        )?;
        Tracer::with_pipeline(gpu, scene, gpu_scene, Arc::new(pipeline), workgroup_size)
    }

    fn with_pipeline(
        gpu: &'a Gpu,
        scene: &Scene,
        gpu_scene: &GpuScene,
        pipeline: Arc<wgpu::ComputePipeline>,
        workgroup_size: u32,
    ) -> Result<Tracer<'a>> {
        let buffers = SceneBuffers::upload(gpu, gpu_scene, gpu_scene.features)?;
        let bind1 = buffers.bind_group(gpu, &pipeline, Kernel::Trace)?;
        Ok(Tracer {
            gpu,
            pipeline,
            bind1,
            // The trace kernel reads only the scene's counts.
            info: scene_info(scene, gpu_scene, &scene.render),
            workgroup_size,
            features: gpu_scene.features,
            _buffers: buffers,
        })
    }

    /// Closest hit, or (with `any_hit`) any hit in (t_min, t_max) as for shadow rays.
    /// Rays are in render space.
    pub fn trace(&self, rays: &[GpuRay], any_hit: bool) -> Result<Vec<GpuHit>> {
        let gpu = self.gpu;
        let mut hits = Vec::with_capacity(rays.len());
        for chunk in rays.chunks(CHUNK) {
            let groups = (chunk.len() as u32).div_ceil(self.workgroup_size);
            let params = GpuTraceParams {
                ray_count: chunk.len() as u32,
                any_hit: any_hit as u32,
                row_stride: ROW_WORKGROUPS * self.workgroup_size,
                _pad: 0,
            };
            let out = gpu.scoped("tracing rays", || -> Result<wgpu::Buffer> {
                let info_buf = gpu
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("scene info"),
                        contents: bytemuck::bytes_of(&self.info),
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
                let bind0 = {
                    use crate::gpu::bindings::*;
                    bind_group(
                        gpu,
                        &self.pipeline,
                        "trace",
                        (FRAME_GROUP, Kernel::Trace, self.features),
                        &[
                            (&SCENE_INFO, Some(&info_buf)),
                            (&TRACE_PARAMS, Some(&params_buf)),
                            (&TRACE_RAYS, Some(&ray_buf)),
                            (&TRACE_HITS, Some(&hit_buf)),
                        ],
                    )?
                };
                let mut encoder = gpu.device.create_command_encoder(&Default::default());
                {
                    let mut pass = encoder.begin_compute_pass(&Default::default());
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &bind0, &[]);
                    pass.set_bind_group(1, &self.bind1, &[]);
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
}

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
    Tracer::new(gpu, scene, gpu_scene)?.trace(rays, any_hit)
}
