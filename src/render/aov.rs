//! Output layers beside the beauty (AOVs, "arbitrary output variables"), for compositing,
//! denoising and tests. The first-hit layers (albedo, normal, depth, position, primitive)
//! are summed on the GPU by shaders/aovs.wgsl, only those asked for; `spp` and `variance`
//! follow from the beauty's own sums.
//!
//! Each first-hit layer is the mean over the pixel's samples whose camera ray hit
//! something, so it is filtered as the beauty is (the same film positions, each weighted
//! one). A pixel none of whose samples hit reads 0, depth +inf.

use super::progressive::{Accumulation, pixel_variance};
use crate::gpu::{Feature, Features};
use crate::output::{Channel, Layer, Samples};
use glam::DVec3;

/// One output layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Aov {
    /// The diffuse colour of the surface hit (textures applied), linear RGB.
    Albedo,
    /// The shading normal there (bump and normal maps applied), on the side the camera
    /// sees, world space; unit length per sample, shorter where a pixel's normals differ.
    Normal,
    /// The distance along the camera ray to the hit (from the lens point with depth of
    /// field), in scene units.
    Depth,
    /// The hit point in the scene file's world space.
    Position,
    /// The id of the primitive the pixel's first hitting sample found, as the trace API
    /// numbers it (not averaged: an id is a label); 4294967295 where no sample hit.
    Primitive,
    /// Samples kept per pixel.
    Spp,
    /// The estimated variance of the pixel's mean (averaged over r, g, b): the per-pixel
    /// term of the render's error estimate; +inf where its samples cannot tell.
    Variance,
}

impl Aov {
    pub const ALL: [Aov; 7] = [
        Aov::Albedo,
        Aov::Normal,
        Aov::Depth,
        Aov::Position,
        Aov::Primitive,
        Aov::Spp,
        Aov::Variance,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Position => "position",
            Aov::Primitive => "primitive",
            Aov::Spp => "spp",
            Aov::Variance => "variance",
        }
    }

    pub fn parse(name: &str) -> Result<Aov, String> {
        let name = name.trim();
        Aov::ALL
            .into_iter()
            .find(|a| a.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                format!(
                    "unknown output layer {name:?}: expected {}",
                    Aov::ALL.map(Aov::name).join(", ")
                )
            })
    }

    /// `albedo,normal,depth`: the layers in the order given, each once.
    pub fn parse_list(text: &str) -> Result<Vec<Aov>, String> {
        let mut out = Vec::new();
        for name in text.split(',') {
            let aov = Aov::parse(name)?;
            if out.contains(&aov) {
                return Err(format!("output layer {:?} is asked for twice", aov.name()));
            }
            out.push(aov);
        }
        Ok(out)
    }

    /// The shader feature that sums a first-hit layer; `None` for the layers that follow
    /// from the beauty's sums.
    pub fn feature(self) -> Option<Feature> {
        match self {
            Aov::Albedo => Some(Feature::AovAlbedo),
            Aov::Normal => Some(Feature::AovNormal),
            Aov::Depth => Some(Feature::AovDepth),
            Aov::Position => Some(Feature::AovPosition),
            Aov::Primitive => Some(Feature::AovPrimitive),
            Aov::Spp | Aov::Variance => None,
        }
    }

    /// Whether an 8-bit PNG can hold the layer (colours and counts; not signed or
    /// unbounded values, nor ids).
    pub fn fits_png(self) -> bool {
        matches!(self, Aov::Albedo | Aov::Spp)
    }
}

/// The shader features that sum `aovs`' first-hit layers.
pub fn features(aovs: &[Aov]) -> Features {
    aovs.iter().filter_map(|a| a.feature()).collect()
}

/// The first-hit layers' per-pixel sums as read back (`None`: not rendered). Each vector's
/// last component counts the samples that hit.
#[derive(Debug, Clone, Default)]
pub struct LayerSums {
    pub albedo: Option<Vec<[f32; 4]>>,
    pub normal: Option<Vec<[f32; 4]>>,
    pub depth: Option<Vec<[f32; 2]>>,
    pub position: Option<Vec<[f32; 4]>>,
    /// 1 + the id, 0 where no sample hit.
    pub primitive: Option<Vec<u32>>,
}

/// Mean of `sum[..N-1]` over `sum[N-1]` hits, `empty` with none.
fn mean_over_hits<const N: usize>(sum: &[f32; N], empty: f32) -> impl Iterator<Item = f32> {
    let hits = sum[N - 1];
    sum[..N - 1]
        .iter()
        .map(move |&s| if hits > 0.0 { s / hits } else { empty })
}

/// Interleaved `pixels` as one planar channel per component.
fn planar(pixels: impl Iterator<Item = f32>, count: usize, names: &[&'static str]) -> Vec<Channel> {
    let mut planes: Vec<Vec<f32>> = vec![Vec::new(); names.len()];
    for (i, v) in pixels.enumerate() {
        planes[i % names.len()].push(v);
    }
    debug_assert!(planes.iter().all(|p| p.len() == count));
    names
        .iter()
        .zip(planes)
        .map(|(name, p)| Channel {
            name,
            samples: Samples::F32(p),
        })
        .collect()
}

/// Layer `aov` of `acc`, named after it. `render_origin` (the scene's) takes positions
/// back to world space. `None` when the render did not sum a first-hit layer.
pub fn layer(acc: &Accumulation, aov: Aov, render_origin: DVec3) -> Option<Layer> {
    let sums = &acc.layers;
    let n = acc.sum.len();
    let channels = match aov {
        Aov::Albedo => planar(
            sums.albedo
                .as_ref()?
                .iter()
                .flat_map(|s| mean_over_hits(s, 0.0)),
            n,
            &["R", "G", "B"],
        ),
        Aov::Normal => planar(
            sums.normal
                .as_ref()?
                .iter()
                .flat_map(|s| mean_over_hits(s, 0.0)),
            n,
            &["X", "Y", "Z"],
        ),
        Aov::Depth => planar(
            sums.depth
                .as_ref()?
                .iter()
                .flat_map(|s| mean_over_hits(s, f32::INFINITY)),
            n,
            &["Z"],
        ),
        Aov::Position => {
            // The mean in render space, moved to world space in f64.
            let world = sums.position.as_ref()?.iter().flat_map(|&[x, y, z, hits]| {
                if hits > 0.0 {
                    let mean = DVec3::new(x as f64, y as f64, z as f64) / hits as f64;
                    (mean + render_origin).as_vec3().to_array()
                } else {
                    [0.0; 3]
                }
            });
            planar(world, n, &["X", "Y", "Z"])
        }
        Aov::Primitive => vec![Channel {
            name: "id",
            samples: Samples::U32(
                sums.primitive
                    .as_ref()?
                    .iter()
                    .map(|&p| p.wrapping_sub(1))
                    .collect(),
            ),
        }],
        Aov::Spp => vec![Channel {
            name: "count",
            samples: Samples::F32(acc.sum.iter().map(|s| s[3]).collect()),
        }],
        Aov::Variance => vec![Channel {
            name: "V",
            samples: Samples::F32(
                acc.sum
                    .iter()
                    .zip(&acc.sum_sq)
                    .zip(&acc.sum_odd)
                    .map(|((s, q), o)| {
                        pixel_variance(s, q, o, acc.sequence).map_or(f32::INFINITY, |v| v as f32)
                    })
                    .collect(),
            ),
        }],
    };
    Some(Layer {
        name: aov.name().into(),
        channels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_in_order_and_refuse_repeats_and_unknown_names() {
        assert_eq!(
            Aov::parse_list("depth, Albedo,spp").unwrap(),
            vec![Aov::Depth, Aov::Albedo, Aov::Spp]
        );
        assert!(
            Aov::parse_list("albedo,albedo")
                .unwrap_err()
                .contains("twice")
        );
        let e = Aov::parse_list("albedo,colour").unwrap_err();
        assert!(e.contains("\"colour\"") && e.contains("variance"), "{e}");
    }

    #[test]
    fn a_mean_over_no_hits_is_the_empty_value() {
        assert_eq!(
            mean_over_hits(&[2.0, 4.0, 6.0, 2.0], 0.0).collect::<Vec<_>>(),
            [1.0, 2.0, 3.0]
        );
        assert_eq!(
            mean_over_hits(&[0.0, 0.0], f32::INFINITY).collect::<Vec<_>>(),
            [f32::INFINITY]
        );
    }
}
