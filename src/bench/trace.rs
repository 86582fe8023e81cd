//! `prism bench trace`: the documented camera's rays (and shadow and bounce rays from its
//! hits) through the `trace` API against whole meshes, in Mrays/s. The rays can be written
//! out so a peer traces exactly the same ones (bench/peers/embree_rays.py).

use super::rays::{DocumentedCamera, bounce_rays, check_values, shadow_rays};
use super::{BenchStep, median};
use crate::Prepared;
use crate::error::{Error, Result};
use crate::gpu::layout::GpuRay;
use crate::render::Gpu;
use crate::render::trace::Tracer;
use crate::scene::BvhKind;
use glam::DVec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One mesh to trace.
#[derive(Debug, Clone)]
pub struct TraceMesh {
    pub name: String,
    pub path: PathBuf,
}

/// A mesh's build figures.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MeshRow {
    pub mesh: String,
    /// The tree traced: "binary" or "wide".
    pub bvh: &'static str,
    pub triangles: usize,
    pub bvh_build_seconds: f64,
    pub sah_cost: f64,
    pub bvh_nodes: usize,
    pub bvh_depth: u32,
    pub gpu_scene_bytes: usize,
    pub bytes_per_triangle: f64,
}

/// One timed ray set.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TraceRow {
    pub mesh: String,
    pub bvh: &'static str,
    /// `camera`, `shadow` or `bounce`.
    pub rays: &'static str,
    /// `closest` or `any` (any hit, as for occlusion).
    pub query: &'static str,
    pub workgroup_size: u32,
    pub ray_count: usize,
    /// Median over the repeats of one `trace` call: rays up, dispatch, hits back.
    pub seconds: f64,
    pub mrays_per_s: f64,
    pub hits: usize,
    /// Sum of hit t (closest-hit queries; any-hit t is whichever hit was found first).
    pub sum_t: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct TraceReport {
    pub adapter: String,
    pub image_size: u32,
    pub repeats: usize,
    pub meshes: Vec<MeshRow>,
    pub rows: Vec<TraceRow>,
}

/// A scene holding just the mesh at `path`, in its own coordinates (the camera sits at the
/// world origin, so render space is world space).
pub fn mesh_scene(path: &Path) -> Result<crate::scene::Scene> {
    let absolute = std::fs::canonicalize(path).map_err(|e| Error::io(path, e))?;
    let file = absolute.to_string_lossy();
    if file.contains('\'') {
        return Err(Error::Usage(format!(
            "{}: a mesh path with a ' cannot go into the benchmark scene",
            absolute.display()
        )));
    }
    let text = format!(
        "[camera]\nposition = [0.0, 0.0, 0.0]\nlook_at = [0.0, 0.0, -1.0]\n\n\
         [[objects]]\ntype = \"mesh\"\nfile = '{file}'\n"
    );
    crate::scene::parse_str(&text, Path::new("<bench>"), Path::new("/"))
}

/// The vertex bounding box of all meshes, in world space.
pub fn mesh_bounds(scene: &crate::scene::Scene) -> (DVec3, DVec3) {
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for p in scene.meshes.iter().flat_map(|m| &m.positions) {
        let p = p.as_dvec3() + scene.render_origin;
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (lo, hi)
}

/// The ray sets of one mesh, in the order they are timed.
const SETS: [(&str, &str); 4] = [
    ("camera", "closest"),
    ("camera", "any"),
    ("shadow", "any"),
    ("bounce", "closest"),
];

/// The tree a prepared scene has (a wide request falls back to binary on a deep tree).
fn tree_of(prepared: &Prepared) -> BvhKind {
    if prepared.gpu.features.contains(crate::gpu::Feature::WideBvh) {
        BvhKind::Wide
    } else {
        BvhKind::Binary
    }
}

/// What [`run`] measures: the camera image's side (its square is the camera ray count),
/// the timed repeats, and the variants compared side by side.
pub struct TracePlan<'a> {
    pub size: u32,
    pub repeats: usize,
    pub workgroup_sizes: &'a [u32],
    pub bvh_kinds: &'a [BvhKind],
    /// Where to write the ray sets for the peer scripts.
    pub dump: Option<&'a Path>,
}

/// Traces every set `repeats` times (after one untimed call) for each workgroup size,
/// interleaved so drift on a busy machine hits every variant alike. With `dump`, writes
/// `NAME_SET.rays` (raw [`GpuRay`]s, little-endian) there for the peer scripts.
pub fn run(
    gpu: &Gpu,
    meshes: &[TraceMesh],
    plan: &TracePlan,
    progress: &mut dyn FnMut(BenchStep),
) -> Result<TraceReport> {
    let &TracePlan {
        size,
        repeats,
        workgroup_sizes,
        bvh_kinds,
        dump,
    } = plan;
    let mut report = TraceReport {
        adapter: gpu.adapter_name(),
        image_size: size,
        repeats,
        meshes: Vec::new(),
        rows: Vec::new(),
    };
    // Per mesh: each tree's build, then the untimed round and the repeats.
    let total = meshes.len() * (bvh_kinds.len() + repeats + 1);
    let mut done = 0;
    for mesh in meshes {
        let mut prepared_by_kind = Vec::new();
        for &kind in bvh_kinds {
            progress(BenchStep {
                done,
                total,
                what: &format!("{}: building the {} tree", mesh.name, kind.name()),
            });
            done += 1;
            let mut scene = mesh_scene(&mesh.path)?;
            scene.render.bvh = kind;
            let prepared = Prepared::new(scene);
            let stats = prepared.gpu.bvh_stats;
            let triangles = prepared.scene.triangle_count();
            report.meshes.push(MeshRow {
                mesh: mesh.name.clone(),
                bvh: tree_of(&prepared).name(),
                triangles,
                bvh_build_seconds: stats.build_seconds,
                sah_cost: stats.sah_cost,
                bvh_nodes: prepared.gpu.nodes.len().max(prepared.gpu.wide_nodes.len()),
                bvh_depth: stats.depth,
                gpu_scene_bytes: prepared.gpu.buffer_bytes(),
                bytes_per_triangle: prepared.gpu.buffer_bytes() as f64 / triangles.max(1) as f64,
            });
            prepared_by_kind.push(prepared);
        }
        let first = &prepared_by_kind[0];
        let (lo, hi) = mesh_bounds(&first.scene);
        let camera = DocumentedCamera::new(lo, hi);
        // Every (tree, workgroup size) variant, traced interleaved.
        let mut variants = Vec::new();
        for prepared in &prepared_by_kind {
            for &w in workgroup_sizes {
                let tracer = Tracer::with_workgroup_size(gpu, &prepared.scene, &prepared.gpu, w)?;
                variants.push((tree_of(prepared).name(), w, tracer));
            }
        }

        let camera_rays = camera.rays(size);
        let world = |rays: &[GpuRay]| first.to_render_space(rays);
        let camera_hits = variants[0].2.trace(&world(&camera_rays), false)?;
        let sets: Vec<Vec<GpuRay>> = vec![
            camera_rays.clone(),
            camera_rays.clone(),
            shadow_rays(&camera, &camera_rays, &camera_hits),
            bounce_rays(&camera, &camera_rays, &camera_hits),
        ];
        if let Some(dir) = dump {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            for (k, &(name, _)) in SETS.iter().enumerate().skip(1) {
                let path = dir.join(format!("{}_{name}.rays", mesh.name));
                std::fs::write(&path, bytemuck::cast_slice(&sets[k]))
                    .map_err(|e| Error::io(&path, e))?;
            }
        }
        let in_render_space: Vec<Vec<GpuRay>> = sets.iter().map(|s| world(s)).collect();

        let mut times = vec![vec![Vec::new(); SETS.len()]; variants.len()];
        let mut answers = vec![vec![(0, 0.0); SETS.len()]; variants.len()];
        for rep in 0..=repeats {
            let what = match rep {
                0 => format!("{}: warming up", mesh.name),
                _ => format!("{}: repeat {rep} of {repeats}", mesh.name),
            };
            progress(BenchStep {
                done,
                total,
                what: &what,
            });
            done += 1;
            for (v, (_, _, tracer)) in variants.iter().enumerate() {
                for (k, &(_, query)) in SETS.iter().enumerate() {
                    let start = Instant::now();
                    let hits = tracer.trace(&in_render_space[k], query == "any")?;
                    let seconds = start.elapsed().as_secs_f64();
                    // The first round warms caches and is not timed.
                    if rep > 0 {
                        times[v][k].push(seconds);
                    }
                    answers[v][k] = check_values(&hits);
                }
            }
        }
        for (v, &(bvh, workgroup_size, _)) in variants.iter().enumerate() {
            for (k, &(rays, query)) in SETS.iter().enumerate() {
                let seconds = median(times[v][k].clone());
                let ray_count = sets[k].len();
                report.rows.push(TraceRow {
                    mesh: mesh.name.clone(),
                    bvh,
                    rays,
                    query,
                    workgroup_size,
                    ray_count,
                    seconds,
                    mrays_per_s: ray_count as f64 / seconds * 1e-6,
                    hits: answers[v][k].0,
                    sum_t: answers[v][k].1,
                });
            }
        }
    }
    Ok(report)
}
