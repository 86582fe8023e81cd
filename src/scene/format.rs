//! The serde mirror of the TOML scene format (documented in docs/scene-format.md).
//!
//! Every field is optional here; defaults and range checks live in `load.rs`, which turns
//! this raw form into a validated [`crate::scene::Scene`]. Values that get range-checked are
//! `Spanned` so the error can point at the exact line and column.

use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

/// Exactly `N` numbers. serde reads a fixed-size array by taking its first `N` elements
/// and ignoring the rest, so `[0.8, 0.1, 0.1, 0.5]` would pass as a colour; this refuses
/// any other length, and the loader reports the array's line and column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Numbers<const N: usize>(pub [f64; N]);

impl<'de, const N: usize> Deserialize<'de> for Numbers<N> {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let values = Vec::<f64>::deserialize(deserializer)?;
        let names = match N {
            2 => " ([u, v] or [x, y])",
            3 => " ([x, y, z] or [r, g, b])",
            _ => "",
        };
        <[f64; N]>::try_from(values.as_slice())
            .map(Numbers)
            .map_err(|_| {
                serde::de::Error::custom(format!(
                    "expected an array of {N} numbers{names}, got {}",
                    values.len()
                ))
            })
    }
}

/// Three numbers: a point, a direction or an RGB colour.
pub type Vec3Desc = Numbers<3>;
/// Two numbers: a pair of roughnesses, a repeat count or an offset.
pub type Vec2Desc = Numbers<2>;

/// The whole scene file.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    #[serde(default)]
    pub camera: CameraDesc,
    #[serde(default)]
    pub render: RenderDesc,
    #[serde(default)]
    pub materials: BTreeMap<String, Spanned<MaterialDesc>>,
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectDesc>>,
    #[serde(default)]
    pub lights: Vec<Spanned<LightDesc>>,
    pub animation: Option<AnimationDesc>,
    pub environment: Option<Spanned<EnvironmentDesc>>,
}

/// `[environment]`: the radiance arriving from every direction no surface blocks: a
/// constant colour or an equirectangular HDR image, scaled and turned about +y.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentDesc {
    pub color: Option<Spanned<Vec3Desc>>,
    /// An equirectangular (latitude-longitude) `.exr` or `.hdr` image, relative to the scene.
    pub image: Option<Spanned<String>>,
    pub intensity: Option<Spanned<f64>>,
    /// Degrees about +y, counter-clockwise seen from above.
    pub rotation_deg: Option<Spanned<f64>>,
}

/// `[animation]`: frames and a camera path through keyframes.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnimationDesc {
    pub frames: Spanned<u32>,
    /// `[[animation.camera]]` keyframes, in frame order.
    #[serde(default)]
    pub camera: Vec<Spanned<CameraKeyDesc>>,
}

/// One camera keyframe; between keyframes position and look_at move linearly.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraKeyDesc {
    pub frame: Spanned<u32>,
    pub position: Spanned<Vec3Desc>,
    pub look_at: Spanned<Vec3Desc>,
}

/// `[camera]`: a pinhole camera and the image size.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub position: Option<Spanned<Vec3Desc>>,
    pub look_at: Option<Spanned<Vec3Desc>>,
    pub up: Option<Spanned<Vec3Desc>>,
    /// Vertical field of view in degrees.
    pub fov_deg: Option<Spanned<f64>>,
    pub width: Option<Spanned<u32>>,
    pub height: Option<Spanned<u32>>,
    /// Thin-lens aperture radius in scene units; 0 (default) is a pinhole.
    pub aperture: Option<Spanned<f64>>,
    /// Distance of the plane in focus (default: camera to look_at).
    pub focus_distance: Option<Spanned<f64>>,
    /// Name of the material whose medium the camera sits in (e.g. under water).
    pub medium: Option<Spanned<String>>,
    /// A glTF file whose first perspective camera gives position, direction, up and
    /// field of view.
    pub gltf: Option<Spanned<String>>,
}

/// `[render]`: how many samples, which seed, what a miss sees.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RenderDesc {
    pub spp: Option<Spanned<u32>>,
    pub seed: Option<u32>,
    pub background: Option<Spanned<Vec3Desc>>,
    pub sampler: Option<Spanned<SamplerKind>>,
    pub filter: Option<FilterKind>,
    /// Adaptive sampler: stop a pixel once its neighbourhood's estimated standard error
    /// (root mean square over channels) is at most this (linear radiance units).
    pub adaptive_threshold: Option<Spanned<f64>>,
    /// Adaptive sampler: samples every pixel gets before its error is estimated.
    pub adaptive_min_spp: Option<Spanned<u32>>,
    /// Maximum reflection/refraction bounces; 0 traces no secondary rays.
    pub max_depth: Option<Spanned<u32>>,
    /// Secondary rays whose weight (largest channel) falls below this are left out.
    pub min_weight: Option<Spanned<f64>>,
    /// Shadow-test every light at each shaded point, or one chosen by its contribution.
    pub light_selection: Option<LightSelection>,
    /// The acceleration structure the shader walks.
    pub bvh: Option<BvhKind>,
    /// How light is carried: the lecture's Whitted rays (default) or path tracing.
    pub integrator: Option<IntegratorKind>,
    /// Path integrator: how light from emitters and the environment is found.
    pub path_sampling: Option<Spanned<PathSampling>>,
}

/// How the path integrator finds light it could reach both ways: by a shadow ray to a
/// sampled point of an emitter or the environment (next-event estimation) or by the
/// material's sampled direction happening to meet it. Delta lights (points, spots, the
/// lecture's sphere lights) are always found by shadow rays and mirrors by their direction.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PathSampling {
    /// Both, weighted by Veach's power heuristic (the default).
    Mis,
    /// Shadow rays only (a check: the same image, noisier on glossy surfaces).
    Light,
    /// Material directions only (a check: the same image, noisier under small emitters).
    Bsdf,
}

/// How the renderer carries light from the lights to the camera.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum IntegratorKind {
    /// The lecture's model: direct Phong light plus mirror and transparency rays.
    Whitted,
    /// Unidirectional path tracing: light bounces between every surface, the background
    /// lights the scene, and the materials' lobes conserve energy.
    Path,
}

/// The tree the shader traverses: both are built from the same binned-SAH binary tree.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum BvhKind {
    /// Two children per node, 32-byte nodes with full-precision boxes.
    Binary,
    /// Eight children per node, their boxes quantised to 8 bits per plane: 80-byte nodes
    /// (Ylitie, Karras and Laine, HPG 2017).
    Wide,
}

/// Which lights a shaded point tests for shadows.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LightSelection {
    /// Every light (the lecture's model).
    All,
    /// One light, chosen with probability proportional to its unshadowed contribution.
    Contribution,
}

/// Where in the pixel the samples go.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SamplerKind {
    /// One ray through the pixel centre, every sample.
    Center,
    /// An n×n regular grid of sub-pixel centres (spp must be n²).
    Grid,
    /// Uniform random points.
    Random,
    /// One random point in each of spp strata.
    Jittered,
    /// A Poisson-disk pattern, toroidally shifted per pixel.
    Poisson,
    /// The sobol sequence until the pixel's neighbourhood error is below the threshold.
    Adaptive,
    /// Owen-scrambled Sobol' points in every dimension (the default).
    Sobol,
}

impl SamplerKind {
    /// Samplers drawing every dimension from the scrambled Sobol' sequence in two
    /// replicates, whose error estimate is valid for stratified samples.
    pub fn is_sequence(self) -> bool {
        matches!(self, SamplerKind::Sobol | SamplerKind::Adaptive)
    }

    /// Samplers whose pattern is laid out for the render's whole sample count, so a
    /// prefix of it is not the pattern and a larger count is another pattern.
    pub fn pattern_depends_on_spp(self) -> bool {
        matches!(
            self,
            SamplerKind::Grid | SamplerKind::Jittered | SamplerKind::Poisson
        )
    }
}

/// How a sphere light's shadow rays pick their points.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LightSampling {
    /// Points of the disk facing the shading point (the lecture's model).
    Disk,
    /// Directions of the cone the sphere subtends.
    SolidAngle,
}

/// The pixel reconstruction filter, applied by importance sampling its footprint.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterKind {
    /// The pixel square.
    Box,
    /// A triangle of radius one pixel.
    Tent,
    /// A Gaussian, σ = 0.5 pixel, truncated at 1.5 pixels.
    Gaussian,
}

/// `[materials.NAME]`: Phong coefficients plus the fields secondary rays use.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MaterialDesc {
    pub diffuse: Option<Spanned<Vec3Desc>>,
    pub specular: Option<Spanned<Vec3Desc>>,
    pub shininess: Option<Spanned<f64>>,
    pub ambient: Option<Spanned<Vec3Desc>>,
    pub reflectivity: Option<Spanned<Vec3Desc>>,
    pub alpha: Option<Spanned<f64>>,
    pub ior: Option<Spanned<f64>>,
    /// Colour filter of the transparency/refraction ray and of transmissive shadows.
    pub transmission: Option<Spanned<Vec3Desc>>,
    /// Beer–Lambert absorption coefficient σa per unit length inside the material.
    pub absorption: Option<Spanned<Vec3Desc>>,
    pub fresnel: Option<FresnelKind>,
    /// Shadow rays pass through the material, filtered by its transmission.
    pub transmissive_shadows: Option<bool>,
    /// A pattern that replaces the diffuse (and ambient) colour.
    pub texture: Option<Spanned<TextureDesc>>,
    /// Procedural bumps or dents that tilt the shading normal.
    pub bump: Option<Spanned<BumpDesc>>,
    /// A tangent-space normal map (`type = "image"`, linear data).
    pub normal_map: Option<Spanned<TextureDesc>>,
    /// A pattern or image that replaces the specular colour.
    pub specular_map: Option<Spanned<TextureDesc>>,
    /// Ward anisotropic specular roughness [along the tangent, across it].
    pub anisotropy: Option<Spanned<Vec2Desc>>,
    /// Radiance the surface emits, from both sides (linear RGB).
    pub emission: Option<Spanned<Vec3Desc>>,
}

/// `[materials.NAME.bump]`: the shading normal tilted by the gradient of fBm noise.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BumpDesc {
    /// Noise lattice cells per world unit.
    pub frequency: Option<Spanned<f64>>,
    /// Tilt strength; positive raises bumps, negative presses dents.
    pub amplitude: Option<Spanned<f64>>,
    pub octaves: Option<Spanned<u32>>,
    pub fade: Option<FadeKind>,
    pub seed: Option<u32>,
}

/// The kinds of procedural texture.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TextureKind {
    /// From (u, v): alternating cells.
    Checker,
    /// From u: alternating bands.
    Stripes,
    /// From (u, v): the lecture's brick wall.
    Brick,
    /// From the 3D point: rings around the y axis disturbed by noise.
    Wood,
    /// From the 3D point: sine bands disturbed by turbulence.
    Marble,
    /// From the 3D point: fBm noise itself, for tuning.
    Noise,
    /// From (u, v): a PNG/JPEG file, filtered.
    Image,
}

/// How an image texture is read between and across texels.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Hash)]
#[serde(rename_all = "lowercase")]
pub enum TextureFilter {
    /// The nearest texel of the full-resolution image: blocky up close, aliased far away.
    Nearest,
    /// The four nearest texels of the full-resolution image, weighted: smooth up close,
    /// still aliased far away.
    Bilinear,
    /// Bilinear on the two mip levels that bracket the hit's footprint, blended: neither.
    Trilinear,
}

/// How an image's stored values are read.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpaceDesc {
    Srgb,
    Linear,
}

/// Perlin's fade curve: the lecture's cubic 3t² − 2t³ or the improved quintic.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FadeKind {
    Cubic,
    Quintic,
}

/// `[materials.NAME.texture]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureDesc {
    #[serde(rename = "type")]
    pub kind: TextureKind,
    /// The second colour (mortar, late wood, veins); the first is the material's diffuse.
    pub color: Option<Spanned<Vec3Desc>>,
    /// Pattern repeats along u and v (the uv scale).
    pub repeat: Option<Spanned<Vec2Desc>>,
    /// Added to (u, v) after `repeat` and `rotation`.
    pub offset: Option<Spanned<Vec2Desc>>,
    /// Turns (u, v) about the uv origin, degrees counter-clockwise, after `repeat`.
    pub rotation: Option<Spanned<f64>>,
    /// Image: the file, relative to the scene file.
    pub file: Option<Spanned<String>>,
    /// Image: `"srgb"` for colour pictures (default), `"linear"` for data.
    pub color_space: Option<ColorSpaceDesc>,
    /// Image: nearest, bilinear or trilinear (default).
    pub filter: Option<TextureFilter>,
    /// Image: drop mip levels larger than this many texels on a side.
    pub max_size: Option<Spanned<u32>>,
    /// Normal map: how strongly the map tilts the normal (1: as stored, 0: flat).
    pub strength: Option<Spanned<f64>>,
    /// Texture frequency: rings or bands per unit of the 3D point.
    pub frequency: Option<Spanned<f64>>,
    pub noise_frequency: Option<Spanned<f64>>,
    pub noise_amplitude: Option<Spanned<f64>>,
    /// fBm / turbulence octaves.
    pub octaves: Option<Spanned<u32>>,
    pub fade: Option<FadeKind>,
    /// Picks another noise instance.
    pub seed: Option<u32>,
}

/// How reflection and transmission split at a dielectric boundary.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FresnelKind {
    /// The material's reflectivity and alpha alone decide.
    None,
    /// Exact dielectric Fresnel equations.
    Exact,
    /// Schlick's approximation.
    Schlick,
}

/// The kinds of `[[objects]]`.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    Sphere,
    Plane,
    Box,
    Quad,
    Torus,
    Mesh,
}

/// A uniform scale factor or one per axis.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged, expecting = "a number or an array of 3 numbers")]
pub enum ScaleDesc {
    Uniform(f64),
    PerAxis(Vec3Desc),
}

/// `[[objects]]`: one shape. Which fields apply depends on `type`; `load.rs` rejects the rest.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectDesc {
    #[serde(rename = "type")]
    pub kind: ObjectKind,
    pub material: Option<Spanned<String>>,
    pub center: Option<Spanned<Vec3Desc>>,
    pub radius: Option<Spanned<f64>>,
    /// Torus: radius of the ring (centre to tube centre).
    pub major_radius: Option<Spanned<f64>>,
    /// Torus: radius of the tube.
    pub minor_radius: Option<Spanned<f64>>,
    pub point: Option<Spanned<Vec3Desc>>,
    pub normal: Option<Spanned<Vec3Desc>>,
    pub file: Option<Spanned<String>>,
    pub smooth: Option<Spanned<bool>>,
    pub translate: Option<Spanned<Vec3Desc>>,
    /// Euler angles in degrees, applied about x, then y, then z.
    pub rotate: Option<Spanned<Vec3Desc>>,
    pub scale: Option<Spanned<ScaleDesc>>,
}

/// The kinds of `[[lights]]`.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum LightKind {
    Point,
    /// A sphere of `radius`: soft shadows from `rays` shadow rays.
    Sphere,
    /// A spotlight along `direction`.
    Spot,
    Ambient,
}

/// `[[lights]]`: one light.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightDesc {
    #[serde(rename = "type")]
    pub kind: LightKind,
    pub position: Option<Spanned<Vec3Desc>>,
    pub color: Option<Spanned<Vec3Desc>>,
    pub intensity: Option<Spanned<f64>>,
    /// Constant, linear and quadratic distance attenuation, as in classic Phong lighting.
    pub attenuation: Option<Spanned<Vec3Desc>>,
    /// Sphere and spot lights: radius of the light's volume (0: hard shadows).
    pub radius: Option<Spanned<f64>>,
    /// Sphere and spot lights: shadow rays per shadow test.
    pub rays: Option<Spanned<u32>>,
    /// Sphere and spot lights: where the shadow rays go (disk or solid angle).
    pub sampling: Option<Spanned<LightSampling>>,
    /// Spot: the axis S the light points along.
    pub direction: Option<Spanned<Vec3Desc>>,
    /// Spot: falloff exponent m of max(L·S, 0)^m (used when no cone is given).
    pub exponent: Option<Spanned<f64>>,
    /// Spot: half-angle of a hard-edged cone, degrees.
    pub cone_deg: Option<Spanned<f64>>,
    /// Spot: width of a soft edge inside the cone, degrees.
    pub soft_edge_deg: Option<Spanned<f64>>,
}

/// The names the scene file and the command line use.
macro_rules! named_enum {
    ($t:ty, $($name:literal => $v:expr),+) => {
        impl $t {
            pub fn name(self) -> &'static str {
                match self { $(v if v == $v => $name,)+ _ => unreachable!() }
            }
        }
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($name => Ok($v),)+
                    _ => Err(format!("expected one of: {}", [$($name),+].join(", "))),
                }
            }
        }
    };
}

named_enum!(SamplerKind, "center" => SamplerKind::Center, "grid" => SamplerKind::Grid,
    "random" => SamplerKind::Random, "jittered" => SamplerKind::Jittered,
    "poisson" => SamplerKind::Poisson, "adaptive" => SamplerKind::Adaptive,
    "sobol" => SamplerKind::Sobol);
named_enum!(FilterKind, "box" => FilterKind::Box, "tent" => FilterKind::Tent,
    "gaussian" => FilterKind::Gaussian);
named_enum!(BvhKind, "binary" => BvhKind::Binary, "wide" => BvhKind::Wide);
named_enum!(IntegratorKind, "whitted" => IntegratorKind::Whitted, "path" => IntegratorKind::Path);
