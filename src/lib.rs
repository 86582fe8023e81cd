//! prism: a GPU compute-shader ray tracer.
//!
//! Data flows one way, one module per stage:
//! `scene` (TOML file → validated [`scene::Scene`]) → `bvh` (SAH hierarchy) → `gpu`
//! (flat `#[repr(C)]` buffers + the scene's [`gpu::Features`]) → `shader` (WGSL assembled for
//! those features) → `render` (wgpu device, dispatch loop, accumulation, `trace` API) →
//! `output` (images) and `metrics` (image comparison).
//!
//! ```no_run
//! let scene = prism::scene::load(std::path::Path::new("scenes/showcase.toml"))?;
//! let prepared = prism::Prepared::new(scene);
//! let gpu = prism::render::Gpu::new(&Default::default())?;
//! let options = prism::render::RenderOptions::from_scene(&prepared.scene);
//! let image = prepared.render(&gpu, &options, &mut |_, _| {})?;
//! # Ok::<(), prism::Error>(())
//! ```

/// A line on stderr (progress, summaries, warnings). A closed pipe (`prism … 2>&1 | head`)
/// or a hung-up terminal must not turn finished work into a panic, so a failed write is
/// ignored: the files are what matters.
#[macro_export]
macro_rules! report {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stderr(), $($arg)*);
    }};
}

/// A line on stdout (tables, figures), a closed pipe ignored like [`report!`].
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stdout(), $($arg)*);
    }};
}

pub mod bench;
pub mod bvh;
pub mod converge;
pub mod error;
pub mod gpu;
pub mod hash;
pub mod metrics;
pub mod noise;
pub mod output;
#[cfg(feature = "preview")]
pub mod preview;
#[cfg(feature = "python")]
mod python;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod shader;

pub use error::{Error, Result};

use gpu::layout::{GpuHit, GpuRay};
use std::time::Instant;

/// A scene ready for the GPU: validated, with its BVH built and buffers flattened.
pub struct Prepared {
    pub scene: scene::Scene,
    pub gpu: gpu::GpuScene,
    /// Seconds spent building the BVH and flattening.
    pub build_seconds: f64,
}

impl Prepared {
    pub fn new(scene: scene::Scene) -> Prepared {
        let start = Instant::now();
        let gpu = gpu::flatten(&scene);
        Prepared {
            scene,
            gpu,
            build_seconds: start.elapsed().as_secs_f64(),
        }
    }

    /// Renders progressively; `progress(done, total)` is called as dispatches finish.
    pub fn render(
        &self,
        gpu: &render::Gpu,
        options: &render::RenderOptions,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<render::Accumulation> {
        let identity = options.identity(&self.scene);
        render::render(gpu, &self.scene, &self.gpu, options, &identity, progress)
    }

    /// Casts `rays` through the renderer's traversal: closest hits, or any hit for shadow
    /// queries. Directions need not be unit length; t is in units of the given direction.
    /// Origins are in the scene file's world space; they move to render space in f64.
    pub fn trace(&self, gpu: &render::Gpu, rays: &[GpuRay], any_hit: bool) -> Result<Vec<GpuHit>> {
        let in_render_space = self.to_render_space(rays);
        render::trace(gpu, &self.scene, &self.gpu, &in_render_space, any_hit)
    }

    /// The scene uploaded once for many [`render::trace::Tracer::trace`] calls (whose rays
    /// are in render space: see [`Prepared::to_render_space`]).
    pub fn tracer<'a>(&self, gpu: &'a render::Gpu) -> Result<render::trace::Tracer<'a>> {
        render::trace::Tracer::new(gpu, &self.scene, &self.gpu)
    }

    /// Rays with world-space origins moved to render space, in f64.
    pub fn to_render_space(&self, rays: &[GpuRay]) -> Vec<GpuRay> {
        let origin = self.scene.render_origin;
        rays.iter()
            .map(|r| GpuRay {
                origin: (glam::Vec3::from_array(r.origin).as_dvec3() - origin)
                    .as_vec3()
                    .to_array(),
                ..*r
            })
            .collect()
    }
}
