//! The benchmark rays, defined by formula so a peer (Embree) can trace the very same ones:
//! the documented camera of our peers notes, shadow rays from its hits, and diffuse bounce
//! rays from its hits. All in world space, unit directions, so t is a distance.

use crate::gpu::layout::{GpuHit, GpuRay, NONE};
use glam::DVec3;

/// The documented camera, framed on a mesh's vertex bounding box.
///
/// `c` = box centre, `diag` = box diagonal; eye = c + (0, 0.25·diag, 1.2·diag), looking at
/// c, up +y, vertical field of view 40°, square image. Pixel (i, j) (column left→right, row
/// top→bottom) gets the ray through its centre.
#[derive(Debug, Clone, Copy)]
pub struct DocumentedCamera {
    pub centre: DVec3,
    pub diag: f64,
    pub eye: DVec3,
    w: DVec3,
    u: DVec3,
    v: DVec3,
    tan_half_fov: f64,
}

impl DocumentedCamera {
    pub fn new(min: DVec3, max: DVec3) -> DocumentedCamera {
        let centre = 0.5 * (min + max);
        let diag = (max - min).length();
        let eye = centre + DVec3::new(0.0, 0.25 * diag, 1.2 * diag);
        let w = (centre - eye).normalize();
        let u = w.cross(DVec3::Y).normalize();
        DocumentedCamera {
            centre,
            diag,
            eye,
            w,
            u,
            v: u.cross(w),
            tan_half_fov: 20f64.to_radians().tan(),
        }
    }

    /// Where the shadow rays aim: c + (0.6, 1.5, 0.8)·diag.
    pub fn light(&self) -> DVec3 {
        self.centre + DVec3::new(0.6, 1.5, 0.8) * self.diag
    }

    /// `size`² camera rays in row-major pixel order, t in [0, f32::MAX].
    pub fn rays(&self, size: u32) -> Vec<GpuRay> {
        let n = size as f64;
        let mut rays = Vec::with_capacity((size * size) as usize);
        for j in 0..size {
            for i in 0..size {
                let sx = (2.0 * (i as f64 + 0.5) / n - 1.0) * self.tan_half_fov;
                let sy = (1.0 - 2.0 * (j as f64 + 0.5) / n) * self.tan_half_fov;
                let d = (self.w + sx * self.u + sy * self.v).normalize();
                rays.push(ray(self.eye, d, f64::from(f32::MAX)));
            }
        }
        rays
    }
}

fn ray(origin: DVec3, direction: DVec3, t_max: f64) -> GpuRay {
    GpuRay {
        origin: origin.as_vec3().to_array(),
        t_min: 0.0,
        direction: direction.as_vec3().to_array(),
        t_max: t_max as f32,
    }
}

/// The hit point and the geometric normal turned to face `toward`, in f64.
fn hit_frame(r: &GpuRay, h: &GpuHit, toward: impl Fn(DVec3) -> DVec3) -> (DVec3, DVec3) {
    let o = glam::Vec3::from_array(r.origin).as_dvec3();
    let d = glam::Vec3::from_array(r.direction).as_dvec3();
    let p = o + d * h.t as f64;
    let n = glam::Vec3::from_array(h.normal).as_dvec3().normalize();
    let n = if n.dot(toward(p)) < 0.0 { -n } else { n };
    (p, n)
}

/// One shadow ray per camera hit (misses give none), toward [`DocumentedCamera::light`]:
/// from the hit moved 1e-4·diag along the normal turned to the light, t up to 1 − 1e-4 of
/// the distance to it.
pub fn shadow_rays(camera: &DocumentedCamera, rays: &[GpuRay], hits: &[GpuHit]) -> Vec<GpuRay> {
    let light = camera.light();
    rays.iter()
        .zip(hits)
        .filter(|(_, h)| h.prim != NONE)
        .map(|(r, h)| {
            let (p, n) = hit_frame(r, h, |p| light - p);
            let o = p + n * (1e-4 * camera.diag);
            let to_light = light - o;
            let dist = to_light.length();
            ray(o, to_light / dist, dist * (1.0 - 1e-4))
        })
        .collect()
}

/// One diffuse bounce ray per camera hit (misses give none): cosine-distributed about the
/// normal turned toward the camera, from the hit moved 1e-4·diag along it, t unbounded.
/// The incoherent rays of a path tracer's second bounce; the random numbers come from a
/// hash of the ray's index, so the set is the same on every run.
pub fn bounce_rays(camera: &DocumentedCamera, rays: &[GpuRay], hits: &[GpuHit]) -> Vec<GpuRay> {
    let eye = camera.eye;
    rays.iter()
        .zip(hits)
        .enumerate()
        .filter(|(_, (_, h))| h.prim != NONE)
        .map(|(i, (r, h))| {
            let (p, n) = hit_frame(r, h, |p| eye - p);
            let (u1, u2) = (unit(hash(2 * i as u64)), unit(hash(2 * i as u64 + 1)));
            // Malley: a uniform disk point lifted to the hemisphere.
            let (radius, phi) = (u1.sqrt(), 2.0 * std::f64::consts::PI * u2);
            let (t, b) = orthonormal(n);
            let d = (radius * phi.cos()) * t
                + (radius * phi.sin()) * b
                + (1.0 - u1).max(0.0).sqrt() * n;
            ray(
                p + n * (1e-4 * camera.diag),
                d.normalize(),
                f64::from(f32::MAX),
            )
        })
        .collect()
}

/// splitmix64's finaliser: a well-mixed 64-bit hash.
fn hash(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The top 53 bits as a number in [0, 1).
fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Two unit vectors completing `n` to an orthonormal basis (Duff et al., JCGT 6(1) 2017).
fn orthonormal(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// Hits and the sum of their t, in f64: the check values of a ray set.
pub fn check_values(hits: &[GpuHit]) -> (usize, f64) {
    hits.iter()
        .filter(|h| h.prim != NONE)
        .fold((0, 0.0), |(n, s), h| (n + 1, s + h.t as f64))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_rays_are_unit_and_centred() {
        let cam = DocumentedCamera::new(DVec3::splat(-1.0), DVec3::splat(1.0));
        let rays = cam.rays(4);
        assert_eq!(rays.len(), 16);
        for r in &rays {
            let d = glam::Vec3::from_array(r.direction);
            assert!((d.length() - 1.0).abs() < 1e-6);
        }
        // The four centre pixels straddle the view axis symmetrically.
        let axis = cam.w.as_vec3();
        let centre: glam::Vec3 = [5, 6, 9, 10]
            .iter()
            .map(|&k| glam::Vec3::from_array(rays[k].direction))
            .sum();
        assert!(centre.normalize().dot(axis) > 0.999_999);
        // Row 0 looks up, column 0 looks left.
        assert!(rays[0].direction[1] > rays[15].direction[1]);
    }

    #[test]
    fn bounce_rays_leave_the_side_facing_the_camera() {
        let cam = DocumentedCamera::new(DVec3::splat(-1.0), DVec3::splat(1.0));
        let r = ray(cam.eye, (cam.centre - cam.eye).normalize(), 1e30);
        let facing_away = GpuHit {
            t: 1.0,
            prim: 0,
            uv: [0.0; 2],
            normal: (cam.centre - cam.eye).normalize().as_vec3().to_array(),
            _pad: 0.0,
        };
        let hits = vec![facing_away; 64];
        let rays = vec![r; 64];
        for b in bounce_rays(&cam, &rays, &hits) {
            let d = glam::Vec3::from_array(b.direction);
            assert!(d.dot(-glam::Vec3::from_array(facing_away.normal)) > 0.0);
        }
        assert_eq!(shadow_rays(&cam, &rays, &hits).len(), 64);
    }
}
