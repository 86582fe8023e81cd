//! Every struct that crosses to WGSL, written once here and mirrored in `shaders/`.
//! `tests/layout.rs` checks each one's size and field offsets against naga's layout of the
//! WGSL twin, so the two cannot drift apart. Offsets are noted beside each field.

use bytemuck::{Pod, Zeroable};

/// Marks a primitive reference as an analytic shape (else it is a triangle index).
pub const SHAPE_REF_BIT: u32 = 0x8000_0000;
/// Marks a top-level primitive reference as a mesh instance (index into the instances).
pub const INSTANCE_REF_BIT: u32 = 0x4000_0000;
/// "No index": a triangle without vertex normals, a ray that hit nothing.
pub const NONE: u32 = u32::MAX;

/// Texels a row of a record texture (common.wgsl's `record_texel`): the BVH nodes, primitive
/// refs, triangles and shapes are uploaded as rows of rgba32uint texels, so a record of
/// `4k` words is `k` consecutive texels. A power of two, so the shader's `%` and `/` are a
/// mask and a shift.
pub const RECORD_ROW_TEXELS: u32 = 4096;

/// `BvhNode` in bvh.wgsl: 32 bytes, two per cache line.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuBvhNode {
    pub bounds_min: [f32; 3], // 0
    /// Interior: index of the second child (the first is the next node). Leaf: first ref.
    pub left_or_first: u32, // 12
    pub bounds_max: [f32; 3], // 16
    /// Number of primitive refs; 0 marks an interior node.
    pub count: u32, // 28
}

/// Entries of the wide traversal's stack (wide_bvh.wgsl): a scene whose wide tree could
/// need more (`bvh::wide::WideStats::max_stack`) is given the binary tree instead.
pub const WIDE_STACK_SIZE: u32 = 64;

/// `WideNode` in wide_bvh.wgsl: an 8-wide compressed node (Ylitie, Karras and Laine, HPG
/// 2017), 80 bytes. Byte `i` of an 8-byte field (two words, little-endian) belongs to slot
/// `i`; `bvh::wide::WideNode` says what each holds, and [`GpuWideNode::pack`] fills it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuWideNode {
    pub origin: [f32; 3], // 0
    /// Bytes 0–2: biased grid-step exponents (x, y, z); byte 3: interior-slot mask.
    pub exponents_imask: u32, // 12
    pub child_base: u32,  // 16
    pub prim_base: u32,   // 20
    pub slot_meta: [u32; 2], // 24
    pub q_lo_x: [u32; 2], // 32
    pub q_lo_y: [u32; 2], // 40
    pub q_lo_z: [u32; 2], // 48
    pub q_hi_x: [u32; 2], // 56
    pub q_hi_y: [u32; 2], // 64
    pub q_hi_z: [u32; 2], // 72
}

impl GpuWideNode {
    /// The GPU form of `node`, its child links shifted by `node_base` and its primitive
    /// base by `ref_base` (where its tree's nodes and refs sit in the shared buffers).
    pub fn pack(node: &crate::bvh::wide::WideNode, node_base: u32, ref_base: u32) -> GpuWideNode {
        let bytes8 = |b: &[u8; 8]| {
            [
                u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
                u32::from_le_bytes([b[4], b[5], b[6], b[7]]),
            ]
        };
        let e = node.exponents;
        GpuWideNode {
            origin: node.origin.to_array(),
            exponents_imask: u32::from_le_bytes([e[0], e[1], e[2], node.imask]),
            child_base: node.child_base + node_base,
            prim_base: node.prim_base + ref_base,
            slot_meta: bytes8(&node.meta),
            q_lo_x: bytes8(&node.q_lo[0]),
            q_lo_y: bytes8(&node.q_lo[1]),
            q_lo_z: bytes8(&node.q_lo[2]),
            q_hi_x: bytes8(&node.q_hi[0]),
            q_hi_y: bytes8(&node.q_hi[1]),
            q_hi_z: bytes8(&node.q_hi[2]),
        }
    }
}

/// `Triangle` in shapes/triangle.wgsl: world-space vertices, stored whole (not indexed) so
/// the intersection test reads one 48-byte record.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuTriangle {
    pub p0: [f32; 3],  // 0
    pub material: u32, // 12
    pub p1: [f32; 3],  // 16
    /// Index into the vertex-normal buffer, or [`NONE`].
    pub normals: u32, // 28
    pub p2: [f32; 3],  // 32
    /// Index into the texture-coordinate buffer, or [`NONE`].
    pub uvs: u32, // 44
}

/// `TriangleUvs` in shapes/triangle.wgsl: the texture coordinates of a triangle's corners.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuTriangleUvs {
    pub uv0: [f32; 2], // 0
    pub uv1: [f32; 2], // 8
    pub uv2: [f32; 2], // 16
}

/// `TriangleNormals` in shapes/triangle.wgsl: the three shading normals of a smooth
/// triangle, each octahedron-encoded in two 16-bit snorms ([`encode_octahedral`]): 12 bytes
/// instead of 48, read only once per shaded hit.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuTriangleNormals {
    pub n0: u32, // 0
    pub n1: u32, // 4
    pub n2: u32, // 8
}

/// A unit vector in the octahedral encoding (Cigolle et al., "A Survey of Efficient
/// Representations for Independent Unit Vectors", JCGT 3(2), 2014), as two snorm16 packed
/// like WGSL's `pack2x16snorm`. Of the four nearest codes the one that decodes closest to
/// `n` is kept (their "precise" variant): angular error below 5e-5 rad (0.003°).
pub fn encode_octahedral(n: glam::DVec3) -> u32 {
    let n = n / (n.x.abs() + n.y.abs() + n.z.abs());
    let sign = |v: f64| if v >= 0.0 { 1.0 } else { -1.0 };
    let p = if n.z >= 0.0 {
        glam::DVec2::new(n.x, n.y)
    } else {
        glam::DVec2::new((1.0 - n.y.abs()) * sign(n.x), (1.0 - n.x.abs()) * sign(n.y))
    };
    let q = (p.clamp(glam::DVec2::splat(-1.0), glam::DVec2::ONE) * 32767.0).floor();
    let pack = |x: f64, y: f64| (x as i16 as u16 as u32) | ((y as i16 as u16 as u32) << 16);
    let target = n.normalize();
    let mut best = (f64::NEG_INFINITY, 0);
    for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
        let (x, y) = ((q.x + dx).min(32767.0), (q.y + dy).min(32767.0));
        let code = pack(x, y);
        let cos = decode_octahedral(code).dot(target);
        if cos > best.0 {
            best = (cos, code);
        }
    }
    best.1
}

/// The shader's decoding of [`encode_octahedral`] (shapes/triangle.wgsl).
pub fn decode_octahedral(code: u32) -> glam::DVec3 {
    let unorm = |bits: u32| ((bits as u16 as i16) as f64 / 32767.0).max(-1.0);
    let (x, y) = (unorm(code & 0xffff), unorm(code >> 16));
    let mut n = glam::DVec3::new(x, y, 1.0 - x.abs() - y.abs());
    let t = (-n.z).max(0.0);
    n.x -= t * if n.x >= 0.0 { 1.0 } else { -1.0 };
    n.y -= t * if n.y >= 0.0 { 1.0 } else { -1.0 };
    n.normalize()
}

/// `Instance` in bvh.wgsl: one placement of an instanced mesh, whose BVH (a BLAS over its
/// object-space triangles) starts at node `root` of the shared node buffer.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuInstance {
    pub object_from_render: GpuAffine, // 0
    pub render_from_object: GpuAffine, // 48
    pub root: u32,                     // 96
    pub _pad: [u32; 3],                // 100
}

/// `Affine` in common.wgsl: a 3×4 row-major affine map, `p' = (r·(p, 1))` per row.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuAffine {
    pub r0: [f32; 4], // 0
    pub r1: [f32; 4], // 16
    pub r2: [f32; 4], // 32
}

/// `Shape` in shapes/shape.wgsl: an analytic shape intersected in its own frame. The frame
/// is object space (the unit sphere, the cube [-1, 1]³, the plane y = 0, the unit torus)
/// moved so that `anchor` is its origin and scaled by 2^`frame_exponent`:
/// `p_frame = 2^e (p_object − anchor)`. The anchor is the point of the shape nearest the
/// camera (`flatten::shape_frame`), so where the camera looks the frame's coordinates are
/// small and keep f32 precision however large the shape, and the scale keeps them near
/// world size however large or small it is.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuShape {
    pub frame_from_render: GpuAffine, // 0
    pub render_from_frame: GpuAffine, // 48
    /// `SHAPE_*` constant of shape.wgsl.
    pub kind: u32, // 96
    pub material: u32,                // 100
    /// Primitive id reported by `trace` (the shape's index in the scene).
    pub id: u32, // 104
    /// Torus: minor radius in object space (the major radius is 1).
    pub param: f32, // 108
    /// The frame's origin in object space: on the unit sphere, in the cube, on y = 0;
    /// zero for the torus, which keeps its object space.
    pub anchor: [f32; 3], // 112
    /// e of the frame's scale 2^e: about log2 of the shape's size; 0 for the torus.
    pub frame_exponent: i32, // 124
}

/// `Material` in materials/phong.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuMaterial {
    pub diffuse: [f32; 3],      // 0
    pub shininess: f32,         // 12
    pub specular: [f32; 3],     // 16
    pub ior: f32,               // 28
    pub ambient: [f32; 3],      // 32
    pub alpha: f32,             // 44
    pub reflectivity: [f32; 3], // 48
    /// `FRESNEL_*` code of dielectric.wgsl.
    pub fresnel: u32, // 60
    /// Filter of transmitted rays and transmissive shadows.
    pub transmission: [f32; 3], // 64
    /// `MATERIAL_*` flag bits.
    pub flags: u32, // 76
    /// Beer–Lambert σa per unit length.
    pub absorption: [f32; 3], // 80
    /// Index into the texture buffer, or [`NONE`].
    pub texture: u32, // 92
    /// Index of the bump record (a `GpuTexture` of kind BUMP), or [`NONE`].
    pub bump: u32, // 96
    /// Index of the specular-colour texture, or [`NONE`].
    pub specular_map: u32, // 100
    /// Ward roughness along and across the tangent; 0 keeps the Phong lobe.
    pub anisotropy: [f32; 2], // 104
    /// Radiance emitted from both sides.
    pub emission: [f32; 3], // 112
    pub _pad: f32,              // 124
}

/// `Texture` in textures.wgsl: a procedural pattern or an image (see `scene::Texture`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuTexture {
    /// `TEXTURE_*` code.
    pub kind: u32, // 0
    pub octaves: u32, // 4
    /// 0: cubic fade, 1: quintic.
    pub fade: u32, // 8
    pub seed: u32,    // 12
    pub color: [f32; 3], // 16
    pub frequency: f32, // 28
    /// The uv transform's rows: u' = uv_u · (u, v, 1), v' = uv_v · (u, v, 1).
    pub uv_u: [f32; 3], // 32
    pub noise_frequency: f32, // 44
    pub uv_v: [f32; 3], // 48
    pub noise_amplitude: f32, // 60
    /// The render origin: mesh points (render space) plus this are world points.
    pub world_from_render: [f32; 3], // 64
    /// [`ImageFilterCode`].
    pub image_filter: u32, // 76
    /// Image: level-0 width and height in texels.
    pub image_size: [u32; 2], // 80
    pub image_levels: u32, // 88
    /// Image: index of level 0's first texel in the texel buffer; the smaller levels
    /// follow it, each row by row.
    pub image_offset: u32, // 92
    /// Image: 1 when texels are sRGB-encoded colour, 0 for linear data.
    pub image_srgb: u32, // 96
    /// Normal map: tilt strength.
    pub strength: f32, // 100
    pub _pad: [u32; 2], // 104
}

/// Material flag: shadow rays pass through, filtered by the transmission.
pub const MATERIAL_TRANSMISSIVE_SHADOWS: u32 = 1;
/// Capacity of the shader's pending-ray stack (a render may ask for less).
pub const RAY_STACK_SIZE: u32 = 12;
/// Media a ray can be nested in at once (glass in water in ...).
pub const MEDIA_DEPTH: u32 = 4;

/// `Emitter` in emitters.wgsl: an emitting sphere, quad or triangle the path integrator samples
/// by shadow rays, in the order of `key` (so a hit finds its record by binary search).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuEmitter {
    /// The hit's primitive ref: a triangle index, or `SHAPE_REF_BIT` | shape index.
    pub key: u32, // 0
    /// The probability of choosing it: its share of all emitters' power.
    pub probability: f32, // 4
    /// The sum of the probabilities up to and including it (the last is 1).
    pub cdf: f32, // 8
    /// A sphere's radius, or a quad's or triangle's area.
    pub size: f32, // 12
    /// A sphere's centre or a quad's corner (render space); unused for a triangle.
    pub point: [f32; 3], // 16
    pub material: u32, // 28
    /// A quad's edges from `point` (render space, perpendicular); zero otherwise.
    pub edge_u: [f32; 3], // 32
    /// [`EmitterCode`]: how shadow rays draw it.
    pub kind: u32, // 44
    pub edge_v: [f32; 3], // 48
    pub _pad: u32,     // 60
}

/// `Light` in lights.wgsl: point, sphere and spot lights in one record.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuLight {
    pub position: [f32; 3], // 0
    /// `LIGHT_*` flag bits of lights.wgsl (spot, hard cone).
    pub flags: u32, // 12
    /// Colour × intensity.
    pub radiance: [f32; 3], // 16
    /// Radius of the light's volume; 0 fires one hard shadow ray.
    pub radius: f32, // 28
    /// Constant, linear, quadratic attenuation.
    pub attenuation: [f32; 3], // 32
    /// Shadow rays per shadow test, on `strata_x × (shadow_rays / strata_x)` strata.
    pub shadow_rays: u32, // 44
    /// Spot axis S (unit).
    pub spot_direction: [f32; 3], // 48
    pub spot_exponent: f32, // 60
    /// cos of the hard cone's half-angle, and of the inner edge of its soft rim.
    pub spot_cos_outer: f32, // 64
    pub spot_cos_inner: f32, // 68
    pub strata_x: u32,      // 72
    pub _pad: u32,          // 76
}

/// Light flag bits, mirrored in lights.wgsl.
pub const LIGHT_SPOT: u32 = 1;
pub const LIGHT_HARD_CONE: u32 = 2;
pub const LIGHT_SOLID_ANGLE: u32 = 4;

/// `SceneInfo` in scene.wgsl: the constants of one render session, written once: the
/// scene's buffer counts and what the render settings ask of each sample (a read-only
/// storage buffer).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuSceneInfo {
    /// Radiance of rays that hit nothing.
    pub background: [f32; 3], // 0
    pub _pad0: f32, // 12
    /// Sum of the ambient lights.
    pub ambient: [f32; 3], // 16
    pub _pad1: f32, // 28
    pub width: u32, // 32
    pub height: u32, // 36
    pub light_count: u32, // 40
    /// Shapes `[0, bounded_shape_count)` are in the BVH; planes follow them.
    pub bounded_shape_count: u32, // 44
    pub plane_count: u32, // 48
    pub bvh_node_count: u32, // 52
    /// Samples per pixel of the whole render (the adaptive sampler's maximum).
    pub spp: u32, // 56
    /// [`SamplerCode`].
    pub pixel_sampler: u32, // 60
    /// [`FilterCode`].
    pub pixel_filter: u32, // 64
    /// Pixel strata along x (grid side; jittered: spp = strata_x · strata_y).
    pub strata_x: u32, // 68
    pub strata_y: u32, // 72
    pub adaptive_min_spp: u32, // 76
    /// Adaptive sampler: a pixel stops once the estimated standard error of its mean and of
    /// its eight neighbours' (root mean square over the channels) is at most this.
    pub adaptive_threshold: f32, // 80
    /// Reflection/refraction bounces; 0: direct light only.
    pub max_depth: u32, // 84
    pub min_weight: f32, // 88
    /// Pending rays kept at once (≤ `RAY_STACK_SIZE`); fuller stacks drop the lightest.
    pub ray_stack_limit: u32, // 92
    /// 1: each shaded point shadow-tests one light chosen by contribution; 0: every light.
    pub light_selection: u32, // 96
    /// Environment image size in texels (0: none; misses see `background`).
    pub environment_width: u32, // 100
    pub environment_height: u32, // 104
    /// The mean of the image's sampling weights (texel luminance × sin θ of its row): a
    /// texel is chosen with probability weight / (mean · texels).
    pub environment_mean_weight: f32, // 108
    /// cos and sin of the image's turn about +y.
    pub environment_rotation: [f32; 2], // 112
    /// [`PathSamplingCode`]: how the path integrator finds emitters and the environment.
    pub path_sampling: u32, // 120
    /// Emitting spheres and triangles the path integrator samples (`GpuScene::emitters`).
    pub emitter_count: u32, // 124
}

/// `FrameInfo` in scene.wgsl: what changes from one frame to the next within a session
/// (an animation's frames, the preview's moving camera): the camera and the seed.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuFrameInfo {
    pub camera_position: [f32; 3], // 0
    /// tan(fov_y / 2).
    pub tan_half_fov_y: f32, // 12
    pub camera_right: [f32; 3],    // 16
    /// width / height.
    pub aspect: f32, // 28
    pub camera_up: [f32; 3],       // 32
    /// Thin-lens radius (0: pinhole).
    pub aperture: f32, // 44
    pub camera_forward: [f32; 3],  // 48
    /// Distance in focus along the view direction.
    pub focus_distance: f32, // 60
    pub seed: u32,                 // 64
    /// Material whose medium the camera is in, or `NONE`.
    pub camera_medium: u32, // 68
    pub _pad: [u32; 2],            // 72
}

/// `Dispatch` in film.wgsl: which tile and which samples one dispatch renders.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuDispatch {
    pub tile_origin: [u32; 2], // 0
    pub tile_size: [u32; 2],   // 8
    /// First sample index; samples `[sample_begin, sample_begin + sample_count)` are added.
    pub sample_begin: u32, // 16
    pub sample_count: u32,     // 20
    /// With `list_count` > 0: render the adaptive list's entries `list_begin..+list_count`
    /// (each from its own sample count on) instead of the tile.
    pub list_begin: u32, // 24
    pub list_count: u32,       // 28
    /// The film (the accumulation buffers) covers the render's region only: pixel p's sums
    /// are at `(p.y - film_origin.y) · film_width + p.x - film_origin.x`, so a small tile of
    /// a huge image allocates the tile.
    pub film_origin: [u32; 2], // 32
    pub film_width: u32,       // 40
    /// The adaptive estimate's round: it revisits the tiles the round before listed
    /// (shaders/estimate.wgsl), `list_count` of them, or every tile when that is 0.
    pub estimate_round: u32, // 44
}

/// `Ray` in trace_api.wgsl: one query of the `trace` API.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuRay {
    pub origin: [f32; 3],    // 0
    pub t_min: f32,          // 12
    pub direction: [f32; 3], // 16
    pub t_max: f32,          // 28
}

/// `TraceHit` in trace_api.wgsl: the answer to one [`GpuRay`].
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuHit {
    /// Ray parameter of the hit, or −1 for a miss.
    pub t: f32, // 0
    /// Primitive id (shapes first, in scene order, then triangles), or [`NONE`].
    pub prim: u32, // 4
    /// Barycentrics (b1, b2) for triangles; surface (u, v) for shapes.
    pub uv: [f32; 2], // 8
    /// Geometric normal, world space, unit length, facing where the surface faces.
    pub normal: [f32; 3], // 16
    pub _pad: f32, // 28
}

/// `TraceParams` in trace_api.wgsl.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuTraceParams {
    pub ray_count: u32, // 0
    /// 0: closest hit; 1: any hit (shadow-ray query, stops at the first hit).
    pub any_hit: u32, // 4
    /// Threads per row of the 2D dispatch grid.
    pub row_stride: u32, // 8
    pub _pad: u32,      // 12
}

/// The render kernel's counters (`counters` in shaders/counters.wgsl, which the shader
/// reads as words: the slots and offsets below go into its header).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct GpuCounters {
    /// (low, high) u32 pairs, one per `COUNT_*` slot.
    pub counts: [[u32; 2]; COUNT_SLOTS],
    /// The largest branch weight and the largest per-camera-ray sum of leaf weights, as f32
    /// bits (non-negative floats order like their bits, so atomicMax keeps the largest).
    pub max_branch_weight: u32,
    pub max_weight_sum: u32,
    /// The first pixel with a NaN/Inf sample as u32::MAX − (y · width + x), so atomicMax
    /// keeps the first in row-major order; 0: none.
    pub first_nan_pixel: u32,
}

/// An adaptive round adds 1/ADAPTIVE_STEP_DIVISOR of a pixel's sample count, at least
/// ADAPTIVE_STEP_MIN samples (`progressive::adaptive_step` on the host, the shader's
/// `adaptive_round_samples` in shaders/film.wgsl).
pub const ADAPTIVE_STEP_DIVISOR: u32 = 4;
pub const ADAPTIVE_STEP_MIN: u32 = 4;

/// The count slots of [`GpuCounters::counts`].
pub const COUNT_CAMERA: u32 = 0;
pub const COUNT_SHADOW: u32 = 1;
pub const COUNT_SECONDARY: u32 = 2;
pub const COUNT_NAN: u32 = 3;
pub const COUNT_PRUNED: u32 = 4;
pub const COUNT_DROPPED: u32 = 5;
pub const COUNT_SLOTS: usize = 6;

pub const COUNTER_WORDS: usize = std::mem::size_of::<GpuCounters>() / 4;

/// Word offsets of the fields after the counts, for the shader.
pub const COUNTER_MAX_BRANCH_WEIGHT: u32 =
    (std::mem::offset_of!(GpuCounters, max_branch_weight) / 4) as u32;
pub const COUNTER_MAX_WEIGHT_SUM: u32 =
    (std::mem::offset_of!(GpuCounters, max_weight_sum) / 4) as u32;
pub const COUNTER_FIRST_NAN_PIXEL: u32 =
    (std::mem::offset_of!(GpuCounters, first_nan_pixel) / 4) as u32;

impl GpuHit {
    /// What a ray that hits nothing reports.
    pub fn default_miss() -> GpuHit {
        GpuHit {
            t: -1.0,
            prim: NONE,
            uv: [0.0; 2],
            normal: [0.0; 3],
            _pad: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn octahedral_normals_round_trip_within_their_bound() {
        let mut worst: f64 = 0.0;
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let axes = [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            -DVec3::X,
            -DVec3::Y,
            -DVec3::Z,
        ];
        let random = (0..100_000).map(|_| DVec3::new(next(), next(), next()));
        // The octahedron's edges (one component 0) and the lower hemisphere's fold.
        let edges = (0..1000).map(|i| {
            let a = i as f64 * 0.00628;
            DVec3::new(a.cos(), a.sin(), 0.0)
        });
        for n in axes.into_iter().chain(random).chain(edges) {
            if n.length_squared() < 1e-6 {
                continue;
            }
            let n = n.normalize();
            let back = decode_octahedral(encode_octahedral(n));
            worst = worst.max(back.dot(n).clamp(-1.0, 1.0).acos());
        }
        // Measured 4.3e-5 rad (0.0025°): far below what shading can show.
        assert!(worst < 5e-5, "worst angular error {worst:e} rad");
    }
}

/// A `#[repr(u32)]` enum of codes a GPU record carries, with the WGSL constant of each
/// (`PREFIX_NAME`), so the shader header is written from the enum.
macro_rules! shader_codes {
    ($(#[$doc:meta])* $name:ident $prefix:literal { $($variant:ident = $value:literal $wgsl:literal),* $(,)? }) => {
        $(#[$doc])*
        #[repr(u32)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $name {
            $($variant = $value),*
        }

        impl $name {
            /// Every code and the name of its WGSL constant.
            pub const ALL: &[($name, &str)] =
                &[$(($name::$variant, concat!($prefix, "_", $wgsl))),*];

            pub const fn code(self) -> u32 {
                self as u32
            }
        }
    };
}

shader_codes! {
    /// `GpuShape::kind`.
    ShapeCode "SHAPE" { Sphere = 0 "SPHERE", Box = 1 "BOX", Plane = 2 "PLANE", Torus = 3 "TORUS", Quad = 4 "QUAD" }
}

shader_codes! {
    /// `GpuSceneInfo::pixel_sampler`.
    SamplerCode "SAMPLER" {
        Center = 0 "CENTER",
        Grid = 1 "GRID",
        Random = 2 "RANDOM",
        Jittered = 3 "JITTERED",
        Poisson = 4 "POISSON",
        Adaptive = 5 "ADAPTIVE",
        Sobol = 6 "SOBOL",
    }
}

shader_codes! {
    /// `GpuSceneInfo::pixel_filter`.
    FilterCode "FILTER" { Box = 0 "BOX", Tent = 1 "TENT", Gaussian = 2 "GAUSSIAN" }
}

shader_codes! {
    /// `GpuMaterial::fresnel`.
    FresnelCode "FRESNEL" { None = 0 "NONE", Exact = 1 "EXACT", Schlick = 2 "SCHLICK" }
}

shader_codes! {
    /// `GpuTexture::kind`.
    TextureCode "TEXTURE" {
        Checker = 0 "CHECKER",
        Stripes = 1 "STRIPES",
        Brick = 2 "BRICK",
        Wood = 3 "WOOD",
        Marble = 4 "MARBLE",
        Noise = 5 "NOISE",
        Bump = 6 "BUMP",
        Image = 7 "IMAGE",
    }
}

shader_codes! {
    /// `GpuTexture::image_filter`.
    ImageFilterCode "IMAGE_FILTER" { Nearest = 0 "NEAREST", Bilinear = 1 "BILINEAR", Trilinear = 2 "TRILINEAR" }
}

shader_codes! {
    /// `GpuEmitter::kind`.
    EmitterCode "EMITTER" { Sphere = 0 "SPHERE", Quad = 1 "QUAD", Triangle = 2 "TRIANGLE" }
}

shader_codes! {
    /// `GpuSceneInfo::path_sampling`.
    PathSamplingCode "PATH_SAMPLING" { Mis = 0 "MIS", Light = 1 "LIGHT", Bsdf = 2 "BSDF" }
}

/// Every code enum's WGSL constants, for the shader header.
pub fn code_constants() -> Vec<(&'static str, u32)> {
    fn all<T: Copy>(table: &[(T, &'static str)], code: fn(T) -> u32) -> Vec<(&'static str, u32)> {
        table.iter().map(|&(v, name)| (name, code(v))).collect()
    }
    [
        all(ShapeCode::ALL, ShapeCode::code),
        all(SamplerCode::ALL, SamplerCode::code),
        all(FilterCode::ALL, FilterCode::code),
        all(FresnelCode::ALL, FresnelCode::code),
        all(TextureCode::ALL, TextureCode::code),
        all(ImageFilterCode::ALL, ImageFilterCode::code),
        all(PathSamplingCode::ALL, PathSamplingCode::code),
        all(EmitterCode::ALL, EmitterCode::code),
    ]
    .concat()
}
