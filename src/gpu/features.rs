//! The feature set of a scene: which code and buffers its shader needs. Derived from the
//! validated scene on the host, it selects shader files and `//#if` blocks, names the
//! pipeline in the cache, and is listed in `--stats`.

/// One optional capability of the shader. The name is what `//#if NAME` tests in WGSL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    Triangles,
    VertexNormals,
    Spheres,
    Boxes,
    Planes,
    /// Bounded squares (`type = "quad"`).
    Quads,
    /// Tori: the quartic root finder.
    Tori,
    /// Any light other than ambient: the light loop and shadow rays.
    PointLights,
    /// Lights with a radius: N stratified shadow rays per shadow test.
    SoftShadows,
    SpotLights,
    /// Sphere lights sampled by solid angle (the cone they subtend) instead of the disk.
    SolidAngleLights,
    /// One light per shaded point, chosen by its unshadowed contribution.
    LightSelection,
    DepthOfField,
    SamplerCenter,
    SamplerGrid,
    SamplerRandom,
    SamplerJittered,
    SamplerPoisson,
    SamplerAdaptive,
    /// The Owen-scrambled Sobol' sequence (sobol.wgsl), the default sampler.
    SamplerSobol,
    FilterTent,
    FilterGaussian,
    /// Mirror reflection rays (a material with reflectivity > 0).
    Reflection,
    /// Transparency rays (a material with alpha < 1) and the medium stack.
    Transparency,
    /// Snell refraction (a transparent material with ior ≠ 1, or a camera medium).
    Refraction,
    Fresnel,
    /// Beer–Lambert absorption inside media.
    Absorption,
    /// Shadow rays that pass through transmissive materials.
    TransmissiveShadows,
    /// Procedural textures (the texture buffer and textures.wgsl).
    Textures,
    /// Perlin noise for the 3D textures (the permutation buffer and noise.wgsl).
    Noise,
    /// Bump mapping: shading normals tilted by the noise gradient.
    Bumps,
    /// Ward's anisotropic specular lobe (materials/ward.wgsl) and surface tangents.
    Anisotropic,
    /// Image textures: the texel buffer, mip filtering and the ray-cone footprint.
    ImageTextures,
    /// Tangent-space normal maps (image textures in the bump slot).
    NormalMaps,
    /// Per-vertex texture coordinates of meshes (the triangle uv buffer).
    MeshUvs,
    /// Mesh instances: a top-level BVH whose leaves may hold a mesh's own BVH (a BLAS).
    Instances,
    /// The tree is the compressed 8-wide BVH (wide_bvh.wgsl) rather than the binary one.
    /// A data format, not a capability: the full shader keeps the scene's choice.
    WideBvh,
    /// First-hit output layers (shaders/aovs.wgsl), each summed per pixel only when the
    /// render asks for it. Outputs, not capabilities: the full shader leaves them out.
    AovAlbedo,
    AovNormal,
    AovDepth,
    AovPosition,
    AovPrimitive,
    /// The path integrator (path.wgsl) instead of Whitted's ray tree. A mode, not a
    /// capability: the full shader keeps the render's choice.
    Path,
    /// Materials that emit light: their radiance is added where rays meet their front.
    Emission,
    /// An equirectangular environment image (shaders/environment.wgsl): seen by rays that
    /// leave the scene, and in the path integrator sampled by its luminance.
    EnvironmentMap,
}

impl Feature {
    /// Every feature, in a fixed order (bit order of [`Features`]).
    pub const ALL: [Feature; 45] = [
        Feature::Triangles,
        Feature::VertexNormals,
        Feature::Spheres,
        Feature::Boxes,
        Feature::Planes,
        Feature::Quads,
        Feature::Tori,
        Feature::PointLights,
        Feature::SoftShadows,
        Feature::SpotLights,
        Feature::SolidAngleLights,
        Feature::LightSelection,
        Feature::DepthOfField,
        Feature::SamplerCenter,
        Feature::SamplerGrid,
        Feature::SamplerRandom,
        Feature::SamplerJittered,
        Feature::SamplerPoisson,
        Feature::SamplerAdaptive,
        Feature::SamplerSobol,
        Feature::FilterTent,
        Feature::FilterGaussian,
        Feature::Reflection,
        Feature::Transparency,
        Feature::Refraction,
        Feature::Fresnel,
        Feature::Absorption,
        Feature::TransmissiveShadows,
        Feature::Textures,
        Feature::Noise,
        Feature::Bumps,
        Feature::Anisotropic,
        Feature::ImageTextures,
        Feature::NormalMaps,
        Feature::MeshUvs,
        Feature::Instances,
        Feature::WideBvh,
        Feature::AovAlbedo,
        Feature::AovNormal,
        Feature::AovDepth,
        Feature::AovPosition,
        Feature::AovPrimitive,
        Feature::Path,
        Feature::Emission,
        Feature::EnvironmentMap,
    ];

    /// The first-hit output layers.
    pub const AOVS: [Feature; 5] = [
        Feature::AovAlbedo,
        Feature::AovNormal,
        Feature::AovDepth,
        Feature::AovPosition,
        Feature::AovPrimitive,
    ];

    /// The identifier used in shader directives and reports.
    pub fn name(self) -> &'static str {
        match self {
            Feature::Triangles => "triangles",
            Feature::VertexNormals => "vertex_normals",
            Feature::Spheres => "spheres",
            Feature::Boxes => "boxes",
            Feature::Planes => "planes",
            Feature::Quads => "quads",
            Feature::Tori => "tori",
            Feature::PointLights => "point_lights",
            Feature::SoftShadows => "soft_shadows",
            Feature::SpotLights => "spot_lights",
            Feature::SolidAngleLights => "solid_angle_lights",
            Feature::LightSelection => "light_selection",
            Feature::DepthOfField => "depth_of_field",
            Feature::SamplerCenter => "sampler_center",
            Feature::SamplerGrid => "sampler_grid",
            Feature::SamplerRandom => "sampler_random",
            Feature::SamplerJittered => "sampler_jittered",
            Feature::SamplerPoisson => "sampler_poisson",
            Feature::SamplerAdaptive => "sampler_adaptive",
            Feature::SamplerSobol => "sampler_sobol",
            Feature::FilterTent => "filter_tent",
            Feature::FilterGaussian => "filter_gaussian",
            Feature::Reflection => "reflection",
            Feature::Transparency => "transparency",
            Feature::Refraction => "refraction",
            Feature::Fresnel => "fresnel",
            Feature::Absorption => "absorption",
            Feature::TransmissiveShadows => "transmissive_shadows",
            Feature::Textures => "textures",
            Feature::Noise => "noise",
            Feature::Bumps => "bumps",
            Feature::Anisotropic => "anisotropic",
            Feature::ImageTextures => "image_textures",
            Feature::NormalMaps => "normal_maps",
            Feature::MeshUvs => "mesh_uvs",
            Feature::Instances => "instances",
            Feature::WideBvh => "wide_bvh",
            Feature::AovAlbedo => "aov_albedo",
            Feature::AovNormal => "aov_normal",
            Feature::AovDepth => "aov_depth",
            Feature::AovPosition => "aov_position",
            Feature::AovPrimitive => "aov_primitive",
            Feature::Path => "path",
            Feature::Emission => "emission",
            Feature::EnvironmentMap => "environment_map",
        }
    }

    /// Features that only make sense together with another one.
    pub fn requires(self) -> Option<Feature> {
        match self {
            Feature::VertexNormals | Feature::Instances => Some(Feature::Triangles),
            Feature::SoftShadows | Feature::SpotLights => Some(Feature::PointLights),
            Feature::Refraction | Feature::Absorption => Some(Feature::Transparency),
            Feature::SolidAngleLights => Some(Feature::SoftShadows),
            Feature::LightSelection => Some(Feature::PointLights),
            Feature::Noise => Some(Feature::Textures),
            Feature::Bumps => Some(Feature::Noise),
            Feature::ImageTextures | Feature::MeshUvs => Some(Feature::Textures),
            Feature::NormalMaps => Some(Feature::ImageTextures),
            _ => None,
        }
    }

    pub fn from_name(name: &str) -> Option<Feature> {
        Feature::ALL.into_iter().find(|f| f.name() == name)
    }
}

/// A set of [`Feature`]s, small and hashable so it can key the pipeline cache.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Features(u64);

impl Features {
    /// Every feature on: the "full shader" used for comparison and `--full-shader`.
    pub fn all() -> Features {
        Feature::ALL.into_iter().collect()
    }

    pub fn contains(self, f: Feature) -> bool {
        self.0 & (1 << f as u64) != 0
    }

    /// Any analytic shape: the shape buffer and shapes/shape.wgsl are needed. WGSL
    /// directives spell the same test as `spheres || boxes || planes || quads || tori`.
    pub fn has_shapes(self) -> bool {
        [
            Feature::Spheres,
            Feature::Boxes,
            Feature::Planes,
            Feature::Quads,
            Feature::Tori,
        ]
        .into_iter()
        .any(|f| self.contains(f))
    }

    pub fn insert(&mut self, f: Feature) {
        self.0 |= 1 << f as u64;
    }

    pub fn union(self, other: Features) -> Features {
        Features(self.0 | other.0)
    }

    /// Whether any first-hit output layer is on (shaders/aovs.wgsl is needed).
    pub fn has_aovs(self) -> bool {
        Feature::AOVS.into_iter().any(|f| self.contains(f))
    }

    /// Every capability, with the tree format of `scene`: the full shader for a scene.
    /// Output layers are the render's choice, not capabilities, and stay out.
    pub fn full_for(scene: Features) -> Features {
        let modes = [Feature::WideBvh, Feature::Path];
        let all = Feature::AOVS
            .into_iter()
            .chain(modes)
            .fold(Features::all(), Features::without);
        modes
            .into_iter()
            .filter(|&f| scene.contains(f))
            .fold(all, Features::with)
    }

    pub fn without(mut self, f: Feature) -> Features {
        self.0 &= !(1 << f as u64);
        self
    }

    pub fn with(mut self, f: Feature) -> Features {
        self.insert(f);
        self
    }

    pub fn iter(self) -> impl Iterator<Item = Feature> {
        Feature::ALL.into_iter().filter(move |f| self.contains(*f))
    }

    /// Names, in a fixed order, for reports and cache keys.
    pub fn names(self) -> Vec<&'static str> {
        self.iter().map(Feature::name).collect()
    }

    /// False when a feature is present without the one it builds on.
    pub fn is_consistent(self) -> bool {
        self.iter()
            .all(|f| f.requires().is_none_or(|r| self.contains(r)))
    }
}

impl FromIterator<Feature> for Features {
    fn from_iter<I: IntoIterator<Item = Feature>>(iter: I) -> Self {
        let mut s = Features::default();
        for f in iter {
            s.insert(f);
        }
        s
    }
}
