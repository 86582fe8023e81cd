//! Accumulation → image files. PNG is 8-bit sRGB (clamped), EXR linear float RGB. Every file
//! is written to a temporary name beside the target and renamed, so a crash never leaves a
//! half-written image.

use crate::error::{Error, Result};
use std::path::Path;

/// Linear → sRGB transfer function (IEC 61966-2-1).
pub fn linear_to_srgb(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.0031308 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// sRGB → linear, the inverse of [`linear_to_srgb`].
pub fn srgb_to_linear(x: f32) -> f32 {
    if x <= 0.04045 {
        x / 12.92
    } else {
        ((x + 0.055) / 1.055).powf(2.4)
    }
}

/// 8-bit sRGB pixels of a linear image.
pub fn to_srgb8(pixels: &[[f32; 3]]) -> Vec<u8> {
    pixels
        .iter()
        .flat_map(|p| p.map(|c| (linear_to_srgb(c) * 255.0 + 0.5) as u8))
        .collect()
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().ok_or_else(|| Error::Output {
        path: path.to_path_buf(),
        message: "not a file name".into(),
    })?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result =
        write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    // Whatever went wrong with the temporary file, the user asked for `path`: name it, and
    // report it as the output failure it is.
    result.map_err(|e| match e {
        Error::Io { source, .. } => Error::Output {
            path: path.to_path_buf(),
            message: format!("cannot write: {source}"),
        },
        Error::Output { message, .. } => Error::Output {
            path: path.to_path_buf(),
            message,
        },
        other => other,
    })
}

/// Checks, before any work starts, that every file a command will write can be written:
/// the name is a file name, not a folder; its folder exists and takes new files; and no two
/// outputs are the same file. `outputs` pairs each path with the option that named it.
/// A render that would fail only at the end is refused before it begins.
pub fn check_outputs(outputs: &[(&str, &Path)]) -> Result<()> {
    let mut seen: Vec<(&str, std::path::PathBuf)> = Vec::new();
    for &(option, path) in outputs {
        let fail = |message: String| Error::Output {
            path: path.to_path_buf(),
            message: format!("{option}: {message}"),
        };
        if path.is_dir() {
            return Err(fail("is a folder; expected a file name".into()));
        }
        let Some(name) = path.file_name() else {
            return Err(fail("not a file name".into()));
        };
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if dir.exists() && !dir.is_dir() {
            return Err(fail(format!("{} is a file, not a folder", dir.display())));
        }
        if !dir.is_dir() {
            return Err(fail(format!(
                "the folder {} does not exist (create it first)",
                dir.display()
            )));
        }
        // The only sure test of "may I create files here" is creating one.
        let probe = dir.join(format!(".prism-probe-{}", std::process::id()));
        match std::fs::File::create(&probe) {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => {
                return Err(fail(format!(
                    "cannot create files in {}: {e}",
                    dir.display()
                )));
            }
        }
        let canonical = std::fs::canonicalize(dir)
            .map_err(|e| fail(format!("{}: {e}", dir.display())))?
            .join(name);
        if let Some((other, _)) = seen.iter().find(|(_, p)| *p == canonical) {
            return Err(fail(format!(
                "{other} writes the same file; give each output its own name"
            )));
        }
        seen.push((option, canonical));
    }
    Ok(())
}

/// Writes a linear RGB image; the format follows the extension (.png or .exr).
pub fn write_image(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]]) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let encode_error = |e: image::ImageError| Error::Output {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    match ext.as_deref() {
        Some("png") => {
            let img =
                image::RgbImage::from_raw(width, height, to_srgb8(pixels)).ok_or_else(|| {
                    Error::Output {
                        path: path.to_path_buf(),
                        message: "pixel count does not match the image size".into(),
                    }
                })?;
            write_atomically(path, |tmp| {
                img.save_with_format(tmp, image::ImageFormat::Png)
                    .map_err(encode_error)
            })
        }
        // Through the layered writer (ZIP scanlines in increasing order), so the same
        // pixels always give the same bytes; the image crate's tiled writer stores its
        // tiles in the order its threads finish them.
        Some("exr") => write_exr_layers(path, width, height, &[Layer::beauty(pixels)]),
        _ => Err(Error::Usage(format!(
            "{}: unsupported output format: use a .png or .exr file name",
            path.display()
        ))),
    }
}

/// One channel of a layered image, planar (row by row).
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    pub name: &'static str,
    pub samples: Samples,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Samples {
    F32(Vec<f32>),
    /// Ids and counts that must stay exact (EXR's UINT channels).
    U32(Vec<u32>),
}

/// A named group of channels: in an EXR its channels are `name.channel` (OpenEXR's
/// multi-layer naming, which compositors read as layers), or bare for the unnamed layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    pub name: String,
    pub channels: Vec<Channel>,
}

impl Layer {
    /// The unnamed R, G, B layer of a linear image: what viewers show of a layered EXR.
    pub fn beauty(pixels: &[[f32; 3]]) -> Layer {
        let plane = |c: usize| Samples::F32(pixels.iter().map(|p| p[c]).collect());
        Layer {
            name: String::new(),
            channels: vec![
                Channel {
                    name: "R",
                    samples: plane(0),
                },
                Channel {
                    name: "G",
                    samples: plane(1),
                },
                Channel {
                    name: "B",
                    samples: plane(2),
                },
            ],
        }
    }
}

/// Writes `layers` as one single-part EXR (ZIP-compressed scan lines), atomically.
pub fn write_exr_layers(path: &Path, width: u32, height: u32, layers: &[Layer]) -> Result<()> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, SmallVec, WritableImage,
    };
    let pixels = width as usize * height as usize;
    let mut channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for layer in layers {
        for c in &layer.channels {
            let (samples, len) = match &c.samples {
                Samples::F32(v) => (FlatSamples::F32(v.clone()), v.len()),
                Samples::U32(v) => (FlatSamples::U32(v.clone()), v.len()),
            };
            if len != pixels {
                return Err(Error::Output {
                    path: path.to_path_buf(),
                    message: format!(
                        "layer {:?} channel {} has {len} values for {pixels} pixels",
                        layer.name, c.name
                    ),
                });
            }
            let name = match layer.name.as_str() {
                "" => c.name.to_string(),
                layer => format!("{layer}.{}", c.name),
            };
            channels.push(AnyChannel::new(name.as_str(), samples));
        }
    }
    let image = Image::from_encoded_channels(
        (width as usize, height as usize),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    write_atomically(path, |tmp| {
        image.write().to_file(tmp).map_err(|e| Error::Output {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    })
}

/// An EXR's channels by full name (`albedo.R`), planar, alphabetical as the file keeps them.
pub type NamedChannels = Vec<(String, Samples)>;

/// Width, height and every channel of an EXR's first layer.
pub fn read_exr_channels(path: &Path) -> Result<(u32, u32, NamedChannels)> {
    use exr::prelude::{FlatSamples, ReadChannels, ReadLayers, read};
    let fail = |e: exr::error::Error| Error::Asset {
        path: path.to_path_buf(),
        message: format!("cannot read the EXR file: {e}"),
    };
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(fail)?;
    let size = image.layer_data.size;
    let pixels = size.0 * size.1;
    let mut channels = Vec::new();
    for c in image.layer_data.channel_data.list {
        let samples = match c.sample_data {
            FlatSamples::F32(v) => Samples::F32(v),
            FlatSamples::U32(v) => Samples::U32(v),
            FlatSamples::F16(v) => Samples::F32(v.into_iter().map(f32::from).collect()),
        };
        let count = match &samples {
            Samples::F32(v) => v.len(),
            Samples::U32(v) => v.len(),
        };
        // Subsampled channels (chroma planes) hold fewer values than the image has pixels;
        // callers index every channel by pixel.
        if count != pixels {
            return Err(Error::Asset {
                path: path.to_path_buf(),
                message: format!(
                    "channel {} holds {count} values for {pixels} pixels (subsampled channels are not read)",
                    c.name
                ),
            });
        }
        channels.push((c.name.to_string(), samples));
    }
    Ok((size.0 as u32, size.1 as u32, channels))
}

/// Reads a PNG/JPEG (as sRGB) or EXR (as linear) image into linear RGB.
pub fn read_image(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let img = image::open(path).map_err(|e| Error::Asset {
        path: path.to_path_buf(),
        message: format!("cannot read the image: {e}"),
    })?;
    let linear = matches!(
        img,
        image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
    );
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    let pixels = rgb
        .pixels()
        .map(|p| if linear { p.0 } else { p.0.map(srgb_to_linear) })
        .collect();
    Ok((w, h, pixels))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Image-diff tests and caches compare files: the same pixels must give the same bytes
    /// however the writer's threads happen to finish, and read back bit for bit.
    #[test]
    fn the_same_pixels_always_give_the_same_exr_bytes() {
        let (w, h) = (512u32, 384u32);
        let pixels: Vec<[f32; 3]> = (0..w * h)
            .map(|i| {
                let x = (i.wrapping_mul(2_654_435_761) >> 8) as f32 / 16_777_216.0;
                [x, x * 0.5, (i % w) as f32 / w as f32]
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("prism-exr-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = |k: usize| dir.join(format!("{k}.exr"));
        let files: Vec<Vec<u8>> = (0..6)
            .map(|k| {
                write_image(&path(k), w, h, &pixels).unwrap();
                std::fs::read(path(k)).unwrap()
            })
            .collect();
        let (rw, rh, channels) = read_exr_channels(&path(0)).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert!(
            files.iter().all(|f| f == &files[0]),
            "EXR bytes differ between writes"
        );
        assert_eq!((rw, rh), (w, h));
        for (c, name) in ["R", "G", "B"].into_iter().enumerate() {
            let Some((_, Samples::F32(plane))) = channels.iter().find(|(n, _)| n == name) else {
                panic!("no f32 channel {name}")
            };
            assert!(
                plane
                    .iter()
                    .zip(&pixels)
                    .all(|(v, p)| v.to_bits() == p[c].to_bits())
            );
        }
    }
}
