//! The nearest point of a polyline, for the path deviation (docs/method.md
//! §3): the smallest squared distance from a point to any segment of the
//! polyline, exactly the value (to the bit) of taking the smallest over all
//! segments, found in about `log` of their number.
//!
//! The segments are kept in a tree of index ranges (consecutive samples of
//! a path are close, so a range's bounding box is tight). A point is looked
//! up branch and bound, first in the leaf of the segment nearest to the
//! previous point (the points of a path come in order too), then in the
//! subtrees beside the way from there up to the root. A box is passed over
//! only when every segment in it is certainly farther, in floating point,
//! than the nearest found so far (see [`Tree::margin`]): the segment that
//! attains the minimum is always examined, and the minimum of the same
//! computed values is the same number whatever the order.

/// Segments per leaf of the tree.
const LEAF: usize = 8;

/// Coordinate magnitudes within which the pruning margin is worked out; the
/// search examines every segment outside them (values that close to the
/// limits of `f64` would make the rounding bounds themselves overflow or
/// underflow).
const SMALLEST_SCALE: f64 = power_of_two(-400);
const LARGEST_SCALE: f64 = power_of_two(400);

/// `2^-500`: covers, in the margin, errors of the order of the smallest subnormal.
const TINY: f64 = power_of_two(-500);

/// `2^e` for a normal `e`.
const fn power_of_two(e: i32) -> f64 {
    f64::from_bits(((1023 + e) as u64) << 52)
}

/// Distances from points to a polyline, each the square root of the
/// smallest over the segments of [`squared_distance_to_segment`] (NaN
/// distances left out, as by `f64::min`).
#[derive(Debug)]
pub(crate) struct Polyline(Shape);

#[derive(Debug)]
enum Shape {
    /// No vertex: every point is infinitely far.
    Empty,
    /// One vertex: the distance to it.
    Point(Vec<f64>),
    /// Segments, and where the last point's nearest one was.
    Segments { tree: Tree, hint: usize, stack: Vec<(f64, usize)> },
}

impl Polyline {
    /// The polyline through `count` vertices, one after another in
    /// `vertices`, `dims` coordinates each.
    pub(crate) fn new(vertices: Vec<f64>, count: usize, dims: usize) -> Self {
        Self(match count {
            0 => Shape::Empty,
            1 => Shape::Point(vertices),
            _ => Shape::Segments { tree: Tree::new(vertices, count, dims), hint: 0, stack: Vec::new() },
        })
    }

    /// Distance from `p` (`dims` coordinates) to the polyline; quickest
    /// when `p` is near the previous point.
    pub(crate) fn distance(&mut self, p: &[f64]) -> f64 {
        match &mut self.0 {
            Shape::Empty => f64::INFINITY,
            Shape::Point(vertex) => squared_distance(p, vertex).sqrt(),
            // Every segment is at an infinite or NaN distance from a point
            // with a coordinate that is not finite.
            Shape::Segments { .. } if !p.iter().all(|x| x.is_finite()) => f64::INFINITY,
            Shape::Segments { tree, hint, stack } => {
                let nearest = tree.nearest(p, *hint, stack);
                *hint = nearest.segment;
                nearest.squared.sqrt()
            }
        }
    }
}

/// The segments of a polyline in a bounding-box tree: leaf `j` holds
/// segments `j LEAF..(j + 1) LEAF` (segment `s` joins vertices `s` and
/// `s + 1`), and the tree over the leaves, padded with empty ones to a power
/// of two, is laid out as a heap (the children of node `i` are `2i + 1` and
/// `2i + 2`, the leaves last): no pointers, little memory to go through.
#[derive(Debug)]
struct Tree {
    dims: usize,
    /// The vertices, one after another, `dims` coordinates each.
    vertices: Vec<f64>,
    /// Number of segments.
    segments: usize,
    /// Index of the first leaf (the number of inner nodes).
    first_leaf: usize,
    /// Per node, the smallest then the largest coordinates of its finite
    /// segments' vertices.
    boxes: Vec<f64>,
    /// Per node, whether it holds a segment with two finite vertices; the
    /// others are at NaN distance from every finite point, so they never
    /// count.
    any_finite: Vec<bool>,
    /// The largest magnitude of a finite vertex coordinate.
    scale: f64,
}

/// The nearest segment found for a point.
#[derive(Debug, Clone, Copy)]
struct Nearest {
    /// Its squared distance ([`f64::INFINITY`] when no segment has a number).
    squared: f64,
    /// Its index: where the next, nearby, point starts looking.
    segment: usize,
}

impl Tree {
    /// The tree of the polyline through `count >= 2` vertices.
    fn new(vertices: Vec<f64>, count: usize, dims: usize) -> Self {
        let scale = vertices.iter().filter(|v| v.is_finite()).fold(0.0, |s, v| larger(s, v.abs()));
        let segments = count - 1;
        let first_leaf = segments.div_ceil(LEAF).next_power_of_two() - 1;
        let nodes = 2 * first_leaf + 1;
        let empty =
            std::iter::repeat_n(f64::INFINITY, dims).chain(std::iter::repeat_n(f64::NEG_INFINITY, dims));
        let boxes = empty.cycle().take(nodes * 2 * dims).collect();
        let any_finite = vec![false; nodes];
        let mut tree = Self { dims, vertices, segments, first_leaf, boxes, any_finite, scale };
        for s in 0..segments {
            tree.include_segment(first_leaf + s / LEAF, s);
        }
        for node in (0..first_leaf).rev() {
            tree.any_finite[node] = tree.any_finite[2 * node + 1] || tree.any_finite[2 * node + 2];
            tree.widen(node, 2 * node + 1);
            tree.widen(node, 2 * node + 2);
        }
        tree
    }

    /// Vertex `i`.
    fn vertex(&self, i: usize) -> &[f64] {
        &self.vertices[i * self.dims..(i + 1) * self.dims]
    }

    /// The segments of leaf `node`.
    fn leaf_segments(&self, node: usize) -> std::ops::Range<usize> {
        let first = (node - self.first_leaf) * LEAF;
        first.min(self.segments)..(first + LEAF).min(self.segments)
    }

    /// Widens the box of `node` over the box of `child`.
    fn widen(&mut self, node: usize, child: usize) {
        let d = self.dims;
        for k in 0..d {
            let (lo, hi) = (self.boxes[2 * d * child + k], self.boxes[2 * d * child + d + k]);
            let b = &mut self.boxes[2 * d * node..2 * d * (node + 1)];
            b[k] = b[k].min(lo);
            b[d + k] = b[d + k].max(hi);
        }
    }

    /// Widens the box of leaf `node` over segment `s`, if both its vertices are finite.
    fn include_segment(&mut self, node: usize, s: usize) {
        let d = self.dims;
        if !(self.vertex(s).iter().chain(self.vertex(s + 1)).all(|v| v.is_finite())) {
            return;
        }
        self.any_finite[node] = true;
        for k in 0..d {
            let (a, b) = (self.vertices[s * d + k], self.vertices[(s + 1) * d + k]);
            let bounds = &mut self.boxes[2 * d * node..2 * d * (node + 1)];
            bounds[k] = bounds[k].min(a.min(b));
            bounds[d + k] = bounds[d + k].max(a.max(b));
        }
    }

    /// How much smaller than a box's computed distance a segment's computed
    /// distance can be, for a finite point whose coordinates (and the
    /// polyline's) are at most `scale` in magnitude.
    ///
    /// A computed segment distance is the distance to a point
    /// `a + s (b - a)` with some `s` in `[0, 1]`, which lies in the box, up
    /// to the rounding of that point (`~5 eps scale` a coordinate) and of
    /// the squares and their sum (`~(D + 2) eps`, relative); the box
    /// distance rounds likewise. With `|p - q|^2 <= 4 D scale^2`, the two can
    /// differ by at most `(8 D^2 + 41 D) eps scale^2`, plus terms of the
    /// order of the smallest subnormal that the `2^-500 scale` term covers
    /// for scales from 2^-400 up. The margin is 30 times or more that bound.
    fn margin(&self, scale: f64) -> f64 {
        if scale == 0.0 {
            // Every distance is exactly 0: the first segment is a nearest one.
            return 0.0;
        }
        if !(SMALLEST_SCALE..=LARGEST_SCALE).contains(&scale) {
            return f64::INFINITY;
        }
        let factor = 256.0 * ((self.dims + 2) * (self.dims + 2)) as f64;
        factor * (f64::EPSILON * scale * scale + scale * TINY)
    }

    /// The nearest segment to the finite point `p`, searched first in the
    /// leaf of segment `hint` and then in the subtrees beside the path from
    /// that leaf up to the root: each of them is passed over in one box test
    /// unless it comes near `p`.
    fn nearest(&self, p: &[f64], hint: usize, stack: &mut Vec<(f64, usize)>) -> Nearest {
        let scale = p.iter().fold(self.scale, |s, v| larger(s, v.abs()));
        let margin = self.margin(scale);
        let mut best = Nearest { squared: f64::INFINITY, segment: hint };
        let mut node = self.first_leaf + hint / LEAF;
        self.examine_leaf(p, node, margin, &mut best);
        // A distance of 0 cannot be beaten.
        while node > 0 && best.squared > 0.0 {
            let sibling = if node % 2 == 1 { node + 1 } else { node - 1 };
            self.search(p, sibling, margin, &mut best, stack);
            node = (node - 1) / 2;
        }
        best
    }

    /// Searches the subtree of `root` for a segment nearer than `best`, depth
    /// first, the nearer child first.
    fn search(&self, p: &[f64], root: usize, margin: f64, best: &mut Nearest, stack: &mut Vec<(f64, usize)>) {
        stack.clear();
        stack.push((self.bound(root, p), root));
        while let Some((bound, node)) = stack.pop() {
            if best.squared == 0.0 {
                return;
            }
            if bound > best.squared + margin {
                continue;
            }
            if node >= self.first_leaf {
                self.examine_leaf(p, node, margin, best);
            } else {
                let (left, right) = (2 * node + 1, 2 * node + 2);
                let a = (self.bound(left, p), left);
                let b = (self.bound(right, p), right);
                let (near, far) = if a.0 <= b.0 { (a, b) } else { (b, a) };
                stack.extend([far, near]);
            }
        }
    }

    /// The box distance of `node` (no segment in it is nearer, in exact
    /// arithmetic), infinite when it holds no finite segment.
    #[inline]
    fn bound(&self, node: usize, p: &[f64]) -> f64 {
        if !self.any_finite[node] {
            return f64::INFINITY;
        }
        let d = self.dims;
        let (lo, hi) = self.boxes[2 * d * node..2 * d * (node + 1)].split_at(d);
        box_distance(p, lo.iter().zip(hi).map(|(lo, hi)| (*lo, *hi)))
    }

    /// Updates `best` with the segments of leaf `node`, each first tested
    /// against its own box (which saves the division of most).
    fn examine_leaf(&self, p: &[f64], node: usize, margin: f64, best: &mut Nearest) {
        for s in self.leaf_segments(node) {
            let (a, b) = (self.vertex(s), self.vertex(s + 1));
            // A NaN coordinate gives that coordinate no gap, and such a
            // segment's distance is NaN, which never counts anyway.
            let bounds = a.iter().zip(b).map(|(a, b)| if a < b { (*a, *b) } else { (*b, *a) });
            if box_distance(p, bounds) > best.squared + margin {
                continue;
            }
            let squared = squared_distance_to_segment(p, a, b);
            if squared < best.squared {
                *best = Nearest { squared, segment: s };
            }
        }
    }
}

/// Squared distance from `p` to the box with per-coordinate `(lo, hi)`; a
/// NaN anywhere gives that coordinate no gap, so the result stays a lower
/// bound.
#[inline]
fn box_distance(p: &[f64], bounds: impl Iterator<Item = (f64, f64)>) -> f64 {
    p.iter()
        .zip(bounds)
        .map(|(x, (lo, hi))| {
            let gap = positive_part(larger(lo - x, x - hi));
            gap * gap
        })
        .sum()
}

/// `a` if it is the larger, else `b` (one instruction, unlike `f64::max`,
/// which also decides what a NaN gives).
#[inline]
fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// `x` if it is above 0, else 0 (also for NaN).
#[inline]
fn positive_part(x: f64) -> f64 {
    if x > 0.0 { x } else { 0.0 }
}

/// Squared distance between two points.
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Squared distance from `p` to the segment from `a` to `b`: to its point
/// `a + s (b - a)` nearest to `p`, `s` clamped to `[0, 1]`.
fn squared_distance_to_segment(p: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let (mut ab_ab, mut ap_ab) = (0.0, 0.0);
    for ((pi, ai), bi) in p.iter().zip(a).zip(b) {
        ab_ab += (bi - ai) * (bi - ai);
        ap_ab += (pi - ai) * (bi - ai);
    }
    let s = if ab_ab > 0.0 { (ap_ab / ab_ab).clamp(0.0, 1.0) } else { 0.0 };
    p.iter()
        .zip(a)
        .zip(b)
        .map(|((pi, ai), bi)| {
            let d = pi - (ai + s * (bi - ai));
            d * d
        })
        .sum()
}
