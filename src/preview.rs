//! `prism preview`: a window that refines the render progressively while you move the
//! camera. Each frame traces one bounded piece of work — a band of rows for one sample
//! index, sized to a target frame time — and adds it to the running sums, so the window
//! stays responsive even on lavapipe. After any change a quarter-resolution image is shown
//! at once and replaced pixel by pixel as the full-resolution samples arrive.
//!
//! Samples are the renderer's own (same seeds, same sample indices, the scene's spp as the
//! total), so once the scene's spp is reached the image is what `prism render` produces.

use crate::Prepared;
use crate::render::{Gpu, RenderOptions};
use crate::scene::{Light, SamplerKind, Scene};
use anyhow::Context;
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Instant, SystemTime};
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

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
pub fn run(gpu: Gpu, options: PreviewOptions) -> anyhow::Result<()> {
    let scene = crate::scene::load(&options.scene_path)?;
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow::anyhow!(
            "cannot open a window on the display: {}",
            without_source_location(&e.to_string())
        )
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App::new(gpu, options, scene);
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

/// The samplers the N key cycles through. Adaptive is left out: it decides from a pixel's
/// accumulated variance, which the preview keeps on the host, not in the render.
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

/// Running sums of the full-resolution image: each frame adds one band of one sample.
struct Progress {
    sum: Vec<[f32; 4]>,
    sum_sq: Vec<[f32; 4]>,
    sum_odd: Vec<[f32; 4]>,
    /// The samples come in the sequence samplers' two replicates.
    sequence: bool,
    /// The quarter-resolution first look, shown where no full sample has landed yet.
    low: Vec<[f32; 3]>,
    low_size: (u32, u32),
    /// Sample index being traced, and the first row of the next band.
    sample: u32,
    row: u32,
    /// Rows per band, adapted to the frame-time target.
    band_rows: u32,
}

struct Display {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    texture: wgpu::Texture,
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    /// The surface texture can be copied from: screenshots read the presented image.
    readable: bool,
}

struct App {
    gpu: Gpu,
    options: PreviewOptions,
    /// The scene as loaded (its camera is the reset target).
    loaded: Scene,
    prepared: Prepared,
    settings: Settings,
    camera: crate::scene::Camera,
    progress: Progress,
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

impl App {
    fn new(gpu: Gpu, options: PreviewOptions, scene: Scene) -> App {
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
        let progress = Progress::new(options.width, options.height);
        App {
            gpu,
            options,
            loaded: scene,
            prepared,
            settings,
            camera,
            progress,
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
        }
    }

    /// Render options for a piece of the current image.
    fn render_options(&self, width: u32, height: u32) -> RenderOptions {
        let mut o = RenderOptions::from_scene(&self.prepared.scene);
        o.width = width;
        o.height = height;
        o.sampler = self.settings.sampler;
        o.max_depth = self.settings.max_depth;
        o
    }

    /// Starts the image over: a quarter-resolution look now, full samples from frame to frame.
    fn restart(&mut self) -> anyhow::Result<()> {
        self.prepared.scene.camera = self.camera.clone();
        let (w, h) = (self.options.width, self.options.height);
        self.progress = Progress::new(w, h);
        let (lw, lh) = self.progress.low_size;
        let mut o = self.render_options(lw, lh);
        o.spp = 1;
        let start = Instant::now();
        let acc = self.prepared.render(&self.gpu, &o, &mut |_, _| {})?;
        self.count(acc.rays.total(), start.elapsed().as_secs_f64());
        self.progress.low = acc.mean();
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
        let p = &self.progress;
        if p.sample >= self.prepared.scene.render.spp {
            // The scene's spp is reached: the image is what `prism render` makes.
            std::thread::sleep(std::time::Duration::from_millis(10));
            return Ok(());
        }
        let rows = p.band_rows.min(h - p.row);
        // The total stays the scene's spp, so stratified samplers place sample k where a
        // full render does.
        let mut o = self.render_options(w, h);
        o.first_sample = p.sample;
        o.sample_end = Some(p.sample + 1);
        o.region = Some([0, p.row, w, rows]);
        let start = Instant::now();
        let acc = self.prepared.render(&self.gpu, &o, &mut |_, _| {})?;
        let seconds = start.elapsed().as_secs_f64();
        self.count(acc.rays.total(), seconds);
        let p = &mut self.progress;
        p.sequence = acc.sequence;
        let first = (p.row * w) as usize;
        let last = ((p.row + rows) * w) as usize;
        // The band's sums come back for the band alone.
        for i in first..last {
            for c in 0..4 {
                p.sum[i][c] += acc.sum[i - first][c];
                p.sum_sq[i][c] += acc.sum_sq[i - first][c];
                p.sum_odd[i][c] += acc.sum_odd[i - first][c];
            }
        }
        self.mrays_per_s = acc.rays.total() as f64 / seconds.max(1e-9) / 1e6;
        // Aim the next band at the target (halving or doubling at most).
        let scale = (self.options.target_frame_seconds / seconds.max(1e-4)).clamp(0.5, 2.0);
        p.band_rows = ((rows as f64 * scale) as u32).clamp(4, h);
        p.row += rows;
        if p.row >= h {
            p.row = 0;
            p.sample += 1;
        }
        Ok(())
    }

    /// The image to show: full-resolution means where a sample has landed, else the
    /// quarter-resolution look; clamped and sRGB-encoded as PNG output is.
    fn image_rgba8(&self) -> Vec<u8> {
        let (w, h) = (self.options.width, self.options.height);
        let p = &self.progress;
        let (lw, lh) = p.low_size;
        let mut out = Vec::with_capacity((w * h * 4) as usize);
        for y in 0..h {
            for x in 0..w {
                let s = p.sum[(y * w + x) as usize];
                let c = if s[3] > 0.0 {
                    [s[0] / s[3], s[1] / s[3], s[2] / s[3]]
                } else {
                    let (lx, ly) = ((x * lw / w).min(lw - 1), (y * lh / h).min(lh - 1));
                    p.low[(ly * lw + lx) as usize]
                };
                for v in c {
                    out.push(srgb8(v));
                }
                out.push(255);
            }
        }
        out
    }

    /// Mean samples per pixel so far and the estimated RMSE of the full-resolution image.
    fn status(&self) -> (f64, f64) {
        let p = &self.progress;
        let spp = p.sum.iter().map(|s| s[3] as f64).sum::<f64>() / p.sum.len() as f64;
        (
            spp,
            crate::render::estimated_rmse(&p.sum, &p.sum_sq, &p.sum_odd, p.sequence),
        )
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

    /// Re-flattens the scene after a settings change that alters its lights.
    fn rebuild(&mut self) -> anyhow::Result<()> {
        self.prepared = Prepared::new(with_settings(&self.loaded, &self.settings));
        self.restart()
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
                "the image uploaded for display"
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
        let rgba = self.image_rgba8();
        let presented = self.present(&rgba)?;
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
            self.save_screenshot(presented.as_deref().unwrap_or(&rgba), presented.is_some())?;
        }
        self.frame_seconds = self.last_frame.elapsed().as_secs_f64();
        self.last_frame = Instant::now();
        if let Some(d) = &self.display {
            d.window.set_title(&self.title());
        }
        Ok(())
    }

    /// Uploads the image, draws it to the window and presents it. Returns the presented
    /// pixels read back from the surface when the surface allows it.
    fn present(&mut self, rgba: &[u8]) -> anyhow::Result<Option<Vec<u8>>> {
        let Some(d) = &self.display else {
            return Ok(None);
        };
        let (w, h) = (self.options.width, self.options.height);
        self.gpu.queue.write_texture(
            d.texture.as_image_copy(),
            rgba,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * w),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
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
        let readback = d.readable.then(|| {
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
                &self.gpu,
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
                    (*d + 1).min(crate::scene::MAX_DEPTH)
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
        let texture = self.gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("preview image"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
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
        let bind_group = self
            .gpu
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("preview image"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(
                        &texture.create_view(&Default::default()),
                    ),
                }],
            });
        self.display = Some(Display {
            window,
            surface,
            config,
            texture,
            pipeline,
            bind_group,
            readable,
        });
        self.restart()
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: anyhow::Error) {
        self.failure = Some(e);
        event_loop.exit();
    }
}

impl Progress {
    fn new(w: u32, h: u32) -> Progress {
        let low_size = (w.div_ceil(4).max(1), h.div_ceil(4).max(1));
        Progress {
            sum: vec![[0.0; 4]; (w * h) as usize],
            sum_sq: vec![[0.0; 4]; (w * h) as usize],
            sum_odd: vec![[0.0; 4]; (w * h) as usize],
            sequence: false,
            low: vec![[0.0; 3]; (low_size.0 * low_size.1) as usize],
            low_size,
            sample: 0,
            row: 0,
            band_rows: 16,
        }
    }
}

impl ApplicationHandler for App {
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
    static BOUNDS: std::sync::OnceLock<[f32; 255]> = std::sync::OnceLock::new();
    let bounds = BOUNDS.get_or_init(|| {
        std::array::from_fn(|k| crate::output::srgb_to_linear((k as f32 + 0.5) / 255.0))
    });
    bounds.partition_point(|&b| b <= v) as u8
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
