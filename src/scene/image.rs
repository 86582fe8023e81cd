//! Image textures: a PNG/JPEG file decoded once into a full mip chain of 8-bit RGBA levels.
//!
//! Colour images are stored sRGB-encoded (the shader decodes each texel to linear before it
//! filters), but every level below the first is averaged in *linear* light: averaging the
//! encoded values would darken each level (a black-and-white checker would fade to sRGB
//! 0.5 = linear 0.21 instead of linear 0.5). Normal maps and other data images are linear
//! throughout.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// How an image's 8-bit values map to the numbers shading uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ColorSpace {
    /// Colour pictures (the usual PNG/JPEG): decoded with the sRGB transfer curve.
    Srgb,
    /// Data (normal maps, masks): value / 255.
    Linear,
}

/// One decoded image with its mip chain; level 0 is the file (or its `max_size`-limited
/// reduction), each next level half the size (rounded down, at least 1) down to 1×1.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub path: PathBuf,
    pub color_space: ColorSpace,
    /// The `max_size` it was loaded with.
    pub max_size: Option<u32>,
    /// (width, height, RGBA8 texels row by row, top row first) per level.
    pub levels: Vec<MipLevel>,
}

/// One level of a mip chain.
#[derive(Debug, Clone, PartialEq)]
pub struct MipLevel {
    pub width: u32,
    pub height: u32,
    /// RGBA8 texels, row by row from the top.
    pub texels: Vec<[u8; 4]>,
}

impl Image {
    /// Decodes the bytes of the file `path` and builds its mip chain; with `max_size`,
    /// levels larger than it along either side are dropped (the image-resolution limit a
    /// scene may impose). The caller reads the file: the scene loader hashes its bytes.
    pub fn decode(
        path: &Path,
        bytes: &[u8],
        color_space: ColorSpace,
        max_size: Option<u32>,
    ) -> Result<Image> {
        let decoded = image::load_from_memory(bytes).map_err(|e| Error::Asset {
            path: path.to_path_buf(),
            message: format!("not a readable PNG/JPEG image: {e}"),
        })?;
        let rgba = decoded.to_rgba8();
        let (width, height) = rgba.dimensions();
        let base = MipLevel {
            width,
            height,
            texels: rgba.pixels().map(|p| p.0).collect(),
        };
        Image::from_level(path, base, color_space, max_size)
    }

    /// An image from its decoded full-resolution texels (`path` names where they came
    /// from, for errors and for sharing), with its mip chain as [`Image::decode`] builds it.
    pub fn from_level(
        path: &Path,
        base: MipLevel,
        color_space: ColorSpace,
        max_size: Option<u32>,
    ) -> Result<Image> {
        let (width, height) = (base.width, base.height);
        let side = super::MAX_IMAGE_SIDE;
        // With a max_size the larger levels are dropped below, so only its own bound counts.
        if max_size.is_none_or(|m| m > side) && (width > side || height > side) {
            return Err(Error::Asset {
                path: path.to_path_buf(),
                message: format!(
                    "{width}×{height} is larger than {side} texels on a side; scale it down or set the texture's max_size"
                ),
            });
        }
        let mut levels = mip_chain(base, color_space);
        if let Some(limit) = max_size {
            let keep_from = levels
                .iter()
                .position(|l| l.width <= limit && l.height <= limit)
                .unwrap_or(levels.len() - 1);
            levels.drain(..keep_from);
        }
        Ok(Image {
            path: path.to_path_buf(),
            color_space,
            max_size,
            levels,
        })
    }

    /// Texels over all levels (the GPU buffer holds them all).
    pub fn texel_count(&self) -> usize {
        self.levels.iter().map(|l| l.texels.len()).sum()
    }
}

/// The sRGB transfer curve (IEC 61966-2-1), value in [0, 1].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Its inverse.
pub fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The full chain down to 1×1. Each texel of a level is the mean of the (up to) 2×2 texels
/// it covers in the level above, in linear light; alpha is averaged as is.
pub fn mip_chain(base: MipLevel, color_space: ColorSpace) -> Vec<MipLevel> {
    let decode = |v: u8| {
        let x = v as f32 / 255.0;
        match color_space {
            ColorSpace::Srgb => srgb_to_linear(x),
            ColorSpace::Linear => x,
        }
    };
    let encode = |x: f32| {
        let y = match color_space {
            ColorSpace::Srgb => linear_to_srgb(x.clamp(0.0, 1.0)),
            ColorSpace::Linear => x.clamp(0.0, 1.0),
        };
        (y * 255.0 + 0.5) as u8
    };
    let mut levels = vec![base];
    loop {
        let above = levels.last().expect("the chain starts with the base");
        if above.width == 1 && above.height == 1 {
            return levels;
        }
        let (w, h) = ((above.width / 2).max(1), (above.height / 2).max(1));
        let mut texels = Vec::with_capacity((w * h) as usize);
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0.0f32; 4];
                let xs = (2 * x).min(above.width - 1)..=(2 * x + 1).min(above.width - 1);
                let ys = (2 * y).min(above.height - 1)..=(2 * y + 1).min(above.height - 1);
                let mut n = 0.0;
                for sy in ys {
                    for sx in xs.clone() {
                        let t = above.texels[(sy * above.width + sx) as usize];
                        for c in 0..3 {
                            sum[c] += decode(t[c]);
                        }
                        sum[3] += t[3] as f32 / 255.0;
                        n += 1.0;
                    }
                }
                texels.push([
                    encode(sum[0] / n),
                    encode(sum[1] / n),
                    encode(sum[2] / n),
                    ((sum[3] / n).clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
                ]);
            }
        }
        levels.push(MipLevel {
            width: w,
            height: h,
            texels,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(side: u32) -> MipLevel {
        let texels = (0..side * side)
            .map(|i| {
                let v = if (i % side + i / side).is_multiple_of(2) {
                    255
                } else {
                    0
                };
                [v, v, v, 255]
            })
            .collect();
        MipLevel {
            width: side,
            height: side,
            texels,
        }
    }

    #[test]
    fn chain_halves_to_one_texel() {
        let chain = mip_chain(checker(8), ColorSpace::Srgb);
        let sides: Vec<_> = chain.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sides, [(8, 8), (4, 4), (2, 2), (1, 1)]);
        let odd = mip_chain(
            MipLevel {
                width: 5,
                height: 2,
                texels: vec![[9; 4]; 10],
            },
            ColorSpace::Linear,
        );
        let sides: Vec<_> = odd.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sides, [(5, 2), (2, 1), (1, 1)]);
        assert!(odd.iter().all(|l| l.texels.iter().all(|t| *t == [9; 4])));
    }

    #[test]
    fn srgb_levels_average_in_linear_light() {
        // A black/white checker averages to linear 0.5, which sRGB encodes as 188, not 128.
        let chain = mip_chain(checker(4), ColorSpace::Srgb);
        assert!(
            chain[1].texels.iter().all(|t| t[0] == 188),
            "{:?}",
            chain[1]
        );
        let data = mip_chain(checker(4), ColorSpace::Linear);
        assert!(data[1].texels.iter().all(|t| t[0] == 128), "{:?}", data[1]);
    }

    #[test]
    fn srgb_curve_round_trips() {
        for i in 0..=255 {
            let x = i as f32 / 255.0;
            let back = linear_to_srgb(srgb_to_linear(x));
            assert!((back - x).abs() < 1e-5, "{i}: {back}");
        }
    }
}
