//! The validated scene: what the renderer needs, with every default applied and every value
//! checked. Nothing here knows about the GPU; `gpu::flatten` turns it into buffers.

pub mod format;
mod load;
mod mesh;

pub use load::{MAX_IMAGE_SIDE, load, parse_str};

use glam::{DAffine3, DVec3, Vec3};

/// A pinhole camera looking from `position` towards `look_at`.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees, in (0, 180).
    pub fov_y_deg: f64,
    pub width: u32,
    pub height: u32,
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

/// Settings that control the sampling of the image rather than its content.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderSettings {
    /// Samples per pixel, at least 1.
    pub spp: u32,
    pub seed: u32,
    /// Linear RGB radiance seen by rays that hit nothing.
    pub background: Vec3,
}

/// A Phong material. `reflectivity`, `alpha` and `ior` are carried to the GPU for the
/// secondary-ray stages.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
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
        }
    }
}

/// The analytic shapes, each defined in its own object space.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ShapeKind {
    /// The unit sphere at the origin.
    Sphere,
    /// The cube [-1, 1]³.
    Box,
    /// The plane y = 0, normal +y, unbounded (kept outside the BVH).
    Plane,
}

/// An analytic shape placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    pub kind: ShapeKind,
    /// Invertible; `load` rejects singular transforms.
    pub world_from_object: DAffine3,
    pub material: u32,
}

/// A triangle mesh already transformed to world space.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex shading normals, when the file has them and smoothing is on.
    pub normals: Option<Vec<Vec3>>,
    pub triangles: Vec<[u32; 3]>,
    /// Material index per triangle.
    pub materials: Vec<u32>,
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
    /// Light reaching every point from everywhere, scaled by the material's ambient colour.
    Ambient { radiance: Vec3 },
}

/// A complete, validated scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub camera: Camera,
    pub render: RenderSettings,
    pub materials: Vec<Material>,
    pub shapes: Vec<Shape>,
    pub meshes: Vec<Mesh>,
    pub lights: Vec<Light>,
    /// Degenerate (zero-area or non-finite) triangles dropped while loading meshes.
    pub dropped_triangles: usize,
}

impl Scene {
    /// Number of triangles over all meshes.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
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
