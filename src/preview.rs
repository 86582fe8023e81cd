//! `prism preview`: a window that refines the render progressively while you move the
//! camera. Each frame traces one bounded piece of work — a band of rows for one sample
//! index, sized to a target frame time — into a render [`Session`]'s film, so the window
//! stays responsive even on lavapipe. After any change a quarter-resolution image is shown
//! at once and replaced pixel by pixel as the full-resolution samples arrive. The window
//! is drawn straight from the films on the GPU: nothing is read back or uploaded per frame
//! but the ray counters.
//!
//! Samples are the renderer's own (same seeds, same sample indices, the scene's spp as the
//! total), so once the scene's spp is reached the image is what `prism render` produces.

use crate::Prepared;
use crate::render::{Gpu, RayCounts, RenderOptions, Session};
use crate::scene::{Light, SamplerKind, Scene};
use anyhow::Context;
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Instant, SystemTime};
use wgpu::util::DeviceExt;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// Largest preview window side: the window is drawn into a surface texture, and 8192 is
/// the 2D texture side every WebGPU device supports (`wgpu::Limits::default()`).
pub const MAX_WINDOW_SIDE: u32 = 8192;

/// What `prism preview` was asked to do.
pub struct PreviewOptions {
    pub scene_path: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Stop after this many frames (tests, benchmarks); otherwise run until closed.
    pub frames: Option<u32>,
    /// Orbit the camera a little every frame: a scripted flight, to measure the frame
    /// rate while moving.
    pub auto_orbit: bool,
    /// Where the screenshot key (and the end of a `frames` run) writes the image.
    pub screenshot: PathBuf,
    /// Frame-time budget for the GPU work of one frame.
    pub target_frame_seconds: f64,
}

/// winit's errors name its own source file (`os error at …/winit-0.30.13/src/….rs:765:
/// …`), which means nothing to a user; the cause after it does.
fn without_source_location(message: &str) -> &str {
    match message.find(".rs:") {
        Some(at) => message[at..]
            .split_once(": ")
            .map_or(message, |(_, cause)| cause),
        None => message,
    }
}

/// Opens the window and runs until it is closed or `frames` have been shown.
pub fn run(gpu: &Gpu, options: PreviewOptions) -> anyhow::Result<()> {
    let scene = crate::scene::load(&options.scene_path)?;
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow::anyhow!(
            "cannot open a window on the display: {}",
            without_source_location(&e.to_string())
        )
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App::new(gpu, options, scene)?;
    event_loop.run_app(&mut app)?;
    // Rates count from the first frame on screen: window creation and the shader compile
    // before it are start-up, not frame time.
    if let Some(first) = app.first_frame {
        let seconds = first.elapsed().as_secs_f64().max(1e-9);
        let (spp, rmse) = app.status();
        crate::report!(
            "{} frames; after the first, {:.1} frames/s ({:.0} % of the time in render calls), {:.2} Mrays/s; {spp:.2} spp, estimated RMSE {}",
            app.frames,
            (app.frames - 1) as f64 / seconds,
            100.0 * app.render_seconds_since_first / seconds,
            app.rays_since_first as f64 / seconds / 1e6,
            format_rmse(rmse),
        );
    }
    match app.failure.take() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// The samplers the N key cycles through. Adaptive is left out: it decides where samples go
/// in rounds over the whole image, which the preview's bands of one sample do not make.
const SAMPLERS: [SamplerKind; 6] = [
    SamplerKind::Sobol,
    SamplerKind::Center,
    SamplerKind::Grid,
    SamplerKind::Random,
    SamplerKind::Jittered,
    SamplerKind::Poisson,
];

/// The render settings the keys change, kept across scene reloads.
struct Settings {
    sampler: SamplerKind,
    max_depth: u32,
    soft_shadows: bool,
}

/// The films being refined: the full-resolution one a band of one sample per frame, and
/// the quarter-resolution first look shown where no full sample has landed yet.
struct Films<'g> {
    full: Session<'g>,
    low: Session<'g>,
    low_size: (u32, u32),
    /// The settings the sessions' shaders and constants were made for.
    made_for: (SamplerKind, u32),
    /// Sample index being traced, and the first row of the next band.
    sample: u32,
    row: u32,
    /// The full film's ray counters when last read, and the render seconds since.
    rays: RayCounts,
    uncounted_seconds: f64,
    /// The last estimated RMSE of the full image, and when it was taken.
    estimate: (f64, Instant),
}

struct Display {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    pipeline: wgpu::RenderPipeline,
    /// Over the films; made again whenever the films are.
    bind_group: wgpu::BindGroup,
    /// The 255 sRGB code boundaries and the films' sizes, for the blit shader.
    bounds: wgpu::Buffer,
    sizes: wgpu::Buffer,
    /// The surface texture can be copied from: screenshots read the presented image.
    readable: bool,
}

struct App<'g> {
    gpu: &'g Gpu,
    options: PreviewOptions,
    /// The scene as loaded (its camera is the reset target).
    loaded: Scene,
    prepared: Prepared,
    settings: Settings,
    camera: crate::scene::Camera,
    films: Films<'g>,
    display: Option<Display>,
    frames: u32,
    scene_mtime: Option<SystemTime>,
    /// Last reload error, shown in the title until a good reload.
    error: Option<String>,
    pressed: std::collections::HashSet<KeyCode>,
    mouse: Option<(f64, f64)>,
    dragging: Option<MouseButton>,
    last_frame: Instant,
    frame_seconds: f64,
    mrays_per_s: f64,
    screenshot_requested: bool,
    failure: Option<anyhow::Error>,
    /// When the first frame was on screen, and the rays and render-call seconds since.
    first_frame: Option<Instant>,
    rays_since_first: u64,
    render_seconds_since_first: f64,
}

fn mtime(path: &Path) -> Option<SystemTime> {
    std::fs::metadata(path).and_then(|m| m.modified()).ok()
}

impl<'g> App<'g> {
    fn new(gpu: &'g Gpu, options: PreviewOptions, scene: Scene) -> anyhow::Result<App<'g>> {
        let settings = Settings {
            sampler: match scene.render.sampler {
                SamplerKind::Adaptive => SamplerKind::Sobol,
                s => s,
            },
            max_depth: scene.render.max_depth,
            soft_shadows: true,
        };
        let camera = scene.camera.clone();
        let prepared = Prepared::new(with_settings(&scene, &settings));
        let scene_mtime = mtime(&options.scene_path);
        let films = Films::new(
            gpu,
            &prepared,
            &settings,
            options.width,
            options.height,
            options.target_frame_seconds,
        )?;
        Ok(App {
            gpu,
            options,
            loaded: scene,
            prepared,
            settings,
            camera,
            films,
            display: None,
            frames: 0,
            scene_mtime,
            error: None,
            pressed: Default::default(),
            mouse: None,
            dragging: None,
            last_frame: Instant::now(),
            frame_seconds: 0.0,
            mrays_per_s: 0.0,
            screenshot_requested: false,
            failure: None,
            first_frame: None,
            rays_since_first: 0,
            render_seconds_since_first: 0.0,
        })
    }

    /// Starts the image over: a quarter-resolution look now, full samples from frame to
    /// frame. New films where the sampler or bounces changed (another shader); otherwise
    /// the same films, cleared, with the new camera.
    fn restart(&mut self) -> anyhow::Result<()> {
        self.prepared.scene.camera = self.camera.clone();
        if self.films.made_for != (self.settings.sampler, self.settings.max_depth) {
            self.films = self.new_films()?;
            self.bind_films();
        }
        let start = Instant::now();
        let rays = self.films.restart(&self.prepared)?;
        self.count(rays, start.elapsed().as_secs_f64());
        Ok(())
    }

    /// Adds a render call to the rates of the exit summary.
    fn count(&mut self, rays: u64, seconds: f64) {
        if self.first_frame.is_some() {
            self.rays_since_first += rays;
            self.render_seconds_since_first += seconds;
        }
    }

    /// One band of one sample at full resolution, sized to the frame-time target.
    fn refine(&mut self) -> anyhow::Result<()> {
        let (w, h) = (self.options.width, self.options.height);
        let f = &mut self.films;
        if f.sample >= self.prepared.scene.render.spp {
            // The scene's spp is reached: the image is what `prism render` makes.
            std::thread::sleep(std::time::Duration::from_millis(10));
            return Ok(());
        }
        // As many rows as the full film's dispatch clock, whose budget is the frame-time
        // target, says fit in one dispatch.
        let fit = f.full.dispatch_clock().allowance() / w as u64;
        let rows = (fit.clamp(1, h as u64) as u32).min(h - f.row);
        let start = Instant::now();
        f.full
            .add_samples([0, f.row, w, rows], f.sample, 1, &mut |_| {})?;
        let seconds = start.elapsed().as_secs_f64();
        f.uncounted_seconds += seconds;
        // Counting the rays reads the counters back, which stalls the device: a few times
        // a second is enough for the title, and the last frame counts for the summary.
        let last_frame = self.options.frames.is_some_and(|n| self.frames + 1 >= n);
        if f.uncounted_seconds > 0.25 || last_frame {
            let (rays, seconds) = f.count_rays()?;
            self.mrays_per_s = rays as f64 / seconds.max(1e-9) / 1e6;
            self.count(rays, seconds);
        }
        let f = &mut self.films;
        f.row += rows;
        if f.row >= h {
            f.row = 0;
            f.sample += 1;
        }
        // The estimate reads a few bytes, but runs over the whole image: about once a second.
        if f.estimate.1.elapsed().as_secs_f64() > 1.0 || last_frame {
            f.estimate = (f.full.estimate()?.0, Instant::now());
        }
        Ok(())
    }

    /// The image shown, read back from the films (for a screenshot where the surface cannot
    /// be copied): full-resolution means where a sample has landed, else the
    /// quarter-resolution look; clamped and sRGB-encoded as PNG output is.
    fn image_rgba8(&self) -> anyhow::Result<Vec<u8>> {
        let (w, h) = (self.options.width, self.options.height);
        let full = self.films.full.read()?.sum;
        let low = self.films.low.read()?.sum;
        let (lw, lh) = self.films.low_size;
        let mean = |s: [f32; 4]| match s[3] > 0.0 {
            true => [s[0] / s[3], s[1] / s[3], s[2] / s[3]],
            false => [0.0; 3],
        };
        let mut out = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let s = full[(y * w + x) as usize];
                let c = if s[3] > 0.0 {
                    mean(s)
                } else {
                    let (lx, ly) = ((x * lw / w).min(lw - 1), (y * lh / h).min(lh - 1));
                    mean(low[(ly * lw + lx) as usize])
                };
                for v in c {
                    out.push(srgb8(v));
                }
                out.push(255);
            }
        }
        Ok(out)
    }

    /// Mean samples per pixel so far and the last estimated RMSE of the full image.
    fn status(&self) -> (f64, f64) {
        let f = &self.films;
        let h = self.options.height as f64;
        (f.sample as f64 + f.row as f64 / h, f.estimate.0)
    }

    fn title(&self) -> String {
        let (spp, rmse) = self.status();
        let base = format!(
            "prism — {} — {spp:.1} spp, {:.0} ms/frame, {:.2} Mrays/s, est. RMSE {}",
            self.options.scene_path.display(),
            self.frame_seconds * 1e3,
            self.mrays_per_s,
            format_rmse(rmse),
        );
        match &self.error {
            Some(e) => format!("{base} — RELOAD FAILED: {e}"),
            None => base,
        }
    }

    /// Reloads the scene when its file changed; on error keeps the last good scene.
    fn watch_scene(&mut self) -> anyhow::Result<()> {
        let now = mtime(&self.options.scene_path);
        if now == self.scene_mtime {
            return Ok(());
        }
        self.scene_mtime = now;
        match crate::scene::load(&self.options.scene_path) {
            Ok(scene) => {
                crate::report!("reloaded {}", self.options.scene_path.display());
                self.error = None;
                self.camera = scene.camera.clone();
                self.loaded = scene;
                self.rebuild()
            }
            Err(e) => {
                crate::report!("reload failed, keeping the last good scene: {e}");
                self.error = Some(e.to_string());
                Ok(())
            }
        }
    }

    /// Films for the current scene and settings at the window's size.
    fn new_films(&self) -> anyhow::Result<Films<'g>> {
        Films::new(
            self.gpu,
            &self.prepared,
            &self.settings,
            self.options.width,
            self.options.height,
            self.options.target_frame_seconds,
        )
    }

    /// Re-flattens the scene after a settings change that alters its lights.
    fn rebuild(&mut self) -> anyhow::Result<()> {
        self.prepared = Prepared::new(with_settings(&self.loaded, &self.settings));
        self.films = self.new_films()?;
        self.bind_films();
        self.restart()
    }

    /// Points the blit at the current films.
    fn bind_films(&mut self) {
        let Some(d) = &mut self.display else {
            return;
        };
        let (w, h) = (self.options.width, self.options.height);
        let (lw, lh) = self.films.low_size;
        self.gpu
            .queue
            .write_buffer(&d.sizes, 0, bytemuck::cast_slice(&[w, h, lw, lh]));
        d.bind_group = self
            .gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("preview films"),
                layout: &d.pipeline.get_bind_group_layout(0),
                entries: &[
                    whole(0, self.films.full.sum_buffer()),
                    whole(1, self.films.low.sum_buffer()),
                    whole(2, &d.sizes),
                    whole(3, &d.bounds),
                ],
            });
    }

    fn save_screenshot(&self, rgba: &[u8], from_surface: bool) -> anyhow::Result<()> {
        let (w, h) = (self.options.width, self.options.height);
        let pixels: Vec<[f32; 3]> = rgba
            .chunks_exact(4)
            .map(|p| [0, 1, 2].map(|c| crate::output::srgb_to_linear(p[c] as f32 / 255.0)))
            .collect();
        let path = &self.options.screenshot;
        crate::output::write_image(path, w, h, &pixels)?;
        let toml_path = path.with_extension("camera.toml");
        let text = camera_toml(&self.camera, &self.loaded);
        crate::output::write_atomically(&toml_path, |tmp| {
            std::fs::write(tmp, &text).map_err(|e| crate::Error::io(&toml_path, e))
        })?;
        crate::report!(
            "saved {} ({}) and {}",
            path.display(),
            if from_surface {
                "read back from the presented surface"
            } else {
                "read back from the render's film"
            },
            toml_path.display()
        );
        Ok(())
    }

    fn frame(&mut self) -> anyhow::Result<()> {
        self.watch_scene()?;
        let mut moved = self.fly();
        if self.options.auto_orbit {
            self.drag(4.0, 0.0, MouseButton::Left);
            moved = true;
        }
        if moved {
            self.restart()?;
        } else {
            self.refine()?;
        }
        let presented = self.present()?;
        self.frames += 1;
        if self.first_frame.is_none() {
            self.first_frame = Some(Instant::now());
            crate::report!(
                "preview: {}x{} on {}. Mouse: left orbit, right pan, wheel zoom; WASD QE fly, \
                 R reset, N sampler, [ ] bounces, L soft shadows, P screenshot",
                self.options.width,
                self.options.height,
                self.gpu.adapter_name()
            );
        }
        let done = self.options.frames.is_some_and(|n| self.frames >= n);
        if self.screenshot_requested || done {
            self.screenshot_requested = false;
            let from_surface = presented.is_some();
            let rgba = match presented {
                Some(pixels) => pixels,
                None => self.image_rgba8()?,
            };
            self.save_screenshot(&rgba, from_surface)?;
        }
        self.frame_seconds = self.last_frame.elapsed().as_secs_f64();
        self.last_frame = Instant::now();
        if let Some(d) = &self.display {
            d.window.set_title(&self.title());
        }
        Ok(())
    }

    /// Draws the films to the window and presents them. Returns the presented pixels read
    /// back from the surface when the surface allows it (and only then is anything read).
    fn present(&mut self) -> anyhow::Result<Option<Vec<u8>>> {
        let Some(d) = &self.display else {
            return Ok(None);
        };
        let (w, h) = (self.options.width, self.options.height);
        let wants_readback =
            self.screenshot_requested || self.options.frames.is_some_and(|n| self.frames + 1 >= n);
        let frame = match d.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                d.surface.configure(&self.gpu.device, &d.config);
                return Ok(None);
            }
            _ => return Ok(None),
        };
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("preview blit"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_pipeline(&d.pipeline);
            pass.set_bind_group(0, &d.bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let readback = (d.readable && wants_readback).then(|| {
            let padded = (4 * w).div_ceil(256) * 256;
            let buffer = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("presented image"),
                size: (padded * h) as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            encoder.copy_texture_to_buffer(
                frame.texture.as_image_copy(),
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(padded),
                        rows_per_image: Some(h),
                    },
                },
                wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
            );
            (buffer, padded)
        });
        self.gpu.queue.submit([encoder.finish()]);
        let presented = match readback {
            Some((buffer, padded)) => Some(read_surface(
                self.gpu,
                &buffer,
                padded,
                w,
                h,
                d.config.format,
            )?),
            None => None,
        };
        self.gpu.queue.present(frame);
        Ok(presented)
    }

    /// Applies held fly keys (WASD + QE); true when the camera moved.
    fn fly(&mut self) -> bool {
        let (right, up, forward) = self.camera.basis();
        let size = (self.camera.look_at - self.camera.position)
            .length()
            .max(1e-6);
        let step = size * 0.02;
        let mut delta = DVec3::ZERO;
        for (key, dir) in [
            (KeyCode::KeyW, forward),
            (KeyCode::KeyS, -forward),
            (KeyCode::KeyD, right),
            (KeyCode::KeyA, -right),
            (KeyCode::KeyE, up),
            (KeyCode::KeyQ, -up),
        ] {
            if self.pressed.contains(&key) {
                delta += dir * step;
            }
        }
        if delta == DVec3::ZERO {
            return false;
        }
        self.camera.position += delta;
        self.camera.look_at += delta;
        true
    }

    /// Mouse drag: left orbits about look_at, right pans.
    fn drag(&mut self, dx: f64, dy: f64, button: MouseButton) {
        let (right, up, _) = self.camera.basis();
        let offset = self.camera.position - self.camera.look_at;
        match button {
            MouseButton::Left => {
                let yaw = glam::DQuat::from_axis_angle(self.camera.up.normalize(), -dx * 0.01);
                let pitch = glam::DQuat::from_axis_angle(right, -dy * 0.01);
                let rotated = yaw * pitch * offset;
                // Keep away from the poles, where the basis would degenerate.
                if rotated.normalize().dot(self.camera.up.normalize()).abs() < 0.995 {
                    self.camera.position = self.camera.look_at + rotated;
                }
            }
            _ => {
                let pan = (-right * dx + up * dy) * offset.length() * 0.002;
                self.camera.position += pan;
                self.camera.look_at += pan;
            }
        }
    }

    fn zoom(&mut self, steps: f64) {
        let offset = self.camera.position - self.camera.look_at;
        self.camera.position = self.camera.look_at + offset * 0.9f64.powf(steps);
    }

    /// A key press: settings and actions. True when the image must start over.
    fn key(&mut self, code: KeyCode) -> anyhow::Result<bool> {
        Ok(match code {
            KeyCode::KeyR => {
                self.camera = self.loaded.camera.clone();
                true
            }
            KeyCode::KeyN => {
                let i = SAMPLERS
                    .iter()
                    .position(|&s| s == self.settings.sampler)
                    .unwrap_or(0);
                self.settings.sampler = SAMPLERS[(i + 1) % SAMPLERS.len()];
                crate::report!("sampler: {}", self.settings.sampler.name());
                true
            }
            KeyCode::BracketRight | KeyCode::BracketLeft => {
                let d = &mut self.settings.max_depth;
                *d = if code == KeyCode::BracketRight {
                    (*d + 1).min(crate::scene::MAX_BOUNCES)
                } else {
                    d.saturating_sub(1)
                };
                crate::report!("max bounces: {d}");
                true
            }
            KeyCode::KeyL => {
                self.settings.soft_shadows = !self.settings.soft_shadows;
                crate::report!("soft shadows: {}", self.settings.soft_shadows);
                self.rebuild()?;
                false
            }
            KeyCode::KeyP => {
                self.screenshot_requested = true;
                false
            }
            _ => false,
        })
    }

    fn create_display(&mut self, event_loop: &ActiveEventLoop) -> anyhow::Result<()> {
        let (w, h) = (self.options.width, self.options.height);
        let window = Arc::new(
            event_loop.create_window(
                Window::default_attributes()
                    .with_title("prism")
                    .with_inner_size(PhysicalSize::new(w, h))
                    .with_resizable(false),
            )?,
        );
        let surface = self.gpu.instance.create_surface(window.clone())?;
        let caps = surface.get_capabilities(&self.gpu.adapter);
        anyhow::ensure!(
            !caps.formats.is_empty(),
            "{} cannot present to this window",
            self.gpu.adapter_name()
        );
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| {
                matches!(
                    f,
                    wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm
                )
            })
            .unwrap_or(caps.formats[0]);
        let readable = caps.usages.contains(wgpu::TextureUsages::COPY_SRC) && !format.is_srgb();
        let mut config = surface
            .get_default_config(&self.gpu.adapter, w, h)
            .context("the surface has no default configuration")?;
        config.format = format;
        config.present_mode = wgpu::PresentMode::Fifo;
        if readable {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        surface.configure(&self.gpu.device, &config);
        let module = self
            .gpu
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("preview blit"),
                source: wgpu::ShaderSource::Wgsl(
                    include_str!("../shaders/preview_blit.wgsl").into(),
                ),
            });
        let pipeline = self
            .gpu
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("preview blit"),
                layout: None,
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("fullscreen"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    // The stored bytes are sRGB already; an sRGB surface would encode twice.
                    entry_point: Some(if format.is_srgb() {
                        "show_decoded"
                    } else {
                        "show"
                    }),
                    compilation_options: Default::default(),
                    targets: &[Some(format.into())],
                }),
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                multiview_mask: None,
                cache: None,
            });
        let bounds = self
            .gpu
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("sRGB code boundaries"),
                contents: bytemuck::cast_slice(srgb_bounds()),
                usage: wgpu::BufferUsages::STORAGE,
            });
        let sizes = self.gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("film sizes"),
            size: 16,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        // A placeholder until bind_films points it at the films.
        let bind_group = self
            .gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("preview films"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    whole(0, self.films.full.sum_buffer()),
                    whole(1, self.films.low.sum_buffer()),
                    whole(2, &sizes),
                    whole(3, &bounds),
                ],
            });
        self.display = Some(Display {
            window,
            surface,
            config,
            pipeline,
            bind_group,
            bounds,
            sizes,
            readable,
        });
        self.bind_films();
        self.restart()
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.failure = Some(e);
        event_loop.exit();
    }
}

impl<'g> Films<'g> {
    /// Sessions for the full image and the quarter-resolution look, with the settings'
    /// shaders; both films start empty.
    fn new(
        gpu: &'g Gpu,
        prepared: &Prepared,
        settings: &Settings,
        w: u32,
        h: u32,
        frame_seconds: f64,
    ) -> anyhow::Result<Films<'g>> {
        let low_size = (w.div_ceil(4).max(1), h.div_ceil(4).max(1));
        let mut full_options = options_for(prepared, settings, w, h);
        // A frame's band is one dispatch: no tiles across it, sized to the frame target.
        full_options.dispatch_seconds = Some(frame_seconds);
        full_options.tile_size = Some(w.max(h));
        let full = Session::new(gpu, &prepared.scene, &prepared.gpu, &full_options, true)?;
        // One sample per restart: the quarter-resolution look is sample 0 of a 1-spp image.
        let mut low_options = options_for(prepared, settings, low_size.0, low_size.1);
        low_options.settings.spp = 1;
        let low = Session::new(gpu, &prepared.scene, &prepared.gpu, &low_options, false)?;
        Ok(Films {
            full,
            low,
            low_size,
            made_for: (settings.sampler, settings.max_depth),
            sample: 0,
            row: 0,
            rays: RayCounts::default(),
            uncounted_seconds: 0.0,
            estimate: (f64::NAN, Instant::now()),
        })
    }

    /// The full film's rays since they were last counted, and the render seconds they took.
    fn count_rays(&mut self) -> anyhow::Result<(u64, f64)> {
        let counts = self.full.ray_counts()?;
        let rays = counts.total() - self.rays.total();
        self.rays = counts;
        Ok((rays, std::mem::take(&mut self.uncounted_seconds)))
    }

    /// Clears both films for the scene's current camera and renders the quarter-resolution
    /// look (one sample); returns its rays and those of the full film not yet counted.
    fn restart(&mut self, prepared: &Prepared) -> anyhow::Result<u64> {
        let (lw, lh) = self.low_size;
        let (uncounted, _) = self.count_rays()?;
        let (camera, seed) = (&prepared.scene.camera, prepared.scene.render.seed);
        self.full.restart(camera, seed)?;
        self.low.restart(camera, seed)?;
        self.low.add_samples([0, 0, lw, lh], 0, 1, &mut |_| {})?;
        self.sample = 0;
        self.row = 0;
        self.rays = RayCounts::default();
        self.estimate = (f64::NAN, Instant::now());
        Ok(uncounted + self.low.ray_counts()?.total())
    }
}

/// Render options for a film of the current image: the scene's own, with the preview's
/// sampler and bounces. The total stays the scene's spp, so stratified samplers place
/// sample k where a full render does.
fn options_for(prepared: &Prepared, settings: &Settings, width: u32, height: u32) -> RenderOptions {
    let mut o = RenderOptions::from_scene(&prepared.scene);
    o.settings.width = width;
    o.settings.height = height;
    o.settings.sampler = settings.sampler;
    o.settings.max_depth = settings.max_depth;
    o
}

/// A whole-buffer binding.
fn whole(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.display.is_none()
            && let Err(e) = self.create_display(event_loop)
        {
            self.fail(event_loop, e);
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let result = match event {
            WindowEvent::CloseRequested => {
                event_loop.exit();
                Ok(())
            }
            WindowEvent::RedrawRequested => {
                let r = self.frame();
                if self.options.frames.is_some_and(|n| self.frames >= n) {
                    event_loop.exit();
                }
                r
            }
            WindowEvent::KeyboardInput { event, .. } => {
                let PhysicalKey::Code(code) = event.physical_key else {
                    return;
                };
                if event.state == ElementState::Pressed {
                    self.pressed.insert(code);
                    match self.key(code) {
                        Ok(true) => self.restart(),
                        Ok(false) => Ok(()),
                        Err(e) => Err(e),
                    }
                } else {
                    self.pressed.remove(&code);
                    Ok(())
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.dragging = (state == ElementState::Pressed).then_some(button);
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                let previous = self.mouse.replace((position.x, position.y));
                match (previous, self.dragging) {
                    (Some((x, y)), Some(button)) => {
                        self.drag(position.x - x, position.y - y, button);
                        self.restart()
                    }
                    _ => Ok(()),
                }
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                self.zoom(steps);
                self.restart()
            }
            _ => Ok(()),
        };
        if let Err(e) = result {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(d) = &self.display {
            d.window.request_redraw();
        }
    }
}

/// Linear value to its 8-bit sRGB code, as PNG output encodes it, by a binary search over
/// the 255 code boundaries (linear values of codes k − ½): a pow per channel and pixel
/// took half the preview's frame time at 640×360.
fn srgb8(v: f32) -> u8 {
    srgb_bounds().partition_point(|&b| b <= v) as u8
}

/// The linear values of the 8-bit sRGB codes k + ½, where code k + 1 begins: the one table
/// both the host ([`srgb8`]) and the blit shader encode with.
fn srgb_bounds() -> &'static [f32; 255] {
    static BOUNDS: std::sync::OnceLock<[f32; 255]> = std::sync::OnceLock::new();
    BOUNDS.get_or_init(|| {
        std::array::from_fn(|k| crate::output::srgb_to_linear((k as f32 + 0.5) / 255.0))
    })
}

/// The estimate needs two samples in a pixel; before that it is unknown.
fn format_rmse(rmse: f64) -> String {
    if rmse.is_finite() {
        format!("{rmse:.4}")
    } else {
        "—".into()
    }
}

/// The scene with the preview's light settings applied (soft shadows off: every sphere
/// light becomes a point light of the same power).
fn with_settings(scene: &Scene, settings: &Settings) -> Scene {
    let mut scene = scene.clone();
    if !settings.soft_shadows {
        for light in &mut scene.lights {
            if let Light::Sphere { radius, rays, .. } = light {
                *radius = 0.0;
                *rays = 1;
            }
        }
        scene.note_edit("sphere lights as point lights");
    }
    scene
}

/// The camera as a `[camera]` table for the scene file (world space).
fn camera_toml(camera: &crate::scene::Camera, scene: &Scene) -> String {
    let world = |p: DVec3| {
        let p = p + scene.render_origin;
        format!("[{}, {}, {}]", p.x, p.y, p.z)
    };
    let up = camera.up;
    format!(
        "[camera]\nposition = {}\nlook_at = {}\nup = [{}, {}, {}]\nfov_deg = {}\n",
        world(camera.position),
        world(camera.look_at),
        up.x,
        up.y,
        up.z,
        camera.fov_y_deg
    )
}

/// Reads the copied surface image back as RGBA8 (the surface may be BGRA).
fn read_surface(
    gpu: &Gpu,
    buffer: &wgpu::Buffer,
    padded: u32,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
) -> anyhow::Result<Vec<u8>> {
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| anyhow::anyhow!("waiting for the screenshot: {e}"))?;
    let data = slice.get_mapped_range()?;
    let bgra = format == wgpu::TextureFormat::Bgra8Unorm;
    let mut out = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        let row = &data[(y * padded) as usize..(y * padded + 4 * w) as usize];
        for p in row.chunks_exact(4) {
            if bgra {
                out.extend_from_slice(&[p[2], p[1], p[0], p[3]]);
            } else {
                out.extend_from_slice(p);
            }
        }
    }
    Ok(out)
}
