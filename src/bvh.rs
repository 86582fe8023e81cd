//! Bounding volume hierarchy over axis-aligned boxes: binned SAH build (Wald, "On fast
//! Construction of SAH-based Bounding Volume Hierarchies", IRT 2007), built in parallel with
//! rayon and flattened depth first with the first child adjacent to its parent (pbrt-v4's
//! `LinearBVHNode` layout). Pure CPU; knows nothing of the GPU.

use glam::Vec3;
use std::time::Instant;

/// Bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Leaves hold at most this many primitives unless the tree is at `MAX_DEPTH`.
pub const MAX_LEAF: usize = 4;
/// Depth cap so the shader's fixed traversal stack can never overflow.
pub const MAX_DEPTH: u32 = 48;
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

/// Builds a BVH over `boxes` (non-empty boxes; callers drop empty ones).
pub fn build(boxes: &[Aabb]) -> Bvh {
    let start = Instant::now();
    if boxes.is_empty() {
        return Bvh::default();
    }
    let centroids: Vec<Vec3> = boxes.iter().map(Aabb::centroid).collect();
    let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
    let tree = build_node(boxes, &centroids, &mut order, 0, 0);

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

fn build_node(
    boxes: &[Aabb],
    centroids: &[Vec3],
    order: &mut [u32],
    first: usize,
    depth: u32,
) -> Tree {
    let mut bounds = Aabb::EMPTY;
    let mut centroid_bounds = Aabb::EMPTY;
    for &i in order.iter() {
        bounds = bounds.union(boxes[i as usize]);
        centroid_bounds = centroid_bounds.grow(centroids[i as usize]);
    }
    let count = order.len();
    let leaf = Tree::Leaf {
        bounds,
        first,
        count,
    };
    if count <= 1 || depth >= MAX_DEPTH {
        return leaf;
    }

    let mid = match best_split(boxes, centroids, order, &bounds, &centroid_bounds) {
        Some((axis, split_bin, cost)) => {
            if cost >= count as f32 * INTERSECTION_COST && count <= MAX_LEAF {
                return leaf;
            }
            let lo = centroid_bounds.min[axis];
            let scale = BINS as f32 / (centroid_bounds.max[axis] - lo);
            partition(order, |i| {
                bin_of(centroids[i as usize][axis], lo, scale) < split_bin
            })
        }
        // All centroids coincide: no split can separate them by position.
        None if count <= MAX_LEAF => return leaf,
        None => count / 2,
    };
    let (left_order, right_order) = order.split_at_mut(mid);
    let (left, right) = if count > PARALLEL_THRESHOLD {
        rayon::join(
            || build_node(boxes, centroids, left_order, first, depth + 1),
            || build_node(boxes, centroids, right_order, first + mid, depth + 1),
        )
    } else {
        (
            build_node(boxes, centroids, left_order, first, depth + 1),
            build_node(boxes, centroids, right_order, first + mid, depth + 1),
        )
    };
    Tree::Interior {
        bounds,
        children: Box::new([left, right]),
    }
}

fn bin_of(c: f32, lo: f32, scale: f32) -> usize {
    (((c - lo) * scale) as usize).min(BINS - 1)
}

/// The cheapest (axis, first bin of the right side, SAH cost relative to this node's area).
fn best_split(
    boxes: &[Aabb],
    centroids: &[Vec3],
    order: &[u32],
    bounds: &Aabb,
    centroid_bounds: &Aabb,
) -> Option<(usize, usize, f32)> {
    let parent_area = bounds.area().max(f32::MIN_POSITIVE);
    let mut best: Option<(usize, usize, f32)> = None;
    #[allow(clippy::needless_range_loop)] // `axis` indexes vectors, not a slice
    for axis in 0..3 {
        let lo = centroid_bounds.min[axis];
        let extent = centroid_bounds.max[axis] - lo;
        // Also skips NaN extents.
        if extent.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let scale = BINS as f32 / extent;
        let mut bin_bounds = [Aabb::EMPTY; BINS];
        let mut bin_counts = [0usize; BINS];
        for &i in order {
            let b = bin_of(centroids[i as usize][axis], lo, scale);
            bin_bounds[b] = bin_bounds[b].union(boxes[i as usize]);
            bin_counts[b] += 1;
        }
        // Sweep from the right to get suffix areas and counts.
        let mut right_area = [0.0f32; BINS];
        let mut right_count = [0usize; BINS];
        let (mut acc, mut n) = (Aabb::EMPTY, 0);
        for b in (1..BINS).rev() {
            acc = acc.union(bin_bounds[b]);
            n += bin_counts[b];
            right_area[b] = acc.area();
            right_count[b] = n;
        }
        let (mut acc, mut n) = (Aabb::EMPTY, 0);
        for split in 1..BINS {
            acc = acc.union(bin_bounds[split - 1]);
            n += bin_counts[split - 1];
            if n == 0 || right_count[split] == 0 {
                continue;
            }
            let cost = TRAVERSAL_COST
                + INTERSECTION_COST
                    * (acc.area() * n as f32 + right_area[split] * right_count[split] as f32)
                    / parent_area;
            if best.is_none_or(|(_, _, c)| cost < c) {
                best = Some((axis, split, cost));
            }
        }
    }
    best
}

/// Stable-enough in-place partition; returns how many satisfy `left`.
fn partition(order: &mut [u32], left: impl Fn(u32) -> bool) -> usize {
    let mut mid = 0;
    for i in 0..order.len() {
        if left(order[i]) {
            order.swap(i, mid);
            mid += 1;
        }
    }
    mid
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
        assert!(bvh.stats.depth <= MAX_DEPTH + 1);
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
