//! The validated scene: what the renderer needs, with every default applied and every value
//! checked. Nothing here knows about the GPU; `gpu::flatten` turns it into buffers.

pub mod environment;
pub mod format;
mod gltf;
pub mod image;
mod load;
mod mesh;
pub mod ply;

pub use environment::Environment;
pub use format::{
    BvhKind, FadeKind, FilterKind, FresnelKind, IntegratorKind, LightSelection, PathSampling,
    SamplerKind, TextureFilter, TextureKind,
};
pub use image::{ColorSpace, Image};
pub use load::{
    DEFAULT_BVH, MAX_BOUNCES, MAX_IMAGE_SIDE, MAX_MAGNITUDE, MAX_PATH_BOUNCES, MAX_SAMPLE_VALUE,
    MAX_SHADOW_RAYS, MAX_TEXTURE_FREQUENCY, check_bounces, check_grid_spp, check_image_side, load,
    parse_str,
};

use glam::{DAffine3, DVec3, Vec3};

/// A pinhole camera looking from `position` towards `look_at`.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_deg: f64,
    /// Thin-lens radius; 0 is a pinhole.
    pub aperture: f64,
    /// Distance along the view direction that is in focus.
    pub focus_distance: f64,
    /// Material index of the medium the camera is in, if not air.
    pub medium: Option<u32>,
}

impl Camera {
    /// Orthonormal (right, up, forward) basis; `load` guarantees it is well defined.
    pub fn basis(&self) -> (DVec3, DVec3, DVec3) {
        let forward = (self.look_at - self.position).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        (right, up, forward)
    }
}

/// The image a render makes and how it samples it: what the loader reads from `[render]`
/// (and the camera's image size), what the command line may change, and what a render is
/// made with: the one settings struct from the file to the GPU's constants.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Image size in pixels (`camera.width`, `camera.height`).
    pub width: u32,
    pub height: u32,
    /// Samples per pixel, at least 1.
    pub spp: u32,
    pub seed: u32,
    /// Linear RGB radiance seen by rays that hit nothing.
    pub background: Vec3,
    pub sampler: SamplerKind,
    pub filter: FilterKind,
    /// Adaptive sampler: stop once the neighbourhood's estimated standard error (root mean
    /// square over channels) is at most this.
    pub adaptive_threshold: f32,
    /// Adaptive sampler: samples before the first error estimate (≥ 2).
    pub adaptive_min_spp: u32,
    /// Bounces of reflection/refraction; 0 is direct lighting only.
    pub max_depth: u32,
    /// Branches lighter than this (largest channel) are left out.
    pub min_weight: f32,
    /// Every light shadow-tested at each shaded point, or one chosen by contribution.
    pub light_selection: LightSelection,
    /// The tree the shader walks.
    pub bvh: BvhKind,
    /// Whitted rays or path tracing.
    pub integrator: IntegratorKind,
    /// Path tracing: shadow rays, material directions or both (MIS) for emitters and the
    /// environment image.
    pub path_sampling: PathSampling,
    /// Pending secondary rays the shader keeps at once, fewer than its stack holds (None:
    /// all it holds). Only to test what a full stack does; not in the scene file.
    pub ray_stack_limit: Option<u32>,
}

/// A Phong material with Whitted-style secondary rays: a node's colour is
/// `alpha · local + reflectivity · reflected + (1 − alpha) · transmission · transmitted`, the
/// transmitted ray refracted by Snell's law when `ior` differs from the medium's.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// With a texture: the pattern's first colour.
    pub diffuse: Vec3,
    pub specular: Vec3,
    /// Phong exponent, ≥ 0.
    pub shininess: f32,
    /// Ambient reflection coefficient (defaults to the diffuse colour).
    pub ambient: Vec3,
    pub reflectivity: Vec3,
    /// Opacity in [0, 1]: 1 is opaque; 1 − alpha weights the transparency ray.
    pub alpha: f32,
    /// Refractive index, > 0.
    pub ior: f32,
    pub transmission: Vec3,
    /// Beer–Lambert σa per unit length.
    pub absorption: Vec3,
    pub fresnel: FresnelKind,
    pub transmissive_shadows: bool,
    /// A procedural pattern for the diffuse and ambient colour.
    pub texture: Option<Texture>,
    /// Procedural bumps: shading only, geometry and silhouette stay.
    pub bump: Option<Bump>,
    /// A tangent-space normal map (an image texture): shading only, like bumps.
    pub normal_map: Option<NormalMap>,
    /// A pattern or image for the specular colour.
    pub specular_map: Option<Texture>,
    /// Ward anisotropic specular roughness (αx along the surface tangent, αy across),
    /// replacing the Phong lobe; None keeps Phong.
    pub anisotropy: Option<[f32; 2]>,
    /// Radiance emitted from both sides (so a mesh's winding does not matter).
    pub emission: Vec3,
}

/// Bumps (amplitude > 0) or dents (< 0): the shading normal n becomes
/// normalize(n − amplitude · (∇f − (∇f·n) n)) for f the fBm noise of frequency · P, with P
/// the world-space point.
#[derive(Debug, Clone, PartialEq)]
pub struct Bump {
    pub frequency: f32,
    pub amplitude: f32,
    pub octaves: u32,
    pub fade: FadeKind,
    pub seed: u32,
}

/// A texture. Procedural ones give a blend factor f from (u, v) or from the 3D point, and
/// the colour base + f · (color − base); image ones give the texel colour itself. 3D
/// textures use the object's own space for analytic shapes (the pattern moves with the
/// object) and world space for meshes.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub kind: TextureKind,
    pub color: Vec3,
    /// The (u, v) a 2D texture reads: `uv_transform · (u, v, 1)`, rows for u and v
    /// (repeat, then rotation, then offset).
    pub uv_transform: [[f32; 3]; 2],
    pub frequency: f32,
    pub noise_frequency: f32,
    pub noise_amplitude: f32,
    pub octaves: u32,
    pub fade: FadeKind,
    pub seed: u32,
    /// Image textures: which of [`Scene::images`], and how it is read.
    pub image: Option<ImageSampling>,
}

/// An image texture's image and filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImageSampling {
    pub image: usize,
    pub filter: TextureFilter,
}

/// A tangent-space normal map: the texel (r, g, b) ↦ 2·(r, g, b) − 1 is the normal in the
/// frame (dp/du, dp/dv, n), its tilt scaled by `strength`.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    pub texture: Texture,
    pub strength: f32,
}

impl Texture {
    /// The uv transform of a 2D texture: scale by `repeat`, turn by `rotation_deg`, shift by
    /// `offset` (the order of glTF's KHR_texture_transform).
    pub fn uv_transform(repeat: [f32; 2], rotation_deg: f32, offset: [f32; 2]) -> [[f32; 3]; 2] {
        let (s, c) = rotation_deg.to_radians().sin_cos();
        [
            [c * repeat[0], -s * repeat[1], offset[0]],
            [s * repeat[0], c * repeat[1], offset[1]],
        ]
    }

    /// The transformed (u, v).
    pub fn apply_uv(&self, uv: glam::Vec2) -> glam::Vec2 {
        let [a, b] = self.uv_transform;
        glam::Vec2::new(
            a[0] * uv.x + a[1] * uv.y + a[2],
            b[0] * uv.x + b[1] * uv.y + b[2],
        )
    }
}

impl Material {
    /// Whether rays pass into the material (its medium matters).
    pub fn transmits(&self) -> bool {
        self.alpha < 1.0
    }
}

impl Default for Material {
    fn default() -> Self {
        let diffuse = Vec3::splat(0.8);
        Material {
            diffuse,
            specular: Vec3::ZERO,
            shininess: 32.0,
            ambient: diffuse,
            reflectivity: Vec3::ZERO,
            alpha: 1.0,
            ior: 1.0,
            transmission: Vec3::ONE,
            absorption: Vec3::ZERO,
            fresnel: FresnelKind::None,
            transmissive_shadows: false,
            texture: None,
            bump: None,
            normal_map: None,
            specular_map: None,
            anisotropy: None,
            emission: Vec3::ZERO,
        }
    }
}

/// The analytic shapes, each defined in its own object space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapeKind {
    /// The unit sphere at the origin.
    Sphere,
    /// The cube [-1, 1]³.
    Box,
    /// The square [-1, 1]² of the plane y = 0 (x and z), normal +y.
    Quad,
    /// The plane y = 0, normal +y, unbounded (kept outside the BVH).
    Plane,
    /// The torus about the y axis with major radius 1 and this minor radius, in (0, 1]:
    /// the object transform carries the major radius, so one parameter is left.
    Torus { minor_radius: f32 },
}

/// An analytic shape placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    pub kind: ShapeKind,
    /// Object space to render space (the scene file's world less `render_origin`);
    /// invertible: `load` rejects singular transforms.
    pub render_from_object: DAffine3,
    /// What f64 rounded off `render_from_object`'s translation when the shape was moved into
    /// render space (world − `render_origin`): the exact translation is the sum of the two.
    /// It matters only for shapes far larger than their distance from the camera: the
    /// centre of a ground sphere of radius 1e18 under a camera at height 3 lies at
    /// y = −1e18 − 3 in render space, which f64 rounds to −1e18; `gpu::flatten` anchors
    /// the shape's frame with the 3 put back.
    pub translation_error: DVec3,
    pub material: u32,
}

/// Largest length of a shape's axes in the world (radius × scale, per axis) the loader
/// accepts. Analytic shapes are intersected in frames anchored next to the camera
/// (`gpu::flatten::shape_frame`), which keep f32 precision at any size f32 can hold; the
/// bound is the BVH's: its f32 boxes' surface areas, which the SAH build and the wide
/// tree's collapse weigh, would overflow beyond a few times 10¹⁸.
pub const MAX_SHAPE_SIZE: f64 = 1e18;
/// Smallest axis length accepted, as for `scale`: the frame's scale 2^e and its inverse
/// stay in f32's normal range with room for the detail below it.
pub const MIN_SHAPE_SIZE: f64 = 1e-30;

impl Shape {
    /// The length of an axis of the shape's object space in the world that lies outside
    /// [`MIN_SHAPE_SIZE`], [`MAX_SHAPE_SIZE`] (the longest when too long), if one does.
    pub fn size_out_of_range(&self) -> Option<f64> {
        let m = self.render_from_object.matrix3;
        let lengths = [m.x_axis.length(), m.y_axis.length(), m.z_axis.length()];
        let longest = lengths.iter().copied().fold(0.0, f64::max);
        let shortest = lengths.iter().copied().fold(f64::INFINITY, f64::min);
        if longest > MAX_SHAPE_SIZE {
            Some(longest)
        } else if shortest < MIN_SHAPE_SIZE {
            Some(shortest)
        } else {
            None
        }
    }

    /// The shape placed by `world_from_object` in the scene file's world space, moved into
    /// render space (relative to `render_origin`) with the rounding of that move kept.
    pub fn in_render_space(
        kind: ShapeKind,
        world_from_object: DAffine3,
        render_origin: DVec3,
        material: u32,
    ) -> Shape {
        let t = world_from_object.translation;
        let shifted = t - render_origin;
        // Knuth's TwoSum: the exact rounding error of t + (−render_origin).
        let back = shifted - t;
        let error = (t - (shifted - back)) + (-render_origin - back);
        Shape {
            kind,
            render_from_object: DAffine3 {
                matrix3: world_from_object.matrix3,
                translation: shifted,
            },
            translation_error: error,
            material,
        }
    }
}

/// A triangle mesh already transformed to world space.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals, when the file has them and smoothing is on.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates, when the file has them: (u, 1 − v) of the OBJ's
    /// `vt`, so v grows downwards through an image as on every other shape.
    pub uvs: Option<Vec<glam::Vec2>>,
    pub triangles: Vec<[u32; 3]>,
    /// Material index per triangle.
    pub materials: Vec<u32>,
}

/// One placement of an instanced mesh: the GPU traces its one BVH (a BLAS) through this
/// transform, so a mesh placed 100 times costs its triangles once.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshInstance {
    /// Index into [`Scene::instanced_meshes`].
    pub mesh: u32,
    /// Object space to render space; invertible.
    pub render_from_object: DAffine3,
}

/// A light source.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// An infinitely small light: hard shadows.
    Point {
        position: Vec3,
        /// Colour times intensity.
        radiance: Vec3,
        /// Constant, linear, quadratic attenuation with distance.
        attenuation: Vec3,
    },
    /// A light with volume (radius > 0: soft shadows from `rays` shadow rays), optionally a
    /// spotlight.
    Sphere {
        position: Vec3,
        radiance: Vec3,
        attenuation: Vec3,
        radius: f32,
        rays: u32,
        /// Shadow rays go to directions of the cone the sphere subtends, not to the disk.
        solid_angle: bool,
        spot: Option<Spot>,
    },
    /// Light reaching every point from everywhere, scaled by the material's ambient colour.
    Ambient { radiance: Vec3 },
}

/// A spotlight's shape: either a power falloff max(L·S, 0)^exponent or a hard cone.
#[derive(Debug, Clone, PartialEq)]
pub struct Spot {
    /// Unit axis S.
    pub direction: Vec3,
    pub exponent: f32,
    /// Half-angle of a hard cone in degrees, with a soft edge of `soft_edge_deg` inside it.
    pub cone_deg: Option<f32>,
    pub soft_edge_deg: f32,
}

/// A complete, validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub camera: Camera,
    pub render: RenderSettings,
    pub materials: Vec<Material>,
    pub shapes: Vec<Shape>,
    /// Meshes placed once, already in render space.
    pub meshes: Vec<Mesh>,
    /// Meshes placed more than once, each in its own object space, loaded once.
    pub instanced_meshes: Vec<Mesh>,
    /// The placements of `instanced_meshes`.
    pub mesh_instances: Vec<MeshInstance>,
    pub lights: Vec<Light>,
    /// Decoded image textures (each file once per colour space and size limit).
    pub images: Vec<Image>,
    /// Degenerate (zero-area or non-finite) triangles dropped while loading meshes.
    pub dropped_triangles: usize,
    /// Frames and camera keyframes, when the scene is animated.
    pub animation: Option<Animation>,
    /// An environment image (`[environment] image`); a constant environment is
    /// `render.background`.
    pub environment: Option<Environment>,
    /// Where the render-space origin lies in the scene file's world space: the camera.
    /// Every position in a `Scene` (shapes, meshes, lights, camera, keyframes) is relative
    /// to it, so f32 keeps its precision where the camera looks however far from the
    /// world origin the scene is. Rays given in world space subtract it (in f64).
    pub render_origin: DVec3,
    /// What loaded but is likely not what was meant (no lights, a missing MTL file), for
    /// the caller to show.
    pub warnings: Vec<String>,
    /// A [`StableHasher`](crate::hash::StableHasher) of the bytes the loader read: the scene
    /// text, then each OBJ, MTL and image file in the order read. Computed once, as the
    /// files are read, so keying a render costs nothing however large its meshes and
    /// images; [`RenderOptions::identity`](crate::render::RenderOptions::identity) adds the
    /// camera and render settings as they stand, which callers change after loading. It is
    /// of bytes, not meaning: a comment or a space changes it. Code that edits anything else
    /// in a loaded scene mixes a description of the edit in ([`Scene::note_edit`]).
    pub content_hash: u64,
}

/// A camera path: keyframes (frame, position, look_at) in increasing frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct Animation {
    pub frames: u32,
    pub keys: Vec<(u32, DVec3, DVec3)>,
}

impl Scene {
    /// The camera at `frame` (in render space): keyframes interpolated linearly, held
    /// before the first and after the last; the scene's own camera when it has no path.
    pub fn camera_at(&self, frame: u32) -> Camera {
        let mut camera = self.camera.clone();
        let Some(a) = self.animation.as_ref().filter(|a| !a.keys.is_empty()) else {
            return camera;
        };
        let keys = &a.keys;
        let (position, look_at) = match keys.iter().position(|k| k.0 >= frame) {
            Some(0) => (keys[0].1, keys[0].2),
            None => (keys[keys.len() - 1].1, keys[keys.len() - 1].2),
            Some(i) => {
                let (f0, p0, l0) = keys[i - 1];
                let (f1, p1, l1) = keys[i];
                let t = (frame - f0) as f64 / (f1 - f0) as f64;
                (p0.lerp(p1, t), l0.lerp(l1, t))
            }
        };
        camera.position = position;
        camera.look_at = look_at;
        camera
    }
}

impl Scene {
    /// Records an edit made in code to a loaded scene's objects, materials or lights (the
    /// camera and render settings need none), so the edited scene does not share the
    /// file's key.
    pub fn note_edit(&mut self, what: &str) {
        let mut hash = crate::hash::StableHasher::new();
        hash.write(&self.content_hash.to_le_bytes());
        hash.write_field(what.as_bytes());
        self.content_hash = hash.finish();
    }

    /// Why `max_depth` bounces would carry a sample past [`MAX_SAMPLE_VALUE`] through some
    /// material's reflectivity or transmission (the loader checks the scene's own depth; this
    /// is for a depth given on the command line).
    pub fn chain_gain_error(&self, max_depth: u32) -> Option<String> {
        let k = self
            .materials
            .iter()
            .map(|m| {
                m.reflectivity
                    .max_element()
                    .max(m.transmission.max_element()) as f64
            })
            .fold(0.0, f64::max);
        load::bounce_gain_excess(k, max_depth).map(|excess| {
            format!(
                "max depth {max_depth}: a reflectivity or transmission of {} over {max_depth} bounces {excess}",
                load::figure(k)
            )
        })
    }

    /// Number of triangles in the image: every mesh, every instance counted.
    pub fn triangle_count(&self) -> usize {
        let instanced: usize = self
            .mesh_instances
            .iter()
            .map(|i| self.instanced_meshes[i.mesh as usize].triangles.len())
            .sum();
        self.meshes.iter().map(|m| m.triangles.len()).sum::<usize>() + instanced
    }

    /// Every mesh, placed once or instanced.
    pub fn all_meshes(&self) -> impl Iterator<Item = &Mesh> {
        self.meshes.iter().chain(&self.instanced_meshes)
    }

    /// Total ambient radiance (sum of the ambient lights).
    pub fn ambient(&self) -> Vec3 {
        self.lights
            .iter()
            .map(|l| match l {
                Light::Ambient { radiance } => *radiance,
                _ => Vec3::ZERO,
            })
            .sum()
    }
}
