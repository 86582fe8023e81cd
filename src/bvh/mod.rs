//! Bounding volume hierarchy over axis-aligned boxes: binned SAH build (Wald, "On fast
//! Construction of SAH-based Bounding Volume Hierarchies", IRT 2007), built in parallel with
//! rayon and flattened depth first with the first child adjacent to its parent (pbrt-v4's
//! `LinearBVHNode` layout). Pure CPU; knows nothing of the GPU.

pub mod wide;

use glam::{Vec3, Vec3A};
use std::time::Instant;

/// Bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Leaves hold at most this many primitives unless the tree is at `MAX_BVH_DEPTH`.
pub const MAX_LEAF: usize = 4;
/// Depth cap so the shader's fixed traversal stack can never overflow.
pub const MAX_BVH_DEPTH: u32 = 48;
/// Relative cost of one node visit and one primitive test in the SAH.
const TRAVERSAL_COST: f32 = 1.0;
const INTERSECTION_COST: f32 = 1.0;
/// Below this many primitives a subtree is built on the current thread.
const PARALLEL_THRESHOLD: usize = 8192;

/// An axis-aligned box. An empty box has `min > max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Surface area (0 for an empty box).
    pub fn area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.max - self.min;
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }
}

/// One flattened node. Interior: children at `index + 1` and `left_or_first`; leaf
/// (`count > 0`): primitives `order[left_or_first .. left_or_first + count]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhNode {
    pub bounds: Aabb,
    pub left_or_first: u32,
    pub count: u32,
}

impl BvhNode {
    pub fn is_leaf(&self) -> bool {
        self.count > 0
    }
}

/// Figures about a build, reported in `--stats` and benchmarks.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct BvhStats {
    pub build_seconds: f64,
    /// Expected cost of a random ray, in units of one node visit (SAH with the costs above).
    pub sah_cost: f64,
    pub nodes: usize,
    pub leaves: usize,
    pub depth: u32,
}

/// A built hierarchy: `order` maps leaf slots to the caller's primitive indices.
#[derive(Debug, Clone, Default)]
pub struct Bvh {
    pub nodes: Vec<BvhNode>,
    pub order: Vec<u32>,
    pub stats: BvhStats,
}

enum Tree {
    Leaf {
        bounds: Aabb,
        first: usize,
        count: usize,
    },
    Interior {
        bounds: Aabb,
        children: Box<[Tree; 2]>,
    },
}

impl Tree {
    fn bounds(&self) -> Aabb {
        match self {
            Tree::Leaf { bounds, .. } | Tree::Interior { bounds, .. } => *bounds,
        }
    }
}

/// A primitive as the builder moves it: its box with its index in the caller's list, so
/// each pass over a node reads one contiguous slice (no indirection through an index list).
#[derive(Debug, Clone, Copy)]
struct Prim {
    min: Vec3,
    index: u32,
    max: Vec3,
}

impl Prim {
    fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    fn bounds(&self) -> Aabb {
        Aabb {
            min: self.min,
            max: self.max,
        }
    }
}

/// Bounds of a set of primitives and of their centroids, which a parent hands its children
/// so no node has to scan its primitives just to learn them.
#[derive(Debug, Clone, Copy)]
struct Extent {
    bounds: Aabb,
    centroids: Aabb,
}

impl Extent {
    const EMPTY: Extent = Extent {
        bounds: Aabb::EMPTY,
        centroids: Aabb::EMPTY,
    };

    fn grow(&mut self, p: &Prim) {
        self.bounds = self.bounds.union(p.bounds());
        self.centroids = self.centroids.grow(p.centroid());
    }
}

/// Builds a BVH over `boxes` (non-empty boxes; callers drop empty ones).
pub fn build(boxes: &[Aabb]) -> Bvh {
    let start = Instant::now();
    if boxes.is_empty() {
        return Bvh::default();
    }
    let mut prims: Vec<Prim> = boxes
        .iter()
        .enumerate()
        .map(|(i, b)| Prim {
            min: b.min,
            index: i as u32,
            max: b.max,
        })
        .collect();
    let mut extent = Extent::EMPTY;
    for p in &prims {
        extent.grow(p);
    }
    let tree = build_node(&mut prims, extent, 0, 0);
    let order = prims.iter().map(|p| p.index).collect();

    let mut nodes = Vec::with_capacity(2 * boxes.len() / MAX_LEAF + 1);
    let mut stats = BvhStats::default();
    let root_area = tree.bounds().area().max(f32::MIN_POSITIVE) as f64;
    flatten(&tree, &mut nodes, &mut stats, root_area, 1);
    stats.nodes = nodes.len();
    stats.build_seconds = start.elapsed().as_secs_f64();
    Bvh {
        nodes,
        order,
        stats,
    }
}

fn build_node(prims: &mut [Prim], extent: Extent, first: usize, depth: u32) -> Tree {
    let count = prims.len();
    let leaf = Tree::Leaf {
        bounds: extent.bounds,
        first,
        count,
    };
    if count <= 1 || depth >= MAX_BVH_DEPTH {
        return leaf;
    }

    let (mid, left, right) = match best_split(prims, &extent) {
        Some(split) => {
            if split.cost >= count as f32 * INTERSECTION_COST && count <= MAX_LEAF {
                return leaf;
            }
            partition(prims, &extent, split.axis, split.bin)
        }
        // All centroids coincide: no split can separate them by position.
        None if count <= MAX_LEAF => return leaf,
        None => {
            let mid = count / 2;
            let side = |part: &[Prim]| {
                let mut e = Extent::EMPTY;
                part.iter().for_each(|p| e.grow(p));
                e
            };
            (mid, side(&prims[..mid]), side(&prims[mid..]))
        }
    };
    let (left_prims, right_prims) = prims.split_at_mut(mid);
    let (left, right) = if count > PARALLEL_THRESHOLD {
        rayon::join(
            || build_node(left_prims, left, first, depth + 1),
            || build_node(right_prims, right, first + mid, depth + 1),
        )
    } else {
        (
            build_node(left_prims, left, first, depth + 1),
            build_node(right_prims, right, first + mid, depth + 1),
        )
    };
    Tree::Interior {
        bounds: extent.bounds,
        children: Box::new([left, right]),
    }
}

fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// The cheapest split found by the binned SAH sweep.
struct Split {
    axis: usize,
    /// First bin of the right side.
    bin: usize,
    /// SAH cost relative to this node's area.
    cost: f32,
}

/// Per axis and bin: the bounds and number of the primitives whose centroid falls there.
/// SIMD vectors (Vec3A): filling these is most of the build's time.
struct Bins {
    min: [[Vec3A; BINS]; 3],
    max: [[Vec3A; BINS]; 3],
    count: [[u32; BINS]; 3],
}

impl Bins {
    fn new() -> Bins {
        Bins {
            min: [[Vec3A::INFINITY; BINS]; 3],
            max: [[Vec3A::NEG_INFINITY; BINS]; 3],
            count: [[0; BINS]; 3],
        }
    }

    /// Bins `prims` by centroid: bin = (c − lo)·scale, clamped to the last bin.
    fn of(prims: &[Prim], lo: Vec3A, scale: Vec3A) -> Bins {
        let mut bins = Bins::new();
        for p in prims {
            let (min, max) = (Vec3A::from(p.min), Vec3A::from(p.max));
            let b = ((0.5 * (min + max) - lo) * scale)
                .as_uvec3()
                .min(glam::UVec3::splat(BINS as u32 - 1));
            for axis in 0..3 {
                let bin = b[axis] as usize;
                bins.min[axis][bin] = bins.min[axis][bin].min(min);
                bins.max[axis][bin] = bins.max[axis][bin].max(max);
                bins.count[axis][bin] += 1;
            }
        }
        bins
    }

    fn merge(mut self, o: &Bins) -> Bins {
        for axis in 0..3 {
            for b in 0..BINS {
                self.min[axis][b] = self.min[axis][b].min(o.min[axis][b]);
                self.max[axis][b] = self.max[axis][b].max(o.max[axis][b]);
                self.count[axis][b] += o.count[axis][b];
            }
        }
        self
    }
}

/// Bins every primitive on all three axes in one pass, then sweeps each axis.
fn best_split(prims: &[Prim], extent: &Extent) -> Option<Split> {
    let lo = extent.centroids.min;
    let size = extent.centroids.max - lo;
    // Axes with no (or a NaN) extent cannot split; their scale of 0 puts all in bin 0.
    let usable = [0, 1, 2].map(|a| size[a].partial_cmp(&0.0) == Some(std::cmp::Ordering::Greater));
    let scale = Vec3::from_array([0, 1, 2].map(|a| {
        if usable[a] {
            BINS as f32 / size[a]
        } else {
            0.0
        }
    }));
    let (lo, scale) = (Vec3A::from(lo), Vec3A::from(scale));
    // The top nodes are few but hold most primitives: bin them in parallel chunks, or the
    // first levels would run on one thread while the others wait.
    let bins = if prims.len() > PARALLEL_THRESHOLD {
        use rayon::prelude::*;
        prims
            .par_chunks(PARALLEL_THRESHOLD)
            .map(|chunk| Bins::of(chunk, lo, scale))
            .reduce(Bins::new, |a, b| a.merge(&b))
    } else {
        Bins::of(prims, lo, scale)
    };
    let (bin_min, bin_max, bin_counts) = (&bins.min, &bins.max, &bins.count);

    // Sweeps compare unnormalised costs (areas times counts); the best is divided by the
    // parent's area once at the end.
    let mut best: Option<(usize, usize, f32)> = None;
    for axis in (0..3).filter(|&a| usable[a]) {
        let (mins, maxs, counts) = (&bin_min[axis], &bin_max[axis], &bin_counts[axis]);
        // Suffix areas and counts, from the right.
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0u32; BINS];
        let (mut acc_min, mut acc_max, mut n) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0);
        for b in (1..BINS).rev() {
            if counts[b] > 0 {
                acc_min = acc_min.min(mins[b]);
                acc_max = acc_max.max(maxs[b]);
                n += counts[b];
            }
            right_area[b] = area_of(acc_min, acc_max);
            right_count[b] = n;
        }
        let (mut acc_min, mut acc_max, mut n) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0);
        for split in 1..BINS {
            if counts[split - 1] > 0 {
                acc_min = acc_min.min(mins[split - 1]);
                acc_max = acc_max.max(maxs[split - 1]);
                n += counts[split - 1];
            }
            if n == 0 || right_count[split] == 0 {
                continue;
            }
            let cost = area_of(acc_min, acc_max) * n as f32
                + right_area[split] * right_count[split] as f32;
            if best.is_none_or(|(_, _, c)| cost < c) {
                best = Some((axis, split, cost));
            }
        }
    }
    let parent_area = extent.bounds.area().max(f32::MIN_POSITIVE);
    best.map(|(axis, bin, cost)| Split {
        axis,
        bin,
        cost: TRAVERSAL_COST + INTERSECTION_COST * cost / parent_area,
    })
}

/// Surface area of a non-empty box given by its corners.
fn area_of(min: Vec3A, max: Vec3A) -> f32 {
    let e = max - min;
    2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
}

/// In-place partition by bin (left: bins below `split_bin`); returns how many go left and
/// the extents of both sides, gathered on the way.
fn partition(
    prims: &mut [Prim],
    extent: &Extent,
    axis: usize,
    split_bin: usize,
) -> (usize, Extent, Extent) {
    let lo = extent.centroids.min[axis];
    let scale = BINS as f32 / (extent.centroids.max[axis] - lo);
    let (mut left, mut right) = (Extent::EMPTY, Extent::EMPTY);
    let mut mid = 0;
    for i in 0..prims.len() {
        let p = prims[i];
        if bin_of(p.centroid()[axis], lo, scale) < split_bin {
            left.grow(&p);
            prims.swap(i, mid);
            mid += 1;
        } else {
            right.grow(&p);
        }
    }
    (mid, left, right)
}

fn flatten(
    tree: &Tree,
    nodes: &mut Vec<BvhNode>,
    stats: &mut BvhStats,
    root_area: f64,
    depth: u32,
) {
    stats.depth = stats.depth.max(depth);
    let rel_area = tree.bounds().area() as f64 / root_area;
    match tree {
        Tree::Leaf {
            bounds,
            first,
            count,
        } => {
            stats.leaves += 1;
            stats.sah_cost += rel_area * *count as f64 * INTERSECTION_COST as f64;
            nodes.push(BvhNode {
                bounds: *bounds,
                left_or_first: *first as u32,
                count: *count as u32,
            });
        }
        Tree::Interior { bounds, children } => {
            stats.sah_cost += rel_area * TRAVERSAL_COST as f64;
            let index = nodes.len();
            nodes.push(BvhNode {
                bounds: *bounds,
                left_or_first: 0,
                count: 0,
            });
            flatten(&children[0], nodes, stats, root_area, depth + 1);
            nodes[index].left_or_first = nodes.len() as u32;
            flatten(&children[1], nodes, stats, root_area, depth + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(c: Vec3) -> Aabb {
        Aabb {
            min: c - 0.5,
            max: c + 0.5,
        }
    }

    #[test]
    fn every_primitive_lands_in_exactly_one_leaf_and_bounds_nest() {
        let boxes: Vec<Aabb> = (0..1000)
            .map(|i| {
                unit_box(Vec3::new((i % 10) as f32, (i / 10 % 10) as f32, (i / 100) as f32) * 3.0)
            })
            .collect();
        let bvh = build(&boxes);
        let mut seen = vec![0; boxes.len()];
        for (i, n) in bvh.nodes.iter().enumerate() {
            if n.is_leaf() {
                assert!(n.count as usize <= MAX_LEAF);
                for slot in n.left_or_first..n.left_or_first + n.count {
                    let p = bvh.order[slot as usize] as usize;
                    seen[p] += 1;
                    assert_eq!(n.bounds.union(boxes[p]), n.bounds);
                }
            } else {
                for child in [i + 1, n.left_or_first as usize] {
                    assert_eq!(n.bounds.union(bvh.nodes[child].bounds), n.bounds);
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert!(bvh.stats.depth <= MAX_BVH_DEPTH + 1);
    }

    #[test]
    fn coincident_primitives_still_build() {
        let boxes = vec![unit_box(Vec3::ZERO); 100];
        let bvh = build(&boxes);
        assert_eq!(bvh.order.len(), 100);
        assert!(
            bvh.nodes
                .iter()
                .filter(|n| n.is_leaf())
                .all(|n| n.count as usize <= MAX_LEAF)
        );
    }
}
