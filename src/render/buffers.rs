//! Uploads a [`GpuScene`] into record textures and binds exactly the ones a kernel uses;
//! storage buffers for the film and the trace API's rays.

use super::device::Gpu;
use crate::error::{Error, Result};
use crate::gpu::bindings::{self, Binding};
use crate::gpu::layout::RECORD_ROW_TEXELS;
use crate::gpu::{Feature, Features, GpuScene};
use crate::shader::Kernel;
use wgpu::util::DeviceExt;

/// The scene's record textures; `None` where the shader lacks the feature.
pub struct SceneBuffers {
    /// The features of the shader they were uploaded for.
    features: Features,
    nodes: wgpu::TextureView,
    prim_refs: wgpu::TextureView,
    triangles: Option<wgpu::TextureView>,
    triangle_normals: Option<wgpu::TextureView>,
    shapes: Option<wgpu::TextureView>,
    materials: wgpu::TextureView,
    lights: Option<wgpu::TextureView>,
    textures: Option<wgpu::TextureView>,
    noise_permutation: Option<wgpu::TextureView>,
    texels: Option<wgpu::TextureView>,
    triangle_uvs: Option<wgpu::TextureView>,
    instances: Option<wgpu::TextureView>,
    environment: Option<wgpu::TextureView>,
    emitters: Option<wgpu::TextureView>,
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
            "rays" | "hits" => "trace fewer rays per call",
            "albedo layer" | "normal layer" | "depth layer" | "position layer"
            | "primitive layer" => {
                "ask for fewer output layers, or render the image in tiles (--tile-region X,Y,W,H, an image each)"
            }
            _ => "use a smaller image",
        };
        return Err(Error::Usage(format!(
            "the {label} buffer needs {} bytes but this device binds at most {limit} bytes per buffer ({}); {advice}, or a GPU with larger limits",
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

/// A record texture of `data` (common.wgsl's `record_texel`): its words as rows of
/// [`RECORD_ROW_TEXELS`] rgba32uint texels, the last row padded with zeros; one zeroed
/// record when `data` is empty. Refused with the figures when the device cannot hold it.
pub fn record_texture<T: bytemuck::Pod>(
    gpu: &Gpu,
    label: &str,
    data: &[T],
) -> Result<wgpu::TextureView> {
    let placeholder = [T::zeroed()];
    let data = if data.is_empty() {
        &placeholder[..]
    } else {
        data
    };
    let bytes: &[u8] = bytemuck::cast_slice(data);
    let texels = bytes.len().div_ceil(16) as u64;
    let width = texels.min(RECORD_ROW_TEXELS as u64);
    let rows = texels.div_ceil(width);
    let limit = gpu.device.limits().max_texture_dimension_2d as u64;
    if rows > limit {
        let advice = match label {
            "image texels" => "lower the textures' max_size (or use smaller images)",
            "environment" => "use a smaller environment image",
            "triangles" | "triangle normals" | "triangle uvs" | "bvh nodes" | "wide bvh nodes"
            | "primitive refs" => "use smaller meshes",
            _ => "use a smaller scene",
        };
        return Err(Error::Usage(format!(
            "the scene's {label} need {} bytes but this device holds at most {} bytes in one texture ({limit} rows of {RECORD_ROW_TEXELS} texels; {}); {advice}, or a GPU with larger limits",
            bytes.len(),
            limit * RECORD_ROW_TEXELS as u64 * 16,
            gpu.info.name
        )));
    }
    // Whole rows: the last one padded (a copy only when it is short).
    let whole = (width * rows * 16) as usize;
    let bytes: std::borrow::Cow<[u8]> = if bytes.len() == whole {
        bytes.into()
    } else {
        let mut padded = bytes.to_vec();
        padded.resize(whole, 0);
        padded.into()
    };
    let texture = gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: width as u32,
                height: rows as u32,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba32Uint,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &bytes,
    );
    Ok(texture.create_view(&Default::default()))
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
                    record_texture(gpu, "wide bvh nodes", &scene.wide_nodes)?
                } else {
                    record_texture(gpu, "bvh nodes", &scene.nodes)?
                },
                prim_refs: record_texture(gpu, "primitive refs", &scene.prim_refs)?,
                triangles: (bindings::TRIANGLES.used)(shader)
                    .then(|| record_texture(gpu, "triangles", &scene.triangles))
                    .transpose()?,
                triangle_normals: (bindings::TRIANGLE_NORMALS.used)(shader)
                    .then(|| record_texture(gpu, "triangle normals", &scene.triangle_normals))
                    .transpose()?,
                shapes: (bindings::SHAPES.used)(shader)
                    .then(|| record_texture(gpu, "shapes", &scene.shapes))
                    .transpose()?,
                instances: (bindings::INSTANCES.used)(shader)
                    .then(|| record_texture(gpu, "mesh instances", &scene.instances))
                    .transpose()?,
                triangle_uvs: (bindings::TRIANGLE_UVS.used)(shader)
                    .then(|| record_texture(gpu, "triangle uvs", &scene.triangle_uvs))
                    .transpose()?,
                texels: (bindings::TEXELS.used)(shader)
                    .then(|| record_texture(gpu, "image texels", &scene.texels))
                    .transpose()?,
                environment: (bindings::ENVIRONMENT.used)(shader)
                    .then(|| record_texture(gpu, "environment", &scene.environment))
                    .transpose()?,
                emitters: (bindings::EMITTERS.used)(shader)
                    .then(|| record_texture(gpu, "emitters", &scene.emitters))
                    .transpose()?,
                materials: record_texture(gpu, "materials", &scene.materials)?,
                lights: (bindings::LIGHTS.used)(shader)
                    .then(|| record_texture(gpu, "lights", &scene.lights))
                    .transpose()?,
                textures: (bindings::TEXTURES.used)(shader)
                    .then(|| record_texture(gpu, "textures", &scene.textures))
                    .transpose()?,
                noise_permutation: if (bindings::NOISE_PERMUTATION.used)(shader) {
                    // The full shader binds it even for a scene without noise.
                    let table = if scene.noise_permutation.is_empty() {
                        crate::noise::permutation()
                    } else {
                        scene.noise_permutation.clone()
                    };
                    Some(record_texture(gpu, "noise permutation", &table)?)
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
        let records = [
            (&NODES, Some(&self.nodes)),
            (&PRIM_REFS, Some(&self.prim_refs)),
            (&TRIANGLES, self.triangles.as_ref()),
            (&SHAPES, self.shapes.as_ref()),
            (&MATERIALS, Some(&self.materials)),
            (&TRIANGLE_NORMALS, self.triangle_normals.as_ref()),
            (&LIGHTS, self.lights.as_ref()),
            (&TEXTURES, self.textures.as_ref()),
            (&NOISE_PERMUTATION, self.noise_permutation.as_ref()),
            (&TEXELS, self.texels.as_ref()),
            (&TRIANGLE_UVS, self.triangle_uvs.as_ref()),
            (&INSTANCES, self.instances.as_ref()),
            (&ENVIRONMENT, self.environment.as_ref()),
            (&EMITTERS, self.emitters.as_ref()),
        ];
        bind_resources(
            gpu,
            pipeline,
            "scene",
            (SCENE_GROUP, kernel, self.features),
            |b| {
                records
                    .iter()
                    .find(|(known, _)| known.name == b.name)
                    .and_then(|(_, view)| *view)
                    .map(wgpu::BindingResource::TextureView)
            },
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
    key: (u32, Kernel, Features),
    buffers: &[(&Binding, Option<&wgpu::Buffer>)],
) -> Result<wgpu::BindGroup> {
    bind_resources(gpu, pipeline, label, key, |b| {
        buffers
            .iter()
            .find(|(known, _)| known.name == b.name)
            .and_then(|(_, buffer)| *buffer)
            .map(wgpu::Buffer::as_entire_binding)
    })
}

/// [`bind_group`] over any resources: `resource` gives each used binding's, or `None`.
fn bind_resources<'a>(
    gpu: &Gpu,
    pipeline: &wgpu::ComputePipeline,
    label: &str,
    (group, kernel, features): (u32, Kernel, Features),
    resource: impl Fn(&Binding) -> Option<wgpu::BindingResource<'a>>,
) -> Result<wgpu::BindGroup> {
    let entries = bindings::used(group, kernel, features)
        .map(|b| {
            resource(b)
                .map(|resource| wgpu::BindGroupEntry {
                    binding: b.index,
                    resource,
                })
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
