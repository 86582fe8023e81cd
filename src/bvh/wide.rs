//! A compressed 8-wide BVH (Ylitie, Karras and Laine, "Efficient Incoherent Ray Traversal on
//! GPUs Through Compressed Wide BVHs", HPG 2017), collapsed from the binary BVH of the
//! parent module. CPU side only: the GPU packing and the traversal live elsewhere.
//!
//! Each wide node stores its children's boxes as 8-bit cells of a per-axis power-of-two grid
//! anchored at the node's box minimum; the cells are rounded outwards and then verified in
//! f32 exactly as the shader decodes them, so a decoded child box always contains the
//! child's true box.
//!
//! Two collapses: [`Collapse::Sah`] (the paper's section 3.1 dynamic programme, the
//! default) and [`Collapse::Greedy`] (open the child of largest area until 8 slots).
//! Nodes are laid out depth first, each node's interior children together right after
//! the first of them is allocated: children always follow their parent. Leaf primitives
//! go to `order` in the same walk, so they follow the binary tree's order.

use super::{Aabb, Bvh, MAX_LEAF};
use glam::Vec3;
use std::time::Instant;

/// Children per wide node.
pub const WIDTH: usize = 8;
/// The most primitives one leaf slot can hold (its 3-bit count in `meta`).
pub const MAX_SLOT_PRIMS: u32 = 7;
/// The largest offset a leaf slot's first primitive can have from `prim_base` (5 bits).
const MAX_PRIM_OFFSET: u32 = 31;
/// Cost of testing one wide node and one primitive, relative: the paper's cost model
/// (c_node = 1, c_prim = 0.3) for the dynamic programme and the reported SAH cost.
pub const NODE_COST: f32 = 1.0;
pub const PRIM_COST: f32 = 0.3;
/// The biased exponent of the smallest normal f32 (2^-126): the least `exponents` byte.
const MIN_EXPONENT_BYTE: u8 = 1;
/// The largest usable biased exponent: 2^127 (255 · 2^127 overflows, but no finite box
/// needs more than 2^121).
const MAX_EXPONENT_BYTE: u8 = 254;

/// One 8-wide node, as the shader reads it (the GPU packing is done elsewhere: keep these
/// fields exactly).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WideNode {
    /// The quantisation frame's origin (the node's box minimum, f32).
    pub origin: Vec3,
    /// Per axis, the exponent e of the grid step 2^e, biased by 127 (the f32 exponent
    /// field), so the shader gets the step as bitcast<f32>(byte << 23), exactly.
    pub exponents: [u8; 3],
    /// Bit i set: slot i holds an interior node.
    pub imask: u8,
    /// Index (in `WideBvh::nodes`) of the first interior child; the interior children are
    /// stored consecutively, in slot order.
    pub child_base: u32,
    /// Index (in `WideBvh::order`) of the first primitive of the leaf children; their
    /// primitives follow consecutively, in slot order.
    pub prim_base: u32,
    /// Per slot: 0 = empty; interior: its offset from child_base (0..=7, told apart from
    /// empty by imask); leaf: (offset of its first primitive from prim_base) << 3 | count
    /// (count 1..=7).
    pub meta: [u8; 8],
    /// Per axis, per slot: the child's box as grid cells: lo = origin + 2^e * q_lo,
    /// hi = origin + 2^e * q_hi. Empty slots: q_lo = 255, q_hi = 0, an inverted box; a
    /// slab test that orders each axis by min/max would turn it valid, so the traversal
    /// skips empty slots by `meta` and `imask`.
    pub q_lo: [[u8; 8]; 3],
    pub q_hi: [[u8; 8]; 3],
}

/// What one slot of a [`WideNode`] holds, with absolute indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Empty,
    /// `WideBvh::nodes[index]`.
    Interior(u32),
    /// `WideBvh::order[first .. first + count]`.
    Leaf {
        first: u32,
        count: u32,
    },
}

impl WideNode {
    /// The grid step of `axis`: 2^e, from the biased exponent byte, exactly.
    pub fn step(&self, axis: usize) -> f32 {
        step_of(self.exponents[axis])
    }

    pub fn slot(&self, slot: usize) -> Slot {
        let meta = self.meta[slot] as u32;
        if self.imask & (1 << slot) != 0 {
            Slot::Interior(self.child_base + meta)
        } else if meta == 0 {
            Slot::Empty
        } else {
            Slot::Leaf {
                first: self.prim_base + (meta >> 3),
                count: meta & 7,
            }
        }
    }

    /// Interior children (how many slots `imask` marks).
    pub fn interior_count(&self) -> u32 {
        self.imask.count_ones()
    }
}

/// Figures about a collapse.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct WideStats {
    /// Wide nodes.
    pub nodes: usize,
    /// Leaf slots.
    pub leaves: usize,
    /// Wide nodes on the longest root-to-node path (a lone root: 1).
    pub depth: u32,
    /// The most interior children a traversal can have pending on its stack: one that pops
    /// a node, tests hit leaves at once, goes on with the nearest hit interior child and
    /// pushes the other hit ones. need(n) = max over interior children c of
    /// (interior_count(n) − 1 + need(c)), 0 for a node without interior children;
    /// this is need(root).
    pub max_stack: u32,
    /// Seconds the collapse took (not counting the binary build).
    pub build_seconds: f64,
    /// Expected cost of a random ray by the paper's model: the sum over wide nodes of
    /// area · NODE_COST plus over leaf slots of area · count · PRIM_COST, over the root's
    /// area (true boxes, not the quantised ones).
    pub sah_cost: f64,
}

/// A collapsed hierarchy. Root at `nodes[0]`; no nodes for no primitives.
#[derive(Debug, Clone, Default)]
pub struct WideBvh {
    pub nodes: Vec<WideNode>,
    /// Ref slots → the caller's primitive indices (as `Bvh::order`).
    pub order: Vec<u32>,
    pub stats: WideStats,
}

/// How a binary tree is collapsed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Collapse {
    /// Slots start as the binary node's two children; the interior slot of largest area
    /// is replaced by its two children until 8 slots are used or none is interior.
    /// Binary leaves are kept as they are.
    Greedy,
    /// Ylitie et al.'s dynamic programme: the SAH-cheapest distribution of every subtree
    /// over at most 8 slots under the paper's cost model. A binary subtree of at most
    /// `max_leaf` (≤ 7) primitives may become one leaf slot where that is cheaper;
    /// `max_leaf` = 0 keeps the binary leaves as they are.
    Sah { max_leaf: u32 },
}

impl Default for Collapse {
    /// The dynamic programme with leaves merged up to the binary tree's own MAX_LEAF:
    /// measured on the bunny and the 1M-triangle mesh it gives the lowest SAH cost and the
    /// fewest nodes but for `max_leaf: 7`, which is within 0.05% of it, while keeping every
    /// leaf within the binary builder's leaf size (so never the 5-bit offset fallback).
    fn default() -> Collapse {
        Collapse::Sah {
            max_leaf: MAX_LEAF as u32,
        }
    }
}

/// Collapses a binary BVH into an 8-wide one with [`Collapse::default`]. Root at
/// nodes[0]. A binary tree that is a single leaf becomes one wide node with one leaf slot.
pub fn collapse(bvh: &Bvh) -> WideBvh {
    collapse_with(bvh, Collapse::default())
}

/// The box of `slot` of `node` decoded exactly as the shader does it in f32:
/// lo = origin + step * f32(q) per axis (step = 2^e; the product is exact, so fma or not
/// gives the same), `None` for an empty slot.
pub fn decode_child(node: &WideNode, slot: usize) -> Option<Aabb> {
    if node.slot(slot) == Slot::Empty {
        return None;
    }
    let mut b = Aabb::EMPTY;
    for axis in 0..3 {
        let step = node.step(axis);
        b.min[axis] = decode(node.origin[axis], step, node.q_lo[axis][slot]);
        b.max[axis] = decode(node.origin[axis], step, node.q_hi[axis][slot]);
    }
    Some(b)
}

/// origin + step · q in f32: the product is exact (an 8-bit integer times a power of two),
/// the sum rounds once, as in the shader.
fn decode(origin: f32, step: f32, q: u8) -> f32 {
    origin + step * q as f32
}

fn step_of(byte: u8) -> f32 {
    f32::from_bits((byte as u32) << 23)
}

/// 2^e in f64, exactly, for e ∈ [-1022, 1023].
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// The SAH cost of a binary BVH under the same model as [`WideStats::sah_cost`] (one
/// NODE_COST per binary node visit), for comparing the two.
pub fn binary_sah_cost(bvh: &Bvh) -> f64 {
    let Some(root) = bvh.nodes.first() else {
        return 0.0;
    };
    let root_area = root.bounds.area().max(f32::MIN_POSITIVE) as f64;
    bvh.nodes
        .iter()
        .map(|n| {
            let a = n.bounds.area() as f64;
            if n.is_leaf() {
                a * n.count as f64 * PRIM_COST as f64
            } else {
                a * NODE_COST as f64
            }
        })
        .sum::<f64>()
        / root_area
}

/// The binary tree as the collapse reads it: children and the range of `Bvh::order` each
/// subtree covers. Leaves of more than MAX_LEAF primitives (the binary build makes them
/// only at its depth cap) are split here into halves under the same box, so every leaf
/// fits a slot and 7 leaves' primitives fit the 5-bit offsets.
struct Binary {
    nodes: Vec<BinNode>,
}

#[derive(Clone, Copy)]
struct BinNode {
    bounds: Aabb,
    /// Children, for an interior node; children always have larger indices.
    kids: [u32; 2],
    /// The subtree's primitives are `order[first .. first + count]`; for an interior
    /// node whose children's ranges do not follow each other, `first` is NOT_CONTIGUOUS
    /// (it cannot become one leaf slot).
    first: u32,
    count: u32,
    leaf: bool,
}

const NOT_CONTIGUOUS: u32 = u32::MAX;

impl Binary {
    fn new(bvh: &Bvh) -> Binary {
        let mut nodes: Vec<BinNode> = bvh
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| BinNode {
                bounds: n.bounds,
                kids: if n.is_leaf() {
                    [0; 2]
                } else {
                    [i as u32 + 1, n.left_or_first]
                },
                first: n.left_or_first,
                count: n.count,
                leaf: n.is_leaf(),
            })
            .collect();
        // Subtree ranges, children first (children have larger indices).
        for i in (0..nodes.len()).rev() {
            if nodes[i].leaf {
                continue;
            }
            let [l, r] = nodes[i].kids.map(|k| nodes[k as usize]);
            nodes[i].count = l.count + r.count;
            nodes[i].first = if l.first != NOT_CONTIGUOUS && r.first == l.first + l.count {
                l.first
            } else {
                NOT_CONTIGUOUS
            };
        }
        // Oversized leaves become subtrees of leaves under the same box (appended, so
        // children still follow their parents).
        let mut i = 0;
        while i < nodes.len() {
            let n = nodes[i];
            if n.leaf && n.count > MAX_LEAF as u32 {
                let half = n.count / 2;
                let base = nodes.len() as u32;
                for (first, count) in [(n.first, half), (n.first + half, n.count - half)] {
                    nodes.push(BinNode { first, count, ..n });
                }
                nodes[i].leaf = false;
                nodes[i].kids = [base, base + 1];
            }
            i += 1;
        }
        Binary { nodes }
    }
}

/// One slot while a wide node is assembled: a binary node and whether it becomes a leaf
/// slot (its whole subtree's primitives) or an interior child (a wide node of its own).
#[derive(Clone, Copy)]
struct Pick {
    node: u32,
    leaf: bool,
}

/// Slots for up to 8 children.
#[derive(Clone, Copy)]
struct Picks {
    len: usize,
    items: [Pick; WIDTH],
}

impl Picks {
    fn new() -> Picks {
        Picks {
            len: 0,
            items: [Pick {
                node: 0,
                leaf: true,
            }; WIDTH],
        }
    }

    fn push(&mut self, p: Pick) {
        self.items[self.len] = p;
        self.len += 1;
    }

    fn as_slice(&self) -> &[Pick] {
        &self.items[..self.len]
    }
}

/// Decisions of the dynamic programme per binary node and slot budget i (index i − 1).
const DECIDE_LEAF: u8 = 0xFE;
const DECIDE_INTERIOR: u8 = 0xFD;
/// Budget i costs no less than budget i − 1: use that.
const DECIDE_FEWER: u8 = 0xFC;
// Other values k (1..=7): the left child gets k slots, the right one i − k.

struct Sah {
    decision: Vec<[u8; WIDTH]>,
    /// Per interior node: the left child's share of 8 slots when it is a wide node.
    split8: Vec<u8>,
}

impl Sah {
    fn new(bin: &Binary, max_leaf: u32) -> Sah {
        let n = bin.nodes.len();
        // Per node: the cheapest cost of its subtree as a forest of at most i roots.
        let mut cost = vec![[0f32; WIDTH]; n];
        let mut decision = vec![[DECIDE_FEWER; WIDTH]; n];
        let mut split8 = vec![0u8; n];
        for i in (0..n).rev() {
            let node = &bin.nodes[i];
            let area = node.bounds.area();
            if node.leaf {
                cost[i] = [area * node.count as f32 * PRIM_COST; WIDTH];
                decision[i][0] = DECIDE_LEAF;
                continue;
            }
            let [l, r] = node.kids.map(|k| cost[k as usize]);
            // dist[j − 1]: the children spread over j slots, j = 2..=8.
            let mut dist = [(f32::INFINITY, 0u8); WIDTH];
            for j in 2..=WIDTH {
                for k in 1..j {
                    let c = l[k - 1] + r[j - k - 1];
                    if c < dist[j - 1].0 {
                        dist[j - 1] = (c, k as u8);
                    }
                }
            }
            split8[i] = dist[WIDTH - 1].1;
            let interior = dist[WIDTH - 1].0 + area * NODE_COST;
            let leaf = if node.count <= max_leaf.min(MAX_SLOT_PRIMS) && node.first != NOT_CONTIGUOUS
            {
                area * node.count as f32 * PRIM_COST
            } else {
                f32::INFINITY
            };
            let (c, d) = if leaf <= interior {
                (leaf, DECIDE_LEAF)
            } else {
                (interior, DECIDE_INTERIOR)
            };
            cost[i][0] = c;
            decision[i][0] = d;
            for j in 2..=WIDTH {
                let (c, k) = dist[j - 1];
                // Ties (zero areas: points, lines) go to more slots: fewer nodes.
                if c <= cost[i][j - 2] {
                    cost[i][j - 1] = c;
                    decision[i][j - 1] = k;
                } else {
                    cost[i][j - 1] = cost[i][j - 2];
                }
            }
        }
        Sah { decision, split8 }
    }

    /// The roots of node's subtree as a forest of at most `budget` trees.
    fn gather(&self, bin: &Binary, node: u32, budget: usize, out: &mut Picks) {
        let mut budget = budget;
        loop {
            match self.decision[node as usize][budget - 1] {
                DECIDE_FEWER => budget -= 1,
                DECIDE_LEAF => return out.push(Pick { node, leaf: true }),
                DECIDE_INTERIOR => return out.push(Pick { node, leaf: false }),
                k => {
                    let [l, r] = bin.nodes[node as usize].kids;
                    self.gather(bin, l, k as usize, out);
                    self.gather(bin, r, budget - k as usize, out);
                    return;
                }
            }
        }
    }
}

/// Chooses the slots of the wide node made of binary interior node `node`.
fn picks(bin: &Binary, sah: Option<&Sah>, node: u32) -> Picks {
    let mut out = Picks::new();
    let kids = bin.nodes[node as usize].kids;
    match sah {
        Some(sah) => {
            let k = sah.split8[node as usize] as usize;
            sah.gather(bin, kids[0], k, &mut out);
            sah.gather(bin, kids[1], WIDTH - k, &mut out);
            fit_offsets(bin, &mut out);
        }
        None => {
            for k in kids {
                out.push(Pick {
                    node: k,
                    leaf: bin.nodes[k as usize].leaf,
                });
            }
            while out.len < WIDTH {
                let widest = (0..out.len)
                    .filter(|&s| !out.items[s].leaf)
                    .max_by(|&a, &b| {
                        let area = |s: usize| bin.nodes[out.items[s].node as usize].bounds.area();
                        area(a).total_cmp(&area(b))
                    });
                let Some(s) = widest else { break };
                let [l, r] = bin.nodes[out.items[s].node as usize].kids;
                let pick = |k: u32| Pick {
                    node: k,
                    leaf: bin.nodes[k as usize].leaf,
                };
                // The second child goes right after the first: slots keep the tree's order.
                out.items.copy_within(s + 1..out.len, s + 2);
                out.items[s] = pick(l);
                out.items[s + 1] = pick(r);
                out.len += 1;
            }
        }
    }
    out
}

/// Leaf slots' first primitives must sit within 31 of prim_base. Binary leaves (≤ 4
/// primitives, 7 of them before the last: ≤ 28) always fit; merged leaves of up to 7 may
/// not: then the largest merged leaf goes last, and while that is not enough the largest
/// merged leaf becomes an interior child instead.
fn fit_offsets(bin: &Binary, picks: &mut Picks) {
    let count = |p: &Pick| bin.nodes[p.node as usize].count;
    let overflows = |picks: &Picks| {
        let leaves = picks.as_slice().iter().filter(|p| p.leaf);
        let (total, last) = leaves.fold((0, 0), |(t, _), p| (t + count(p), count(p)));
        total - last > MAX_PRIM_OFFSET
    };
    if !overflows(picks) {
        return;
    }
    let n = picks.len;
    picks.items[..n].sort_by_key(|p| (p.leaf, if p.leaf { count(p) } else { 0 }));
    while overflows(picks) {
        let merged = (0..n)
            .filter(|&s| picks.items[s].leaf && !bin.nodes[picks.items[s].node as usize].leaf)
            .max_by_key(|&s| count(&picks.items[s]))
            .expect("binary leaves of at most MAX_LEAF primitives always fit");
        picks.items[merged].leaf = false;
    }
}

/// Collapses a binary BVH into an 8-wide one by `method`. Root at nodes[0]. A binary tree
/// that is a single leaf becomes one wide node with one leaf slot.
pub fn collapse_with(bvh: &Bvh, method: Collapse) -> WideBvh {
    let start = Instant::now();
    if bvh.nodes.is_empty() {
        return WideBvh::default();
    }
    let bin = Binary::new(bvh);
    let sah = match method {
        Collapse::Sah { max_leaf } => Some(Sah::new(&bin, max_leaf)),
        Collapse::Greedy => None,
    };

    let root_area = bin.nodes[0].bounds.area().max(f32::MIN_POSITIVE) as f64;
    let mut stats = WideStats::default();
    let mut nodes: Vec<WideNode> = Vec::with_capacity(bin.nodes.len() / 4 + 1);
    let mut order: Vec<u32> = Vec::with_capacity(bvh.order.len());
    // Depth first, a node's interior children allocated together when it is made (so
    // they are consecutive and follow it): (wide index, binary node, depth).
    let blank = WideNode {
        origin: Vec3::ZERO,
        exponents: [0; 3],
        imask: 0,
        child_base: 0,
        prim_base: 0,
        meta: [0; 8],
        q_lo: [[255; 8]; 3],
        q_hi: [[0; 8]; 3],
    };
    nodes.push(blank);
    let mut todo: Vec<(u32, u32, u32)> = vec![(0, 0, 1)];
    while let Some((i, b, depth)) = todo.pop() {
        let slots = if bin.nodes[b as usize].leaf {
            let mut p = Picks::new();
            p.push(Pick {
                node: b,
                leaf: true,
            });
            p
        } else {
            picks(&bin, sah.as_ref(), b)
        };
        let mut node = WideNode {
            child_base: nodes.len() as u32,
            prim_base: order.len() as u32,
            ..blank
        };
        let mut boxes = [Aabb::EMPTY; WIDTH];
        let mut interior = 0u32;
        for (s, p) in slots.as_slice().iter().enumerate() {
            let child = &bin.nodes[p.node as usize];
            boxes[s] = child.bounds;
            if p.leaf {
                let offset = order.len() as u32 - node.prim_base;
                debug_assert!(offset <= MAX_PRIM_OFFSET && child.count <= MAX_SLOT_PRIMS);
                node.meta[s] = (offset << 3 | child.count) as u8;
                // Only binary leaves and subtrees with consecutive ranges become leaf slots.
                debug_assert_ne!(child.first, NOT_CONTIGUOUS);
                let range = child.first as usize..(child.first + child.count) as usize;
                order.extend_from_slice(&bvh.order[range]);
                stats.leaves += 1;
                stats.sah_cost +=
                    child.bounds.area() as f64 * child.count as f64 * PRIM_COST as f64;
            } else {
                node.imask |= 1 << s;
                node.meta[s] = interior as u8;
                interior += 1;
            }
        }
        // Children in slot order, the first one made next.
        let first_child = nodes.len() as u32;
        nodes.resize(nodes.len() + interior as usize, blank);
        let mut k = interior;
        for p in slots.as_slice().iter().rev().filter(|p| !p.leaf) {
            k -= 1;
            todo.push((first_child + k, p.node, depth + 1));
        }
        let bounds = boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(*b));
        quantise(&mut node, bounds, &boxes[..slots.len]);
        stats.sah_cost += bounds.area() as f64 * NODE_COST as f64;
        stats.depth = stats.depth.max(depth);
        nodes[i as usize] = node;
    }
    debug_assert_eq!(order.len(), bvh.order.len());

    // Children follow their parents: the stack need, bottom up.
    let mut need = vec![0u32; nodes.len()];
    for i in (0..nodes.len()).rev() {
        let n = &nodes[i];
        let k = n.interior_count();
        need[i] = (0..k)
            .map(|c| k - 1 + need[(n.child_base + c) as usize])
            .max()
            .unwrap_or(0);
    }
    stats.max_stack = need[0];
    stats.nodes = nodes.len();
    stats.sah_cost /= root_area;
    stats.build_seconds = start.elapsed().as_secs_f64();
    WideBvh {
        nodes,
        order,
        stats,
    }
}

/// Fills `origin`, `exponents`, `q_lo` and `q_hi` of `node` for children `boxes` (slot
/// order) inside `bounds`; the other slots stay empty (q_lo = 255, q_hi = 0).
fn quantise(node: &mut WideNode, bounds: Aabb, boxes: &[Aabb]) {
    node.origin = bounds.min;
    for axis in 0..3 {
        let (lo, hi) = (&mut node.q_lo[axis], &mut node.q_hi[axis]);
        node.exponents[axis] =
            quantise_axis(bounds.min[axis], bounds.max[axis], boxes, axis, lo, hi);
    }
    #[cfg(debug_assertions)]
    for (s, b) in boxes.iter().enumerate() {
        let d = decode_child(node, s).expect("a filled slot");
        assert!(
            d.min.cmple(b.min).all() && d.max.cmpge(b.max).all(),
            "slot {s}: decoded {d:?} does not contain {b:?}"
        );
    }
}

/// One axis: the exponent byte and the cells of every child, verified in f32.
fn quantise_axis(
    origin: f32,
    max: f32,
    boxes: &[Aabb],
    axis: usize,
    q_lo: &mut [u8; 8],
    q_hi: &mut [u8; 8],
) -> u8 {
    let mut byte = first_exponent(origin, max);
    'grid: loop {
        assert!(
            byte <= MAX_EXPONENT_BYTE,
            "no grid fits a box from {origin} to {max}"
        );
        let step = step_of(byte);
        // 1/2^e, exact; e ∈ [-126, 127].
        let inv_step = pow2(127 - byte as i32);
        for (s, b) in boxes.iter().enumerate() {
            let (min, max) = (b.min[axis], b.max[axis]);
            // floor and ceil of the cell coordinates (non-negative after the clamp, so the
            // cast truncates: floor); the f32 checks below have the last word.
            let lo = ((min as f64 - origin as f64) * inv_step).clamp(0.0, 255.0) as u32;
            let hi_cell = ((max as f64 - origin as f64) * inv_step).clamp(0.0, 255.0);
            let hi = hi_cell as u32 + ((hi_cell as u32 as f64) < hi_cell) as u32;
            // Decoded values grow with q, and q = 0 decodes to the origin, the minimum.
            let mut lo = lo;
            while lo > 0 && decode(origin, step, lo as u8) > min {
                lo -= 1;
            }
            let mut hi = hi;
            while decode(origin, step, hi as u8) < max {
                if hi == 255 {
                    byte += 1;
                    continue 'grid;
                }
                hi += 1;
            }
            q_lo[s] = lo as u8;
            q_hi[s] = hi as u8;
        }
        return byte;
    }
}

/// The biased exponent of the smallest e with 255 · 2^e ≥ max − origin. For zero extent,
/// the smallest e (from the smallest normal up) with origin + 255 · 2^e > origin in f32,
/// so that an empty slot (q_lo = 255, q_hi = 0) decodes to lo > hi on every axis.
fn first_exponent(origin: f32, max: f32) -> u8 {
    let extent = max as f64 - origin as f64;
    let mut e: i32 = if extent > 0.0 {
        // ⌈log2(extent / 255)⌉ from the bits, give or take one (fixed below).
        let bits = (extent / 255.0).to_bits();
        ((bits >> 52) & 0x7ff) as i32 - 1023 + (bits & ((1 << 52) - 1) != 0) as i32
    } else {
        // ulp(origin) ≈ 2^(E − 23); 255 · 2^(E − 31) is just under it.
        let biased = ((origin.to_bits() >> 23) & 0xff) as i32;
        biased - 127 - 33
    };
    e = e.clamp(
        MIN_EXPONENT_BYTE as i32 - 127,
        MAX_EXPONENT_BYTE as i32 - 127,
    );
    let fits = |e: i32| {
        if extent > 0.0 {
            255.0 * pow2(e) >= extent
        } else {
            decode(origin, step_of((e + 127) as u8), 255) > origin
        }
    };
    while e > MIN_EXPONENT_BYTE as i32 - 127 && fits(e - 1) {
        e -= 1;
    }
    while e < MAX_EXPONENT_BYTE as i32 - 127 && !fits(e) {
        e += 1;
    }
    (e + 127) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::{BvhNode, build};

    /// SplitMix64.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
            z ^ (z >> 31)
        }
        fn f32(&mut self) -> f32 {
            (self.next() >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// Every decoded slot contains the union of its subtree's primitive boxes; every
    /// primitive appears once; meta, imask and the bases are consistent.
    fn check(wide: &WideBvh, boxes: &[Aabb]) {
        check_tight(wide, boxes, true);
    }

    /// With `tight`, also that each decoded bound lies at most one cell (plus the ulps of
    /// rounding) outside the true one (not so where split oversized leaves keep their
    /// parent's box).
    fn check_tight(wide: &WideBvh, boxes: &[Aabb], tight: bool) {
        let mut seen = vec![0; boxes.len()];
        walk(wide, boxes, 0, &mut seen, tight);
        assert!(
            seen.iter().all(|&s| s == 1),
            "a primitive not seen exactly once"
        );
        assert_eq!(wide.order.len(), boxes.len());
    }

    fn walk(wide: &WideBvh, boxes: &[Aabb], i: usize, seen: &mut [u32], tight: bool) -> Aabb {
        let n = &wide.nodes[i];
        let mut all = Aabb::EMPTY;
        let mut interior = 0;
        let mut prims = 0;
        for s in 0..WIDTH {
            let truth = match n.slot(s) {
                Slot::Empty => {
                    for a in 0..3 {
                        assert_eq!((n.q_lo[a][s], n.q_hi[a][s]), (255, 0));
                    }
                    continue;
                }
                Slot::Interior(c) => {
                    assert_eq!(c, n.child_base + interior, "interior slots in order");
                    assert!(c as usize > i);
                    interior += 1;
                    walk(wide, boxes, c as usize, seen, tight)
                }
                Slot::Leaf { first, count } => {
                    assert_eq!(first, n.prim_base + prims, "leaf slots in order");
                    assert!((1..=7).contains(&count));
                    prims += count;
                    (first..first + count).fold(Aabb::EMPTY, |a, r| {
                        let p = wide.order[r as usize] as usize;
                        seen[p] += 1;
                        a.union(boxes[p])
                    })
                }
            };
            let d = decode_child(n, s).unwrap();
            assert!(
                d.min.cmple(truth.min).all() && d.max.cmpge(truth.max).all(),
                "node {i} slot {s}: decoded {d:?} does not contain {truth:?}"
            );
            if tight {
                for a in 0..3 {
                    let slack = |x: f32| n.step(a) + 2.0 * f32::EPSILON * x.abs();
                    assert!(
                        d.min[a] >= truth.min[a] - slack(truth.min[a]),
                        "loose: {d:?} {truth:?}"
                    );
                    assert!(
                        d.max[a] <= truth.max[a] + slack(truth.max[a]),
                        "loose: {d:?} {truth:?}"
                    );
                }
            }
            all = all.union(truth);
        }
        // Split oversized leaves keep their parent's box: the origin may lie below.
        assert!(n.origin.cmple(all.min).all());
        if tight {
            assert_eq!(n.origin, all.min);
        }
        all
    }

    fn methods() -> [Collapse; 4] {
        [
            Collapse::Greedy,
            Collapse::Sah { max_leaf: 0 },
            Collapse::Sah { max_leaf: 4 },
            Collapse::Sah { max_leaf: 7 },
        ]
    }

    #[test]
    fn decoded_boxes_contain_children_at_every_scale_and_offset() {
        let mut rng = Rng(1);
        for &scale in &[1e-3f32, 1.0, 1e3, 1e5] {
            for &offset in &[0.0f32, -3.7e4, 1e7] {
                for &n in &[1usize, 2, 9, 100, 3000] {
                    let boxes: Vec<Aabb> = (0..n)
                        .map(|_| {
                            let c = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * scale
                                + Vec3::splat(offset);
                            let e = Vec3::new(rng.f32(), rng.f32(), rng.f32()) * scale * 0.05;
                            // Some flat, some points.
                            let e = match rng.next() % 4 {
                                0 => e * Vec3::new(0.0, 1.0, 1.0),
                                1 => Vec3::ZERO,
                                _ => e,
                            };
                            Aabb {
                                min: c - e,
                                max: c + e,
                            }
                        })
                        .collect();
                    let bvh = build(&boxes);
                    for m in methods() {
                        check(&collapse_with(&bvh, m), &boxes);
                    }
                }
            }
        }
    }

    #[test]
    fn a_single_leaf_becomes_one_node_with_one_leaf_slot() {
        let boxes = vec![Aabb {
            min: Vec3::splat(1.0),
            max: Vec3::new(1.0, 2.0, 3.0),
        }];
        let wide = collapse(&build(&boxes));
        assert_eq!(wide.nodes.len(), 1);
        let n = &wide.nodes[0];
        assert_eq!(n.imask, 0);
        assert_eq!(n.slot(0), Slot::Leaf { first: 0, count: 1 });
        assert!((1..8).all(|s| n.slot(s) == Slot::Empty));
        assert_eq!(
            (wide.stats.depth, wide.stats.max_stack, wide.stats.leaves),
            (1, 0, 1)
        );
        check(&wide, &boxes);
        assert!(collapse(&Bvh::default()).nodes.is_empty());
    }

    #[test]
    fn coincident_boxes_zero_extent_axes_and_empty_slots_decode_inverted() {
        // All boxes one point far from the origin: every axis has zero extent.
        for p in [Vec3::ZERO, Vec3::new(1e7, -3.0, 1e-30), Vec3::splat(-5e5)] {
            let boxes = vec![Aabb { min: p, max: p }; 37];
            let bvh = build(&boxes);
            for m in methods() {
                let wide = collapse_with(&bvh, m);
                check(&wide, &boxes);
                for n in &wide.nodes {
                    for s in (0..8).filter(|&s| n.slot(s) == Slot::Empty) {
                        for a in 0..3 {
                            let lo = decode(n.origin[a], n.step(a), n.q_lo[a][s]);
                            let hi = decode(n.origin[a], n.step(a), n.q_hi[a][s]);
                            assert!(lo > hi, "empty slot decodes to {lo}..{hi}");
                        }
                    }
                }
            }
        }
    }

    /// Child bounds whose offsets from the origin f64 cannot hold exactly (tiny values
    /// beside huge ones, subnormals, neighbours of grid points): the f32 check must fix
    /// what the f64 estimate gets wrong.
    #[test]
    fn quantisation_is_verified_in_f32() {
        let mut rng = Rng(3);
        let nasty = [
            -3.0e38f32, -1e10, -1e7, -1.0, -1e-30, -1e-45, 0.0, 1e-45, 1e-38, 1e-30, 0.1, 1.0,
            255.0, 256.0, 3.0e5, 1e7, 1e10, 3.0e38,
        ];
        let value = |rng: &mut Rng| {
            let v = nasty[(rng.next() % nasty.len() as u64) as usize];
            match rng.next() % 4 {
                0 => v.next_up(),
                1 => v.next_down(),
                2 => v * (1.0 + rng.f32()),
                _ => v,
            }
        };
        for _ in 0..20_000 {
            let n = 1 + (rng.next() % 8) as usize;
            let boxes: Vec<Aabb> = (0..n)
                .map(|_| {
                    let p = Vec3::from_array([0; 3].map(|_| value(&mut rng)));
                    let q = Vec3::from_array([0; 3].map(|_| value(&mut rng)));
                    Aabb {
                        min: p.min(q),
                        max: p.max(q),
                    }
                })
                .filter(|b| b.min.is_finite() && b.max.is_finite())
                .collect();
            if boxes.is_empty() {
                continue;
            }
            let bounds = boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(*b));
            let mut node = WideNode {
                origin: Vec3::ZERO,
                exponents: [0; 3],
                imask: 0,
                child_base: 0,
                prim_base: 0,
                meta: [1; 8],
                q_lo: [[255; 8]; 3],
                q_hi: [[0; 8]; 3],
            };
            quantise(&mut node, bounds, &boxes);
            for (s, b) in boxes.iter().enumerate() {
                let d = decode_child(&node, s).unwrap();
                assert!(
                    d.min.cmple(b.min).all() && d.max.cmpge(b.max).all(),
                    "decoded {d:?} does not contain {b:?} (node {bounds:?})"
                );
            }
        }
    }

    #[test]
    fn exponents_are_the_smallest_that_fit() {
        for (origin, max) in [
            (0.0f32, 255.0f32),
            (0.0, 255.5),
            (1.0, 1.0 + 1e-3),
            (-7.0, 1e5),
        ] {
            let byte = first_exponent(origin, max);
            let e = byte as i32 - 127;
            let ext = max as f64 - origin as f64;
            assert!(255.0 * 2f64.powi(e) >= ext && 255.0 * 2f64.powi(e - 1) < ext);
        }
        assert_eq!(first_exponent(0.0, 255.0), 127);
        assert_eq!(first_exponent(0.0, 255.5), 128);
        assert_eq!(first_exponent(0.0, 0.0), MIN_EXPONENT_BYTE);
    }

    /// A hand-made binary tree with an oversized leaf (the build's depth cap) and leaves
    /// whose ranges are out of order.
    #[test]
    fn oversized_and_out_of_order_leaves() {
        let b = |x: f32| Aabb {
            min: Vec3::splat(x),
            max: Vec3::splat(x + 1.0),
        };
        let boxes: Vec<Aabb> = (0..40).map(|i| b(i as f32 * 0.1)).collect();
        let all = boxes.iter().fold(Aabb::EMPTY, |a, x| a.union(*x));
        let of = |r: std::ops::Range<usize>| boxes[r].iter().fold(Aabb::EMPTY, |a, x| a.union(*x));
        // Root: left = leaf of 30 (order 10..40), right = interior of two leaves out of order.
        let nodes = vec![
            BvhNode {
                bounds: all,
                left_or_first: 2,
                count: 0,
            },
            BvhNode {
                bounds: of(10..40),
                left_or_first: 10,
                count: 30,
            },
            BvhNode {
                bounds: of(0..10),
                left_or_first: 4,
                count: 0,
            },
            BvhNode {
                bounds: of(6..10),
                left_or_first: 6,
                count: 4,
            },
            BvhNode {
                bounds: of(0..6),
                left_or_first: 0,
                count: 6,
            },
        ];
        let bvh = Bvh {
            nodes,
            order: (0..40).collect(),
            stats: Default::default(),
        };
        for m in methods() {
            check_tight(&collapse_with(&bvh, m), &boxes, false);
        }
    }

    /// Merged leaves of up to 7 primitives in all 8 slots would put leaf offsets past 31:
    /// eight far-apart clusters of 7 nearly coincident boxes each (where one leaf of 7
    /// is cheaper than a node over smaller leaves).
    #[test]
    fn merged_leaves_fit_the_five_bit_offsets() {
        let mut rng = Rng(5);
        let boxes: Vec<Aabb> = (0..56)
            .map(|i| {
                let c = Vec3::new((i / 7 % 2) as f32, (i / 14 % 2) as f32, (i / 28) as f32) * 100.0
                    + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * 0.01;
                Aabb {
                    min: c,
                    max: c + 1.0,
                }
            })
            .collect();
        let bvh = build(&boxes);
        let wide = collapse_with(&bvh, Collapse::Sah { max_leaf: 7 });
        check(&wide, &boxes);
        let biggest = wide
            .nodes
            .iter()
            .flat_map(|n| (0..8).map(|s| n.slot(s)))
            .filter_map(|s| match s {
                Slot::Leaf { count, .. } => Some(count),
                _ => None,
            })
            .max();
        assert!(
            biggest > Some(4),
            "some leaves merged beyond the binary size"
        );
        assert!(
            wide.nodes.len() > 1,
            "some merged leaves made interior children"
        );
    }

    #[test]
    fn max_stack_follows_the_recurrence() {
        // A full 8-ary tree of 8^3 leaves (one primitive each): the root has 8 interior
        // children, each with 8 interior children of 8 leaves: 7 + 7 + 0.
        let boxes: Vec<Aabb> = (0..512)
            .map(|i| {
                let c = Vec3::new((i % 8) as f32, (i / 8 % 8) as f32, (i / 64) as f32) * 4.0;
                Aabb {
                    min: c,
                    max: c + 1.0,
                }
            })
            .collect();
        let wide = collapse_with(&build(&boxes), Collapse::Greedy);
        check(&wide, &boxes);
        let root = &wide.nodes[0];
        assert!(root.interior_count() >= 2);
        // Recompute by recursion.
        fn need(w: &WideBvh, i: usize) -> u32 {
            let n = &w.nodes[i];
            let k = n.interior_count();
            (0..k)
                .map(|c| k - 1 + need(w, (n.child_base + c) as usize))
                .max()
                .unwrap_or(0)
        }
        assert_eq!(wide.stats.max_stack, need(&wide, 0));
        assert!(wide.stats.max_stack > 0);
    }

    #[test]
    fn sah_is_never_worse_than_greedy_on_its_own_model() {
        let mut rng = Rng(9);
        let boxes: Vec<Aabb> = (0..5000)
            .map(|_| {
                let c = Vec3::new(rng.f32(), rng.f32(), rng.f32());
                Aabb {
                    min: c,
                    max: c + 0.01,
                }
            })
            .collect();
        let bvh = build(&boxes);
        let greedy = collapse_with(&bvh, Collapse::Greedy);
        let sah = collapse_with(&bvh, Collapse::Sah { max_leaf: 0 });
        let merged = collapse_with(&bvh, Collapse::Sah { max_leaf: 7 });
        assert!(sah.stats.sah_cost <= greedy.stats.sah_cost * (1.0 + 1e-5));
        assert!(merged.stats.sah_cost <= sah.stats.sah_cost * (1.0 + 1e-5));
        for w in [&greedy, &sah, &merged] {
            assert!(w.stats.nodes < bvh.nodes.len() / 2);
        }
    }
}
