//! The benchmark suite's million-triangle mesh: a bumpy sphere, generated (never committed)
//! so prism's `trace` benchmark and the Embree peer read the very same file.
//!
//! Latitude-longitude grid of `RINGS` rings (poles excluded) by `SEGMENTS` segments, closed
//! by a fan at each pole: 2·SEGMENTS·(RINGS − 1) + 2·SEGMENTS = 1,000,000 triangles. Centre
//! (0, 3, 0), base radius 3, radius scaled by
//! `1 + 0.04 sin 9θ sin 12φ + 0.02 sin(31 dx) sin(27 dz)` for the unit direction d. The
//! formula and vertex order follow our peers notes' `make_bigmesh.py`, so either tool gives
//! the same OBJ. Deterministic: same numbers, same text, on every machine.

use crate::error::{Error, Result};
use std::f64::consts::PI;
use std::io::Write;
use std::path::Path;

/// Segments around the axis.
pub const SEGMENTS: usize = 1000;
/// Rings between the poles.
pub const RINGS: usize = 500;
/// Triangles in the mesh.
pub const TRIANGLES: usize = 2 * SEGMENTS * (RINGS - 1) + 2 * SEGMENTS;

/// Vertex positions: ring-major grid, then the north and south poles.
pub fn vertices() -> Vec<[f64; 3]> {
    let mut v = Vec::with_capacity(RINGS * SEGMENTS + 2);
    for k in 0..RINGS {
        let theta = PI * (k + 1) as f64 / (RINGS + 1) as f64;
        for i in 0..SEGMENTS {
            let phi = 2.0 * PI * i as f64 / SEGMENTS as f64;
            let d = [
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ];
            let r = 1.0
                + 0.04 * (9.0 * theta).sin() * (12.0 * phi).sin()
                + 0.02 * (31.0 * d[0]).sin() * (27.0 * d[2]).sin();
            v.push([3.0 * r * d[0], 3.0 * r * d[1] + 3.0, 3.0 * r * d[2]]);
        }
    }
    v.push([0.0, 6.0, 0.0]);
    v.push([0.0, 0.0, 0.0]);
    v
}

/// Triangles as 0-based vertex indices, counter-clockwise seen from outside.
pub fn triangles() -> Vec<[u32; 3]> {
    let idx = |k: usize, i: usize| (k * SEGMENTS + i % SEGMENTS) as u32;
    let mut t = Vec::with_capacity(TRIANGLES);
    for k in 0..RINGS - 1 {
        for i in 0..SEGMENTS {
            t.push([idx(k, i), idx(k + 1, i), idx(k, i + 1)]);
        }
    }
    for k in 0..RINGS - 1 {
        for i in 0..SEGMENTS {
            t.push([idx(k, i + 1), idx(k + 1, i), idx(k + 1, i + 1)]);
        }
    }
    let (top, bottom) = ((RINGS * SEGMENTS) as u32, (RINGS * SEGMENTS + 1) as u32);
    for i in 0..SEGMENTS {
        t.push([top, idx(0, i), idx(0, i + 1)]);
    }
    for i in 0..SEGMENTS {
        t.push([bottom, idx(RINGS - 1, i + 1), idx(RINGS - 1, i)]);
    }
    t
}

/// Writes the mesh to `path` as OBJ (six decimals), unless a file is there already;
/// `progress(lines written, lines)` as it goes.
pub fn ensure(path: &Path, progress: &mut dyn FnMut(u64, u64)) -> Result<()> {
    if path.is_file() {
        return Ok(());
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    crate::output::write_atomically(path, |tmp| {
        let file = std::fs::File::create(tmp).map_err(|e| Error::io(tmp, e))?;
        let mut out = std::io::BufWriter::new(file);
        let v = vertices();
        let t = triangles();
        let lines = (v.len() + t.len()) as u64;
        let write = |out: &mut std::io::BufWriter<std::fs::File>,
                     progress: &mut dyn FnMut(u64, u64)| {
            writeln!(
                out,
                "# displaced sphere, {} verts, {} tris (prism bench)",
                v.len(),
                t.len()
            )?;
            for (k, p) in v.iter().enumerate() {
                writeln!(out, "v {:.6} {:.6} {:.6}", p[0], p[1], p[2])?;
                if k % 65536 == 0 {
                    progress(k as u64, lines);
                }
            }
            for (k, f) in t.iter().enumerate() {
                writeln!(out, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1)?;
                if k % 65536 == 0 {
                    progress((v.len() + k) as u64, lines);
                }
            }
            progress(lines, lines);
            out.flush()
        };
        write(&mut out, progress).map_err(|e| Error::io(tmp, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_indices_are_in_range() {
        let v = vertices();
        let t = triangles();
        assert_eq!(t.len(), 1_000_000);
        assert_eq!(t.len(), TRIANGLES);
        assert!(t.iter().flatten().all(|&i| (i as usize) < v.len()));
        // Every edge of a closed mesh is shared by exactly two triangles, once each way.
        let mut edges: Vec<(u32, u32)> = t
            .iter()
            .flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])])
            .collect();
        edges.sort_unstable();
        assert!(edges.windows(2).all(|w| w[0] != w[1]), "an edge repeats");
        assert!(
            edges
                .iter()
                .all(|&(a, b)| edges.binary_search(&(b, a)).is_ok()),
            "an edge has no twin"
        );
    }
}
