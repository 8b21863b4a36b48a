//! CPU body of the kernel `interior2d` (two particles): for every cell of the grid, gather
//! the mode vectors `g_u(x) = (sin 2 pi u x1, sin 2 pi u x2)` from the axis table and decide
//! where 0 lies with respect to their convex hull.
//!
//! Mirror: `shaders/interior2d.wgsl` (same sweep, constants and bindings; change both together).
//!
//! Bindings:
//!   0: `Interior2dParams` (uniform), 1: axis table (`points * n_modes` values, row `k - 1`
//!   = point `k`), 2: classes out (one byte per cell, `i1 * points + i2`; the GPU packs four
//!   per u32 with rows padded to whole words), 3: counts out (one per class). The prefix
//!   variant `interior2d_prefixes` (counts per prefix of the mode list) has no GPU kernel yet.
//!
//! The test is an O(N) sweep over the vectors, no trigonometry (DESIGN.md section 2, "Two
//! particles", the angular-gap form): relative to the first nonzero vector w, it keeps the
//! extreme vectors on either side of w's line (`ConeSweep`), which is all the largest angular
//! gap depends on. Interior iff that gap is below pi; boundary iff it is exactly pi (two
//! exactly opposite extremes, or -w closing a half-plane), or a zero vector is present;
//! outside otherwise; degenerate iff no vector leaves w's line (rank < 2). Three cross
//! products per vector and no data-dependent branch but the final exit, which suits SIMD lanes
//! (the GPU kernel) as well as the CPU's branch predictor. The vectors only add up, so the
//! verdict for every prefix `u_1..u_j` of the mode list comes out of the same sweep, which
//! stops early once the vectors span the plane.

use crate::kernels::class::{Class, ClassCounts};
use bytemuck::{Pod, Zeroable};
use glam::DVec2;

/// Relative tolerance under which a cross product counts as zero (the two vectors are
/// collinear): `|a x b| <= CROSS_REL_TOL * (|a.x b.y| + |a.y b.x|)`. The grid's own
/// degeneracies are exact zeros; the tolerance absorbs rounding when the vectors carry
/// physical factors (radii, contrast, energies), which scale each term by a few ulps.
pub const CROSS_REL_TOL: f64 = 1e-12;

/// Uniform block of `interior2d` (WGSL `struct Interior2dParams`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct Interior2dParams {
    /// Points per axis.
    pub points: u32,
    /// Modes in the set (length of an axis-table row).
    pub n_modes: u32,
    /// First row (x1 index, 0-based) of this dispatch.
    pub row_offset: u32,
    /// Rows in this dispatch.
    pub rows: u32,
    /// Nonzero: visit only the fundamental domain of the grid's symmetry, with weights
    /// (counts only; see `for_each_cell`).
    pub folded: u32,
    /// Nonzero: write the class of every cell (binding 2).
    pub write_classes: u32,
    /// Padding to the WGSL struct's size, a multiple of 16 bytes.
    pub _pad: [u32; 2],
}

/// Sign of `a x b` with the tolerance above: -1, 0 or 1. The kernel's vectors have
/// coordinates in [-1, 1] (sines, or vectors scaled to unit max-norm), so `|a.x b.y| + |a.y b.x|
/// <= 2` and any `|a x b| > 2 CROSS_REL_TOL` is a clear sign: the exact test runs only below that.
#[inline(always)]
fn side(a: DVec2, b: DVec2) -> i32 {
    let p = a.x * b.y;
    let q = a.y * b.x;
    let d = p - q;
    if d > 2.0 * CROSS_REL_TOL {
        1
    } else if d < -2.0 * CROSS_REL_TOL {
        -1
    } else if d.abs() <= CROSS_REL_TOL * (p.abs() + q.abs()) {
        0
    } else if d > 0.0 {
        1
    } else {
        -1
    }
}

/// The sweep state. `w` is the first nonzero vector; every later nonzero vector lies strictly
/// left of it (L), strictly right (R), along it, or along `-w` (`opposite`). Of L the sweep
/// keeps the most counter-clockwise vector `left`, of R the most clockwise-from-`-w` one
/// `right` (both start as `w`, which every L or R vector beats). The sorted angles around 0
/// then have one gap that can reach pi: from `left` over `-w` to `right`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeSweep {
    w: DVec2,
    left: DVec2,
    right: DVec2,
    has_w: bool,
    has_left: bool,
    has_right: bool,
    opposite: bool,
    has_zero: bool,
}

impl Default for ConeSweep {
    fn default() -> Self {
        ConeSweep {
            w: DVec2::ZERO,
            left: DVec2::ZERO,
            right: DVec2::ZERO,
            has_w: false,
            has_left: false,
            has_right: false,
            opposite: false,
            has_zero: false,
        }
    }
}

impl ConeSweep {
    /// Adds one vector. Returns true once the vectors positively span the plane (final).
    #[inline(always)]
    pub fn push(&mut self, v: DVec2) -> bool {
        if v.x == 0.0 && v.y == 0.0 {
            self.has_zero = true;
            return self.is_plane();
        }
        if !self.has_w {
            (self.w, self.left, self.right, self.has_w) = (v, v, v, true);
            return false;
        }
        let s = side(self.w, v);
        // Branch-free updates: which of them applies is data-dependent.
        let into_left = s > 0 && side(self.left, v) > 0;
        let into_right = s < 0 && side(v, self.right) > 0;
        self.left = if into_left { v } else { self.left };
        self.right = if into_right { v } else { self.right };
        self.has_left |= s > 0;
        self.has_right |= s < 0;
        self.opposite |= s == 0 && self.w.dot(v) < 0.0;
        self.is_plane()
    }

    /// The gap from `left` to `right` is below pi (or split by `-w`): the plane.
    #[inline(always)]
    fn is_plane(&self) -> bool {
        self.has_left && self.has_right && (self.opposite || side(self.left, self.right) > 0)
    }

    /// The verdict for the vectors pushed so far.
    #[inline(always)]
    pub fn class(&self) -> Class {
        if !self.has_left && !self.has_right {
            // No vector off the line of w (or none at all): rank < 2.
            return Class::Degenerate;
        }
        let half_plane = if self.has_left && self.has_right {
            if self.is_plane() {
                return Class::Interior;
            }
            // left and right exactly opposite: the largest gap is exactly pi.
            !self.opposite && side(self.left, self.right) == 0
        } else {
            // All off-line vectors on one side; -w closes a half-plane.
            self.opposite
        };
        if half_plane || self.has_zero {
            Class::Boundary
        } else {
            Class::Outside
        }
    }
}

/// The verdict for any set of vectors in R^2 (physical or not). Each vector is first scaled to
/// unit max-norm (a positive factor: the verdict does not change), as `side` expects.
pub fn classify_vectors(vectors: impl IntoIterator<Item = DVec2>) -> Class {
    let mut sweep = ConeSweep::default();
    for v in vectors {
        let m = v.abs().max_element();
        let v = if m > 0.0 { v / m } else { v };
        if sweep.push(v) {
            break;
        }
    }
    sweep.class()
}

/// One cell: `a` and `b` are the axis-table rows of x1 and x2.
#[inline(always)]
pub fn interior2d_cell(a: &[f64], b: &[f64]) -> Class {
    let mut sweep = ConeSweep::default();
    for (&x, &y) in a.iter().zip(b) {
        if sweep.push(DVec2::new(x, y)) {
            return Class::Interior;
        }
    }
    sweep.class()
}

/// One cell, the verdict after every prefix of the mode list: `out[j]` for modes `u_1..u_{j+1}`.
#[inline(always)]
pub fn interior2d_cell_prefixes(a: &[f64], b: &[f64], out: &mut [Class]) {
    let mut sweep = ConeSweep::default();
    for j in 0..a.len() {
        if sweep.push(DVec2::new(a[j], b[j])) {
            out[j..].fill(Class::Interior);
            return;
        }
        out[j] = sweep.class();
    }
}

/// One dispatch: rows `row_offset .. row_offset + rows` of the grid. Writes the classes of
/// those rows into `classes` (when given, `rows * points` entries) and returns the counts.
pub fn interior2d(params: &Interior2dParams, axis: &[f64], classes: Option<&mut [u8]>) -> ClassCounts {
    let (p, n) = (params.points as usize, params.n_modes as usize);
    let mut counts = ClassCounts::default();
    let mut classes = classes;
    for r in 0..params.rows as usize {
        let i1 = params.row_offset as usize + r;
        let a = &axis[i1 * n..(i1 + 1) * n];
        for (i2, b) in axis.chunks_exact(n).take(p).enumerate() {
            let class = interior2d_cell(a, b);
            counts.add(class);
            if let Some(out) = classes.as_deref_mut() {
                out[r * p + i2] = class as u8;
            }
        }
    }
    counts
}

/// The cells a dispatch visits, with the number of grid cells each one stands for.
///
/// Unfolded: every cell of the rows, weight 1. Folded (`params.folded != 0`, only for grids
/// mapped onto themselves by `x -> 1 - x`, i.e. `(points + 1) * step == period`): the verdict
/// is invariant, bit for bit, under `x_i -> 1 - x_i` (the axis table is exactly antisymmetric,
/// `side` flips sign exactly) and under swapping x1 and x2, so the cells
/// `i1 <= i2 < half = ceil(points / 2)` stand for all eight images: weight `w(i1) w(i2)`,
/// doubled off the diagonal, with `w(i) = 1` on the middle index of an odd axis and 2
/// elsewhere. That triangle is visited as a rectangle: dispatch row `r` takes grid row `r`
/// (`half - r` cells) followed by grid row `half - 1 - r` (`r + 1` cells), `half + 1` cells in
/// all, so `ceil(half / 2)` dispatch rows cover it with no idle lanes (`fold_cell`).
#[inline(always)]
fn for_each_cell(params: &Interior2dParams, axis: &[f64], mut visit: impl FnMut(&[f64], &[f64], u64)) {
    let (p, n) = (params.points as usize, params.n_modes as usize);
    let row = |i: usize| &axis[i * n..(i + 1) * n];
    for r in params.row_offset as usize..(params.row_offset + params.rows) as usize {
        if params.folded == 0 {
            let a = row(r);
            for b in axis.chunks_exact(n).take(p) {
                visit(a, b, 1);
            }
        } else {
            for c in 0..=p.div_ceil(2) {
                if let Some((i1, i2, weight)) = fold_cell(p, r, c) {
                    visit(row(i1), row(i2), weight);
                }
            }
        }
    }
}

/// Cell `c` of folded dispatch row `r` (see `for_each_cell`): `(i1, i2, weight)`, or `None`
/// past the row's end.
#[inline(always)]
pub fn fold_cell(points: usize, r: usize, c: usize) -> Option<(usize, usize, u64)> {
    let half = points.div_ceil(2);
    let (ia, ib) = (r, half - 1 - r);
    let len_a = half - ia;
    let (i1, i2) = if c < len_a {
        (ia, ia + c)
    } else if ib != ia && c - len_a < half - ib {
        (ib, ib + c - len_a)
    } else {
        return None;
    };
    let w = |i: usize| if points % 2 == 1 && i == points / 2 { 1u64 } else { 2 };
    Some((i1, i2, w(i1) * w(i2) * if i1 == i2 { 1 } else { 2 }))
}

/// Rows the dispatches of a counts-only run cover: every grid row, or the
/// `ceil(ceil(points / 2) / 2)` rows of the folded rectangle (`fold_cell`).
pub fn dispatch_rows(points: usize, fold: bool) -> usize {
    if fold { points.div_ceil(2).div_ceil(2) } else { points }
}

/// One dispatch, counts only (the rows of the fundamental domain when folded).
pub fn interior2d_counts(params: &Interior2dParams, axis: &[f64]) -> ClassCounts {
    let mut counts = ClassCounts::default();
    for_each_cell(params, axis, |a, b, weight| {
        counts.0[interior2d_cell(a, b) as usize] += weight
    });
    counts
}

/// One dispatch of the prefix variant: per-prefix counts, `counts[j]` for modes `u_1..u_{j+1}`.
pub fn interior2d_prefixes(params: &Interior2dParams, axis: &[f64]) -> Vec<ClassCounts> {
    let n = params.n_modes as usize;
    let mut counts = vec![ClassCounts::default(); n];
    let mut scratch = vec![Class::Degenerate; n];
    for_each_cell(params, axis, |a, b, weight| {
        interior2d_cell_prefixes(a, b, &mut scratch);
        for (c, &class) in counts.iter_mut().zip(&scratch) {
            c.0[class as usize] += weight;
        }
    });
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn small_cases() {
        assert_eq!(classify_vectors([]), Class::Degenerate);
        assert_eq!(classify_vectors([v(1.0, 0.0), v(2.0, 0.0)]), Class::Degenerate);
        assert_eq!(classify_vectors([v(1.0, 0.0), v(-2.0, 0.0)]), Class::Degenerate);
        assert_eq!(classify_vectors([v(1.0, 0.0), v(0.0, 1.0)]), Class::Outside);
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(0.0, 1.0), v(0.0, 0.0)]),
            Class::Boundary
        );
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(0.0, 1.0), v(-1.0, 0.0)]),
            Class::Boundary
        );
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(0.0, 1.0), v(-1.0, -1.0)]),
            Class::Interior
        );
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(-1.0, 0.0), v(0.0, 1.0), v(0.0, -1.0)]),
            Class::Interior
        );
        assert_eq!(
            classify_vectors([v(1.0, 1.0), v(1.0, -1.0), v(2.0, 0.1)]),
            Class::Outside
        );
        assert_eq!(classify_vectors([v(0.0, 0.0)]), Class::Degenerate);
        // Three vectors only just missing a half-plane: outside, then interior.
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(0.0, 1.0), v(-1.0, 1e-9)]),
            Class::Outside
        );
        assert_eq!(
            classify_vectors([v(1.0, 0.0), v(0.0, 1.0), v(-1.0, -1e-9)]),
            Class::Interior
        );
    }

    #[test]
    fn order_does_not_matter() {
        let sets = [
            vec![v(1.0, 0.0), v(0.0, 1.0), v(-1.0, -1.0)],
            vec![v(1.0, 0.0), v(0.0, 1.0), v(-1.0, 0.0)],
            vec![v(3.0, 1.0), v(-1.0, 2.0), v(0.5, 0.5), v(0.0, 0.0)],
            vec![v(1.0, 1.0), v(-1.0, -1.0), v(2.0, 2.0)],
            vec![v(1.0, 1.0), v(-1.0, -1.0), v(1.0, 0.0), v(-1.0, 0.0)],
        ];
        for set in sets {
            let want = classify_vectors(set.clone());
            let mut rev = set.clone();
            rev.reverse();
            assert_eq!(classify_vectors(rev), want, "{set:?}");
            let mut rot = set.clone();
            rot.rotate_left(1);
            assert_eq!(classify_vectors(rot), want, "{set:?}");
        }
    }
}
