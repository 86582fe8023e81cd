//! Uploads a [`GpuScene`] into storage buffers and binds exactly the ones a kernel uses.

use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::bindings::{self, Binding};
use crate::gpu::{Feature, Features, GpuScene};
use crate::shader::Kernel;
use wgpu::util::DeviceExt;

/// The scene's storage buffers; `None` where the scene lacks the feature.
pub struct SceneBuffers {
    /// The features of the shader they were uploaded for.
    features: Features,
    nodes: wgpu::Buffer,
    prim_refs: wgpu::Buffer,
    triangles: Option<wgpu::Buffer>,
    triangle_normals: Option<wgpu::Buffer>,
    shapes: Option<wgpu::Buffer>,
    materials: wgpu::Buffer,
    lights: Option<wgpu::Buffer>,
    textures: Option<wgpu::Buffer>,
    noise_permutation: Option<wgpu::Buffer>,
    texels: Option<wgpu::Buffer>,
    triangle_uvs: Option<wgpu::Buffer>,
    instances: Option<wgpu::Buffer>,
    environment: Option<wgpu::Buffer>,
    emitters: Option<wgpu::Buffer>,
}

/// A storage buffer of `data`, refused with the figures when the device cannot bind it.
pub fn storage<T: bytemuck::Pod>(
    gpu: &Gpu,
    label: &str,
    data: &[T],
    usage: wgpu::BufferUsages,
) -> Result<wgpu::Buffer> {
    let bytes: &[u8] = bytemuck::cast_slice(data);
    let limit = gpu.device.limits().max_storage_buffer_binding_size;
    if bytes.len() as u64 > limit {
        let advice = match label {
            "image texels" => "lower the textures' max_size (or use smaller images)",
            "environment" => "use a smaller environment image",
            "triangles" | "triangle normals" | "triangle uvs" | "bvh nodes" | "wide bvh nodes"
            | "primitive refs" => "use smaller meshes",
            "rays" => "trace fewer rays per call",
            "albedo layer" | "normal layer" | "depth layer" | "position layer"
            | "primitive layer" => {
                "ask for fewer output layers, or render the image in tiles (--tile-region X,Y,W,H, an image each)"
            }
            _ => "use a smaller scene",
        };
        return Err(Error::Usage(format!(
            "the scene's {label} buffer needs {} bytes but this device binds at most {limit} bytes per buffer ({}); {advice}, or a GPU with larger limits",
            bytes.len(),
            gpu.info.name
        )));
    }
    Ok(gpu
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::STORAGE | usage,
        }))
}

/// A buffer for a binding the shader declares: the scene's data, one zeroed record when the
/// shader has the feature but the scene does not (the `--full-shader` comparison), or
/// nothing when the shader leaves the binding out.
fn optional<T: bytemuck::Pod>(
    gpu: &Gpu,
    label: &str,
    data: &[T],
    in_shader: bool,
) -> Result<Option<wgpu::Buffer>> {
    if !in_shader {
        return Ok(None);
    }
    let placeholder = [T::zeroed()];
    let data = if data.is_empty() {
        &placeholder[..]
    } else {
        data
    };
    Ok(Some(storage(
        gpu,
        label,
        data,
        wgpu::BufferUsages::empty(),
    )?))
}

impl SceneBuffers {
    /// Uploads the buffers a shader built for `shader` features binds (a superset of the
    /// scene's own features for the full shader).
    pub fn upload(gpu: &Gpu, scene: &GpuScene, shader: Features) -> Result<SceneBuffers> {
        gpu.scoped("uploading the scene", || -> Result<SceneBuffers> {
            Ok(SceneBuffers {
                features: shader,
                // Binding 0 holds whichever tree the scene has (the shader matches it).
                nodes: if scene.features.contains(Feature::WideBvh) {
                    required(optional(gpu, "wide bvh nodes", &scene.wide_nodes, true)?)
                } else {
                    required(optional(gpu, "bvh nodes", &scene.nodes, true)?)
                },
                prim_refs: required(optional(gpu, "primitive refs", &scene.prim_refs, true)?),
                triangles: optional(
                    gpu,
                    "triangles",
                    &scene.triangles,
                    (bindings::TRIANGLES.used)(shader),
                )?,
                triangle_normals: optional(
                    gpu,
                    "triangle normals",
                    &scene.triangle_normals,
                    (bindings::TRIANGLE_NORMALS.used)(shader),
                )?,
                shapes: optional(
                    gpu,
                    "shapes",
                    &scene.shapes,
                    (bindings::SHAPES.used)(shader),
                )?,
                instances: optional(
                    gpu,
                    "mesh instances",
                    &scene.instances,
                    (bindings::INSTANCES.used)(shader),
                )?,
                triangle_uvs: optional(
                    gpu,
                    "triangle uvs",
                    &scene.triangle_uvs,
                    (bindings::TRIANGLE_UVS.used)(shader),
                )?,
                texels: optional(
                    gpu,
                    "image texels",
                    &scene.texels,
                    (bindings::TEXELS.used)(shader),
                )?,
                environment: optional(
                    gpu,
                    "environment",
                    &scene.environment,
                    (bindings::ENVIRONMENT.used)(shader),
                )?,
                emitters: optional(
                    gpu,
                    "emitters",
                    &scene.emitters,
                    (bindings::EMITTERS.used)(shader),
                )?,
                materials: required(optional(gpu, "materials", &scene.materials, true)?),
                lights: optional(
                    gpu,
                    "lights",
                    &scene.lights,
                    (bindings::LIGHTS.used)(shader),
                )?,
                textures: optional(
                    gpu,
                    "textures",
                    &scene.textures,
                    (bindings::TEXTURES.used)(shader),
                )?,
                noise_permutation: if (bindings::NOISE_PERMUTATION.used)(shader) {
                    // The full shader binds it even for a scene without noise.
                    let table = if scene.noise_permutation.is_empty() {
                        crate::noise::permutation()
                    } else {
                        scene.noise_permutation.clone()
                    };
                    Some(storage(
                        gpu,
                        "noise permutation",
                        &table,
                        wgpu::BufferUsages::empty(),
                    )?)
                } else {
                    None
                },
            })
        })?
    }

    /// The scene group for `kernel`: the buffers the bindings table says its shader uses.
    pub fn bind_group(
        &self,
        gpu: &Gpu,
        pipeline: &wgpu::ComputePipeline,
        kernel: Kernel,
    ) -> Result<wgpu::BindGroup> {
        use bindings::*;
        bind_group(
            gpu,
            pipeline,
            "scene",
            (SCENE_GROUP, kernel, self.features),
            &[
                (&NODES, Some(&self.nodes)),
                (&PRIM_REFS, Some(&self.prim_refs)),
                (&TRIANGLES, self.triangles.as_ref()),
                (&TRIANGLE_NORMALS, self.triangle_normals.as_ref()),
                (&SHAPES, self.shapes.as_ref()),
                (&MATERIALS, Some(&self.materials)),
                (&LIGHTS, self.lights.as_ref()),
                (&TEXTURES, self.textures.as_ref()),
                (&NOISE_PERMUTATION, self.noise_permutation.as_ref()),
                (&TEXELS, self.texels.as_ref()),
                (&TRIANGLE_UVS, self.triangle_uvs.as_ref()),
                (&INSTANCES, self.instances.as_ref()),
                (&ENVIRONMENT, self.environment.as_ref()),
                (&EMITTERS, self.emitters.as_ref()),
            ],
        )
    }
}

/// The bind group `(group, kernel, features)` of `pipeline`: every binding the table says
/// that kernel's shader uses, each from `buffers`. A used binding without a buffer is a
/// bug in the caller, reported as such.
pub fn bind_group(
    gpu: &Gpu,
    pipeline: &wgpu::ComputePipeline,
    label: &str,
    (group, kernel, features): (u32, Kernel, Features),
    buffers: &[(&Binding, Option<&wgpu::Buffer>)],
) -> Result<wgpu::BindGroup> {
    let entries = bindings::used(group, kernel, features)
        .map(|b| {
            buffers
                .iter()
                .find(|(known, _)| known.name == b.name)
                .and_then(|(_, buffer)| *buffer)
                .map(|buffer| entry(b.index, buffer))
                .ok_or_else(|| {
                    Error::Gpu(format!(
                        "{label}: no buffer for binding {} ({kernel:?} kernel)",
                        b.name
                    ))
                })
        })
        .collect::<Result<Vec<_>>>()?;
    gpu.scoped(label, || {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout: &pipeline.get_bind_group_layout(group),
            entries: &entries,
        })
    })
}

fn required(b: Option<wgpu::Buffer>) -> wgpu::Buffer {
    b.expect("always-present bindings are uploaded")
}

/// A whole-buffer binding.
pub fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

/// Copies `buffer` (which needs COPY_SRC) back to the host.
pub fn read_back(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let size = buffer.size();
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    gpu.queue.submit([encoder.finish()]);
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
    gpu.check_lost()?;
    rx.recv()
        .map_err(|_| Error::Gpu("readback callback never ran".into()))?
        .map_err(|e| Error::Gpu(format!("mapping the readback buffer: {e}")))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| Error::Gpu(format!("reading the readback buffer: {e:?}")))?
        .to_vec();
    staging.unmap();
    Ok(data)
}
