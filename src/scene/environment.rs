//! The environment image: an equirectangular HDR picture of the radiance arriving from
//! every direction no surface blocks (`[environment] image`), decoded once.

use glam::DVec3;
use std::path::{Path, PathBuf};

/// Largest environment image accepted, in texels (8192 × 4096): its radiance and sampling
/// tables take 16 bytes a texel, and the device's binding limit is checked again at upload.
pub const MAX_ENVIRONMENT_TEXELS: usize = 8192 * 4096;

/// Texel (column i, row j) covers φ ∈ 2π·[i, i+1)/width and θ ∈ π·[j, j+1)/height, where θ
/// is the angle from +y and φ the angle from −z towards +x (Mitsuba 3's `envmap` directions,
/// though its rows run pole to pole), after the image is turned by `rotation_deg` about +y.
/// Radiance is read bilinearly between texel centres, wrapping in φ and clamped at the poles.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Linear RGB radiance, row by row from the top (θ = 0), already times the intensity.
    pub radiance: Vec<[f32; 3]>,
    pub rotation_deg: f32,
}

impl Environment {
    /// Decodes an `.exr` or Radiance `.hdr` file; every texel must be finite and ≥ 0.
    /// Errors are one line naming what is wrong (the caller adds the file and position).
    pub fn decode(
        path: &Path,
        bytes: &[u8],
        intensity: f32,
        rotation_deg: f32,
    ) -> Result<Environment, String> {
        let format = image::guess_format(bytes)
            .map_err(|_| "not an EXR or Radiance HDR image".to_string())?;
        if !matches!(
            format,
            image::ImageFormat::OpenExr | image::ImageFormat::Hdr
        ) {
            return Err(format!(
                "is a {format:?} image; an environment needs linear HDR radiance (.exr or .hdr)"
            ));
        }
        let decoded = image::load_from_memory_with_format(bytes, format)
            .map_err(|e| format!("not a readable {format:?} image: {e}"))?
            .to_rgb32f();
        let (width, height) = decoded.dimensions();
        if (width as usize) * (height as usize) > MAX_ENVIRONMENT_TEXELS {
            return Err(format!(
                "{width}×{height} is past the {MAX_ENVIRONMENT_TEXELS} texels an environment may have (8192×4096)"
            ));
        }
        let mut radiance = Vec::with_capacity(width as usize * height as usize);
        for (x, y, p) in decoded.enumerate_pixels() {
            let c = p.0.map(|v| v * intensity);
            if let Some(bad) = c.iter().find(|v| !v.is_finite() || **v < 0.0) {
                return Err(format!(
                    "texel ({x}, {y}) is {bad} (times the intensity); radiance must be finite and ≥ 0"
                ));
            }
            if c.iter().any(|&v| v as f64 > super::MAX_SAMPLE_VALUE) {
                return Err(format!(
                    "texel ({x}, {y}) is past {:e} (times the intensity), the brightest value a sample may carry",
                    super::MAX_SAMPLE_VALUE
                ));
            }
            radiance.push(c);
        }
        Ok(Environment {
            path: path.to_path_buf(),
            width,
            height,
            radiance,
            rotation_deg,
        })
    }

    /// The image coordinates (u, v) ∈ [0, 1]² of the world direction `d` (unit).
    pub fn uv(&self, d: DVec3) -> (f64, f64) {
        let (s, c) = (self.rotation_deg as f64).to_radians().sin_cos();
        // The image frame: d turned back by the rotation about +y.
        let local = DVec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z);
        let u = (local.x.atan2(-local.z) / std::f64::consts::TAU).rem_euclid(1.0);
        let v = local.y.clamp(-1.0, 1.0).acos() / std::f64::consts::PI;
        (u, v)
    }

    fn texel_radiance(&self, i: usize, j: usize) -> DVec3 {
        DVec3::from(self.radiance[j * self.width as usize + i].map(f64::from))
    }

    /// The radiance arriving from the world direction `d` (unit): the four nearest texel
    /// centres blended.
    pub fn radiance_from(&self, d: DVec3) -> DVec3 {
        let (w, h) = (self.width as i64, self.height as i64);
        let (u, v) = self.uv(d);
        let (x, y) = (u * w as f64 - 0.5, v * h as f64 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let column = |k: i64| (k.rem_euclid(w)) as usize;
        let row = |k: i64| k.clamp(0, h - 1) as usize;
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self
            .texel_radiance(column(x0), row(y0))
            .lerp(self.texel_radiance(column(x0 + 1), row(y0)), fx);
        let bottom = self
            .texel_radiance(column(x0), row(y0 + 1))
            .lerp(self.texel_radiance(column(x0 + 1), row(y0 + 1)), fx);
        top.lerp(bottom, fy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An EXR of `texels` (rows from the top) in memory.
    fn exr(width: u32, height: u32, texels: &[[f32; 3]]) -> Vec<u8> {
        let image = image::Rgb32FImage::from_fn(width, height, |i, j| {
            image::Rgb(texels[(j * width + i) as usize])
        });
        let mut bytes = std::io::Cursor::new(Vec::new());
        image
            .write_to(&mut bytes, image::ImageFormat::OpenExr)
            .unwrap();
        bytes.into_inner()
    }

    #[test]
    fn texels_are_read_row_by_row_from_the_top_and_scaled() {
        let texels: Vec<[f32; 3]> = (0..6).map(|k| [k as f32, 0.5, 2.0]).collect();
        let env = Environment::decode(Path::new("t.exr"), &exr(3, 2, &texels), 2.0, 0.0).unwrap();
        assert_eq!((env.width, env.height), (3, 2));
        assert_eq!(env.radiance[4], [8.0, 1.0, 4.0]);
        // Columns start at −z and run towards +x; straight up is the top row.
        assert_eq!(env.uv(DVec3::NEG_Z), (0.0, 0.5));
        assert_eq!(env.uv(DVec3::X), (0.25, 0.5));
        let up = env.radiance_from(DVec3::Y);
        assert!((up.y - 1.0).abs() < 1e-12, "{up}");
    }

    #[test]
    fn bad_texels_and_non_hdr_files_are_refused() {
        let nan = exr(2, 1, &[[1.0, f32::NAN, 1.0], [1.0, 1.0, 1.0]]);
        let e = Environment::decode(Path::new("t.exr"), &nan, 1.0, 0.0).unwrap_err();
        assert!(e.contains("texel (0, 0) is NaN"), "{e}");
        let negative = exr(2, 1, &[[1.0, 1.0, 1.0], [1.0, 1.0, -0.5]]);
        let e = Environment::decode(Path::new("t.exr"), &negative, 1.0, 0.0).unwrap_err();
        assert!(e.contains("texel (1, 0) is -0.5"), "{e}");
        let mut png = std::io::Cursor::new(Vec::new());
        image::RgbImage::new(2, 2)
            .write_to(&mut png, image::ImageFormat::Png)
            .unwrap();
        let e = Environment::decode(Path::new("t.png"), png.get_ref(), 1.0, 0.0).unwrap_err();
        assert!(
            e.contains("is a Png image; an environment needs linear HDR"),
            "{e}"
        );
    }
}
