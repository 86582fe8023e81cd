//! Scene file → validated [`Scene`]: applies defaults, checks ranges, resolves asset paths.

use super::format::{
    AnimationDesc, BumpDesc, BvhKind, CameraDesc, ColorSpaceDesc, EnvironmentDesc, FadeKind,
    FilterKind, FresnelKind, IntegratorKind, LightDesc, LightKind, LightSampling, LightSelection,
    MaterialDesc, ObjectDesc, ObjectKind, PathSampling, RenderDesc, SamplerKind, ScaleDesc,
    SceneFile, TextureDesc, TextureFilter, TextureKind, Vec2Desc, Vec3Desc,
};
use super::image::{ColorSpace, Image};
use super::mesh::load_mesh;
use super::{
    Animation, Bump, Camera, Environment, ImageSampling, Light, Material, MeshInstance, NormalMap,
    RenderSettings, Scene, Shape, ShapeKind, Spot, Texture,
};
use crate::error::{Error, Result};
use crate::hash::StableHasher;
use glam::{DAffine3, DMat3, DQuat, DVec3, EulerRot, Vec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

/// Most reflection/refraction bounces (`render.max_depth`, `--max-depth`) the Whitted
/// integrator accepts: the depth of the deepest ray tree.
pub const MAX_BOUNCES: u32 = 16;

/// Most bounces of a path (the path integrator keeps no ray tree, so only the time a long
/// path takes bounds it; Russian roulette ends most paths long before).
pub const MAX_PATH_BOUNCES: u32 = 1024;

/// Shadow rays per shadow test where a light does not say. Measured on
/// scenes/soft_shadows_r1.toml against 1 and 20 (bench/peers/equal_error.py's ladder, sobol):
/// 4 rays had the lowest MSE × render time at 16, 32 and 64 spp, 1.25–1.6× lower than 20 and
/// 1.8–2.4× lower than 1, because a pixel's shadow rays are stratified together across its
/// samples, so more camera samples buy more than more rays per sample.
pub const DEFAULT_SHADOW_RAYS: u32 = 4;
/// The tree a scene gets unless `render.bvh` says otherwise.
pub const DEFAULT_BVH: BvhKind = BvhKind::Binary;

/// Most shadow rays one light may fire per shadow test.
pub const MAX_SHADOW_RAYS: u32 = 1024;
/// Most noise octaves a texture may sum (each one is a full noise evaluation per hit).
pub const MAX_OCTAVES: u32 = 8;
/// Thinnest torus tube, relative to the ring radius, that the f32 root finder resolves.
pub const MIN_TORUS_RATIO: f64 = 1e-3;

/// The brightest value any sample may carry. Its square, summed over 65536 samples (the
/// early-stop cap) in the f32 film, stays finite: 1e15² × 2^16 ≈ 6.6e34 < 3.4e38. Colours,
/// light radiance (colour × intensity, divided by the attenuation at distance 1) and the
/// gain of a full reflection/refraction chain are held to it where they are read.
pub const MAX_SAMPLE_VALUE: f64 = 1e15;
/// Largest texture or bump frequency. Noise and patterns take `floor(p × frequency)`: f32
/// keeps fractional lattice positions only below 2^23, so at 1e6 a point may lie 8 units
/// from its frame before the pattern falls apart.
pub const MAX_TEXTURE_FREQUENCY: f64 = 1e6;
/// Largest magnitude of any number the GPU receives (f32 holds up to 3.4e38; positions and
/// scales beyond this overflow once multiplied).
pub const MAX_MAGNITUDE: f64 = 1e30;

/// Why a bounce factor `k` (reflectivity or transmission) compounded over `max_depth`
/// bounces passes [`MAX_SAMPLE_VALUE`], or `None` where it stays within it.
pub(super) fn bounce_gain_excess(k: f64, max_depth: u32) -> Option<String> {
    let gain = k.powi(max_depth as i32);
    (k > 1.0 && gain > MAX_SAMPLE_VALUE).then(|| {
        format!(
            "multiplies a sample by up to {}, past {MAX_SAMPLE_VALUE:e}, the brightest value a sample may carry in f32",
            if gain.is_finite() { figure(gain) } else { "more than f64 holds".into() }
        )
    })
}

/// A figure for a message: `1e30`, `2.5e-7`, `0.8`, not `999999999999999900000000`.
pub fn figure(x: f64) -> String {
    if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
        return format!("{}", (x * 1e6).round() / 1e6);
    }
    let text = format!("{x:.4e}");
    match text.split_once('e') {
        Some((mantissa, exponent)) if mantissa.contains('.') => {
            format!(
                "{}e{exponent}",
                mantissa.trim_end_matches('0').trim_end_matches('.')
            )
        }
        _ => text,
    }
}

/// The TOML reader's message in the scene format's words: Rust type names become what
/// they mean, a duplicate key is named, and an unknown field gets the nearest valid one.
fn plain_message(message: &str, at: &str) -> String {
    let mut text = message
        .replace("expected u32", "expected a whole number ≥ 0")
        .replace("expected f64", "expected a number")
        .replace("expected a boolean", "expected true or false");
    if text == "duplicate key" {
        let key = at.split(['=', '.', ']']).next().unwrap_or("").trim();
        text = format!("duplicate key `{key}`: each key may appear once per table");
    }
    if let Some(rest) = text.strip_prefix("unknown field `")
        && let Some((field, valid)) = rest.split_once("`, expected one of ")
        && let Some(nearest) = nearest_name(field, valid.split(", ").map(|v| v.trim_matches('`')))
    {
        text = format!("{text}; did you mean `{nearest}`?");
    }
    text
}

/// The candidate within an edit distance of 2 (or a third of its length) of `name`.
fn nearest_name<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    let distance = |a: &str, b: &str| {
        // Levenshtein distance, one row at a time.
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut previous = row[0];
            row[0] = i + 1;
            for (j, &cb) in b.iter().enumerate() {
                let substitute = previous + usize::from(ca != cb);
                previous = row[j + 1];
                row[j + 1] = substitute.min(row[j] + 1).min(previous + 1);
            }
        }
        row[b.len()]
    };
    candidates
        .map(|c| (distance(name, c), c))
        .filter(|&(d, c)| d <= 2.max(c.len() / 3))
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// The grid sampler needs a square sample count.
pub fn check_grid_spp(spp: u32) -> std::result::Result<(), String> {
    let n = (spp as f64).sqrt().floor() as u32;
    if n * n == spp {
        Ok(())
    } else {
        Err(format!(
            "the grid sampler needs a square sample count (got {spp}; use {} or {})",
            n * n,
            (n + 1) * (n + 1)
        ))
    }
}

/// Largest image side accepted before the device is even asked; the device limit is checked
/// again at render time.
pub const MAX_IMAGE_SIDE: u32 = 16384;

/// The one check of an image side, for every place one is given: the scene file's
/// `camera.width`, `--width`, [`RenderOptions`](crate::render::RenderOptions), the preview
/// window. `name` says which in the message; `max_side` is [`MAX_IMAGE_SIDE`] for renders.
pub fn check_image_side(name: &str, side: u32, max_side: u32) -> std::result::Result<(), String> {
    if (1..=max_side).contains(&side) {
        Ok(())
    } else {
        Err(format!("{name}: expected 1..={max_side}, got {side}"))
    }
}

/// The one check of a bounce count, for the scene file's `render.max_depth`, `--max-depth`
/// and [`RenderOptions`](crate::render::RenderOptions); `name` says which in the message.
pub fn check_bounces(
    name: &str,
    depth: u32,
    integrator: IntegratorKind,
) -> std::result::Result<(), String> {
    let most = match integrator {
        IntegratorKind::Whitted => MAX_BOUNCES,
        IntegratorKind::Path => MAX_PATH_BOUNCES,
    };
    if depth <= most {
        Ok(())
    } else {
        Err(format!(
            "{name}: expected 0..={most} with the {} integrator, got {depth}",
            integrator.name()
        ))
    }
}

/// Reads and validates a scene file. Relative asset paths resolve against its folder.
pub fn load(path: &Path) -> Result<Scene> {
    if path.is_dir() {
        return Err(Error::Asset {
            path: path.to_path_buf(),
            message: "is a folder; expected a scene file (.toml)".into(),
        });
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let source = match String::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => {
            // Point at the first bad byte: the valid text before it gives line and column.
            let valid = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let before = std::str::from_utf8(&bytes[..valid]).expect("valid up to here");
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            return Err(Error::Scene {
                path: path.to_path_buf(),
                line,
                column,
                message: format!(
                    "byte 0x{:02x} is not UTF-8 text (scene files are UTF-8)",
                    bytes[valid]
                ),
            });
        }
    };
    let base = path.parent().unwrap_or(Path::new("."));
    parse_str(&source, path, base)
}

/// Validates scene text; `path` is only used in messages, `base_dir` to resolve assets.
/// The scene's [`content_hash`](Scene::content_hash) is of `source` and the assets it
/// reads, so a scene written in code is keyed like the same text in a file.
pub fn parse_str(source: &str, path: &Path, base_dir: &Path) -> Result<Scene> {
    let mut content = StableHasher::new();
    content.write_field(source.as_bytes());
    let ctx = Ctx {
        path,
        source,
        base_dir,
        images: RefCell::new(Vec::new()),
        content: RefCell::new(content),
    };
    let file: SceneFile = toml::from_str(source).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        ctx.error(span.clone(), plain_message(e.message(), &source[span]))
    })?;
    ctx.scene(&file, base_dir)
}

/// Source text and its path, to turn byte spans into `file:line:column` errors; the images
/// textures have loaded so far, each file decoded once; the hash of every byte read.
struct Ctx<'a> {
    path: &'a Path,
    source: &'a str,
    base_dir: &'a Path,
    images: RefCell<Vec<Image>>,
    content: RefCell<StableHasher>,
}

impl Ctx<'_> {
    fn error(&self, span: Range<usize>, message: impl Into<String>) -> Error {
        let start = span.start.min(self.source.len());
        let before = &self.source[..start];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        Error::Scene {
            path: self.path.to_path_buf(),
            line,
            column,
            message: message.into(),
        }
    }

    /// A number the GPU can hold: finite, and at most [`MAX_MAGNITUDE`] in size.
    fn finite(&self, v: &Spanned<f64>, what: &str) -> Result<f64> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.error(
                v.span(),
                format!("{what}: expected a finite number, got {x}"),
            ));
        }
        self.within_magnitude(&[x], v.span(), what)?;
        Ok(x)
    }

    fn vec3(&self, v: &Spanned<Vec3Desc>, what: &str) -> Result<DVec3> {
        let a = v.get_ref().0;
        if !a.iter().all(|x| x.is_finite()) {
            return Err(self.error(
                v.span(),
                format!("{what}: expected finite numbers, got {a:?}"),
            ));
        }
        self.within_magnitude(&a, v.span(), what)?;
        Ok(DVec3::from_array(a))
    }

    /// Refuses a number beyond ±[`MAX_MAGNITUDE`] among `values` (finite ones).
    fn within_magnitude(&self, values: &[f64], span: Range<usize>, what: &str) -> Result<()> {
        match values.iter().find(|x| x.abs() > MAX_MAGNITUDE) {
            Some(x) => Err(self.error(
                span,
                format!(
                    "{what}: {} is beyond ±{MAX_MAGNITUDE:e}, past what f32 arithmetic on the GPU holds",
                    figure(*x)
                ),
            )),
            None => Ok(()),
        }
    }

    fn vec3_or(&self, v: &Option<Spanned<Vec3Desc>>, what: &str, default: DVec3) -> Result<DVec3> {
        v.as_ref().map_or(Ok(default), |v| self.vec3(v, what))
    }

    fn colour_or(&self, v: &Option<Spanned<Vec3Desc>>, what: &str, default: Vec3) -> Result<Vec3> {
        let Some(v) = v else { return Ok(default) };
        let c = self.vec3(v, what)?;
        if c.min_element() < 0.0 {
            return Err(self.error(v.span(), format!("{what}: expected colour components ≥ 0")));
        }
        if c.max_element() > MAX_SAMPLE_VALUE {
            return Err(self.error(
                v.span(),
                format!(
                    "{what}: {} is past {MAX_SAMPLE_VALUE:e}, the brightest value a sample may carry (its square summed over the samples must stay finite in f32)",
                    figure(c.max_element())
                ),
            ));
        }
        Ok(c.as_vec3())
    }

    /// A finite number checked against `ok`, with `expected` naming the allowed range.
    fn number_or(
        &self,
        v: &Option<Spanned<f64>>,
        what: &str,
        default: f64,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64> {
        let Some(v) = v else { return Ok(default) };
        let x = self.finite(v, what)?;
        if ok(x) {
            Ok(x)
        } else {
            Err(self.error(
                v.span(),
                format!("{what}: expected {expected}, got {}", figure(x)),
            ))
        }
    }

    fn direction(&self, v: &Spanned<Vec3Desc>, what: &str) -> Result<DVec3> {
        let d = self.vec3(v, what)?;
        if d.length_squared() > 0.0 && d.length_squared().is_finite() {
            Ok(d)
        } else {
            Err(self.error(v.span(), format!("{what}: expected a non-zero direction")))
        }
    }

    fn scene(&self, file: &SceneFile, base_dir: &Path) -> Result<Scene> {
        let camera = self.camera(&file.camera)?;
        let mut render = self.render(&file.render, &file.camera)?;
        let environment = match &file.environment {
            None => None,
            Some(e) => self.environment(e, &file.render, &mut render)?,
        };

        let mut materials = vec![Material::default()];
        let mut material_ids = HashMap::new();
        for (name, desc) in &file.materials {
            material_ids.insert(name.clone(), materials.len() as u32);
            materials.push(self.material(desc.get_ref(), name, render.max_depth)?);
        }

        let mut camera = camera;
        if let Some(m) = &file.camera.medium {
            let id = *material_ids.get(m.get_ref()).ok_or_else(|| {
                self.error(
                    m.span(),
                    format!("camera.medium: unknown material {:?}", m.get_ref()),
                )
            })?;
            camera.medium = Some(id);
        }
        // Render space: world space moved so the camera is at the origin (pbrt-v4's
        // "camera-world" space). Done here in f64, before anything becomes f32, so a scene
        // far from the world origin keeps full f32 precision where the camera looks.
        let origin = camera.position;
        let render_from_world = DAffine3::from_translation(-origin);
        camera.position = DVec3::ZERO;
        camera.look_at -= origin;
        let mut warnings = Vec::new();
        let mut shapes = Vec::new();
        let mut meshes = Vec::new();
        let mut instanced_meshes = Vec::new();
        let mut mesh_instances = Vec::new();
        // A mesh file placed by more than one object (same file, smoothing and material)
        // is loaded once in its own space and instanced; a mesh placed once is moved to
        // render space here, in f64.
        let mesh_key = |d: &ObjectDesc| {
            let file = d.file.as_ref().map(|f| base_dir.join(f.get_ref()));
            let smooth = d.smooth.as_ref().is_none_or(|s| *s.get_ref());
            let material = d.material.as_ref().map(|m| m.get_ref().clone());
            (file, smooth, material)
        };
        let mut uses = HashMap::new();
        for obj in file.objects.iter().map(Spanned::get_ref) {
            if obj.kind == ObjectKind::Mesh && obj.file.is_some() {
                *uses.entry(mesh_key(obj)).or_insert(0usize) += 1;
            }
        }
        let mut instanced_ids = HashMap::new();
        let mut dropped_triangles = 0;
        for (i, obj) in file.objects.iter().enumerate() {
            let what = format!("objects[{i}] ({:?})", obj.get_ref().kind).to_lowercase();
            let desc = obj.get_ref();
            self.reject_foreign_fields(obj, &what)?;
            let material = match &desc.material {
                None => None,
                Some(m) => Some(*material_ids.get(m.get_ref()).ok_or_else(|| {
                    let known: Vec<_> = material_ids.keys().map(String::as_str).collect();
                    self.error(
                        m.span(),
                        format!(
                            "{what}: unknown material {:?} (defined: {})",
                            m.get_ref(),
                            if known.is_empty() {
                                "none".to_string()
                            } else {
                                known.join(", ")
                            }
                        ),
                    )
                })?),
            };
            let world_from_object = self.transform(desc, &what, obj.span())?;
            match desc.kind {
                ObjectKind::Mesh => {
                    let file_field = desc.file.as_ref().ok_or_else(|| {
                        self.error(obj.span(), format!("{what}: missing field `file`"))
                    })?;
                    let mesh_path = base_dir.join(file_field.get_ref());
                    let key = mesh_key(desc);
                    let instanced = uses.get(&key).is_some_and(|&n| n > 1);
                    let render_from_object = render_from_world * world_from_object;
                    if instanced && let Some(&id) = instanced_ids.get(&key) {
                        mesh_instances.push(MeshInstance {
                            mesh: id,
                            render_from_object,
                        });
                        continue;
                    }
                    let loaded = load_mesh(
                        &mesh_path,
                        &if instanced {
                            DAffine3::IDENTITY
                        } else {
                            render_from_object
                        },
                        key.1,
                        // Instances are one level deep: a file the scene instances keeps
                        // its own repeats flattened.
                        !instanced,
                        material,
                        &mut materials,
                        &mut self.images.borrow_mut(),
                        &mut self.content.borrow_mut(),
                    )
                    .map_err(|e| match e {
                        Error::Io { source, .. } => self.error(
                            file_field.span(),
                            format!("{what}: cannot read {}: {source}", mesh_path.display()),
                        ),
                        other => other,
                    })?;
                    dropped_triangles += loaded.dropped;
                    warnings.extend(loaded.warnings.iter().cloned());
                    if instanced {
                        let id = instanced_meshes.len() as u32;
                        instanced_ids.insert(key, id);
                        instanced_meshes.push(loaded.mesh);
                        mesh_instances.push(MeshInstance {
                            mesh: id,
                            render_from_object,
                        });
                    } else {
                        if !loaded.mesh.triangles.is_empty() {
                            meshes.push(loaded.mesh);
                        }
                        for part in loaded.instanced {
                            let id = instanced_meshes.len() as u32;
                            instanced_meshes.push(part.mesh);
                            mesh_instances.extend(part.placements.iter().map(|p| MeshInstance {
                                mesh: id,
                                render_from_object: render_from_object * *p,
                            }));
                        }
                    }
                }
                kind => {
                    let (kind, local) = self.shape_local(desc, kind, &what, obj.span())?;
                    let shape = Shape::in_render_space(
                        kind,
                        world_from_object * local,
                        origin,
                        material.unwrap_or(0),
                    );
                    if let Some(size) = shape.size_out_of_range() {
                        return Err(self.shape_size_error(desc, &what, obj.span(), size));
                    }
                    shapes.push(shape);
                }
            }
        }

        let lights = file
            .lights
            .iter()
            .enumerate()
            .map(|(i, l)| self.light(l, i, origin))
            .collect::<Result<Vec<_>>>()?;

        let animation = match &file.animation {
            None => None,
            Some(a) => Some(self.animation(a, &camera, origin)?),
        };
        if file.objects.is_empty() {
            warnings.push("the scene has no objects: the image is the background".into());
        } else if lights.is_empty() {
            // Under path tracing the background, an environment image and emitting
            // materials light the scene too, but only where a path bounces.
            let path = render.integrator == IntegratorKind::Path;
            let lit_otherwise = environment.is_some()
                || render.background.max_element() > 0.0
                || materials.iter().any(|m| m.emission.max_element() > 0.0);
            if !path || !lit_otherwise {
                warnings.push(
                    "the scene has no lights: every surface renders black (only the background shows)"
                        .into(),
                );
            } else if render.max_depth == 0
                && !materials.iter().any(|m| m.emission.max_element() > 0.0)
            {
                warnings.push(
                    "render.max_depth = 0: the background and environment light surfaces only through bounces, so every surface renders black"
                        .into(),
                );
            }
        }
        Ok(Scene {
            warnings,
            camera,
            render,
            materials,
            shapes,
            meshes,
            instanced_meshes,
            mesh_instances,
            lights,
            images: self.images.take(),
            dropped_triangles,
            animation,
            environment,
            render_origin: origin,
            content_hash: self.content.borrow().finish(),
        })
    }

    /// Keyframes, moved into render space (relative to `origin`).
    fn animation(&self, a: &AnimationDesc, camera: &Camera, origin: DVec3) -> Result<Animation> {
        let frames = *a.frames.get_ref();
        if frames == 0 {
            return Err(self.error(a.frames.span(), "animation.frames: expected at least 1"));
        }
        let mut keys: Vec<(u32, DVec3, DVec3)> = Vec::new();
        for (i, k) in a.camera.iter().enumerate() {
            let d = k.get_ref();
            let what = format!("animation.camera[{i}]");
            let frame = *d.frame.get_ref();
            if keys.last().is_some_and(|last| last.0 >= frame) {
                return Err(self.error(
                    d.frame.span(),
                    format!("{what}.frame: keyframes must be in increasing frame order"),
                ));
            }
            let position = self.vec3(&d.position, &format!("{what}.position"))?;
            let look_at = self.vec3(&d.look_at, &format!("{what}.look_at"))?;
            let forward = look_at - position;
            if forward.length_squared() == 0.0
                || forward.normalize().cross(camera.up.normalize()).length() < 1e-6
            {
                // At the value that makes the view impossible: look_at, given position.
                return Err(self.error(
                    d.look_at.span(),
                    format!("{what}: look_at must differ from position and not be along camera.up"),
                ));
            }
            keys.push((frame, position - origin, look_at - origin));
        }
        Ok(Animation { frames, keys })
    }

    fn camera(&self, c: &CameraDesc) -> Result<Camera> {
        if let Some(file) = &c.gltf {
            return self.gltf_camera(c, file);
        }
        let position = self.vec3_or(&c.position, "camera.position", DVec3::new(0.0, 0.0, 5.0))?;
        let look_at = self.vec3_or(&c.look_at, "camera.look_at", DVec3::ZERO)?;
        let up = match &c.up {
            Some(u) => self.direction(u, "camera.up")?,
            None => DVec3::Y,
        };
        let forward = look_at - position;
        let here = c
            .look_at
            .as_ref()
            .or(c.position.as_ref())
            .map_or(0..0, Spanned::span);
        if forward.length_squared() == 0.0 {
            return Err(self.error(here, "camera.look_at: must differ from camera.position"));
        }
        if forward.normalize().cross(up.normalize()).length() < 1e-6 {
            let span = c.up.as_ref().map_or(here, Spanned::span);
            return Err(self.error(
                span,
                "camera.up: must not be parallel to the view direction",
            ));
        }
        let fov_y_deg = self.number_or(
            &c.fov_deg,
            "camera.fov_deg",
            45.0,
            |x| x > 0.0 && x < 180.0,
            "degrees in (0, 180)",
        )?;
        let (aperture, focus_distance) = self.lens(c, forward.length())?;
        Ok(Camera {
            position,
            look_at,
            up,
            fov_y_deg,
            aperture,
            focus_distance,
            medium: None,
        })
    }

    /// The thin lens: `camera.aperture` (default a pinhole) and `camera.focus_distance`.
    fn lens(&self, c: &CameraDesc, default_focus: f64) -> Result<(f64, f64)> {
        let aperture = self.number_or(
            &c.aperture,
            "camera.aperture",
            0.0,
            |x| x >= 0.0,
            "a radius ≥ 0",
        )?;
        let focus_distance = self.number_or(
            &c.focus_distance,
            "camera.focus_distance",
            default_focus,
            |x| x > 0.0,
            "a distance > 0",
        )?;
        Ok((aperture, focus_distance))
    }

    /// `camera.gltf`: the file's first perspective camera, in the file's scene space (the
    /// world: a mesh object placing the same file does not move it). The image size stays
    /// the scene's, so the horizontal field of view follows its aspect.
    fn gltf_camera(&self, c: &CameraDesc, file: &Spanned<String>) -> Result<Camera> {
        let given = [
            ("position", c.position.as_ref().map(Spanned::span)),
            ("look_at", c.look_at.as_ref().map(Spanned::span)),
            ("up", c.up.as_ref().map(Spanned::span)),
            ("fov_deg", c.fov_deg.as_ref().map(Spanned::span)),
        ];
        if let Some((name, Some(span))) = given.into_iter().find(|(_, s)| s.is_some()) {
            return Err(self.error(
                span,
                format!("camera.{name}: the camera comes from camera.gltf; set one or the other"),
            ));
        }
        let path = self.base_dir.join(file.get_ref());
        let fail =
            |m: String| self.error(file.span(), format!("camera.gltf: {}: {m}", path.display()));
        let bytes = std::fs::read(&path).map_err(|e| fail(format!("cannot read it: {e}")))?;
        self.content.borrow_mut().write_field(&bytes);
        let read = std::panic::catch_unwind(|| super::gltf::read_camera(&bytes))
            .unwrap_or_else(|_| Err("the glTF reader failed on malformed data".into()));
        let g = read.map_err(fail)?;
        if !(g.position.is_finite() && g.forward.is_finite() && g.up.is_finite())
            || g.forward.cross(g.up).length() < 1e-6
            || !(g.yfov_deg > 0.0 && g.yfov_deg < 180.0)
        {
            return Err(fail(format!(
                "its camera is not usable (position {}, forward {}, up {}, yfov {}°)",
                g.position, g.forward, g.up, g.yfov_deg
            )));
        }
        let (aperture, focus_distance) = self.lens(c, 1.0)?;
        Ok(Camera {
            position: g.position,
            look_at: g.position + g.forward * focus_distance,
            up: g.up,
            fov_y_deg: g.yfov_deg,
            aperture,
            focus_distance,
            medium: None,
        })
    }

    /// The render settings: `[render]`, and the image size from `[camera]`.
    fn render(&self, r: &RenderDesc, c: &CameraDesc) -> Result<RenderSettings> {
        let side = |v: &Option<Spanned<u32>>, what: &str| -> Result<u32> {
            let Some(v) = v else { return Ok(512) };
            let x = *v.get_ref();
            check_image_side(what, x, MAX_IMAGE_SIDE).map_err(|m| self.error(v.span(), m))?;
            Ok(x)
        };
        let spp = match &r.spp {
            None => 16,
            Some(s) if *s.get_ref() == 0 => {
                return Err(self.error(s.span(), "render.spp: expected at least 1"));
            }
            Some(s) => *s.get_ref(),
        };
        let sampler = r
            .sampler
            .as_ref()
            .map_or(SamplerKind::Sobol, |s| *s.get_ref());
        if sampler == SamplerKind::Grid {
            check_grid_spp(spp).map_err(|m| {
                let span = match (&r.spp, &r.sampler) {
                    (Some(s), _) => s.span(),
                    (None, Some(s)) => s.span(),
                    (None, None) => 0..0,
                };
                self.error(span, format!("render.spp: {m}"))
            })?;
        }
        let adaptive_min_spp = match &r.adaptive_min_spp {
            None => 8,
            Some(m) if *m.get_ref() < 2 => {
                return Err(self.error(
                    m.span(),
                    "render.adaptive_min_spp: expected at least 2 (a variance needs two samples)",
                ));
            }
            Some(m) => *m.get_ref(),
        };
        let max_depth = match &r.max_depth {
            None => 3,
            Some(d) => {
                check_bounces(
                    "render.max_depth",
                    *d.get_ref(),
                    r.integrator.unwrap_or(IntegratorKind::Whitted),
                )
                .map_err(|message| self.error(d.span(), message))?;
                *d.get_ref()
            }
        };
        Ok(RenderSettings {
            width: side(&c.width, "camera.width")?,
            height: side(&c.height, "camera.height")?,
            ray_stack_limit: None,
            max_depth,
            light_selection: r.light_selection.unwrap_or(LightSelection::All),
            bvh: r.bvh.unwrap_or(DEFAULT_BVH),
            integrator: r.integrator.unwrap_or(IntegratorKind::Whitted),
            path_sampling: match &r.path_sampling {
                Some(p) if r.integrator != Some(IntegratorKind::Path) => {
                    return Err(self.error(
                        p.span(),
                        "render.path_sampling: only the path integrator samples emitters; add render.integrator = \"path\"",
                    ));
                }
                p => p.as_ref().map_or(PathSampling::Mis, |p| *p.get_ref()),
            },
            min_weight: self.number_or(
                &r.min_weight,
                "render.min_weight",
                1e-3,
                |x| (0.0..1.0).contains(&x),
                "a number in [0, 1)",
            )? as f32,
            spp,
            seed: r.seed.unwrap_or(0),
            background: self.colour_or(&r.background, "render.background", Vec3::ZERO)?,
            sampler,
            filter: r.filter.unwrap_or(FilterKind::Box),
            adaptive_threshold: self.number_or(
                &r.adaptive_threshold,
                "render.adaptive_threshold",
                0.01,
                |x| x > 0.0,
                "a number > 0",
            )? as f32,
            adaptive_min_spp,
        })
    }

    /// `[environment]`: a constant colour becomes `render.background` (which it replaces,
    /// so the two together are refused); an image is decoded and checked texel by texel.
    fn environment(
        &self,
        e: &Spanned<EnvironmentDesc>,
        r: &RenderDesc,
        render: &mut RenderSettings,
    ) -> Result<Option<Environment>> {
        let desc = e.get_ref();
        if let Some(b) = &r.background {
            return Err(self.error(
                b.span(),
                "render.background: the scene has an [environment], which sets what rays that hit nothing see; keep one of the two",
            ));
        }
        let intensity = self.number_or(
            &desc.intensity,
            "environment.intensity",
            1.0,
            |x| x >= 0.0,
            "a number ≥ 0",
        )?;
        let rotation_deg = match &desc.rotation_deg {
            None => 0.0,
            Some(v) => self.finite(v, "environment.rotation_deg")?,
        };
        match (&desc.color, &desc.image) {
            (Some(_), Some(image)) => Err(self.error(
                image.span(),
                "environment.image: the environment already has a `color`; give a colour or an image, not both",
            )),
            (None, None) => Err(self.error(
                e.span(),
                "[environment]: expected `color = [r, g, b]` or `image = \"file.exr\"` (or .hdr)",
            )),
            (Some(color), None) => {
                if desc.rotation_deg.is_some() {
                    return Err(self.error(
                        e.span(),
                        "environment.rotation_deg: a constant colour looks the same turned; rotation is for an image",
                    ));
                }
                let c = self.colour_or(&desc.color, "environment.color", Vec3::ZERO)?;
                render.background = (c.as_dvec3() * intensity).as_vec3();
                if render.background.max_element() as f64 > MAX_SAMPLE_VALUE {
                    return Err(self.error(
                        color.span(),
                        format!("environment.color: times the intensity it is past {MAX_SAMPLE_VALUE:e}, the brightest value a sample may carry"),
                    ));
                }
                Ok(None)
            }
            (None, Some(file)) => {
                let path = self.base_dir.join(file.get_ref());
                let bytes = std::fs::read(&path).map_err(|err| {
                    self.error(
                        file.span(),
                        format!("environment.image: cannot read {}: {err}", path.display()),
                    )
                })?;
                self.content.borrow_mut().write_field(&bytes);
                let decoded =
                    Environment::decode(&path, &bytes, intensity as f32, rotation_deg as f32)
                        .map_err(|message| {
                            self.error(
                                file.span(),
                                format!("environment.image: {}: {message}", path.display()),
                            )
                        })?;
                Ok(Some(decoded))
            }
        }
    }

    fn material(&self, m: &MaterialDesc, name: &str, max_depth: u32) -> Result<Material> {
        let what = |f: &str| format!("materials.{name}.{f}");
        let d = Material::default();
        let diffuse = self.colour_or(&m.diffuse, &what("diffuse"), d.diffuse)?;
        for (field, v) in [
            ("reflectivity", &m.reflectivity),
            ("transmission", &m.transmission),
        ] {
            if let Some(v) = v {
                let k = self.vec3(v, &what(field))?.max_element();
                if let Some(excess) = bounce_gain_excess(k, max_depth) {
                    return Err(self.error(
                        v.span(),
                        format!(
                            "{}: {} over render.max_depth = {max_depth} bounces {excess}; at this depth keep it at most {}",
                            what(field),
                            figure(k),
                            figure(MAX_SAMPLE_VALUE.powf(1.0 / max_depth as f64))
                        ),
                    ));
                }
            }
        }
        Ok(Material {
            diffuse,
            specular: self.colour_or(&m.specular, &what("specular"), d.specular)?,
            shininess: self.number_or(
                &m.shininess,
                &what("shininess"),
                d.shininess as f64,
                |x| x >= 0.0,
                "a number ≥ 0",
            )? as f32,
            ambient: self.colour_or(&m.ambient, &what("ambient"), diffuse)?,
            reflectivity: self.colour_or(&m.reflectivity, &what("reflectivity"), d.reflectivity)?,
            alpha: self.number_or(
                &m.alpha,
                &what("alpha"),
                1.0,
                |x| (0.0..=1.0).contains(&x),
                "a number in [0, 1]",
            )? as f32,
            ior: self.number_or(&m.ior, &what("ior"), 1.0, |x| x > 0.0, "a number > 0")? as f32,
            transmission: self.colour_or(&m.transmission, &what("transmission"), d.transmission)?,
            absorption: self.colour_or(&m.absorption, &what("absorption"), d.absorption)?,
            fresnel: m.fresnel.unwrap_or(FresnelKind::None),
            transmissive_shadows: m.transmissive_shadows.unwrap_or(false),
            texture: match &m.texture {
                None => None,
                Some(t) => {
                    if let Some(a) = &m.ambient {
                        return Err(self.error(
                            a.span(),
                            format!("{}: a textured material takes its ambient colour from the texture; remove `ambient`", what("ambient")),
                        ));
                    }
                    Some(self.texture(t, &what("texture"), false)?)
                }
            },
            bump: match &m.bump {
                None => None,
                Some(b) => Some(self.bump(b.get_ref(), &what("bump"))?),
            },
            normal_map: match &m.normal_map {
                None => None,
                Some(n) => {
                    if m.bump.is_some() {
                        return Err(self.error(
                            n.span(),
                            format!(
                                "{}: a material takes either bumps or a normal map, not both",
                                what("normal_map")
                            ),
                        ));
                    }
                    Some(self.normal_map(n, &what("normal_map"))?)
                }
            },
            specular_map: match &m.specular_map {
                None => None,
                Some(t) => Some(self.texture(t, &what("specular_map"), false)?),
            },
            emission: self.colour_or(&m.emission, &what("emission"), d.emission)?,
            anisotropy: match &m.anisotropy {
                None => None,
                Some(a) => {
                    if let Some(s) = &m.shininess {
                        return Err(self.error(
                            s.span(),
                            format!("{}: an anisotropic (Ward) material has no Phong exponent; remove `shininess`", what("shininess")),
                        ));
                    }
                    let [x, y] = a.get_ref().0;
                    let ok = |v: f64| v.is_finite() && (1e-3..=1.0).contains(&v);
                    if !(ok(x) && ok(y)) {
                        return Err(self.error(
                            a.span(),
                            format!(
                                "{}: expected two roughnesses in [0.001, 1], got [{x}, {y}]",
                                what("anisotropy")
                            ),
                        ));
                    }
                    Some([x as f32, y as f32])
                }
            },
        })
    }

    fn bump(&self, b: &BumpDesc, what: &str) -> Result<Bump> {
        let frequency = self.number_or(
            &b.frequency,
            &format!("{what}.frequency"),
            1.0,
            |x| x > 0.0 && x <= MAX_TEXTURE_FREQUENCY,
            &format!(
                "a number in (0, {MAX_TEXTURE_FREQUENCY:e}] (past it f32 loses the noise lattice)"
            ),
        )? as f32;
        let amplitude = self.number_or(
            &b.amplitude,
            &format!("{what}.amplitude"),
            0.5,
            |_| true,
            "",
        )? as f32;
        Ok(Bump {
            frequency,
            amplitude,
            octaves: self.octaves(&b.octaves, what)?,
            fade: b.fade.unwrap_or(FadeKind::Cubic),
            seed: b.seed.unwrap_or(0),
        })
    }

    fn octaves(&self, octaves: &Option<Spanned<u32>>, what: &str) -> Result<u32> {
        match octaves {
            None => Ok(4),
            Some(o) => {
                let n = *o.get_ref();
                if (1..=MAX_OCTAVES).contains(&n) {
                    Ok(n)
                } else {
                    Err(self.error(
                        o.span(),
                        format!("{what}.octaves: expected 1 to {MAX_OCTAVES}, got {n}"),
                    ))
                }
            }
        }
    }

    fn normal_map(&self, n: &Spanned<TextureDesc>, what: &str) -> Result<NormalMap> {
        let d = n.get_ref();
        if d.kind != TextureKind::Image {
            return Err(self.error(
                n.span(),
                format!("{what}: a normal map is an image; set type = \"image\" and `file`"),
            ));
        }
        let strength = self.number_or(
            &d.strength,
            &format!("{what}.strength"),
            1.0,
            |x| (0.0..=10.0).contains(&x),
            "a number in [0, 10]",
        )? as f32;
        Ok(NormalMap {
            texture: self.texture(n, what, true)?,
            strength,
        })
    }

    /// An image texture's decoded mip chain, shared by every texture naming the same file
    /// with the same colour space and size limit.
    fn image(
        &self,
        file: &Spanned<String>,
        color_space: ColorSpace,
        max_size: Option<u32>,
        what: &str,
    ) -> Result<usize> {
        let path = self.base_dir.join(file.get_ref());
        let mut images = self.images.borrow_mut();
        if let Some(i) = images.iter().position(|img| {
            img.path == path && img.color_space == color_space && img.max_size == max_size
        }) {
            return Ok(i);
        }
        let image = std::fs::read(&path)
            .map_err(|e| Error::io(&path, e))
            .and_then(|bytes| {
                self.content.borrow_mut().write_field(&bytes);
                Image::decode(&path, &bytes, color_space, max_size)
            });
        let image = image.map_err(|e| match e {
            Error::Io { source, .. } => self.error(
                file.span(),
                format!("{what}.file: cannot read {}: {source}", path.display()),
            ),
            Error::Asset { message, .. } => self.error(
                file.span(),
                format!("{what}.file: {}: {message}", path.display()),
            ),
            other => other,
        })?;
        images.push(image);
        Ok(images.len() - 1)
    }

    fn pair(
        &self,
        v: &Option<Spanned<Vec2Desc>>,
        what: &str,
        default: [f64; 2],
        ok: fn(f64) -> bool,
        expected: &str,
    ) -> Result<[f32; 2]> {
        match v {
            None => Ok(default.map(|x| x as f32)),
            Some(r) => {
                let [u, w] = r.get_ref().0;
                if !(ok(u) && ok(w)) {
                    return Err(self.error(
                        r.span(),
                        format!("{what}: expected two {expected}, got [{u}, {w}]"),
                    ));
                }
                Ok([u as f32, w as f32])
            }
        }
    }

    /// A texture; `data` marks a normal map (linear values, `strength` allowed).
    fn texture(&self, spanned: &Spanned<TextureDesc>, what: &str, data: bool) -> Result<Texture> {
        let t = spanned.get_ref();
        let is_image = t.kind == TextureKind::Image;
        let image_only = [
            ("file", t.file.as_ref().map(Spanned::span)),
            ("max_size", t.max_size.as_ref().map(Spanned::span)),
        ];
        if !is_image {
            if let Some((name, Some(span))) = image_only.iter().find(|(_, s)| s.is_some()) {
                return Err(self.error(
                    span.clone(),
                    format!("{what}.{name}: only image textures (type = \"image\") read files"),
                ));
            }
            if t.filter.is_some() || t.color_space.is_some() {
                return Err(self.error(
                    spanned.span(),
                    format!("{what}: `filter` and `color_space` apply to image textures only"),
                ));
            }
        }
        if let (false, Some(s)) = (data, &t.strength) {
            return Err(self.error(
                s.span(),
                format!("{what}.strength: only normal maps have a strength"),
            ));
        }
        let image = if is_image {
            let file = t.file.as_ref().ok_or_else(|| {
                self.error(
                    spanned.span(),
                    format!("{what}: an image texture needs `file`"),
                )
            })?;
            let color_space = match (t.color_space, data) {
                (Some(ColorSpaceDesc::Linear), _) | (None, true) => ColorSpace::Linear,
                (Some(ColorSpaceDesc::Srgb), true) => {
                    return Err(self.error(
                        spanned.span(),
                        format!("{what}.color_space: a normal map holds vectors, not colours: it is read as linear"),
                    ));
                }
                _ => ColorSpace::Srgb,
            };
            let max_size = match &t.max_size {
                None => None,
                Some(m) if *m.get_ref() >= 1 => Some(*m.get_ref()),
                Some(m) => {
                    return Err(
                        self.error(m.span(), format!("{what}.max_size: expected at least 1"))
                    );
                }
            };
            Some(ImageSampling {
                image: self.image(file, color_space, max_size, what)?,
                filter: t.filter.unwrap_or(TextureFilter::Trilinear),
            })
        } else {
            None
        };
        let frequency = |v: &Option<Spanned<f64>>, name: &str, default: f64| {
            self.number_or(
                v,
                &format!("{what}.{name}"),
                default,
                |x| x > 0.0 && x <= MAX_TEXTURE_FREQUENCY,
                &format!("a number in (0, {MAX_TEXTURE_FREQUENCY:e}] (past it f32 loses the pattern's lattice)"),
            )
        };
        let repeat = self.pair(
            &t.repeat,
            &format!("{what}.repeat"),
            [1.0, 1.0],
            |x| x.is_finite() && x > 0.0,
            "numbers > 0",
        )?;
        let offset = self.pair(
            &t.offset,
            &format!("{what}.offset"),
            [0.0, 0.0],
            f64::is_finite,
            "finite numbers",
        )?;
        let rotation = match &t.rotation {
            None => 0.0,
            Some(r) => self.finite(r, &format!("{what}.rotation"))? as f32,
        };
        let octaves = self.octaves(&t.octaves, what)?;
        Ok(Texture {
            kind: t.kind,
            color: self.colour_or(&t.color, &format!("{what}.color"), Vec3::ONE)?,
            uv_transform: Texture::uv_transform(repeat, rotation, offset),
            frequency: frequency(&t.frequency, "frequency", 1.0)? as f32,
            noise_frequency: frequency(&t.noise_frequency, "noise_frequency", 1.0)? as f32,
            noise_amplitude: self.number_or(
                &t.noise_amplitude,
                &format!("{what}.noise_amplitude"),
                1.0,
                |x| x >= 0.0,
                "a number ≥ 0",
            )? as f32,
            octaves,
            fade: t.fade.unwrap_or(FadeKind::Cubic),
            seed: t.seed.unwrap_or(0),
            image,
        })
    }

    /// Fields valid for each object type; anything else set on the object is an error, so a
    /// typo such as `radius` on a box never passes silently.
    fn reject_foreign_fields(&self, obj: &Spanned<ObjectDesc>, what: &str) -> Result<()> {
        let d = obj.get_ref();
        let present = [
            ("center", d.center.as_ref().map(Spanned::span)),
            ("radius", d.radius.as_ref().map(Spanned::span)),
            ("major_radius", d.major_radius.as_ref().map(Spanned::span)),
            ("minor_radius", d.minor_radius.as_ref().map(Spanned::span)),
            ("point", d.point.as_ref().map(Spanned::span)),
            ("normal", d.normal.as_ref().map(Spanned::span)),
            ("file", d.file.as_ref().map(Spanned::span)),
            ("smooth", d.smooth.as_ref().map(Spanned::span)),
        ];
        let allowed: &[&str] = match d.kind {
            ObjectKind::Sphere => &["center", "radius"],
            ObjectKind::Plane => &["point", "normal"],
            ObjectKind::Box | ObjectKind::Quad => &[],
            ObjectKind::Torus => &["center", "major_radius", "minor_radius"],
            ObjectKind::Mesh => &["file", "smooth"],
        };
        self.only_allowed(&present, allowed, |name| {
            format!(
                "{what}: field `{name}` does not apply to this type (its own fields: {}; all objects: material, translate, rotate, scale)",
                if allowed.is_empty() { "none".into() } else { allowed.join(", ") }
            )
        })
    }

    /// The first field set in `present` that is not in `allowed`, as an error at its span.
    fn only_allowed(
        &self,
        present: &[(&str, Option<Range<usize>>)],
        allowed: &[&str],
        message: impl Fn(&str) -> String,
    ) -> Result<()> {
        match present
            .iter()
            .find(|(name, span)| span.is_some() && !allowed.contains(name))
        {
            Some((name, Some(span))) => Err(self.error(span.clone(), message(name))),
            _ => Ok(()),
        }
    }

    /// translate · rotate(z·y·x) · scale, checked to be invertible.
    fn transform(&self, d: &ObjectDesc, what: &str, span: Range<usize>) -> Result<DAffine3> {
        let t = self.vec3_or(&d.translate, &format!("{what}.translate"), DVec3::ZERO)?;
        let r = self.vec3_or(&d.rotate, &format!("{what}.rotate"), DVec3::ZERO)?;
        let (s, s_span) = match &d.scale {
            None => (DVec3::ONE, span),
            Some(s) => {
                let v = match *s.get_ref() {
                    ScaleDesc::Uniform(x) => DVec3::splat(x),
                    ScaleDesc::PerAxis(a) => DVec3::from_array(a.0),
                };
                (v, s.span())
            }
        };
        if !s.is_finite()
            || s.abs().min_element() < 1.0 / MAX_MAGNITUDE
            || s.abs().max_element() > MAX_MAGNITUDE
        {
            return Err(self.error(
                s_span,
                format!("{what}.scale: expected factors of magnitude {} ..= {} (a zero factor makes the transform singular, a huge one overflows f32), got [{}]", figure(1.0 / MAX_MAGNITUDE), figure(MAX_MAGNITUDE), s.to_array().map(figure).join(", ")),
            ));
        }
        let rotation = DQuat::from_euler(
            EulerRot::ZYX,
            r.z.to_radians(),
            r.y.to_radians(),
            r.x.to_radians(),
        );
        Ok(DAffine3::from_scale_rotation_translation(s, rotation, t))
    }

    /// The shape's placement inside its object frame (centre and radius, plane point/normal).
    fn shape_local(
        &self,
        d: &ObjectDesc,
        kind: ObjectKind,
        what: &str,
        span: Range<usize>,
    ) -> Result<(ShapeKind, DAffine3)> {
        Ok(match kind {
            ObjectKind::Sphere => {
                let c = self.vec3_or(&d.center, &format!("{what}.center"), DVec3::ZERO)?;
                let r = self.number_or(
                    &d.radius,
                    &format!("{what}.radius"),
                    1.0,
                    |x| x > 0.0,
                    "a radius > 0",
                )?;
                (
                    ShapeKind::Sphere,
                    DAffine3::from_scale_rotation_translation(DVec3::splat(r), DQuat::IDENTITY, c),
                )
            }
            ObjectKind::Plane => {
                let p = self.vec3_or(&d.point, &format!("{what}.point"), DVec3::ZERO)?;
                let n = match &d.normal {
                    Some(n) => self.direction(n, &format!("{what}.normal"))?.normalize(),
                    None => DVec3::Y,
                };
                // Any orthonormal frame whose y axis is the normal.
                let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Z };
                let tangent = helper.cross(n).normalize();
                let bitangent = n.cross(tangent);
                let m = DMat3::from_cols(bitangent, n, tangent);
                (ShapeKind::Plane, DAffine3::from_mat3_translation(m, p))
            }
            ObjectKind::Box => (ShapeKind::Box, DAffine3::IDENTITY),
            ObjectKind::Quad => (ShapeKind::Quad, DAffine3::IDENTITY),
            ObjectKind::Torus => {
                let c = self.vec3_or(&d.center, &format!("{what}.center"), DVec3::ZERO)?;
                let major = self.number_or(
                    &d.major_radius,
                    &format!("{what}.major_radius"),
                    1.0,
                    |x| x > 0.0,
                    "a radius > 0",
                )?;
                // Thinner tubes than 1/1000 of the ring lose the f32 quartic's precision.
                let minor = self.number_or(
                    &d.minor_radius,
                    &format!("{what}.minor_radius"),
                    0.25 * major,
                    |x| x >= major * MIN_TORUS_RATIO && x <= major,
                    &format!(
                        "a tube radius in [{MIN_TORUS_RATIO} × major_radius, major_radius] = [{}, {major}]",
                        major * MIN_TORUS_RATIO
                    ),
                )?;
                (
                    ShapeKind::Torus {
                        minor_radius: (minor / major) as f32,
                    },
                    DAffine3::from_scale_rotation_translation(
                        DVec3::splat(major),
                        DQuat::IDENTITY,
                        c,
                    ),
                )
            }
            ObjectKind::Mesh => {
                return Err(self.error(span, format!("{what}: a mesh is not an analytic shape")));
            }
        })
    }

    /// A light, its position in render space (relative to `origin`).
    fn light(&self, l: &Spanned<LightDesc>, i: usize, origin: DVec3) -> Result<Light> {
        let d = l.get_ref();
        let what = |f: &str| format!("lights[{i}].{f}");
        let colour = self.colour_or(&d.color, &what("color"), Vec3::ONE)?;
        let intensity = self.number_or(
            &d.intensity,
            &what("intensity"),
            1.0,
            |x| x >= 0.0,
            "a number ≥ 0",
        )?;
        let brightest = colour.max_element() as f64 * intensity;
        if brightest > MAX_SAMPLE_VALUE {
            let span = d.intensity.as_ref().map_or(l.span(), Spanned::span);
            return Err(self.error(
                span,
                format!(
                    "{}: colour × intensity = {}, past {MAX_SAMPLE_VALUE:e}, the brightest value a sample may carry in f32",
                    what("intensity"),
                    figure(brightest)
                ),
            ));
        }
        let radiance = colour * intensity as f32;
        // Fields each kind accepts besides color and intensity.
        let allowed: &[&str] = match d.kind {
            LightKind::Ambient => &[],
            LightKind::Point => &["position", "attenuation"],
            LightKind::Sphere => &["position", "attenuation", "radius", "rays", "sampling"],
            LightKind::Spot => &[
                "position",
                "attenuation",
                "radius",
                "rays",
                "sampling",
                "direction",
                "exponent",
                "cone_deg",
                "soft_edge_deg",
            ],
        };
        let present = [
            ("position", d.position.as_ref().map(Spanned::span)),
            ("attenuation", d.attenuation.as_ref().map(Spanned::span)),
            ("radius", d.radius.as_ref().map(Spanned::span)),
            ("rays", d.rays.as_ref().map(Spanned::span)),
            ("sampling", d.sampling.as_ref().map(Spanned::span)),
            ("direction", d.direction.as_ref().map(Spanned::span)),
            ("exponent", d.exponent.as_ref().map(Spanned::span)),
            ("cone_deg", d.cone_deg.as_ref().map(Spanned::span)),
            ("soft_edge_deg", d.soft_edge_deg.as_ref().map(Spanned::span)),
        ];
        self.only_allowed(&present, allowed, |name| {
            format!(
                "lights[{i}]: field `{name}` does not apply to this light type (its fields: color, intensity{}{})",
                if allowed.is_empty() { "" } else { ", " },
                allowed.join(", ")
            )
        })?;
        if d.kind == LightKind::Ambient {
            return Ok(Light::Ambient { radiance });
        }
        let position = match &d.position {
            Some(p) => (self.vec3(p, &what("position"))? - origin).as_vec3(),
            None => {
                return Err(self.error(l.span(), format!("lights[{i}]: missing field `position`")));
            }
        };
        let attenuation = match &d.attenuation {
            None => Vec3::X,
            Some(a) => {
                let v = self.vec3(a, &what("attenuation"))?;
                if v.min_element() < 0.0 || v.max_element() <= 0.0 {
                    return Err(self.error(
                        a.span(),
                        format!(
                            "{}: expected [constant, linear, quadratic] ≥ 0, not all 0",
                            what("attenuation")
                        ),
                    ));
                }
                let at_unit_distance = brightest / v.element_sum();
                if at_unit_distance > MAX_SAMPLE_VALUE {
                    return Err(self.error(
                        a.span(),
                        format!(
                            "{}: [{}] divides the light's colour × intensity ({}) by {} at distance 1, giving {}, past {MAX_SAMPLE_VALUE:e}, the brightest value a sample may carry in f32",
                            what("attenuation"),
                            v.to_array().map(figure).join(", "),
                            figure(brightest),
                            figure(v.element_sum()),
                            figure(at_unit_distance)
                        ),
                    ));
                }
                v.as_vec3()
            }
        };
        if d.kind == LightKind::Point {
            return Ok(Light::Point {
                position,
                radiance,
                attenuation,
            });
        }
        let radius = self.number_or(
            &d.radius,
            &what("radius"),
            if d.kind == LightKind::Sphere {
                1.0
            } else {
                0.0
            },
            |x| x >= 0.0,
            "a radius ≥ 0",
        )? as f32;
        let rays = match &d.rays {
            None => DEFAULT_SHADOW_RAYS,
            Some(r) if !(1..=MAX_SHADOW_RAYS).contains(r.get_ref()) => {
                return Err(self.error(
                    r.span(),
                    format!("{}: expected 1..={MAX_SHADOW_RAYS}", what("rays")),
                ));
            }
            Some(r) => *r.get_ref(),
        };
        let spot = if d.kind == LightKind::Spot {
            let direction = match &d.direction {
                Some(v) => self.direction(v, &what("direction"))?.normalize().as_vec3(),
                None => {
                    return Err(self.error(
                        l.span(),
                        format!("lights[{i}]: a spot light needs `direction`"),
                    ));
                }
            };
            let cone_deg = match &d.cone_deg {
                None => None,
                Some(c) => Some(self.number_or(
                    &Some(c.clone()),
                    &what("cone_deg"),
                    0.0,
                    |x| x > 0.0 && x < 90.0,
                    "degrees in (0, 90)",
                )? as f32),
            };
            let soft_edge_deg = self.number_or(
                &d.soft_edge_deg,
                &what("soft_edge_deg"),
                0.0,
                |x| x >= 0.0,
                "degrees ≥ 0",
            )? as f32;
            if let (Some(c), Some(e)) = (cone_deg, &d.soft_edge_deg)
                && soft_edge_deg > c
            {
                return Err(self.error(
                    e.span(),
                    format!("{}: must not exceed cone_deg ({c})", what("soft_edge_deg")),
                ));
            }
            Some(Spot {
                direction,
                exponent: self.number_or(
                    &d.exponent,
                    &what("exponent"),
                    1.0,
                    |x| x >= 0.0,
                    "a number ≥ 0",
                )? as f32,
                cone_deg,
                soft_edge_deg,
            })
        } else {
            None
        };
        Ok(Light::Sphere {
            position,
            radiance,
            attenuation,
            radius,
            rays,
            solid_angle: d
                .sampling
                .as_ref()
                .is_some_and(|s| *s.get_ref() == LightSampling::SolidAngle),
            spot,
        })
    }
}

// Shape sizes f32 cannot place (kept apart from the checks above to merge cleanly).
impl Ctx<'_> {
    /// The error for a shape whose size (`size_out_of_range`) is refused, at the field that
    /// sets it: the radius (sphere) or ring radius (torus) when given, else the scale.
    fn shape_size_error(&self, d: &ObjectDesc, what: &str, span: Range<usize>, size: f64) -> Error {
        use crate::scene::{MAX_SHAPE_SIZE, MIN_SHAPE_SIZE};
        let (field, at) = [("radius", &d.radius), ("major_radius", &d.major_radius)]
            .into_iter()
            .find_map(|(name, v)| v.as_ref().map(|v| (name, v.span())))
            .or_else(|| d.scale.as_ref().map(|s| ("scale", s.span())))
            .unwrap_or(("scale", span));
        self.error(
            at,
            format!(
                "{what}.{field}: the shape's size in the world (radius × scale, per axis) is {size:e}; its f32 geometry holds sizes in [{MIN_SHAPE_SIZE:e}, {MAX_SHAPE_SIZE:e}]"
            ),
        )
    }
}
