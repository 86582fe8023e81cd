//! The headless GPU context: instance, adapter choice, device, and a pipeline cache keyed by
//! feature set so repeated renders (and the test suite) compile each shader once.

use crate::error::{Error, Result};
use crate::gpu::Features;
use crate::shader::{self, Kernel};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// What the user can do when no adapter is usable.
pub const NO_ADAPTER_HINT: &str = "no usable GPU adapter was found. On a machine without a GPU install the \
software Vulkan driver lavapipe (Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers`); \
`prism info` lists the adapters that are visible";

/// How to pick the device.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// `vulkan` (default), `gl`, `metal`, `dx12` or `all`.
    pub backend: Option<String>,
    /// Case-insensitive substring of the adapter name to pick.
    pub adapter: Option<String>,
}

/// One adapter as `prism info` reports it.
#[derive(Debug, Clone)]
pub struct AdapterReport {
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub features: wgpu::Features,
}

/// A device with its queue, shared by every render and trace call of a process.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pipelines: Mutex<HashMap<(Features, Kernel), Arc<wgpu::ComputePipeline>>>,
    lost: Arc<Mutex<Option<String>>>,
}

fn backends(name: Option<&str>) -> Result<wgpu::Backends> {
    Ok(match name.map(str::to_ascii_lowercase).as_deref() {
        None | Some("vulkan") | Some("vk") => wgpu::Backends::VULKAN,
        Some("gl") | Some("opengl") => wgpu::Backends::GL,
        Some("metal") => wgpu::Backends::METAL,
        Some("dx12") => wgpu::Backends::DX12,
        Some("all") => wgpu::Backends::all(),
        Some(other) => {
            return Err(Error::Usage(format!(
                "unknown backend {other:?}: expected vulkan, gl, metal, dx12 or all"
            )));
        }
    })
}

fn instance(backend: Option<&str>) -> Result<wgpu::Instance> {
    Ok(wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: backends(backend)?,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    }))
}

/// Every adapter the backend sees.
pub fn list_adapters(backend: Option<&str>) -> Result<Vec<AdapterReport>> {
    let instance = instance(backend)?;
    let adapters = pollster::block_on(instance.enumerate_adapters(backends(backend)?));
    Ok(adapters
        .iter()
        .map(|a| AdapterReport {
            info: a.get_info(),
            limits: a.limits(),
            features: a.features(),
        })
        .collect())
}

/// Real GPUs first, then lavapipe and other CPU adapters.
fn preference(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    }
}

impl Gpu {
    /// Opens the preferred (or the named) adapter with its full limits.
    pub fn new(options: &GpuOptions) -> Result<Gpu> {
        let backend = options.backend.as_deref();
        let instance = instance(backend)?;
        let mut adapters = pollster::block_on(instance.enumerate_adapters(backends(backend)?));
        if let Some(want) = &options.adapter {
            let want = want.to_lowercase();
            let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
            adapters.retain(|a| a.get_info().name.to_lowercase().contains(&want));
            if adapters.is_empty() {
                return Err(Error::NoGpu(format!(
                    "no adapter name contains {want:?} (adapters: {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                )));
            }
        }
        adapters.sort_by_key(|a| preference(a.get_info().device_type));
        let adapter = adapters
            .into_iter()
            .next()
            .ok_or_else(|| Error::NoGpu(NO_ADAPTER_HINT.into()))?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("prism"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| Error::NoGpu(format!("could not open {}: {e}", info.name)))?;

        let lost = Arc::new(Mutex::new(None));
        let lost_slot = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut slot) = lost_slot.lock() {
                *slot = Some(format!("device lost ({reason:?}): {message}"));
            }
        });
        // Errors outside an error scope must not abort the process; they surface through
        // the scopes around each operation, this only keeps wgpu from panicking.
        device.on_uncaptured_error(Arc::new(|e| eprintln!("prism: uncaptured GPU error: {e}")));
        Ok(Gpu {
            device,
            queue,
            info,
            pipelines: Mutex::new(HashMap::new()),
            lost,
        })
    }

    /// "name (backend, driver)": what summaries and stats call the adapter.
    pub fn adapter_name(&self) -> String {
        format!(
            "{} ({:?}, {})",
            self.info.name, self.info.backend, self.info.driver_info
        )
    }

    /// Fails with the device-lost reason once the device has gone.
    pub fn check_lost(&self) -> Result<()> {
        match self.lost.lock().ok().and_then(|l| l.clone()) {
            Some(msg) => Err(Error::Gpu(format!(
                "{msg}. The driver reset the GPU or it ran out of resources; try a smaller image or fewer samples per pass"
            ))),
            None => Ok(()),
        }
    }

    /// Runs `f` inside validation and out-of-memory error scopes.
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let v = pollster::block_on(validation.pop());
        let o = pollster::block_on(oom.pop());
        if let Some(e) = o {
            return Err(Error::Gpu(format!(
                "{what}: out of GPU memory ({e}); try a smaller image or scene"
            )));
        }
        if let Some(e) = v {
            return Err(Error::Gpu(format!("{what}: {e}")));
        }
        self.check_lost()?;
        Ok(value)
    }

    /// The compute pipeline for a kernel and feature set, compiled once per process.
    pub fn pipeline(
        &self,
        features: Features,
        kernel: Kernel,
    ) -> Result<Arc<wgpu::ComputePipeline>> {
        let key = (features, kernel);
        if let Some(p) = self.pipelines.lock().map_err(poisoned)?.get(&key) {
            return Ok(p.clone());
        }
        let wgsl = shader::assemble(features, kernel);
        shader::validate(&wgsl)?;
        let pipeline = self.scoped("creating the compute pipeline", || {
            let module = self
                .device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(kernel.entry_point()),
                    source: wgpu::ShaderSource::Wgsl(wgsl.into()),
                });
            self.device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(kernel.entry_point()),
                    layout: None,
                    module: &module,
                    entry_point: Some(kernel.entry_point()),
                    compilation_options: Default::default(),
                    cache: None,
                })
        })?;
        let pipeline = Arc::new(pipeline);
        self.pipelines
            .lock()
            .map_err(poisoned)?
            .insert(key, pipeline.clone());
        Ok(pipeline)
    }
}

fn poisoned<T>(_: T) -> Error {
    Error::Gpu("pipeline cache lock poisoned by an earlier panic".into())
}
