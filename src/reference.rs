//! A double-precision CPU ray caster over the same scene: the oracle the tests hold the GPU
//! traversal to, and a brute-force check of the BVH. Primitive ids match the GPU's: shapes
//! in scene order, then triangles in mesh order; then every instance's triangles, moved to
//! their place (the GPU names those by the mesh's own triangle, shared by its instances).

use crate::gpu::GpuScene;
use crate::gpu::layout::{INSTANCE_REF_BIT, SHAPE_REF_BIT};
use crate::scene::{Scene, ShapeKind};
use glam::{DAffine3, DVec3};

/// A hit found by the oracle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefHit {
    pub t: f64,
    pub prim: u32,
    /// Geometric normal, world space, unit length.
    pub normal: DVec3,
}

struct RefShape {
    kind: ShapeKind,
    object_from_render: DAffine3,
}

/// The scene's primitives in f64.
pub struct Oracle {
    /// The scene's render origin: rays come in world space and are moved by it.
    origin: DVec3,
    shapes: Vec<RefShape>,
    triangles: Vec<[DVec3; 3]>,
    /// Instance k's triangles are `triangles[instance_ranges[k]]`.
    instance_ranges: Vec<std::ops::Range<usize>>,
    /// The GPU's id of each triangle (its index in the triangle buffer).
    gpu_triangle_ids: Vec<u32>,
}

impl Oracle {
    pub fn new(scene: &Scene) -> Oracle {
        let shapes = scene
            .shapes
            .iter()
            .map(|s| RefShape {
                kind: s.kind,
                object_from_render: s.render_from_object.inverse(),
            })
            .collect();
        let mut triangles: Vec<[DVec3; 3]> = scene
            .meshes
            .iter()
            .flat_map(|m| {
                m.triangles
                    .iter()
                    .map(|t| t.map(|i| m.positions[i as usize].as_dvec3()))
            })
            .collect();
        let mut gpu_triangle_ids: Vec<u32> = (0..triangles.len() as u32).collect();
        let mut mesh_starts = Vec::new();
        let mut next = triangles.len() as u32;
        for m in &scene.instanced_meshes {
            mesh_starts.push(next);
            next += m.triangles.len() as u32;
        }
        let mut instance_ranges = Vec::new();
        for inst in &scene.mesh_instances {
            let m = &scene.instanced_meshes[inst.mesh as usize];
            let start = triangles.len();
            let first = mesh_starts[inst.mesh as usize];
            gpu_triangle_ids.extend(first..first + m.triangles.len() as u32);
            // A mirroring placement keeps each face's outward side (docs/scene-format.md,
            // `scale`): the winding is turned back, as for a mesh placed once.
            let mirrored = inst.render_from_object.matrix3.determinant() < 0.0;
            triangles.extend(m.triangles.iter().map(|&[a, b, c]| {
                let order = if mirrored { [a, c, b] } else { [a, b, c] };
                order.map(|i| {
                    inst.render_from_object
                        .transform_point3(m.positions[i as usize].as_dvec3())
                })
            }));
            instance_ranges.push(start..triangles.len());
        }
        Oracle {
            origin: scene.render_origin,
            shapes,
            triangles,
            instance_ranges,
            gpu_triangle_ids,
        }
    }

    /// The id the GPU's trace API reports for oracle primitive `prim`: the same, except
    /// that all instances of a mesh triangle share the mesh triangle's id.
    pub fn gpu_prim(&self, prim: u32) -> u32 {
        match (prim as usize).checked_sub(self.shapes.len()) {
            Some(t) => self.shapes.len() as u32 + self.gpu_triangle_ids[t],
            None => prim,
        }
    }

    pub fn primitive_count(&self) -> usize {
        self.shapes.len() + self.triangles.len()
    }

    /// Ray (origin in world space) against primitive `prim`: the nearest t in
    /// (t_min, t_max), if any.
    pub fn intersect(
        &self,
        prim: u32,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<RefHit> {
        self.intersect_render(prim, o - self.origin, d, t_min, t_max)
    }

    /// As [`Oracle::intersect`], the origin already in render space.
    fn intersect_render(
        &self,
        prim: u32,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<RefHit> {
        let p = prim as usize;
        if p < self.shapes.len() {
            let s = &self.shapes[p];
            let ol = s.object_from_render.transform_point3(o);
            let dl = s.object_from_render.transform_vector3(d);
            let (t, n) = match s.kind {
                ShapeKind::Sphere => sphere(ol, dl, t_min, t_max)?,
                ShapeKind::Box => unit_box(ol, dl, t_min, t_max)?,
                ShapeKind::Plane => plane(ol, dl, t_min, t_max)?,
                ShapeKind::Quad => quad(ol, dl, t_min, t_max)?,
                ShapeKind::Torus { minor_radius } => {
                    torus(ol, dl, minor_radius as f64, t_min, t_max)?
                }
            };
            let normal = (s.object_from_render.matrix3.transpose() * n).normalize();
            Some(RefHit { t, prim, normal })
        } else {
            let [a, b, c] = self.triangles[p - self.shapes.len()];
            let t = triangle(a, b, c, o, d, t_min, t_max)?;
            Some(RefHit {
                t,
                prim,
                normal: (b - a).cross(c - a).normalize(),
            })
        }
    }

    /// Closest hit by testing every primitive.
    pub fn closest_brute_force(
        &self,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<RefHit> {
        let mut best: Option<RefHit> = None;
        for prim in 0..self.primitive_count() as u32 {
            let limit = best.map_or(t_max, |h| h.t);
            if let Some(h) = self.intersect(prim, o, d, t_min, limit) {
                best = Some(h);
            }
        }
        best
    }

    /// Closest hit through the flattened binary BVH of `gpu` (same tree the shader walks).
    pub fn closest_bvh(
        &self,
        gpu: &GpuScene,
        o: DVec3,
        d: DVec3,
        t_min: f64,
        t_max: f64,
    ) -> Option<RefHit> {
        let o = o - self.origin;
        let mut best: Option<RefHit> = None;
        let consider = |prim: u32, best: &mut Option<RefHit>| {
            let limit = best.map_or(t_max, |h| h.t);
            if let Some(h) = self.intersect_render(prim, o, d, t_min, limit) {
                *best = Some(h);
            }
        };
        let id_of = |r: u32| {
            if r & SHAPE_REF_BIT != 0 {
                gpu.shapes[(r & !SHAPE_REF_BIT) as usize].id
            } else {
                self.shapes.len() as u32 + r
            }
        };
        assert!(
            gpu.wide_nodes.is_empty(),
            "closest_bvh walks the binary tree; this scene has the wide one"
        );
        let first_triangle = self.shapes.len();
        for plane in &gpu.shapes[gpu.bounded_shape_count as usize..] {
            consider(plane.id, &mut best);
        }
        if gpu.nodes.is_empty() {
            return best;
        }
        let inv = DVec3::ONE / d;
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let n = &gpu.nodes[i];
            let limit = best.map_or(t_max, |h| h.t);
            let lo = (DVec3::from_array(n.bounds_min.map(f64::from)) - o) * inv;
            let hi = (DVec3::from_array(n.bounds_max.map(f64::from)) - o) * inv;
            let t_near = lo.min(hi).max_element().max(t_min);
            let t_far = lo.max(hi).min_element().min(limit);
            // NaN (0 · inf on a slab boundary) counts as "maybe": never cull on it.
            if t_near > t_far {
                continue;
            }
            if n.count > 0 {
                for slot in n.left_or_first..n.left_or_first + n.count {
                    let r = gpu.prim_refs[slot as usize];
                    if r & SHAPE_REF_BIT == 0 && r & INSTANCE_REF_BIT != 0 {
                        // The instance's BLAS is checked by the brute-force test; here
                        // every one of its triangles is.
                        let range = &self.instance_ranges[(r & !INSTANCE_REF_BIT) as usize];
                        for t in range.clone() {
                            consider((first_triangle + t) as u32, &mut best);
                        }
                    } else {
                        consider(id_of(r), &mut best);
                    }
                }
            } else {
                stack.push(n.left_or_first as usize);
                stack.push(i + 1);
            }
        }
        best
    }
}

fn in_range(t: f64, t_min: f64, t_max: f64) -> bool {
    t > t_min && t < t_max
}

fn sphere(o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
    let a = d.dot(d);
    let b = o.dot(d);
    let c = o.dot(o) - 1.0;
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let q = -b - s.copysign(b);
    let (t0, t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q / a) };
    let (t0, t1) = (t0.min(t1), t0.max(t1));
    let t = [t0, t1].into_iter().find(|&t| in_range(t, t_min, t_max))?;
    Some((t, (o + t * d).normalize()))
}

fn unit_box(o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
    let inv = DVec3::ONE / d;
    let t0 = (DVec3::NEG_ONE - o) * inv;
    let t1 = (DVec3::ONE - o) * inv;
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    if near > far {
        return None;
    }
    let t = [near, far]
        .into_iter()
        .find(|&t| in_range(t, t_min, t_max))?;
    let p = o + t * d;
    let a = p.abs();
    let n = if a.x >= a.y && a.x >= a.z {
        DVec3::new(p.x.signum(), 0.0, 0.0)
    } else if a.y >= a.z {
        DVec3::new(0.0, p.y.signum(), 0.0)
    } else {
        DVec3::new(0.0, 0.0, p.z.signum())
    };
    Some((t, n))
}

fn plane(o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
    let t = -o.y / d.y;
    in_range(t, t_min, t_max).then_some((t, DVec3::Y))
}

fn quad(o: DVec3, d: DVec3, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
    let (t, n) = plane(o, d, t_min, t_max)?;
    let p = o + t * d;
    (p.x.abs() <= 1.0 && p.z.abs() <= 1.0).then_some((t, n))
}

/// Exact distance to the torus of major radius 1 and minor radius `r` about the y axis.
fn torus_distance(p: DVec3, r: f64) -> f64 {
    let ring = (p.x * p.x + p.z * p.z).sqrt() - 1.0;
    (ring * ring + p.y * p.y).sqrt() - r
}

/// Sphere tracing (Hart, "Sphere tracing", The Visual Computer 12(10), 1996) on the exact
/// distance in f64: a method independent of the shader's quartic root finder, so the two
/// cannot share a mistake. Steps are never longer than the distance to the surface, so
/// no crossing is skipped; grazing rays just take more steps.
fn torus(o: DVec3, d: DVec3, r: f64, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
    let len = d.length();
    let dn = d / len;
    // Start where the ray enters the bounding sphere (radius 1 + r), or at t_min.
    let b = o.dot(dn);
    let disc = (1.0 + r).powi(2) - (o - b * dn).length_squared();
    if disc < 0.0 {
        return None;
    }
    let (enter, exit) = (-b - disc.sqrt(), -b + disc.sqrt());
    let mut s = enter.max(t_min * len);
    let end = exit.min(t_max * len);
    for _ in 0..1_000_000 {
        if s > end {
            return None;
        }
        let dist = torus_distance(o + s * dn, r).abs();
        if dist < 1e-13 {
            let p = o + s * dn;
            let ring = DVec3::new(p.x, 0.0, p.z).normalize();
            return in_range(s / len, t_min, t_max).then(|| (s / len, (p - ring).normalize()));
        }
        s += dist;
    }
    None
}

/// Möller–Trumbore in f64 (exact enough as an oracle; edge-on rays are the tests' margin).
fn triangle(
    a: DVec3,
    b: DVec3,
    c: DVec3,
    o: DVec3,
    d: DVec3,
    t_min: f64,
    t_max: f64,
) -> Option<f64> {
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    if u < 0.0 || v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) / det;
    in_range(t, t_min, t_max).then_some(t)
}
