//! The dense two-phase tableau of the mirror (`kernels::cpu::interior_nd`, same rules, same
//! bits), with its row updates in the CPU's widest vector unit (`kernels::simd`): the simplex,
//! its pricing and ratio test (serial below `LANES_FROM` candidates, in four branch-free lanes
//! above, making the serial loops' choices), and the drive that takes the artificials out of
//! the basis. The n-dimensional test's dense solve and the steering LP's fallback use it.

use crate::kernels::cpu::interior_nd::{COST_TOL, DEGENERATE_STEP, DEGENERATE_STREAK, PIVOT_TOL};

/// Artificials still basic (at zero) swapped for a mu column of their row where it has one,
/// as in the mirror.
pub(crate) fn drive_out_artificials(
    tab: &mut [f64],
    pivot_row: &mut [f64],
    basis: &mut [usize],
    dims: usize,
    n: usize,
    pivots: &mut usize,
) {
    let width = n + dims + 1;
    for i in 0..dims {
        if basis[i] < n {
            continue;
        }
        let mut best = PIVOT_TOL;
        let mut col = usize::MAX;
        for j in 0..n {
            let x = tab[i * width + j].abs();
            if x > best {
                best = x;
                col = j;
            }
        }
        if col != usize::MAX {
            pivot(tab, pivot_row, dims + 2, width, i, col);
            basis[i] = col;
            *pivots += 1;
        }
    }
}

/// The mirror's simplex (`kernels::cpu::interior_nd`, same rules, same bits) with its row updates in
/// the CPU's widest vector unit (`kernels::simd`): minimises the objective in row `obj` over the
/// first `cols` columns; returns the pivots taken and whether the cap stopped it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn simplex(
    tab: &mut [f64],
    pivot_row: &mut [f64],
    basis: &mut [usize],
    rows: usize,
    width: usize,
    obj: usize,
    cols: usize,
    cap: usize,
) -> (usize, bool) {
    let mut streak = 0;
    for taken in 0..cap {
        let bland = streak >= DEGENERATE_STREAK;
        let costs = &tab[obj * width..obj * width + cols];
        let col = if bland {
            costs.iter().position(|&d| d < -COST_TOL).unwrap_or(usize::MAX)
        } else if cols >= LANES_FROM {
            most_negative(costs)
        } else {
            most_negative_serial(costs)
        };
        if col == usize::MAX {
            return (taken, false);
        }
        // Ratio test; ties go to the smallest basic index (Bland's leaving rule).
        let (row, best_ratio) = if rows >= LANES_FROM {
            leaving_row(tab, basis, rows, width, col)
        } else {
            leaving_row_serial(tab, basis, rows, width, col)
        };
        if row == usize::MAX {
            return (taken, false);
        }
        streak = if best_ratio <= DEGENERATE_STEP { streak + 1 } else { 0 };
        pivot(tab, pivot_row, rows + 2, width, row, col);
        basis[row] = col;
    }
    (cap, true)
}

/// From this many candidates on, the pricing and the ratio test run in lanes (below, the
/// serial loops: the same choices, and cheaper for the paper's sizes).
const LANES_FROM: usize = 16;

/// The mirror's pricing as its serial loop.
#[inline(always)]
fn most_negative_serial(costs: &[f64]) -> usize {
    let (mut col, mut best) = (usize::MAX, -COST_TOL);
    for (j, &d) in costs.iter().enumerate() {
        if d < best {
            col = j;
            best = d;
        }
    }
    col
}

/// The mirror's ratio test as its serial loop (see [`leaving_row`]).
#[inline(always)]
fn leaving_row_serial(tab: &[f64], basis: &[usize], rows: usize, width: usize, col: usize) -> (usize, f64) {
    let (mut row, mut best) = (usize::MAX, f64::INFINITY);
    for i in 0..rows {
        let a = tab[i * width + col];
        if a > PIVOT_TOL {
            let ratio = (tab[i * width + width - 1] / a).max(0.0);
            if ratio < best || (ratio == best && basis[i] < basis[row]) {
                best = ratio;
                row = i;
            }
        }
    }
    (row, best)
}

/// The first index of the smallest entry below `-COST_TOL` (`usize::MAX` if none): the
/// mirror's pricing, in four lanes without branches (each lane keeps its first smallest; the
/// smallest value wins, ties the lowest index: the serial loop's choice).
#[inline(always)]
fn most_negative(costs: &[f64]) -> usize {
    let mut best = [-COST_TOL; 4];
    let mut at = [usize::MAX; 4];
    let chunks = costs.chunks_exact(4);
    let tail = chunks.len() * 4;
    for (c, d4) in chunks.enumerate() {
        for k in 0..4 {
            let take = d4[k] < best[k];
            best[k] = if take { d4[k] } else { best[k] };
            at[k] = if take { 4 * c + k } else { at[k] };
        }
    }
    for (k, &d) in costs[tail..].iter().enumerate() {
        if d < best[k] {
            best[k] = d;
            at[k] = tail + k;
        }
    }
    let mut col = usize::MAX;
    let mut low = -COST_TOL;
    for k in 0..4 {
        if at[k] != usize::MAX && (best[k] < low || (best[k] == low && at[k] < col)) {
            low = best[k];
            col = at[k];
        }
    }
    col
}

/// The mirror's ratio test on column `col`: among the rows with an entry above `PIVOT_TOL`,
/// the smallest `max(rhs / a, 0)`, ties to the smallest basic index (`usize::MAX` if none),
/// with that ratio. In four lanes of rows without branches: the choice depends on the ratios
/// and basic indices only, not on the order they are seen in, so it is the serial loop's.
#[inline(always)]
fn leaving_row(tab: &[f64], basis: &[usize], rows: usize, width: usize, col: usize) -> (usize, f64) {
    let rhs = width - 1;
    let mut best = [f64::INFINITY; 4];
    let mut key = [usize::MAX; 4];
    let mut at = [usize::MAX; 4];
    let mut lane = |k: usize, i: usize| {
        let row = &tab[i * width..(i + 1) * width];
        let a = row[col];
        let ratio = (row[rhs] / a).max(0.0);
        let take = (a > PIVOT_TOL) & ((ratio < best[k]) | ((ratio == best[k]) & (basis[i] < key[k])));
        best[k] = if take { ratio } else { best[k] };
        key[k] = if take { basis[i] } else { key[k] };
        at[k] = if take { i } else { at[k] };
    };
    let full = rows / 4 * 4;
    for i0 in (0..full).step_by(4) {
        for k in 0..4 {
            lane(k, i0 + k);
        }
    }
    for i in full..rows {
        lane(i - full, i);
    }
    let (mut row, mut ratio, mut low_key) = (usize::MAX, f64::INFINITY, usize::MAX);
    for k in 0..4 {
        if at[k] != usize::MAX && (best[k] < ratio || (best[k] == ratio && key[k] < low_key)) {
            (row, ratio, low_key) = (at[k], best[k], key[k]);
        }
    }
    (row, ratio)
}

/// Rows at least this wide get the wide vector units; shorter ones the portable pivot,
/// inlined (the dispatch costs more than it saves there).
const WIDE_ROW: usize = 64;

/// The mirror's Gauss-Jordan pivot on (`r`, `c`) over all `rows_total` rows, on the mu columns
/// and the right-hand side only (`kernels::simd::pivot_narrow`: the tableau is laid out as
/// `setup_tableau` does, `n` mu columns, then `rows_total - 2` artificials, then the right-hand
/// side). Nothing reads the artificials' columns after the start (the outside verdicts' duals
/// come from `tableau_duals`), so they are left out of date; every other entry has the
/// mirror's bits. Compiled for the CPU's widest vector unit where the rows are long.
fn pivot(tab: &mut [f64], pivot_row: &mut [f64], rows_total: usize, width: usize, r: usize, c: usize) {
    let cols = width + 1 - rows_total;
    if width >= WIDE_ROW {
        crate::kernels::simd::pivot_narrow(tab, pivot_row, rows_total, width, cols, r, c);
    } else {
        crate::kernels::simd::pivot_narrow_portable(tab, pivot_row, rows_total, width, cols, r, c);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pricing_in_lanes_picks_the_serial_loops_column() {
        let serial = most_negative_serial;
        let mut state = 7u64;
        for len in 0..40 {
            for _ in 0..50 {
                // Few distinct values, so that ties (and entries at -COST_TOL) are common.
                let costs: Vec<f64> = (0..len)
                    .map(|_| {
                        state = state
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        [-2.0, -1.0, -COST_TOL, 0.0, 1.0][(state >> 33) as usize % 5]
                    })
                    .collect();
                assert_eq!(most_negative(&costs), serial(&costs), "{costs:?}");
            }
        }
    }

    #[test]
    fn the_ratio_test_in_lanes_picks_the_serial_loops_row() {
        let serial = leaving_row_serial;
        let mut state = 11u64;
        let mut next = |k: usize| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as usize % k
        };
        let (mut ties, mut none) = (0, 0);
        for rows in 1..23 {
            for _ in 0..100 {
                let width = 6;
                // Entries and right-hand sides from a few values: ties, zeros, negatives.
                let tab: Vec<f64> = (0..rows * width)
                    .map(|_| [-1.0, 0.0, 1e-12, 0.5, 1.0, 2.0][next(6)])
                    .collect();
                let mut basis: Vec<usize> = (0..rows).map(|i| 3 * i + 1).collect();
                for i in (1..rows).rev() {
                    basis.swap(i, next(i + 1));
                }
                let got = leaving_row(&tab, &basis, rows, width, 2);
                let want = serial(&tab, &basis, rows, width, 2);
                assert_eq!(got.0, want.0, "rows {rows}");
                if want.0 != usize::MAX {
                    assert_eq!(got.1, want.1);
                    let at_min = (0..rows)
                        .filter(|&i| {
                            tab[i * width + 2] > PIVOT_TOL
                                && (tab[i * width + 5] / tab[i * width + 2]).max(0.0) == want.1
                        })
                        .count();
                    ties += (at_min > 1) as usize;
                } else {
                    none += 1;
                }
            }
        }
        // Ties (broken by the basic index) and columns without a pivot both occurred.
        assert!(ties > 100 && none > 10, "{ties} {none}");
    }
}
