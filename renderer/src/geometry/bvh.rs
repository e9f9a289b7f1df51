//! A bounding volume hierarchy built by binned SAH, collapsed to four children per
//! node, with closest-hit and any-hit traversal.
//!
//! # Construction (Wald 2007, "On fast construction of SAH-based bounding volume
//! hierarchies", IEEE Symposium on Interactive Ray Tracing)
//!
//! Top down, for the primitives of a node:
//!
//! 1. **Bounds**: the union of the primitives' boxes, and the box of their centroids.
//! 2. **Binning**: along each axis the centroid box is cut into `bins` equal intervals
//!    (16 by default); one pass counts the primitives of each bin and grows the bin's
//!    box (Wald bins along the widest axis only; we bin all three).
//! 3. **Sweep**: for every plane between bins, prefix and suffix sweeps give the counts
//!    and surface areas of both sides, and the surface area heuristic (Goldsmith &
//!    Salmon 1987; MacDonald & Booth 1990) estimates the cost of the split,
//!    `C = C_trav + (A_L N_L + A_R N_R) / A` in units of one primitive test.
//! 4. **Decision**: a node with at most `max_leaf_size` primitives (4) becomes a leaf
//!    if `N <= C`; larger nodes are always split, at the cheapest plane. Where SAH
//!    cannot split (all centroids equal, a box of zero area) or the tree would grow
//!    too deep for the traversal stack, the node is split at the object median of its
//!    widest centroid axis, so every leaf holds at most `max_leaf_size` primitives
//!    whatever the input.
//! 5. **Partition** the primitive indices in place and recurse; subtrees of more than
//!    [`PARALLEL_THRESHOLD`] primitives are built in parallel with `rayon::join`.
//!    Each subtree is a pure function of its primitives, so the tree does not depend on
//!    the number of threads or on scheduling: the same input gives the same tree.
//!
//! # Four-wide nodes
//!
//! The binary tree is then collapsed into nodes of up to four children (as in Embree
//! and pbrt-v4's GPU path; Wald, Benthin & Boulos 2008, "Getting rid of packets"): a
//! node takes its two children and, while it has fewer than four, replaces the
//! interior child with the largest surface area by that child's two children. Each
//! [`BvhNode`] is two cache lines: the four children's boxes in `f32`, rounded outward,
//! structure of arrays ([`Aabb4`]), and what each child is (an interior node, a leaf,
//! or nothing). A ray tests all four boxes at once with the conservative `f32` slab
//! test of [`aabb4`](super::aabb4), which never culls a box the exact ray segment
//! meets; rays outside the range where that is proved (origins beyond `2^64`, direction
//! components below `2^-60` that are not zero; no renderer makes them) use the `f64`
//! slab test of [`Aabb::intersect`] on the same boxes.
//!
//! Leaves hold at most `max_leaf_size` primitives, in leaf order, and are stored as
//! packs of four ([`Triangle4`]): triangles ([`Primitive::as_triangle`]) are tested four
//! at a time with exactly the arithmetic of [`Triangle::intersect`](super::Triangle::intersect),
//! so they return the same hits bit for bit; other primitives (spheres) are tested
//! one by one through [`Primitive::intersect`].
//!
//! # Traversal
//!
//! Iterative, with a fixed stack (its size picked from the tree's depth, so that a
//! small scene does not pay for initialising a deep one's). At an interior node the four
//! boxes are tested; a lone child hit is visited at once, otherwise the children hit
//! are visited nearest first and the others pushed with their entry distances, which
//! are compared with the limit of the closest hit found so far when they are popped.
//! `occluded` stops at the first hit and does not order.
//!
//! Tried and dropped (measured on the Cornell box): an SAH that counts leaf costs in
//! packs of four (`ceil(N/4)`, as Embree counts blocks) makes leaves fuller, but a pack
//! test costs two to three box tests, so the tree with smaller leaves was 10-25%
//! faster; a branch-free push of the children hit (each written to its sorted slot)
//! was slower than the branches it removed.
//!
//! **The closest hit** is the hit with the smallest `t`, ties broken by the smallest
//! primitive index (in input order), the same rule as [`brute_force_intersect`], so the
//! two agree exactly. This is the lexicographic minimum of `(t, index)` over all hits, so
//! it does not depend on the order in which leaves are visited, as long as no leaf that
//! may hold a hit with `t <= t_best` is culled: boxes are culled only when the box test,
//! conservative for the closed segment `[0, t_best]`, says the exact segment misses
//! them, so an equally close primitive in a box not yet visited is still found. Within
//! a leaf, every primitive is tested against the `t_best` from before the leaf; a hit
//! beyond a closer one found in the same leaf then loses the comparison, as it would
//! have failed the test.

use glam::DVec3;

use super::aabb::Aabb;
use super::aabb4::{may_enter, Aabb4, Aabb4Entries, Aabb4Ray, F32_BOX_LIMIT};
use super::primitive::{Primitive, PrimitiveHit};
use super::ray::{PreparedRay, Ray};
use super::triangle4::{Triangle4, LANES};

/// Subtrees with more primitives than this are built in parallel.
pub const PARALLEL_THRESHOLD: usize = 4096;

/// Maximum depth of the binary tree (and so of the four-wide one).
const MAX_DEPTH: usize = 64;

/// Size of the traversal stack: a node pushes at most four children after popping
/// itself, so three more per level of the four-wide tree, which is at most `MAX_DEPTH`
/// levels deep; plus one for the nearest child, which is pushed and popped at once, and
/// [`SCRATCH`] slots past the top that the branch-free push writes missed children to.
/// Trees with `max_pending` up to 10 (58) use a stack of 16 (64) entries instead, which
/// is cheaper to initialise.
const STACK_SIZE: usize = 3 * MAX_DEPTH + 1 + SCRATCH + 1;

/// The slot above the top of the stack that missed children are written to.
const SCRATCH: usize = 4;

/// Construction parameters. The defaults are what the renderer uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhOptions {
    /// Number of SAH bins per axis (2..=256; default 16).
    pub bins: usize,
    /// Largest number of primitives in a leaf (1..=255; default 4).
    pub max_leaf_size: usize,
    /// Cost of visiting a node in units of one primitive test (default 1).
    pub traversal_cost: f64,
}

impl Default for BvhOptions {
    fn default() -> Self {
        BvhOptions {
            bins: 16,
            max_leaf_size: 4,
            traversal_cost: 1.0,
        }
    }
}

/// An interior node of the flattened tree: the boxes of its (up to) four children and
/// what they are. Leaves have no node of their own; their packs are referred to by the
/// parent.
///
/// The boxes are stored in `f32`, rounded outward (min down, max up), structure of
/// arrays, so the node is two cache lines and a ray tests all four boxes with a dozen
/// vector instructions. Rounding outward only grows boxes, so no hit is lost.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct BvhNode {
    bounds: Aabb4,
    children: [ChildRef; 4],
}

/// A child of a node, as stored: `count == 0` is an interior node (index `offset` into
/// the nodes) or, with `offset == u32::MAX`, an empty slot; otherwise a leaf of `count`
/// primitives, in the packs from `offset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ChildRef {
    offset: u32,
    count: u32,
}

impl ChildRef {
    /// An empty slot of a node.
    const EMPTY: ChildRef = ChildRef {
        offset: u32::MAX,
        count: 0,
    };

    /// All zero bits: the filler of unused stack slots (so filling the stack is a
    /// `memset`; filling it with anything else cost 15% of a Cornell-box trace).
    const ZERO: ChildRef = ChildRef {
        offset: 0,
        count: 0,
    };
}

/// What a child of a [`BvhNode`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BvhChild {
    /// An interior node: index into [`Bvh::nodes`].
    Node(usize),
    /// A leaf: primitives `first..first + count` of [`Bvh::primitives`].
    Leaf {
        /// Index of the first primitive.
        first: usize,
        /// Number of primitives (>= 1).
        count: usize,
    },
}

/// Up to four consecutive primitives of a leaf: the triangles among them in a
/// [`Triangle4`], the others tested one by one.
#[derive(Debug, Clone, PartialEq)]
#[repr(C, align(64))]
struct LeafPack {
    triangles: Triangle4,
    /// Leaf-order index of the primitive in lane 0; lane `i` holds `first + i`.
    first: u32,
    /// Lanes holding a primitive that is not a triangle.
    others: [bool; LANES],
    /// Whether any lane is in `others`.
    has_others: bool,
}

impl BvhNode {
    /// The box of child `i` (0 to 3), as stored (rounded outward to `f32`; empty for an
    /// empty slot).
    pub fn child_bounds(&self, i: usize) -> Aabb {
        self.bounds.get(i)
    }

    /// The number of children (2 to 4; the slots after them are empty).
    pub fn len(&self) -> usize {
        self.children
            .iter()
            .filter(|c| **c != ChildRef::EMPTY)
            .count()
    }

    /// Whether the node has no children (never, for nodes of a built tree).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The closest (or any) hit found in a BVH.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhHit<H> {
    /// Index of the primitive in the order the BVH was given them.
    pub primitive: usize,
    /// The primitive's hit record.
    pub hit: H,
}

/// Shape of a built tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhStats {
    /// Number of primitives.
    pub primitives: usize,
    /// Number of nodes (interior and leaves).
    pub nodes: usize,
    /// Number of leaves.
    pub leaves: usize,
    /// Length of the longest root-to-leaf path of the four-wide tree (a lone root leaf
    /// has depth 1).
    pub depth: usize,
    /// Most primitives in one leaf.
    pub max_leaf_size: usize,
    /// Expected cost of a ray that meets the root box, in primitive tests: the SAH sum
    /// `sum_interior C_trav A/A_root + sum_leaves N A/A_root` over the four-wide tree
    /// (with `C_trav` from the options).
    pub sah_cost: f64,
}

/// A bounding volume hierarchy over primitives of type `P`.
#[derive(Debug, Clone)]
pub struct Bvh<P> {
    /// Interior nodes, depth first (the first is the root's, if the root is not a leaf).
    nodes: Vec<BvhNode>,
    /// The leaves' packs, in leaf order.
    packs: Vec<LeafPack>,
    /// The root: a leaf or node 0.
    root: ChildRef,
    /// The box of everything, exact.
    root_bounds: Aabb,
    /// Whether all boxes are small enough for the `f32` slab test.
    f32_boxes: bool,
    /// Most entries on a traversal's stack: three for every interior node on a path,
    /// and the nearest child of the last.
    max_pending: usize,
    primitives: Vec<P>,
    /// `original_index[k]`: input position of `primitives[k]`.
    original_index: Vec<u32>,
    options: BvhOptions,
}

/// A primitive's box and centroid, all construction looks at.
#[derive(Debug, Clone, Copy)]
struct BuildPrimitive {
    bounds: Aabb,
    centroid: DVec3,
}

/// The binary tree before collapsing and flattening. Leaves refer to a range of the
/// partitioned index array.
enum BuildNode {
    Leaf {
        bounds: Aabb,
        start: usize,
        count: usize,
    },
    Interior {
        bounds: Aabb,
        children: Box<[BuildNode; 2]>,
    },
}

#[derive(Clone, Copy)]
struct Bin {
    bounds: Aabb,
    count: usize,
}

/// The box test of a traversal: [`Aabb4::entries`] for rays in its range, else
/// [`Aabb4::entries_f64`].
trait BoxTest {
    /// The children of `boxes` the segment ending at `t_max` (whose [`Aabb4Ray::limit`]
    /// is `limit`) may enter.
    fn entries(&self, boxes: &Aabb4, t_max: f64, limit: f32) -> Aabb4Entries;
}

/// The conservative `f32` test.
struct F32Boxes(Aabb4Ray);

impl BoxTest for F32Boxes {
    #[inline(always)]
    fn entries(&self, boxes: &Aabb4, _: f64, limit: f32) -> Aabb4Entries {
        boxes.entries(&self.0, limit)
    }
}

/// The `f64` test.
struct F64Boxes<'a>(&'a PreparedRay);

impl BoxTest for F64Boxes<'_> {
    #[inline(always)]
    fn entries(&self, boxes: &Aabb4, t_max: f64, _: f32) -> Aabb4Entries {
        boxes.entries_f64(self.0, t_max)
    }
}

/// The closest hit found so far, with the limit of the box test that goes with it.
struct Closest<H> {
    best: Option<BvhHit<H>>,
    t_best: f64,
    limit: f32,
}

impl<H: PrimitiveHit> Closest<H> {
    /// Take `hit` of the primitive with input index `index` if it is closer (ties to the
    /// smaller index).
    #[inline(always)]
    fn offer(&mut self, index: usize, hit: H) {
        let t = hit.t();
        let closer = match &self.best {
            None => true,
            Some(b) => t < self.t_best || (t == self.t_best && index < b.primitive),
        };
        if closer {
            self.t_best = t;
            self.best = Some(BvhHit {
                primitive: index,
                hit,
            });
        }
    }
}

impl<P: Primitive> Bvh<P> {
    /// Build with the default options.
    pub fn new(primitives: Vec<P>) -> Bvh<P> {
        Bvh::with_options(primitives, BvhOptions::default())
    }

    /// Build with `options` (values outside their documented ranges are clamped into
    /// them).
    ///
    /// # Panics
    /// If there are more than `u32::MAX` primitives.
    pub fn with_options(primitives: Vec<P>, options: BvhOptions) -> Bvh<P> {
        use rayon::prelude::*;
        assert!(
            primitives.len() < u32::MAX as usize,
            "a BVH holds at most 2^32 - 2 primitives"
        );
        let options = BvhOptions {
            bins: options.bins.clamp(2, 256),
            max_leaf_size: options.max_leaf_size.clamp(1, 255),
            traversal_cost: if options.traversal_cost.is_finite() {
                options.traversal_cost.max(0.0)
            } else {
                1.0
            },
        };
        if primitives.is_empty() {
            return Bvh {
                nodes: Vec::new(),
                packs: Vec::new(),
                root: ChildRef::EMPTY,
                root_bounds: Aabb::EMPTY,
                f32_boxes: false,
                max_pending: 0,
                primitives,
                original_index: Vec::new(),
                options,
            };
        }
        let build: Vec<BuildPrimitive> = primitives
            .par_iter()
            .map(|p| {
                let bounds = p.bounds();
                BuildPrimitive {
                    bounds,
                    centroid: bounds.centroid(),
                }
            })
            .collect();
        let mut order: Vec<u32> = (0..primitives.len() as u32).collect();
        let root = build_node(&build, &mut order, 0, 1, &options);
        let root_bounds = root.bounds();

        // Reorder the primitives to leaf order.
        let mut slots: Vec<Option<P>> = primitives.into_iter().map(Some).collect();
        let primitives: Vec<P> = order
            .iter()
            .map(|&i| slots[i as usize].take().expect("each index once"))
            .collect();

        let mut nodes = Vec::with_capacity(primitives.len() / options.max_leaf_size + 1);
        let mut packs = Vec::with_capacity(primitives.len() / LANES + 1);
        let root = flatten(&root, &primitives, &mut nodes, &mut packs);
        let limit = DVec3::splat(F32_BOX_LIMIT);
        let f32_boxes =
            root_bounds.min.abs().cmple(limit).all() && root_bounds.max.abs().cmple(limit).all();
        let mut bvh = Bvh {
            nodes,
            packs,
            root,
            root_bounds,
            f32_boxes,
            max_pending: STACK_SIZE,
            primitives,
            original_index: order,
            options,
        };
        bvh.max_pending = 3 * (bvh.stats().depth - 1) + 1;
        assert!(
            bvh.max_pending + SCRATCH < STACK_SIZE,
            "the tree is at most MAX_DEPTH deep"
        );
        bvh
    }

    /// The closest hit with `0 < t <= t_max` (smallest `t`, ties to the smallest
    /// primitive index).
    pub fn intersect(&self, ray: &Ray, t_max: f64) -> Option<BvhHit<P::Hit>> {
        // A NaN t_max hits nothing, as the slab test decided before.
        if self.primitives.is_empty() || t_max.is_nan() || t_max < 0.0 {
            return None;
        }
        let prepared = PreparedRay::new(ray);
        match Aabb4Ray::new(&prepared).filter(|_| self.f32_boxes) {
            Some(box_ray) => {
                let test = F32Boxes(box_ray);
                if self.max_pending + SCRATCH < 16 {
                    self.closest::<16, _>(&prepared, t_max, &test)
                } else if self.max_pending + SCRATCH < 64 {
                    self.closest::<64, _>(&prepared, t_max, &test)
                } else {
                    self.closest::<STACK_SIZE, _>(&prepared, t_max, &test)
                }
            }
            None => self.closest::<STACK_SIZE, _>(&prepared, t_max, &F64Boxes(&prepared)),
        }
    }

    /// Whether any primitive is hit with `0 < t <= t_max` (shadow rays).
    pub fn occluded(&self, ray: &Ray, t_max: f64) -> bool {
        if self.primitives.is_empty() || t_max.is_nan() || t_max < 0.0 {
            return false;
        }
        let prepared = PreparedRay::new(ray);
        match Aabb4Ray::new(&prepared).filter(|_| self.f32_boxes) {
            Some(box_ray) => {
                let test = F32Boxes(box_ray);
                if self.max_pending + SCRATCH < 16 {
                    self.any_hit::<16, _>(&prepared, t_max, &test)
                } else if self.max_pending + SCRATCH < 64 {
                    self.any_hit::<64, _>(&prepared, t_max, &test)
                } else {
                    self.any_hit::<STACK_SIZE, _>(&prepared, t_max, &test)
                }
            }
            None => self.any_hit::<STACK_SIZE, _>(&prepared, t_max, &F64Boxes(&prepared)),
        }
    }

    /// Closest-hit traversal with the box test `boxes`, with a stack of `N >=
    /// max_pending` entries.
    #[inline(always)]
    fn closest<const N: usize, B: BoxTest>(
        &self,
        ray: &PreparedRay,
        t_max: f64,
        boxes: &B,
    ) -> Option<BvhHit<P::Hit>> {
        let mut closest = Closest {
            best: None,
            t_best: t_max,
            limit: Aabb4Ray::limit(t_max),
        };
        let mut stack = [(ChildRef::ZERO, 0.0f32); N];
        let mut stack_len = 0;
        let mut current = self.root;
        loop {
            if current.count > 0 {
                let t_before = closest.t_best;
                self.leaf_closest(current, ray, &mut closest);
                if closest.t_best != t_before {
                    closest.limit = Aabb4Ray::limit(closest.t_best);
                }
            } else {
                let node = &self.nodes[current.offset as usize];
                let e = boxes.entries(&node.bounds, closest.t_best, closest.limit);
                match e.hit.count_ones() {
                    0 => {}
                    1 => {
                        current = node.children[e.hit.trailing_zeros() as usize];
                        continue;
                    }
                    n => {
                        // The children hit, sorted by entry distance, farthest first.
                        let n = n as usize;
                        let mut hit = [(ChildRef::ZERO, 0.0f32); 4];
                        let mut lanes = e.hit;
                        for entry in &mut hit[..n] {
                            let i = lanes.trailing_zeros() as usize;
                            lanes &= lanes - 1;
                            *entry = (node.children[i], e.t_enter[i]);
                        }
                        for i in 1..n {
                            let mut j = i;
                            while j > 0 && hit[j - 1].1 < hit[j].1 {
                                hit.swap(j - 1, j);
                                j -= 1;
                            }
                        }
                        for &entry in &hit[..n - 1] {
                            stack[stack_len] = entry;
                            stack_len += 1;
                        }
                        current = hit[n - 1].0;
                        continue;
                    }
                }
            }
            // Pop the next subtree that may still hold a hit as close as the best.
            loop {
                if stack_len == 0 {
                    return closest.best;
                }
                stack_len -= 1;
                let (child, t_enter) = stack[stack_len];
                if may_enter(t_enter, closest.limit) {
                    current = child;
                    break;
                }
            }
        }
    }

    /// Offer every hit of the leaf `leaf` with `t <= t_best` to `closest`.
    #[inline(always)]
    fn leaf_closest(&self, leaf: ChildRef, ray: &PreparedRay, closest: &mut Closest<P::Hit>) {
        let first = leaf.offset as usize;
        let t_max = closest.t_best;
        for pack in &self.packs[first..first + (leaf.count as usize).div_ceil(LANES)] {
            let k = pack.first as usize;
            if let Some(hits) = pack.triangles.intersect(ray, t_max) {
                let mut lanes = hits.hit;
                while lanes != 0 {
                    let lane = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    let index = self.original_index[k + lane] as usize;
                    closest.offer(index, P::from_triangle_hit(hits.lane(lane)));
                }
            }
            if pack.has_others {
                for lane in 0..LANES {
                    if pack.others[lane] {
                        if let Some(hit) = self.primitives[k + lane].intersect(ray, t_max) {
                            let index = self.original_index[k + lane] as usize;
                            closest.offer(index, hit);
                        }
                    }
                }
            }
        }
    }

    /// Any-hit traversal with the box test `boxes`, with a stack of `N >= max_pending`
    /// entries.
    #[inline(always)]
    fn any_hit<const N: usize, B: BoxTest>(
        &self,
        ray: &PreparedRay,
        t_max: f64,
        boxes: &B,
    ) -> bool {
        let limit = Aabb4Ray::limit(t_max);
        let mut stack = [ChildRef::ZERO; N];
        let mut stack_len = 0;
        let mut current = self.root;
        loop {
            if current.count > 0 {
                let first = current.offset as usize;
                let packs = &self.packs[first..first + (current.count as usize).div_ceil(LANES)];
                for pack in packs {
                    if pack.triangles.intersect(ray, t_max).is_some() {
                        return true;
                    }
                    if pack.has_others {
                        let k = pack.first as usize;
                        for lane in 0..LANES {
                            if pack.others[lane] && self.primitives[k + lane].occludes(ray, t_max) {
                                return true;
                            }
                        }
                    }
                }
            } else {
                let node = &self.nodes[current.offset as usize];
                let e = boxes.entries(&node.bounds, t_max, limit);
                if e.hit != 0 {
                    // Go to the first child hit, push the others.
                    let mut lanes = e.hit;
                    current = node.children[lanes.trailing_zeros() as usize];
                    lanes &= lanes - 1;
                    while lanes != 0 {
                        stack[stack_len] = node.children[lanes.trailing_zeros() as usize];
                        stack_len += 1;
                        lanes &= lanes - 1;
                    }
                    continue;
                }
            }
            if stack_len == 0 {
                return false;
            }
            stack_len -= 1;
            current = stack[stack_len];
        }
    }
}

impl<P> Bvh<P> {
    /// The primitives in leaf order.
    pub fn primitives(&self) -> &[P] {
        &self.primitives
    }

    /// `primitive_order()[k]` is the input index of `primitives()[k]`.
    pub fn primitive_order(&self) -> &[u32] {
        &self.original_index
    }

    /// The interior nodes, depth first (empty if the root is a leaf).
    pub fn nodes(&self) -> &[BvhNode] {
        &self.nodes
    }

    /// Child `i` (0 to 3) of `node`; `None` for an empty slot.
    pub fn child(&self, node: &BvhNode, i: usize) -> Option<BvhChild> {
        self.resolve(node.children[i])
    }

    fn resolve(&self, child: ChildRef) -> Option<BvhChild> {
        if child == ChildRef::EMPTY {
            None
        } else if child.count == 0 {
            Some(BvhChild::Node(child.offset as usize))
        } else {
            Some(BvhChild::Leaf {
                first: self.packs[child.offset as usize].first as usize,
                count: child.count as usize,
            })
        }
    }

    /// The root: a leaf, or node 0. `None` for an empty BVH.
    pub fn root(&self) -> Option<BvhChild> {
        self.resolve(self.root)
    }

    /// The box of everything (empty for an empty BVH).
    pub fn bounds(&self) -> Aabb {
        self.root_bounds
    }

    /// The options the tree was built with.
    pub fn options(&self) -> BvhOptions {
        self.options
    }

    /// Counts, depth and SAH cost of the tree.
    pub fn stats(&self) -> BvhStats {
        let mut stats = BvhStats {
            primitives: self.primitives.len(),
            nodes: 0,
            leaves: 0,
            depth: 0,
            max_leaf_size: 0,
            sah_cost: 0.0,
        };
        let Some(root) = self.root() else {
            return stats;
        };
        let root_area = self.root_bounds.surface_area();
        let relative_area = |b: &Aabb| {
            if root_area > 0.0 {
                b.surface_area() / root_area
            } else {
                1.0
            }
        };
        let mut stack = vec![(root, self.root_bounds, 1usize)];
        while let Some((child, bounds, depth)) = stack.pop() {
            stats.nodes += 1;
            stats.depth = stats.depth.max(depth);
            match child {
                BvhChild::Leaf { count, .. } => {
                    stats.leaves += 1;
                    stats.max_leaf_size = stats.max_leaf_size.max(count);
                    stats.sah_cost += count as f64 * relative_area(&bounds);
                }
                BvhChild::Node(i) => {
                    stats.sah_cost += self.options.traversal_cost * relative_area(&bounds);
                    let node = &self.nodes[i];
                    for k in 0..4 {
                        if let Some(c) = self.child(node, k) {
                            stack.push((c, node.child_bounds(k), depth + 1));
                        }
                    }
                }
            }
        }
        stats
    }
}

/// The closest hit by testing every primitive: the reference the BVH is tested against
/// (same tie rule: smallest `t`, then smallest index).
pub fn brute_force_intersect<P: Primitive>(
    primitives: &[P],
    ray: &Ray,
    t_max: f64,
) -> Option<BvhHit<P::Hit>> {
    let ray = PreparedRay::new(ray);
    let mut best: Option<BvhHit<P::Hit>> = None;
    let mut t_best = t_max;
    for (index, p) in primitives.iter().enumerate() {
        if let Some(hit) = p.intersect(&ray, t_best) {
            // Indices increase, so only a strictly smaller t replaces an earlier hit.
            if best.is_none() || hit.t() < t_best {
                t_best = hit.t();
                best = Some(BvhHit {
                    primitive: index,
                    hit,
                });
            }
        }
    }
    best
}

/// Whether any primitive is hit with `0 < t <= t_max`, by testing every primitive.
pub fn brute_force_occluded<P: Primitive>(primitives: &[P], ray: &Ray, t_max: f64) -> bool {
    let ray = PreparedRay::new(ray);
    primitives.iter().any(|p| p.occludes(&ray, t_max))
}

/// Levels needed below a node of `n` primitives if every split halves it.
fn median_levels(n: usize, max_leaf_size: usize) -> usize {
    let mut levels = 0;
    let mut size = n;
    while size > max_leaf_size {
        size = size.div_ceil(2);
        levels += 1;
    }
    levels
}

fn build_node(
    prims: &[BuildPrimitive],
    indices: &mut [u32],
    start: usize,
    depth: usize,
    options: &BvhOptions,
) -> BuildNode {
    let n = indices.len();
    let (bounds, centroid_bounds) =
        indices
            .iter()
            .fold((Aabb::EMPTY, Aabb::EMPTY), |(b, c), &i| {
                let p = &prims[i as usize];
                (b.union(&p.bounds), c.union_point(p.centroid))
            });
    let leaf = || BuildNode::Leaf {
        bounds,
        start,
        count: n,
    };
    if n == 1 {
        return leaf();
    }

    let area = bounds.surface_area();
    let extent = centroid_bounds.extent();
    let median_only = depth + median_levels(n, options.max_leaf_size) + 1 >= MAX_DEPTH;
    // NaN-safe: a box with NaN coordinates gets no SAH split either.
    let can_bin = extent.max_element() > 0.0 && area > 0.0 && area.is_finite();

    let mid = if !can_bin || median_only {
        if n <= options.max_leaf_size {
            return leaf();
        }
        median_split(prims, indices, &extent)
    } else {
        match best_sah_split(prims, indices, &centroid_bounds, options) {
            Some(split) => {
                let split_cost = options.traversal_cost + split.cost / area;
                if n <= options.max_leaf_size && n as f64 <= split_cost {
                    return leaf();
                }
                let (axis, min, scale, bins) = (
                    split.axis,
                    centroid_bounds.min[split.axis],
                    split.scale,
                    options.bins,
                );
                partition(indices, |i| {
                    bin_index(prims[i as usize].centroid[axis], min, scale, bins) < split.plane
                })
            }
            None => {
                if n <= options.max_leaf_size {
                    return leaf();
                }
                median_split(prims, indices, &extent)
            }
        }
    };

    let (left, right) = indices.split_at_mut(mid);
    let (a, b) = if n > PARALLEL_THRESHOLD {
        rayon::join(
            || build_node(prims, left, start, depth + 1, options),
            || build_node(prims, right, start + mid, depth + 1, options),
        )
    } else {
        (
            build_node(prims, left, start, depth + 1, options),
            build_node(prims, right, start + mid, depth + 1, options),
        )
    };
    BuildNode::Interior {
        bounds,
        children: Box::new([a, b]),
    }
}

/// The cheapest SAH plane over all axes.
struct SahSplit {
    axis: usize,
    /// Bins `< plane` go left.
    plane: usize,
    /// `scale` of [`bin_index`] on `axis`.
    scale: f64,
    /// `A_L N_L + A_R N_R`.
    cost: f64,
}

#[inline]
fn bin_index(c: f64, min: f64, scale: f64, bins: usize) -> usize {
    (((c - min) * scale) as usize).min(bins - 1)
}

fn best_sah_split(
    prims: &[BuildPrimitive],
    indices: &[u32],
    centroid_bounds: &Aabb,
    options: &BvhOptions,
) -> Option<SahSplit> {
    let bins = options.bins;
    let extent = centroid_bounds.extent();
    let mut best: Option<SahSplit> = None;
    let empty = Bin {
        bounds: Aabb::EMPTY,
        count: 0,
    };
    let mut bin = vec![empty; bins];
    let mut right_area = vec![0.0; bins];
    let mut right_count = vec![0usize; bins];
    for axis in 0..3 {
        if extent[axis].is_nan() || extent[axis] <= 0.0 {
            continue;
        }
        // Slightly less than bins / extent, so the largest centroid lands in the last bin
        // by computation rather than by clamping alone (Wald 2007's `k1`).
        let scale = bins as f64 * (1.0 - 1e-6) / extent[axis];
        let min = centroid_bounds.min[axis];
        bin.fill(empty);
        for &i in indices {
            let p = &prims[i as usize];
            let b = &mut bin[bin_index(p.centroid[axis], min, scale, bins)];
            b.bounds = b.bounds.union(&p.bounds);
            b.count += 1;
        }
        // Suffix sweep: the right side of plane k holds bins k..bins.
        let mut acc = Aabb::EMPTY;
        let mut count = 0;
        for k in (1..bins).rev() {
            acc = acc.union(&bin[k].bounds);
            count += bin[k].count;
            right_area[k] = acc.surface_area();
            right_count[k] = count;
        }
        // Prefix sweep and cost of each plane.
        let mut acc = Aabb::EMPTY;
        let mut count = 0;
        for plane in 1..bins {
            acc = acc.union(&bin[plane - 1].bounds);
            count += bin[plane - 1].count;
            if count == 0 || right_count[plane] == 0 {
                continue;
            }
            let cost =
                acc.surface_area() * count as f64 + right_area[plane] * right_count[plane] as f64;
            if best.as_ref().is_none_or(|b| cost < b.cost) {
                best = Some(SahSplit {
                    axis,
                    plane,
                    scale,
                    cost,
                });
            }
        }
    }
    best
}

/// Split at the object median of the widest centroid axis; returns the size of the left
/// part. With all centroids equal any split is as good, and the order is kept.
fn median_split(prims: &[BuildPrimitive], indices: &mut [u32], extent: &DVec3) -> usize {
    let mid = indices.len() / 2;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    if extent[axis] > 0.0 {
        indices.select_nth_unstable_by(mid, |&a, &b| {
            let (ca, cb) = (
                prims[a as usize].centroid[axis],
                prims[b as usize].centroid[axis],
            );
            ca.total_cmp(&cb).then(a.cmp(&b))
        });
    }
    mid
}

/// Reorder `indices` so that those satisfying `left` come first; returns their number.
fn partition(indices: &mut [u32], left: impl Fn(u32) -> bool) -> usize {
    let mut first = 0;
    let mut last = indices.len();
    while first < last {
        if left(indices[first]) {
            first += 1;
        } else {
            last -= 1;
            indices.swap(first, last);
        }
    }
    first
}

impl BuildNode {
    fn bounds(&self) -> Aabb {
        match self {
            BuildNode::Leaf { bounds, .. } | BuildNode::Interior { bounds, .. } => *bounds,
        }
    }
}

/// Append the interior nodes below `node` depth first, collapsed to four children
/// each, and the packs of its leaves; returns the reference to it. `primitives` are in
/// leaf order.
fn flatten<P: Primitive>(
    node: &BuildNode,
    primitives: &[P],
    nodes: &mut Vec<BvhNode>,
    packs: &mut Vec<LeafPack>,
) -> ChildRef {
    match node {
        BuildNode::Leaf { start, count, .. } => {
            let first_pack = packs.len();
            for chunk_start in (*start..start + count).step_by(LANES) {
                let chunk = &primitives[chunk_start..(chunk_start + LANES).min(start + count)];
                let triangles: Vec<_> = chunk.iter().map(|p| p.as_triangle()).collect();
                let mut others = [false; LANES];
                for (lane, t) in triangles.iter().enumerate() {
                    others[lane] = t.is_none();
                }
                packs.push(LeafPack {
                    triangles: Triangle4::new(&triangles),
                    first: chunk_start as u32,
                    others,
                    has_others: others.iter().any(|&o| o),
                });
            }
            ChildRef {
                offset: first_pack as u32,
                count: *count as u32,
            }
        }
        BuildNode::Interior { children, .. } => {
            // Open the interior child with the largest area until there are four.
            let mut kids: Vec<&BuildNode> = vec![&children[0], &children[1]];
            while kids.len() < 4 {
                let mut widest: Option<(usize, f64)> = None;
                for (i, k) in kids.iter().enumerate() {
                    if let BuildNode::Interior { bounds, .. } = k {
                        let area = bounds.surface_area();
                        if widest.is_none_or(|(_, a)| area > a) {
                            widest = Some((i, area));
                        }
                    }
                }
                let Some((i, _)) = widest else { break };
                let BuildNode::Interior { children, .. } = kids[i] else {
                    unreachable!("chosen among interior nodes")
                };
                kids.splice(i..=i, [&children[0], &children[1]]);
            }
            let index = nodes.len();
            let boxes: Vec<Aabb> = kids.iter().map(|k| k.bounds()).collect();
            nodes.push(BvhNode {
                bounds: Aabb4::new(&boxes),
                children: [ChildRef::EMPTY; 4],
            });
            for (i, kid) in kids.iter().enumerate() {
                let child = flatten(kid, primitives, nodes, packs);
                nodes[index].children[i] = child;
            }
            ChildRef {
                offset: index as u32,
                count: 0,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::triangle::Triangle;

    fn grid(n: usize) -> Vec<Triangle> {
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let p = DVec3::new(i as f64, j as f64, 0.0);
                tris.push(Triangle::new(p, p + DVec3::X, p + DVec3::Y));
                tris.push(Triangle::new(
                    p + DVec3::X,
                    p + DVec3::ONE - DVec3::Z,
                    p + DVec3::Y,
                ));
            }
        }
        tris
    }

    #[test]
    fn leaves_hold_at_most_four_and_every_primitive_once() {
        let bvh = Bvh::new(grid(20));
        let stats = bvh.stats();
        assert!(stats.max_leaf_size <= 4);
        assert!(stats.depth < MAX_DEPTH);
        let mut seen = bvh.primitive_order().to_vec();
        seen.sort_unstable();
        assert_eq!(seen, (0..800).collect::<Vec<u32>>());
        // Every leaf's box contains its primitives' boxes, every node's its children's;
        // nodes have two to four children, in the first slots.
        let mut leaf_primitives = 0;
        for node in bvh.nodes() {
            assert!((2..=4).contains(&node.len()));
            for k in 0..4 {
                let outer = node.child_bounds(k);
                match bvh.child(node, k) {
                    None => {
                        assert!(k >= node.len());
                        assert!(outer.is_empty());
                    }
                    Some(BvhChild::Leaf { first, count }) => {
                        leaf_primitives += count;
                        for p in &bvh.primitives()[first..first + count] {
                            let b = p.bounds();
                            assert!(outer.contains(b.min) && outer.contains(b.max));
                        }
                    }
                    Some(BvhChild::Node(i)) => {
                        let inner = &bvh.nodes()[i];
                        for j in 0..inner.len() {
                            let inner = inner.child_bounds(j);
                            assert!(outer.contains(inner.min) && outer.contains(inner.max));
                        }
                    }
                }
            }
        }
        assert_eq!(leaf_primitives, 800);
        assert_eq!(std::mem::size_of::<BvhNode>(), 128);
        // Collapsing halves the depth or so: a binary tree over 200 leaves is at least
        // 8 deep.
        assert!(stats.depth <= 7, "{stats:?}");
    }

    #[test]
    fn identical_primitives_still_make_small_leaves() {
        let tri = Triangle::new(DVec3::ZERO, DVec3::X, DVec3::Y);
        let bvh = Bvh::new(vec![tri; 1000]);
        let stats = bvh.stats();
        assert!(
            stats.max_leaf_size <= 4 && stats.depth < MAX_DEPTH,
            "{stats:?}"
        );
        let hit = bvh
            .intersect(
                &Ray::new(DVec3::new(0.2, 0.2, 1.0), -DVec3::Z),
                f64::INFINITY,
            )
            .unwrap();
        assert_eq!(hit.primitive, 0);
    }

    #[test]
    fn the_empty_bvh_hits_nothing() {
        let bvh: Bvh<Triangle> = Bvh::new(Vec::new());
        let ray = Ray::new(DVec3::ZERO, DVec3::Z);
        assert!(bvh.intersect(&ray, f64::INFINITY).is_none());
        assert!(!bvh.occluded(&ray, f64::INFINITY));
        assert_eq!(bvh.stats().nodes, 0);
        assert!(bvh.root().is_none());
    }

    #[test]
    fn rays_outside_the_f32_range_take_the_f64_box_test_and_agree() {
        let tris = grid(6);
        let bvh = Bvh::new(tris.clone());
        assert!(bvh.f32_boxes);
        // A direction component of 1e-30 is below the f32 test's range.
        for d in [
            DVec3::new(1e-30, 0.3, -1.0),
            DVec3::new(0.3, -1e-30, -1.0),
            DVec3::new(0.0, 1e-70, -1.0),
        ] {
            let prepared = PreparedRay::new(&Ray::new(DVec3::ZERO, d));
            assert!(Aabb4Ray::new(&prepared).is_none());
            for i in 0..40 {
                let o = DVec3::new(0.15 * i as f64, 0.1 * i as f64 + 0.05, 2.0);
                let ray = Ray::new(o, d);
                let a = bvh.intersect(&ray, f64::INFINITY).map(|h| h.primitive);
                let b = brute_force_intersect(&tris, &ray, f64::INFINITY).map(|h| h.primitive);
                assert_eq!(a, b);
                assert_eq!(a.is_some(), bvh.occluded(&ray, f64::INFINITY));
            }
        }
        // A scene beyond 2^64 uses the f64 test for every ray.
        let far: Vec<Triangle> = tris
            .iter()
            .map(|t| Triangle::new(t.p0 * 1e20, t.p1 * 1e20, t.p2 * 1e20))
            .collect();
        let bvh = Bvh::new(far.clone());
        assert!(!bvh.f32_boxes);
        let ray = Ray::new(DVec3::new(2.1e20, 3.3e20, 1e21), -DVec3::Z);
        assert_eq!(
            bvh.intersect(&ray, f64::INFINITY).map(|h| h.primitive),
            brute_force_intersect(&far, &ray, f64::INFINITY).map(|h| h.primitive)
        );
    }

    #[test]
    fn median_levels_counts_halvings() {
        assert_eq!(median_levels(4, 4), 0);
        assert_eq!(median_levels(5, 4), 1);
        assert_eq!(median_levels(1 << 20, 4), 18);
    }
}
