//! Validated scene → BVH → flat GPU buffers, plus the scene's feature set.

use super::features::{Feature, Features};
use super::layout::*;
use crate::bvh::{self, Aabb, Bvh, BvhStats};
use crate::scene::{
    Bump, BvhKind, Camera, ColorSpace, FadeKind, FilterKind, FresnelKind, Image, IntegratorKind,
    Light, LightSelection, PathSampling, RenderSettings, SamplerKind, Scene, Shape, ShapeKind,
    Texture, TextureFilter, TextureKind,
};
use bytemuck::Zeroable;
use glam::{DAffine3, DMat3, DVec3, Vec3};

/// The scene as the GPU sees it. Buffers that a scene's features do not need are empty and
/// never bound.
#[derive(Debug, Clone, Default)]
pub struct GpuScene {
    /// The binary tree's nodes, or empty when the scene has the wide tree.
    pub nodes: Vec<GpuBvhNode>,
    /// The compressed 8-wide tree's nodes (`Feature::WideBvh`), or empty.
    pub wide_nodes: Vec<GpuWideNode>,
    /// Leaf slots → triangle index, or `SHAPE_REF_BIT | shape index`.
    pub prim_refs: Vec<u32>,
    pub triangles: Vec<GpuTriangle>,
    pub triangle_normals: Vec<GpuTriangleNormals>,
    /// Corner texture coordinates of mesh triangles, when a textured scene's meshes have them.
    pub triangle_uvs: Vec<GpuTriangleUvs>,
    /// Placements of instanced meshes (their BLAS roots are in `nodes`).
    pub instances: Vec<GpuInstance>,
    /// Bounded shapes first (referenced from the BVH), then planes.
    pub shapes: Vec<GpuShape>,
    pub bounded_shape_count: u32,
    pub materials: Vec<GpuMaterial>,
    /// Lights other than ambient (ambient is a constant in `SceneInfo`).
    pub lights: Vec<GpuLight>,
    /// Procedural textures, referenced from materials.
    pub textures: Vec<GpuTexture>,
    /// The noise permutation table (512 entries), when a texture uses noise.
    pub noise_permutation: Vec<u32>,
    /// Every image's mip chain, RGBA8 packed in a u32 (red in the low byte).
    pub texels: Vec<u32>,
    /// The environment image and its sampling tables ([`environment_tables`]), or empty.
    pub environment: Vec<f32>,
    /// The mean of the environment's sampling weights (0 without one, or for a black one).
    pub environment_mean_weight: f32,
    /// Emitting spheres and triangles for the path integrator's shadow rays ([`emitters`]).
    pub emitters: Vec<GpuEmitter>,
    pub features: Features,
    pub bvh_stats: BvhStats,
    /// Primitives in the top-level BVH: bounded shapes, the triangles of meshes placed once,
    /// and instances.
    pub bvh_primitives: usize,
}

impl GpuScene {
    /// What a ray is tested against at the top level: the BVH's primitives and the planes
    /// outside it (for reports).
    pub fn primitive_count(&self) -> usize {
        self.bvh_primitives + self.shapes.len() - self.bounded_shape_count as usize
    }

    /// Bytes of all scene buffers together, for reports.
    pub fn buffer_bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice())
            + std::mem::size_of_val(self.wide_nodes.as_slice())
            + std::mem::size_of_val(self.prim_refs.as_slice())
            + std::mem::size_of_val(self.triangles.as_slice())
            + std::mem::size_of_val(self.triangle_normals.as_slice())
            + std::mem::size_of_val(self.triangle_uvs.as_slice())
            + std::mem::size_of_val(self.texels.as_slice())
            + std::mem::size_of_val(self.environment.as_slice())
            + std::mem::size_of_val(self.emitters.as_slice())
            + std::mem::size_of_val(self.shapes.as_slice())
            + std::mem::size_of_val(self.instances.as_slice())
            + std::mem::size_of_val(self.materials.as_slice())
            + std::mem::size_of_val(self.lights.as_slice())
            + std::mem::size_of_val(self.textures.as_slice())
            + std::mem::size_of_val(self.noise_permutation.as_slice())
    }
}

/// The shader's code for a shape kind.
pub fn shape_code(kind: ShapeKind) -> ShapeCode {
    match kind {
        ShapeKind::Sphere => ShapeCode::Sphere,
        ShapeKind::Box => ShapeCode::Box,
        ShapeKind::Plane => ShapeCode::Plane,
        ShapeKind::Quad => ShapeCode::Quad,
        ShapeKind::Torus { .. } => ShapeCode::Torus,
    }
}

/// The one shape parameter the shader needs besides the transform (torus minor radius).
fn shape_param(kind: ShapeKind) -> f32 {
    match kind {
        ShapeKind::Torus { minor_radius } => minor_radius,
        _ => 0.0,
    }
}

/// The frame a shape is intersected in (`GpuShape`): object space moved to `anchor` and
/// scaled by 2^`exponent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapeFrame {
    pub frame_from_render: DAffine3,
    pub render_from_frame: DAffine3,
    /// The frame's origin in object space, as the shader gets it (f32).
    pub anchor: Vec3,
    pub exponent: i32,
}

/// The frame of `shape` (render space: the camera is at the origin). The anchor is the
/// point of the shape nearest the camera in object space: the camera's direction on the
/// unit sphere, the camera clamped into the cube, its foot on the plane. Rays near the
/// camera then meet the shape near the frame's origin, where f32 coordinates are finest:
/// a ground sphere of radius 10⁷ under the camera gets a frame in which the camera sits at
/// (0, h, 0), not at (0, 1 + h/10⁷, 0) where h is lost. The scale 2^e, e = round(log2 of
/// the longest axis), makes frame units about world units, so neither the anchored
/// coordinates nor the direction underflow for huge shapes.
///
/// The anchor's render-space position `W(anchor)` is a small number made of huge ones
/// (centre −10⁷ − h plus radius times 1), so it is summed as if in twice f64's precision:
/// the products split exactly by `mul_add`, the sums in double-double, with the shape's
/// `translation_error` put back (Ogita, Rump and Oishi, "Accurate Sum and Dot Product",
/// SIAM J. Sci. Comput. 26(6), 2005). `frame_from_render` is the f64 inverse of the
/// resulting `render_from_frame`, so the two agree to f64 rounding of small numbers. The
/// torus keeps its object space (anchor 0, e = 0): its solver works on the unit torus.
pub fn shape_frame(shape: &Shape) -> ShapeFrame {
    let render_from_object = shape.render_from_object;
    if let ShapeKind::Torus { .. } = shape.kind {
        return ShapeFrame {
            frame_from_render: render_from_object.inverse(),
            render_from_frame: render_from_object,
            anchor: Vec3::ZERO,
            exponent: 0,
        };
    }
    let camera = render_from_object.inverse().translation;
    let anchor = match shape.kind {
        ShapeKind::Sphere => camera.try_normalize().unwrap_or(DVec3::Y),
        ShapeKind::Box => camera.clamp(DVec3::splat(-1.0), DVec3::ONE),
        ShapeKind::Quad => DVec3::new(camera.x.clamp(-1.0, 1.0), 0.0, camera.z.clamp(-1.0, 1.0)),
        _ => DVec3::new(camera.x, 0.0, camera.z),
    }
    .as_vec3();
    let a = anchor.as_dvec3();
    let m = render_from_object.matrix3;
    let t = render_from_object.translation;
    let r = shape.translation_error;
    let anchor_in_render_space = DVec3::from_array(std::array::from_fn(|i| {
        exact_sum(&[
            t[i],
            r[i],
            m.x_axis[i] * a.x,
            m.x_axis[i].mul_add(a.x, -(m.x_axis[i] * a.x)),
            m.y_axis[i] * a.y,
            m.y_axis[i].mul_add(a.y, -(m.y_axis[i] * a.y)),
            m.z_axis[i] * a.z,
            m.z_axis[i].mul_add(a.z, -(m.z_axis[i] * a.z)),
        ])
    }));
    // A quad has no extent along y: its scale there would only coarsen the frame.
    let height = if shape.kind == ShapeKind::Quad {
        0.0
    } else {
        m.y_axis.length()
    };
    let size = m.x_axis.length().max(height).max(m.z_axis.length());
    // Within f32's normal range either way (the loader bounds shape sizes far inside it).
    let exponent = (size.log2().round() as i32).clamp(-120, 120);
    let render_from_frame = DAffine3::from_mat3_translation(
        m * DMat3::from_diagonal(DVec3::splat(2f64.powi(-exponent))),
        anchor_in_render_space,
    );
    ShapeFrame {
        frame_from_render: render_from_frame.inverse(),
        render_from_frame,
        anchor,
        exponent,
    }
}

/// The sum of `terms` as if computed in twice f64's precision and then rounded: TwoSum
/// cascaded, its errors summed apart (Ogita–Rump–Oishi's Sum2).
fn exact_sum(terms: &[f64]) -> f64 {
    let (mut sum, mut error) = (0.0f64, 0.0f64);
    for &x in terms {
        let s = sum + x;
        let back = s - sum;
        error += (sum - (s - back)) + (x - back);
        sum = s;
    }
    sum + error
}

/// Render-space bounds of a bounded shape, rounded outward so f32 traversal never culls a
/// hit.
pub fn shape_bounds(kind: ShapeKind, render_from_object: &DAffine3) -> Aabb {
    debug_assert!(kind != ShapeKind::Plane);
    // Object-space half extents: the unit cube, the square, or the torus's ring and tube.
    let half = match kind {
        ShapeKind::Torus { minor_radius } => {
            let r = minor_radius as f64;
            DVec3::new(1.0 + r, r, 1.0 + r)
        }
        ShapeKind::Quad => DVec3::new(1.0, 0.0, 1.0),
        _ => DVec3::ONE,
    };
    transformed_bounds(-half, half, render_from_object)
}

/// Appends a BVH's nodes to `out`, its child links shifted by `node_base` and its leaves'
/// first primitive ref by `ref_base` (where its refs will sit in the shared ref buffer).
fn append_nodes(out: &mut Vec<GpuBvhNode>, bvh: &Bvh, node_base: u32, ref_base: u32) {
    out.extend(bvh.nodes.iter().map(|n| GpuBvhNode {
        bounds_min: n.bounds.min.to_array(),
        left_or_first: n.left_or_first + if n.count > 0 { ref_base } else { node_base },
        bounds_max: n.bounds.max.to_array(),
        count: n.count,
    }));
}

/// Render-space bounds of the object-space box [lo, hi] under `render_from_object`, rounded
/// outward by a few f32 ulps so the shader's rounding never culls a hit.
fn transformed_bounds(lo_object: DVec3, hi_object: DVec3, render_from_object: &DAffine3) -> Aabb {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for i in 0..8 {
        let corner = DVec3::new(
            if i & 1 == 0 { lo_object.x } else { hi_object.x },
            if i & 2 == 0 { lo_object.y } else { hi_object.y },
            if i & 4 == 0 { lo_object.z } else { hi_object.z },
        );
        let p = render_from_object.transform_point3(corner);
        lo = lo.min(p);
        hi = hi.max(p);
    }
    // A margin of a few f32 ulps of the magnitude covers the shader's rounding.
    let pad = (lo.abs().max(hi.abs()) + (hi - lo)) * 4.0 * f32::EPSILON as f64;
    Aabb {
        min: (lo - pad).as_vec3(),
        max: (hi + pad).as_vec3(),
    }
}

fn affine(m: &DAffine3) -> GpuAffine {
    let c = m.matrix3;
    let t = m.translation;
    let row = |i: usize| {
        [
            c.x_axis[i] as f32,
            c.y_axis[i] as f32,
            c.z_axis[i] as f32,
            t[i] as f32,
        ]
    };
    GpuAffine {
        r0: row(0),
        r1: row(1),
        r2: row(2),
    }
}

/// The feature set a scene needs.
pub fn scene_features(scene: &Scene) -> Features {
    let mut f = Features::default();
    if scene.triangle_count() > 0 {
        f.insert(Feature::Triangles);
    }
    if scene.all_meshes().any(|m| m.normals.is_some()) {
        f.insert(Feature::VertexNormals);
    }
    if !scene.mesh_instances.is_empty() {
        f.insert(Feature::Instances);
    }
    for s in &scene.shapes {
        f.insert(match s.kind {
            ShapeKind::Sphere => Feature::Spheres,
            ShapeKind::Box => Feature::Boxes,
            ShapeKind::Plane => Feature::Planes,
            ShapeKind::Quad => Feature::Quads,
            ShapeKind::Torus { .. } => Feature::Tori,
        });
    }
    for l in &scene.lights {
        match l {
            Light::Ambient { .. } => {}
            Light::Point { .. } => f.insert(Feature::PointLights),
            Light::Sphere {
                radius,
                spot,
                solid_angle,
                ..
            } => {
                f.insert(Feature::PointLights);
                if *radius > 0.0 {
                    f.insert(Feature::SoftShadows);
                    if *solid_angle {
                        f.insert(Feature::SolidAngleLights);
                    }
                }
                if spot.is_some() {
                    f.insert(Feature::SpotLights);
                }
            }
        }
    }
    if scene.camera.aperture > 0.0 {
        f.insert(Feature::DepthOfField);
    }
    let shadowed_lights = scene
        .lights
        .iter()
        .filter(|l| !matches!(l, Light::Ambient { .. }))
        .count();
    if scene.render.integrator == IntegratorKind::Path {
        f.insert(Feature::Path);
    }
    if scene.environment.is_some() {
        f.insert(Feature::EnvironmentMap);
    }
    if scene.render.light_selection == LightSelection::Contribution && shadowed_lights > 1 {
        f.insert(Feature::LightSelection);
    }
    for m in &scene.materials {
        if m.anisotropy.is_some() {
            f.insert(Feature::Anisotropic);
        }
        if m.bump.is_some() {
            f.insert(Feature::Bumps);
            f.insert(Feature::Noise);
            f.insert(Feature::Textures);
        }
        if let Some(n) = &m.normal_map {
            f.insert(Feature::NormalMaps);
            f.insert(Feature::ImageTextures);
            f.insert(Feature::Textures);
            debug_assert_eq!(n.texture.kind, TextureKind::Image);
        }
        for t in m.texture.iter().chain(&m.specular_map) {
            f.insert(Feature::Textures);
            match t.kind {
                TextureKind::Wood | TextureKind::Marble | TextureKind::Noise => {
                    f.insert(Feature::Noise);
                }
                TextureKind::Image => f.insert(Feature::ImageTextures),
                _ => {}
            }
        }
        if m.reflectivity.max_element() > 0.0 {
            f.insert(Feature::Reflection);
        }
        if m.emission.max_element() > 0.0 {
            f.insert(Feature::Emission);
        }
        if m.transmits() {
            f.insert(Feature::Transparency);
            if m.ior != 1.0 || scene.camera.medium.is_some() {
                f.insert(Feature::Refraction);
            }
            if m.fresnel != FresnelKind::None {
                f.insert(Feature::Fresnel);
            }
            if m.absorption.max_element() > 0.0 {
                f.insert(Feature::Absorption);
            }
            // Wherever shadow rays are cast: to the lights, or to an environment image.
            let shadow_rays = f.contains(Feature::PointLights)
                || (f.contains(Feature::Path) && f.contains(Feature::EnvironmentMap));
            if m.transmissive_shadows && shadow_rays {
                f.insert(Feature::TransmissiveShadows);
            }
        }
    }
    if f.contains(Feature::Textures) && scene.all_meshes().any(|m| m.uvs.is_some()) {
        f.insert(Feature::MeshUvs);
    }
    if let Some(medium) = scene.camera.medium {
        let m = &scene.materials[medium as usize];
        f.insert(Feature::Transparency);
        if m.ior != 1.0 {
            f.insert(Feature::Refraction);
        }
        if m.absorption.max_element() > 0.0 {
            f.insert(Feature::Absorption);
        }
    }
    f
}

/// The sampling features of a sampler and filter choice.
pub fn sampling_features(sampler: SamplerKind, filter: FilterKind) -> Features {
    let mut f = Features::default();
    f.insert(match sampler {
        SamplerKind::Center => Feature::SamplerCenter,
        SamplerKind::Grid => Feature::SamplerGrid,
        SamplerKind::Random => Feature::SamplerRandom,
        SamplerKind::Jittered => Feature::SamplerJittered,
        SamplerKind::Poisson => Feature::SamplerPoisson,
        SamplerKind::Adaptive => Feature::SamplerAdaptive,
        SamplerKind::Sobol => Feature::SamplerSobol,
    });
    match filter {
        FilterKind::Box => {}
        FilterKind::Tent => f.insert(Feature::FilterTent),
        FilterKind::Gaussian => f.insert(Feature::FilterGaussian),
    }
    f
}

/// Builds the BVH over every bounded primitive and flattens everything into GPU records.
pub fn flatten(scene: &Scene) -> GpuScene {
    let mut features = scene_features(scene);

    // Bounded shapes keep their scene order; planes go last, outside the BVH.
    let (bounded, planes): (Vec<_>, Vec<_>) = scene
        .shapes
        .iter()
        .enumerate()
        .partition(|(_, s)| s.kind != ShapeKind::Plane);
    let shapes: Vec<GpuShape> = bounded
        .iter()
        .chain(planes.iter())
        .map(|&(id, s)| {
            let frame = shape_frame(s);
            GpuShape {
                frame_from_render: affine(&frame.frame_from_render),
                render_from_frame: affine(&frame.render_from_frame),
                kind: shape_code(s.kind).code(),
                material: s.material,
                id: id as u32,
                param: shape_param(s.kind),
                anchor: frame.anchor.to_array(),
                frame_exponent: frame.exponent,
            }
        })
        .collect();

    let mut triangles = Vec::with_capacity(scene.all_meshes().map(|m| m.triangles.len()).sum());
    let mut triangle_normals = Vec::new();
    let mut triangle_uvs = Vec::new();
    let keep_uvs = features.contains(Feature::MeshUvs);
    // Meshes placed once (render space), then the instanced ones (object space): the
    // triangles of instanced mesh k are `instanced_ranges[k]`.
    let mut instanced_ranges = Vec::new();
    for (k, mesh) in scene.all_meshes().enumerate() {
        if k >= scene.meshes.len() {
            instanced_ranges.push(triangles.len()..triangles.len() + mesh.triangles.len());
        }
        for (t, &material) in mesh.triangles.iter().zip(&mesh.materials) {
            let [p0, p1, p2] = t.map(|i| mesh.positions[i as usize].to_array());
            let normals = match &mesh.normals {
                Some(n) => {
                    let [n0, n1, n2] = t.map(|i| encode_octahedral(n[i as usize].as_dvec3()));
                    triangle_normals.push(GpuTriangleNormals { n0, n1, n2 });
                    triangle_normals.len() as u32 - 1
                }
                None => NONE,
            };
            let uvs = match (&mesh.uvs, keep_uvs) {
                (Some(uv), true) => {
                    let [uv0, uv1, uv2] = t.map(|i| uv[i as usize].to_array());
                    triangle_uvs.push(GpuTriangleUvs { uv0, uv1, uv2 });
                    triangle_uvs.len() as u32 - 1
                }
                _ => NONE,
            };
            triangles.push(GpuTriangle {
                p0,
                material,
                p1,
                normals,
                p2,
                uvs,
            });
        }
    }

    // The top-level BVH over bounded shapes, the triangles of meshes placed once and the
    // instances; then one BLAS per instanced mesh, after it in the same buffers.
    let triangle_box = |t: &GpuTriangle| {
        Aabb::EMPTY
            .grow(Vec3::from_array(t.p0))
            .grow(Vec3::from_array(t.p1))
            .grow(Vec3::from_array(t.p2))
    };
    let mut boxes: Vec<Aabb> = bounded
        .iter()
        .map(|(_, s)| shape_bounds(s.kind, &s.render_from_object))
        .collect();
    let mut refs: Vec<u32> = (0..bounded.len() as u32)
        .map(|i| SHAPE_REF_BIT | i)
        .collect();
    let placed_once = instanced_ranges
        .first()
        .map_or(triangles.len(), |r| r.start);
    for (i, t) in triangles[..placed_once].iter().enumerate() {
        boxes.push(triangle_box(t));
        refs.push(i as u32);
    }
    let mesh_boxes: Vec<Vec<Aabb>> = instanced_ranges
        .iter()
        .map(|r| triangles[r.clone()].iter().map(triangle_box).collect())
        .collect();
    for (i, inst) in scene.mesh_instances.iter().enumerate() {
        let object = mesh_boxes[inst.mesh as usize]
            .iter()
            .fold(Aabb::EMPTY, |a, b| a.union(*b));
        boxes.push(transformed_bounds(
            object.min.as_dvec3(),
            object.max.as_dvec3(),
            &inst.render_from_object,
        ));
        refs.push(INSTANCE_REF_BIT | i as u32);
    }
    let bvh: Bvh = bvh::build(&boxes);
    let blases: Vec<Bvh> = mesh_boxes.iter().map(|b| bvh::build(b)).collect();
    // The wide form of every tree, unless one of them could overflow the shader's stack.
    let wide_trees = (scene.render.bvh == BvhKind::Wide)
        .then(|| {
            std::iter::once(&bvh)
                .chain(&blases)
                .map(bvh::wide::collapse)
                .collect::<Vec<_>>()
        })
        .filter(|trees| trees.iter().all(|w| w.stats.max_stack < WIDE_STACK_SIZE));
    // Leaf slots of tree k → the caller's primitive refs: the top level's `refs`, a BLAS's
    // triangles in its mesh's range.
    let ref_of = |tree: usize, i: u32| {
        if tree == 0 {
            refs[i as usize]
        } else {
            instanced_ranges[tree - 1].start as u32 + i
        }
    };
    let mut prim_refs: Vec<u32> = Vec::with_capacity(boxes.len());
    let mut nodes: Vec<GpuBvhNode> = Vec::new();
    let mut wide_nodes: Vec<GpuWideNode> = Vec::new();
    let mut blas_roots = Vec::new();
    match &wide_trees {
        None => {
            for (tree, b) in std::iter::once(&bvh).chain(&blases).enumerate() {
                let node_base = nodes.len() as u32;
                if tree > 0 {
                    blas_roots.push(node_base);
                }
                append_nodes(&mut nodes, b, node_base, prim_refs.len() as u32);
                prim_refs.extend(b.order.iter().map(|&i| ref_of(tree, i)));
            }
        }
        Some(trees) => {
            features.insert(Feature::WideBvh);
            for (tree, w) in trees.iter().enumerate() {
                let (node_base, ref_base) = (wide_nodes.len() as u32, prim_refs.len() as u32);
                if tree > 0 {
                    blas_roots.push(node_base);
                }
                wide_nodes.extend(
                    w.nodes
                        .iter()
                        .map(|n| GpuWideNode::pack(n, node_base, ref_base)),
                );
                prim_refs.extend(w.order.iter().map(|&i| ref_of(tree, i)));
            }
        }
    }
    let instances = scene
        .mesh_instances
        .iter()
        .map(|inst| GpuInstance {
            object_from_render: affine(&inst.render_from_object.inverse()),
            render_from_object: affine(&inst.render_from_object),
            root: blas_roots[inst.mesh as usize],
            _pad: [0; 3],
        })
        .collect();

    let (texels, image_offsets) = pack_images(&scene.images);
    let mut textures = Vec::new();
    let mut push_texture = |g: GpuTexture| {
        textures.push(g);
        textures.len() as u32 - 1
    };
    let image_texture = |t: &Texture| gpu_texture(t, scene, &image_offsets);
    let materials: Vec<GpuMaterial> = scene
        .materials
        .iter()
        .map(|m| GpuMaterial {
            texture: m
                .texture
                .as_ref()
                .map_or(NONE, |t| push_texture(image_texture(t))),
            diffuse: m.diffuse.to_array(),
            shininess: m.shininess,
            specular: m.specular.to_array(),
            ior: m.ior,
            ambient: m.ambient.to_array(),
            alpha: m.alpha,
            reflectivity: m.reflectivity.to_array(),
            fresnel: match m.fresnel {
                FresnelKind::None => FresnelCode::None,
                FresnelKind::Exact => FresnelCode::Exact,
                FresnelKind::Schlick => FresnelCode::Schlick,
            }
            .code(),
            transmission: m.transmission.to_array(),
            flags: if m.transmissive_shadows {
                MATERIAL_TRANSMISSIVE_SHADOWS
            } else {
                0
            },
            absorption: m.absorption.to_array(),
            // The bump slot holds procedural bumps or a normal map (never both).
            bump: match (&m.bump, &m.normal_map) {
                (Some(b), _) => push_texture(gpu_bump(b, scene.render_origin)),
                (None, Some(n)) => push_texture(GpuTexture {
                    strength: n.strength,
                    ..image_texture(&n.texture)
                }),
                (None, None) => NONE,
            },
            specular_map: m
                .specular_map
                .as_ref()
                .map_or(NONE, |t| push_texture(image_texture(t))),
            anisotropy: m.anisotropy.unwrap_or([0.0, 0.0]),
            emission: m.emission.to_array(),
            _pad: 0.0,
        })
        .collect();
    let noise_permutation = if features.contains(Feature::Noise) {
        crate::noise::permutation()
    } else {
        Vec::new()
    };
    let lights = scene.lights.iter().filter_map(gpu_light).collect();
    let (environment, environment_mean_weight) = scene
        .environment
        .as_ref()
        .map_or((Vec::new(), 0.0), environment_tables);

    let emitters = if features.contains(Feature::Path) {
        emitters(
            &bounded,
            &triangles[..scene.meshes.iter().map(|m| m.triangles.len()).sum()],
            &materials,
        )
    } else {
        Vec::new()
    };

    GpuScene {
        environment,
        environment_mean_weight,
        emitters,
        nodes,
        wide_nodes,
        prim_refs,
        triangles,
        triangle_normals,
        triangle_uvs,
        instances,
        shapes,
        bounded_shape_count: bounded.len() as u32,
        materials,
        lights,
        textures,
        noise_permutation,
        texels,
        features,
        bvh_stats: bvh.stats,
        bvh_primitives: boxes.len(),
    }
}

/// The emitters the path integrator samples by shadow rays: spheres (of equal axes; a
/// stretched one is left to bounced rays) and the triangles of meshes placed once, whose
/// material emits, each chosen with probability in proportion to its power (area times
/// mean emitted radiance), sorted by their primitive refs. Triangles of instanced meshes
/// are left to bounced rays: a hit through an instance does not say which placement's
/// triangle it is in the list's terms.
pub fn emitters(
    bounded: &[(usize, &Shape)],
    placed_triangles: &[GpuTriangle],
    materials: &[GpuMaterial],
) -> Vec<GpuEmitter> {
    let radiance = |material: u32| {
        let e = materials[material as usize].emission;
        (e[0] as f64 + e[1] as f64 + e[2] as f64) / 3.0
    };
    let mut out: Vec<(GpuEmitter, f64)> = Vec::new();
    for (k, (_, shape)) in bounded.iter().enumerate() {
        if radiance(shape.material) <= 0.0 {
            continue;
        }
        if shape.kind == ShapeKind::Quad {
            out.push(quad_emitter(
                SHAPE_REF_BIT | k as u32,
                shape,
                radiance(shape.material),
            ));
            continue;
        }
        if shape.kind != ShapeKind::Sphere {
            continue;
        }
        let m = shape.render_from_object.matrix3;
        let (a, b, c) = (m.x_axis, m.y_axis, m.z_axis);
        let r = a.length();
        let round = (b.length() - r).abs() <= 1e-6 * r
            && (c.length() - r).abs() <= 1e-6 * r
            && a.dot(b).abs() <= 1e-6 * r * r
            && a.dot(c).abs() <= 1e-6 * r * r
            && b.dot(c).abs() <= 1e-6 * r * r;
        if !round {
            continue;
        }
        let centre = shape.render_from_object.translation + shape.translation_error;
        let power = 4.0 * std::f64::consts::PI * r * r * radiance(shape.material);
        out.push((
            GpuEmitter {
                key: SHAPE_REF_BIT | k as u32,
                probability: 0.0,
                cdf: 0.0,
                size: r as f32,
                point: centre.as_vec3().to_array(),
                material: shape.material,
                kind: EmitterCode::Sphere as u32,
                ..Zeroable::zeroed()
            },
            power,
        ));
    }
    for (i, t) in placed_triangles.iter().enumerate() {
        if radiance(t.material) <= 0.0 {
            continue;
        }
        let [p0, p1, p2] = [t.p0, t.p1, t.p2].map(|p| Vec3::from_array(p).as_dvec3());
        let area = 0.5 * (p1 - p0).cross(p2 - p0).length();
        out.push((
            GpuEmitter {
                key: i as u32,
                probability: 0.0,
                cdf: 0.0,
                size: area as f32,
                material: t.material,
                kind: EmitterCode::Triangle as u32,
                ..Zeroable::zeroed()
            },
            area * radiance(t.material),
        ));
    }
    out.sort_by_key(|(e, _)| e.key);
    let total: f64 = out.iter().map(|(_, p)| p).sum();
    let mut running = 0.0;
    let count = out.len();
    out.into_iter()
        .enumerate()
        .map(|(i, (mut e, power))| {
            running += power;
            e.probability = (power / total) as f32;
            e.cdf = if i + 1 == count {
                1.0
            } else {
                (running / total) as f32
            };
            e
        })
        .collect()
}

/// The record of an emitting quad (primitive ref `key`) and its power: its corner and edge
/// vectors in render space. The loader's transforms (translate · rotation · scale) keep
/// the square's edges perpendicular, which spherical-rectangle sampling needs.
fn quad_emitter(key: u32, shape: &Shape, radiance: f64) -> (GpuEmitter, f64) {
    let m = shape.render_from_object.matrix3;
    let (edge_u, edge_v) = (2.0 * m.x_axis, 2.0 * m.z_axis);
    debug_assert!(
        edge_u.dot(edge_v).abs() <= 1e-9 * edge_u.length_squared().max(edge_v.length_squared())
    );
    let corner =
        shape.render_from_object.translation + shape.translation_error - 0.5 * (edge_u + edge_v);
    let area = edge_u.cross(edge_v).length();
    let record = GpuEmitter {
        key,
        size: area as f32,
        point: corner.as_vec3().to_array(),
        material: shape.material,
        edge_u: edge_u.as_vec3().to_array(),
        kind: EmitterCode::Quad as u32,
        edge_v: edge_v.as_vec3().to_array(),
        ..Zeroable::zeroed()
    };
    (record, area * radiance)
}

/// The environment's buffer and the mean of its sampling weights. The buffer holds, one
/// after another: the radiance (3 floats a texel, rows from the top); each texel's sampling
/// weight; the marginal CDF over rows (height + 1 entries, from 0 to 1); and each row's
/// conditional CDF over its columns (width + 1 entries each). Directions are drawn texel by
/// texel in proportion to the weight (a 2D piecewise-constant distribution, pbrt-v4's
/// `PiecewiseConstant2D`), and the shader's pdf is weight / mean weight per unit of (u, v).
///
/// A texel's weight is the brightest channel mean among it and its eight neighbours, times
/// sin θ at its row's centre. The bilinear lookup anywhere in a texel blends texel centres
/// of that 3×3 block, so the weight bounds the radiance a draw can find there: a sun one
/// texel wide does not bleed into neighbours that are drawn as rarely as the sky around
/// them (which made every such draw a firefly). A row (or an image) of weight 0 gets a
/// uniform CDF, never drawn from, so the tables stay finite.
pub fn environment_tables(env: &crate::scene::Environment) -> (Vec<f32>, f32) {
    let (w, h) = (env.width as usize, env.height as usize);
    let mean_channel = |i: usize, j: usize| -> f64 {
        let [r, g, b] = env.radiance[j * w + i];
        (r as f64 + g as f64 + b as f64) / 3.0
    };
    let weight = |i: usize, j: usize| -> f64 {
        let mut brightest: f64 = 0.0;
        for dj in [-1i64, 0, 1] {
            let row = (j as i64 + dj).clamp(0, h as i64 - 1) as usize;
            for di in [-1i64, 0, 1] {
                let column = (i as i64 + di).rem_euclid(w as i64) as usize;
                brightest = brightest.max(mean_channel(column, row));
            }
        }
        brightest * (std::f64::consts::PI * (j as f64 + 0.5) / h as f64).sin()
    };
    // A CDF of `values` from 0 to 1; uniform where they sum to 0.
    let cdf = |values: &[f64]| -> Vec<f32> {
        let total: f64 = values.iter().sum();
        let mut out = Vec::with_capacity(values.len() + 1);
        let mut running = 0.0;
        out.push(0.0);
        for (k, v) in values.iter().enumerate() {
            running += v;
            out.push(if total > 0.0 {
                (running / total) as f32
            } else {
                ((k + 1) as f64 / values.len() as f64) as f32
            });
        }
        // Rounding must not leave the last entry short of 1 (a draw past it).
        *out.last_mut().expect("non-empty") = 1.0;
        out
    };
    let weights: Vec<f64> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| weight(i, j))
        .collect();
    let mut buffer: Vec<f32> = env.radiance.iter().flatten().copied().collect();
    buffer.extend(weights.iter().map(|&x| x as f32));
    let row_sums: Vec<f64> = weights.chunks(w).map(|row| row.iter().sum()).collect();
    buffer.extend(cdf(&row_sums));
    for row in weights.chunks(w) {
        buffer.extend(cdf(row));
    }
    let mean = row_sums.iter().sum::<f64>() / (w * h) as f64;
    (buffer, mean as f32)
}

/// Every image's levels, one after another, and where each image starts.
fn pack_images(images: &[Image]) -> (Vec<u32>, Vec<u32>) {
    let mut texels = Vec::with_capacity(images.iter().map(Image::texel_count).sum());
    let mut offsets = Vec::with_capacity(images.len());
    for image in images {
        offsets.push(texels.len() as u32);
        for level in &image.levels {
            texels.extend(level.texels.iter().map(|t| u32::from_le_bytes(*t)));
        }
    }
    (texels, offsets)
}

fn gpu_texture(t: &Texture, scene: &Scene, image_offsets: &[u32]) -> GpuTexture {
    let kind = match t.kind {
        TextureKind::Checker => TextureCode::Checker,
        TextureKind::Stripes => TextureCode::Stripes,
        TextureKind::Brick => TextureCode::Brick,
        TextureKind::Wood => TextureCode::Wood,
        TextureKind::Marble => TextureCode::Marble,
        TextureKind::Noise => TextureCode::Noise,
        TextureKind::Image => TextureCode::Image,
    };
    let [uv_u, uv_v] = t.uv_transform;
    let mut g = GpuTexture {
        kind: kind.code(),
        octaves: t.octaves,
        fade: (t.fade == FadeKind::Quintic) as u32,
        seed: t.seed,
        color: t.color.to_array(),
        frequency: t.frequency,
        uv_u,
        noise_frequency: t.noise_frequency,
        uv_v,
        noise_amplitude: t.noise_amplitude,
        world_from_render: scene.render_origin.as_vec3().to_array(),
        ..GpuTexture::zeroed()
    };
    if let Some(s) = t.image {
        let image = &scene.images[s.image];
        g.image_filter = match s.filter {
            TextureFilter::Nearest => ImageFilterCode::Nearest,
            TextureFilter::Bilinear => ImageFilterCode::Bilinear,
            TextureFilter::Trilinear => ImageFilterCode::Trilinear,
        }
        .code();
        g.image_size = [image.levels[0].width, image.levels[0].height];
        g.image_levels = image.levels.len() as u32;
        g.image_offset = image_offsets[s.image];
        g.image_srgb = (image.color_space == ColorSpace::Srgb) as u32;
    }
    g
}

/// A bump record: a texture of kind BUMP whose noise fields carry the bump's.
fn gpu_bump(b: &Bump, render_origin: DVec3) -> GpuTexture {
    GpuTexture {
        kind: TextureCode::Bump.code(),
        octaves: b.octaves,
        fade: (b.fade == FadeKind::Quintic) as u32,
        seed: b.seed,
        uv_u: [1.0, 0.0, 0.0],
        noise_frequency: b.frequency,
        uv_v: [0.0, 1.0, 0.0],
        noise_amplitude: b.amplitude,
        world_from_render: render_origin.as_vec3().to_array(),
        ..GpuTexture::zeroed()
    }
}

/// A light's GPU record; ambient lights become a constant instead.
fn gpu_light(l: &Light) -> Option<GpuLight> {
    let mut g = GpuLight {
        position: [0.0; 3],
        flags: 0,
        radiance: [0.0; 3],
        radius: 0.0,
        attenuation: [1.0, 0.0, 0.0],
        shadow_rays: 1,
        spot_direction: [0.0, -1.0, 0.0],
        spot_exponent: 0.0,
        spot_cos_outer: -1.0,
        spot_cos_inner: -1.0,
        strata_x: 1,
        _pad: 0,
    };
    match l {
        Light::Ambient { .. } => return None,
        Light::Point {
            position,
            radiance,
            attenuation,
        } => {
            g.position = position.to_array();
            g.radiance = radiance.to_array();
            g.attenuation = attenuation.to_array();
        }
        Light::Sphere {
            position,
            radiance,
            attenuation,
            radius,
            rays,
            solid_angle,
            spot,
        } => {
            if *solid_angle {
                g.flags |= LIGHT_SOLID_ANGLE;
            }
            g.position = position.to_array();
            g.radiance = radiance.to_array();
            g.attenuation = attenuation.to_array();
            g.radius = *radius;
            // A light without volume needs one shadow ray, however many were asked for.
            g.shadow_rays = if *radius > 0.0 { *rays } else { 1 };
            g.strata_x = crate::sampling::strata(g.shadow_rays).0;
            if let Some(spot) = spot {
                g.flags |= LIGHT_SPOT;
                g.spot_direction = spot.direction.to_array();
                g.spot_exponent = spot.exponent;
                if let Some(cone) = spot.cone_deg {
                    g.flags |= LIGHT_HARD_CONE;
                    g.spot_cos_outer = cone.to_radians().cos();
                    g.spot_cos_inner = (cone - spot.soft_edge_deg).to_radians().cos();
                }
            }
        }
    }
    Some(g)
}

/// Most strata of one jittered pattern; beyond it the pattern repeats in blocks of 256.
pub const JITTER_STRATA_MAX: u32 = 1024;

/// The constants of a render session: the scene's buffer counts and lights, and what
/// `settings` ask of each sample. Written once per session; [`frame_info`] holds what
/// changes between frames.
pub fn scene_info(scene: &Scene, gpu: &GpuScene, settings: &RenderSettings) -> GpuSceneInfo {
    let (strata_x, strata_y) = match settings.sampler {
        SamplerKind::Grid => {
            let n = (settings.spp as f64).sqrt().round() as u32;
            (n, n)
        }
        // Long or open-ended renders (stop rules set a high cap) cycle through blocks of
        // 256 strata, so a pixel is stratified at every multiple of 256 samples.
        _ => crate::sampling::strata(if settings.spp <= JITTER_STRATA_MAX {
            settings.spp
        } else {
            256
        }),
    };
    GpuSceneInfo {
        background: settings.background.to_array(),
        _pad0: 0.0,
        ambient: scene.ambient().to_array(),
        _pad1: 0.0,
        width: settings.width,
        height: settings.height,
        light_count: gpu.lights.len() as u32,
        bounded_shape_count: gpu.bounded_shape_count,
        plane_count: gpu.shapes.len() as u32 - gpu.bounded_shape_count,
        bvh_node_count: gpu.nodes.len().max(gpu.wide_nodes.len()) as u32,
        spp: settings.spp,
        pixel_sampler: match settings.sampler {
            SamplerKind::Center => SamplerCode::Center,
            SamplerKind::Grid => SamplerCode::Grid,
            SamplerKind::Random => SamplerCode::Random,
            SamplerKind::Jittered => SamplerCode::Jittered,
            SamplerKind::Poisson => SamplerCode::Poisson,
            SamplerKind::Adaptive => SamplerCode::Adaptive,
            SamplerKind::Sobol => SamplerCode::Sobol,
        }
        .code(),
        pixel_filter: match settings.filter {
            FilterKind::Box => FilterCode::Box,
            FilterKind::Tent => FilterCode::Tent,
            FilterKind::Gaussian => FilterCode::Gaussian,
        }
        .code(),
        strata_x,
        strata_y,
        adaptive_min_spp: settings.adaptive_min_spp,
        adaptive_threshold: settings.adaptive_threshold,
        max_depth: settings.max_depth,
        min_weight: settings.min_weight,
        ray_stack_limit: settings
            .ray_stack_limit
            .map_or(RAY_STACK_SIZE, |l| l.clamp(1, RAY_STACK_SIZE)),
        light_selection: (settings.light_selection == LightSelection::Contribution) as u32,
        environment_width: scene.environment.as_ref().map_or(0, |e| e.width),
        environment_height: scene.environment.as_ref().map_or(0, |e| e.height),
        environment_mean_weight: gpu.environment_mean_weight,
        environment_rotation: {
            let turn = scene
                .environment
                .as_ref()
                .map_or(0.0, |e| e.rotation_deg)
                .to_radians();
            [turn.cos(), turn.sin()]
        },
        path_sampling: match settings.path_sampling {
            PathSampling::Mis => PathSamplingCode::Mis,
            PathSampling::Light => PathSamplingCode::Light,
            PathSampling::Bsdf => PathSamplingCode::Bsdf,
        }
        .code(),
        emitter_count: gpu.emitters.len() as u32,
    }
}

/// The constants of one frame: `camera` (in render space) on a `settings.width` ×
/// `settings.height` image, sampled with `settings.seed`.
pub fn frame_info(camera: &Camera, settings: &RenderSettings) -> GpuFrameInfo {
    let (right, up, forward) = camera.basis();
    GpuFrameInfo {
        camera_position: camera.position.as_vec3().to_array(),
        tan_half_fov_y: (camera.fov_y_deg.to_radians() * 0.5).tan() as f32,
        camera_right: right.as_vec3().to_array(),
        aspect: settings.width as f32 / settings.height as f32,
        camera_up: up.as_vec3().to_array(),
        aperture: camera.aperture as f32,
        camera_forward: forward.as_vec3().to_array(),
        focus_distance: camera.focus_distance as f32,
        seed: settings.seed,
        camera_medium: camera.medium.unwrap_or(NONE),
        _pad: [0; 2],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Environment;

    #[test]
    fn environment_tables_are_cdfs_of_the_brightest_neighbour_times_sin_theta() {
        // 4 columns, 2 rows; the top row's third texel and the whole bottom row black.
        let radiance = vec![
            [1.0, 1.0, 1.0],
            [2.0, 2.0, 2.0],
            [0.0, 0.0, 0.0],
            [3.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ];
        let env = Environment {
            path: "t.exr".into(),
            width: 4,
            height: 2,
            radiance: radiance.clone(),
            rotation_deg: 0.0,
        };
        let (buffer, mean) = environment_tables(&env);
        let (texels, rest) = buffer.split_at(3 * 8);
        assert_eq!(texels, radiance.as_flattened());
        let (weights, rest) = rest.split_at(8);
        let (marginal, conditional) = rest.split_at(3);
        // Channel means 1, 2, 0, 1 in row 0 and nothing in row 1; each weight the brightest
        // of its 3×3 block (columns wrap, rows clamp) times sin(π/4), both rows' centre.
        let s = (std::f64::consts::PI / 4.0).sin() as f32;
        assert_eq!(
            weights,
            &[
                2.0 * s,
                2.0 * s,
                2.0 * s,
                1.0 * s,
                2.0 * s,
                2.0 * s,
                2.0 * s,
                1.0 * s
            ]
        );
        assert_eq!(marginal, &[0.0, 0.5, 1.0]);
        assert_eq!(
            &conditional[..5],
            &[0.0, 2.0 / 7.0, 4.0 / 7.0, 6.0 / 7.0, 1.0]
        );
        assert_eq!(conditional[..5], conditional[5..]);
        assert!((mean - 14.0 * s / 8.0).abs() < 1e-6, "{mean}");
    }
}
