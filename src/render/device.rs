//! The headless GPU context: instance, adapter choice, device, and a pipeline cache keyed by
//! feature set so repeated renders (and the test suite) compile each shader once.

use super::dispatch::Tuning;
use crate::error::{Error, Result};
use crate::gpu::Features;
use crate::shader::{self, Kernel};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

/// What the user can do when no adapter is usable.
pub const NO_ADAPTER_HINT: &str = "no usable GPU adapter was found. On a machine without a GPU install the \
software Vulkan driver lavapipe (Debian/Ubuntu: `apt-get install -y mesa-vulkan-drivers`); \
`prism info` lists the adapters that are visible";

/// The oldest Mesa whose lavapipe is not far behind: Mesa 25.0 renders 1.3–4× faster than
/// Debian 12's 22.3 with the same images (README, Performance).
pub const CURRENT_MESA_MAJOR: u32 = 24;

/// The Mesa version (major, minor, patch) in a driver description such as
/// "Mesa 22.3.6 (LLVM 15.0.6)", if it names one.
pub fn mesa_version(driver_info: &str) -> Option<(u32, u32, u32)> {
    let rest = &driver_info[driver_info.find("Mesa ")? + 5..];
    let version: String = rest
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    let mut parts = version.split('.').map(|p| p.parse::<u32>().ok());
    let major = parts.next()??;
    Some((
        major,
        parts.next().flatten().unwrap_or(0),
        parts.next().flatten().unwrap_or(0),
    ))
}

/// A one-line warning for a software adapter from a Mesa older than
/// [`CURRENT_MESA_MAJOR`], with how to get a current one; `None` otherwise.
pub fn outdated_driver_warning(info: &wgpu::AdapterInfo) -> Option<String> {
    outdated_software_mesa(&info.name, info.device_type, &info.driver_info)
}

fn outdated_software_mesa(
    name: &str,
    device_type: wgpu::DeviceType,
    driver_info: &str,
) -> Option<String> {
    if device_type != wgpu::DeviceType::Cpu {
        return None;
    }
    let (major, minor, patch) = mesa_version(driver_info)?;
    (major < CURRENT_MESA_MAJOR).then(|| {
        format!(
            "{name} is from Mesa {major}.{minor}.{patch}; Mesa {CURRENT_MESA_MAJOR}+ renders 1.3-4x \
             faster (Debian 12: tools/install_lavapipe.sh installs 25.0 from bookworm-backports)"
        )
    })
}

/// How to pick the device.
#[derive(Debug, Clone, Default)]
pub struct GpuOptions {
    /// `vulkan` (default), `gl`, `metal`, `dx12` or `all`.
    pub backend: Option<String>,
    /// Case-insensitive substring of the adapter name to pick.
    pub adapter: Option<String>,
    /// Folder for the driver's compiled-pipeline cache (where the backend supports one);
    /// `None` keeps nothing on disk.
    pub cache_dir: Option<PathBuf>,
}

/// The default on-disk pipeline cache folder: `$XDG_CACHE_HOME/prism` or `~/.cache/prism`.
pub fn default_cache_dir() -> Option<PathBuf> {
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|p| p.is_absolute())
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .map(|c| c.join("prism"))
}

/// A driver pipeline cache and the file it is saved to.
struct DiskCache {
    cache: wgpu::PipelineCache,
    file: PathBuf,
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
    /// Kept so a window (the preview) can make a surface on the same adapter.
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    /// What renders on this adapter use unless told otherwise.
    pub tuning: Tuning,
    /// Whether the device writes GPU timestamps, which time each dispatch exactly.
    pub timestamps: bool,
    /// Compiled pipelines by feature set, kernel and (render kernel) workgroup size.
    pipelines: Mutex<HashMap<PipelineKey, Arc<wgpu::ComputePipeline>>>,
    disk_cache: Option<DiskCache>,
    lost: Arc<Mutex<Option<String>>>,
}

/// A compiled pipeline's feature set, kernel and render workgroup (`[0, 0]` for the others).
type PipelineKey = (Features, Kernel, [u32; 2]);

fn backends(name: Option<&str>) -> Result<wgpu::Backends> {
    Ok(match name.map(str::to_ascii_lowercase).as_deref() {
        None | Some("vulkan" | "vk") => wgpu::Backends::VULKAN,
        Some("gl" | "opengl") => wgpu::Backends::GL,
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
        let cache_file = options
            .cache_dir
            .as_ref()
            .filter(|_| adapter.features().contains(wgpu::Features::PIPELINE_CACHE))
            .and_then(|dir| Some(dir.join(wgpu::util::pipeline_cache_key(&info)?)));
        let mut required_features = if cache_file.is_some() {
            wgpu::Features::PIPELINE_CACHE
        } else {
            wgpu::Features::empty()
        };
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        if timestamps {
            required_features |= wgpu::Features::TIMESTAMP_QUERY;
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("prism"),
            required_features,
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
        device.on_uncaptured_error(Arc::new(|e| {
            crate::report!("prism: uncaptured GPU error: {e}");
        }));
        let disk_cache = cache_file.map(|file| {
            let data = std::fs::read(&file).ok();
            // SAFETY: the data was written by `get_data` of a cache for an adapter with the
            // same cache key (the file name); `fallback` makes wgpu ignore data it rejects.
            #[allow(unsafe_code)]
            let cache = unsafe {
                device.create_pipeline_cache(&wgpu::PipelineCacheDescriptor {
                    label: Some("prism"),
                    data: data.as_deref(),
                    fallback: true,
                })
            };
            DiskCache { cache, file }
        });
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
            tuning: Tuning::for_adapter(info.device_type, info.subgroup_max_size),
            timestamps,
            info,
            pipelines: Mutex::new(HashMap::new()),
            disk_cache,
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

    /// The compute pipeline for a kernel and feature set, compiled once per process (the
    /// render kernel with this adapter's workgroup size).
    pub fn pipeline(
        &self,
        features: Features,
        kernel: Kernel,
    ) -> Result<Arc<wgpu::ComputePipeline>> {
        self.pipeline_sized(features, kernel, self.tuning.render_workgroup)
    }

    /// [`Gpu::pipeline`] with the render kernel's workgroup of `workgroup` (x, y)
    /// invocations, a pipeline-overridable constant; other kernels ignore it.
    pub fn pipeline_sized(
        &self,
        features: Features,
        kernel: Kernel,
        workgroup: [u32; 2],
    ) -> Result<Arc<wgpu::ComputePipeline>> {
        let workgroup = if kernel == Kernel::Render {
            self.check_workgroup(workgroup)?;
            workgroup
        } else {
            [0, 0]
        };
        let key = (features, kernel, workgroup);
        if let Some(p) = self.pipelines.lock().map_err(poisoned)?.get(&key) {
            return Ok(p.clone());
        }
        let constants = [
            ("render_workgroup_x", workgroup[0] as f64),
            ("render_workgroup_y", workgroup[1] as f64),
        ];
        let constants: &[(&str, f64)] = if kernel == Kernel::Render {
            &constants
        } else {
            &[]
        };
        let pipeline = self.compile_with(features, kernel, true, constants)?;
        let pipeline = Arc::new(pipeline);
        self.pipelines
            .lock()
            .map_err(poisoned)?
            .insert(key, pipeline.clone());
        Ok(pipeline)
    }
}

impl Gpu {
    /// Writes the driver's pipeline cache to disk; a failure only costs compile time later.
    fn save_disk_cache(&self) {
        let Some(c) = &self.disk_cache else { return };
        let Some(data) = c.cache.get_data() else {
            return;
        };
        let saved = c
            .file
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|_| {
                let tmp = c.file.with_extension(format!("tmp-{}", std::process::id()));
                std::fs::write(&tmp, &data).and_then(|_| std::fs::rename(&tmp, &c.file))
            });
        if let Err(e) = saved {
            crate::report!(
                "prism: could not save the pipeline cache to {}: {e}",
                c.file.display()
            );
        }
    }

    /// Whether compiled pipelines persist across runs on this device.
    pub fn has_disk_cache(&self) -> bool {
        self.disk_cache.is_some()
    }

    /// Compiles a pipeline, through the driver's disk cache when `use_disk_cache`. Skips
    /// the in-process cache: benchmarks call this to measure compile time.
    pub fn compile(
        &self,
        features: Features,
        kernel: Kernel,
        use_disk_cache: bool,
    ) -> Result<wgpu::ComputePipeline> {
        self.compile_with(features, kernel, use_disk_cache, &[])
    }

    /// [`Gpu::compile`] with values for the shader's `override` constants (tunables such
    /// as the trace kernel's workgroup size, swept by `prism bench trace`).
    pub fn compile_with(
        &self,
        features: Features,
        kernel: Kernel,
        use_disk_cache: bool,
        constants: &[(&str, f64)],
    ) -> Result<wgpu::ComputePipeline> {
        let wgsl = shader::assemble(features, kernel);
        shader::validate(&wgsl)?;
        let cache = self
            .disk_cache
            .as_ref()
            .filter(|_| use_disk_cache)
            .map(|c| &c.cache);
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
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    cache,
                })
        })?;
        if cache.is_some() {
            self.save_disk_cache();
        }
        Ok(pipeline)
    }
}

impl Gpu {
    /// Refuses a render workgroup this device cannot launch, naming its limits.
    pub fn check_workgroup(&self, [x, y]: [u32; 2]) -> Result<()> {
        let l = self.device.limits();
        if x == 0
            || y == 0
            || x > l.max_compute_workgroup_size_x
            || y > l.max_compute_workgroup_size_y
            || x as u64 * y as u64 > l.max_compute_invocations_per_workgroup as u64
        {
            return Err(Error::Usage(format!(
                "workgroup {x}x{y}: {} launches at most {}x{} and {} invocations per workgroup",
                self.info.name,
                l.max_compute_workgroup_size_x,
                l.max_compute_workgroup_size_y,
                l.max_compute_invocations_per_workgroup
            )));
        }
        Ok(())
    }
}

fn poisoned<T>(_: T) -> Error {
    Error::Gpu("pipeline cache lock poisoned by an earlier panic".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesa_versions_are_read_from_the_driver_description() {
        assert_eq!(mesa_version("Mesa 22.3.6 (LLVM 15.0.6)"), Some((22, 3, 6)));
        assert_eq!(
            mesa_version("Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)"),
            Some((25, 0, 7))
        );
        assert_eq!(mesa_version("Mesa 24.1"), Some((24, 1, 0)));
        assert_eq!(mesa_version("535.104.05"), None);
    }

    #[test]
    fn only_old_software_mesa_is_warned_about() {
        use wgpu::DeviceType::{Cpu, DiscreteGpu};
        let name = "llvmpipe (LLVM 15.0.6, 256 bits)";
        let warning = outdated_software_mesa(name, Cpu, "Mesa 22.3.6 (LLVM 15.0.6)");
        assert!(
            warning.is_some_and(|w| w.contains("Mesa 22.3.6") && w.contains("install_lavapipe"))
        );
        assert_eq!(
            outdated_software_mesa(name, Cpu, "Mesa 25.0.7 (LLVM 15.0.6)"),
            None
        );
        assert_eq!(
            outdated_software_mesa("RADV", DiscreteGpu, "Mesa 22.3.6"),
            None
        );
    }
}
