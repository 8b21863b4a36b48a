//! The sample grid of the paper (section IV.B) and the exact evaluation of the mode vectors on it.
//!
//! Points sit at `X = k * spacing` for `k = 1, 2, ...` while `X < H`, on every axis. With the
//! spacing over the height reduced to `s / M`, the scaled coordinate is `x = k s / M`, and
//! `sin(2 pi u x) = sin(2 pi r / M)` with the integer `r = u k s mod M`. Evaluating the sine
//! through `r`, with exact zeros and exact antisymmetry `sin(2 pi (M - r) / M) = -sin(2 pi r / M)`,
//! makes the degenerate lines `x_i = 1/2`, `x_i = x_j`, `x_i + x_j = 1` exactly collinear in
//! floating point (DESIGN.md section 2).

use crate::physics::model::ModeSet;
use crate::physics::units::Length;
use std::f64::consts::PI;

/// The largest reduced denominator `M` accepted: far beyond any useful spacing (800 um over
/// 1 pm), small enough that `u * k * s` never overflows 128-bit arithmetic.
pub const MAX_PERIOD: u128 = 1 << 48;

/// Why a grid is refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    /// A height that is not positive.
    #[error("the channel height must be positive, got {0}")]
    HeightNotPositive(Length),
    /// A spacing that is not positive.
    #[error("the grid spacing must be positive, got {0}")]
    SpacingNotPositive(Length),
    /// Spacing over height is not a fraction the exact sines evaluate (past `MAX_PERIOD`).
    #[error("spacing {spacing} over height {height} is too fine a fraction to evaluate exactly")]
    TooFine {
        /// The spacing.
        spacing: Length,
        /// The height.
        height: Length,
    },
    /// The spacing is not below the height.
    #[error("spacing {spacing} is not inside the channel (height {height}): no grid point")]
    NoPoint {
        /// The spacing.
        spacing: Length,
        /// The height.
        height: Length,
    },
}

/// A regular grid on `]0, H[^dims`.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Distance between neighbouring points.
    pub spacing: Length,
    /// The channel height H.
    pub height: Length,
    /// Numerator of spacing / height, reduced.
    pub step: u64,
    /// Denominator of spacing / height, reduced: the sine period in grid units.
    pub period: u64,
    /// Points per axis.
    pub points: u64,
    /// Dimensions: the particle count p.
    pub dims: usize,
}

impl Grid {
    /// The grid, or why not (the caller adds the flag): both lengths must be positive, the
    /// spacing inside the channel, their ratio an exact fraction small enough to evaluate.
    ///
    /// ```
    /// use gridmap::physics::grid::Grid;
    /// use gridmap::physics::units::Length;
    /// let g = Grid::new(Length::from_um(5), Length::from_um(800), 2).unwrap();
    /// assert_eq!((g.points, g.step, g.period), (159, 1, 160));
    /// ```
    pub fn new(spacing: Length, height: Length, dims: usize) -> Result<Grid, GridError> {
        if !height.is_positive() {
            return Err(GridError::HeightNotPositive(height));
        }
        if !spacing.is_positive() {
            return Err(GridError::SpacingNotPositive(spacing));
        }
        let (step, period) = spacing
            .ratio(&height)
            .filter(|&(_, m)| m <= MAX_PERIOD)
            .ok_or(GridError::TooFine { spacing, height })?;
        if step >= period {
            return Err(GridError::NoPoint { spacing, height });
        }
        let points = (period - 1) / step;
        Ok(Grid {
            spacing,
            height,
            step: step as u64,
            period: period as u64,
            points: points as u64,
            dims,
        })
    }

    /// Total number of cells, `points^dims`, or `None` past `u64`.
    pub fn cells(&self) -> Option<u64> {
        self.points.checked_pow(self.dims as u32)
    }

    /// Whether `x -> 1 - x` maps the grid onto itself (the last point mirrors the first).
    pub fn is_symmetric(&self) -> bool {
        (self.points + 1) as u128 * self.step as u128 == self.period as u128
    }

    /// Physical position of the `k`-th point in micrometres.
    pub fn position_um(&self, k: u64) -> f64 {
        k as f64 * self.spacing.micrometers()
    }

    /// `r = u k s mod M`: `sin(2 pi u x_k) = exact_sine(r, M)`.
    pub fn residue(&self, mode: u32, k: u64) -> u64 {
        ((mode as u128 * k as u128 * self.step as u128) % self.period as u128) as u64
    }
}

/// `sin(2 pi u x)` at an exact `x = num / den` (`den > 0`): the exact sine of the integer
/// residue `u num mod den`, so the same symmetries hold bit for bit as on a grid.
pub fn exact_sine_at(num: i64, den: i64, mode: u32) -> f64 {
    let r = (num as i128 * mode as i128).rem_euclid(den as i128);
    exact_sine(r as u64, den as u64)
}

/// `sin(2 pi r / m)` for `0 <= r < m`, evaluated at a canonical representative so that every
/// symmetry of the sine that maps the grid onto itself holds bit for bit:
/// zeros at `r = 0` and `2 r = m`; `sin(2 pi (m - r) / m) = -sin(2 pi r / m)` (reflection
/// `x -> 1 - x`); for even `m`, `sin(2 pi (r + m/2) / m) = -sin(2 pi r / m)` (shift by 1/2);
/// for `m` divisible by 4, `sin(2 pi (m/2 - r) / m) = sin(2 pi r / m)`. Then the vectors on
/// `x2 = x1 +- 1/2` and `x1 + x2 = 1/2, 3/2` lie exactly on the diagonals, as they do in exact
/// arithmetic, instead of a rounding error away from them.
pub fn exact_sine(r: u64, m: u64) -> f64 {
    debug_assert!(r < m);
    let (mut r, mut sign) = (r, 1.0);
    if m.is_multiple_of(2) && 2 * r >= m {
        // sin(theta + pi) = -sin(theta)
        r -= m / 2;
        sign = -1.0;
    } else if 2 * r > m {
        // sin(2 pi - theta) = -sin(theta)
        r = m - r;
        sign = -1.0;
    }
    if r == 0 || 2 * r == m {
        return 0.0;
    }
    if m.is_multiple_of(4) && 4 * r > m {
        // sin(pi - theta) = sin(theta)
        r = m / 2 - r;
    }
    sign * (2.0 * PI * (r as f64 / m as f64)).sin()
}

/// The mode values of one axis: `value(k, j) = sin(2 pi u_j x_k)` for every grid point `k`
/// and every mode `u_j` of the set. Shared input of every backend's kernels (binding 1 of
/// `interior2d`): row `k - 1` holds the `n_modes` values of point `k`.
#[derive(Clone, Debug)]
pub struct AxisTable {
    /// Modes per point.
    pub n_modes: usize,
    /// Row-major: `n_modes` values per grid point.
    pub values: Vec<f64>,
    /// Whether the values are the exact sines, so that the grid's symmetries hold bit for bit
    /// and a count may fold (false for a tabulated field: `field::Field::axis_table`).
    pub symmetric: bool,
}

impl AxisTable {
    /// The exact sines of `modes` at the points of `grid` (`exact_sine`).
    pub fn new(grid: &Grid, modes: &ModeSet) -> AxisTable {
        let n = modes.len();
        let mut values = Vec::with_capacity(grid.points as usize * n);
        for k in 1..=grid.points {
            values.extend(
                modes
                    .modes()
                    .iter()
                    .map(|&u| exact_sine(grid.residue(u, k), grid.period)),
            );
        }
        AxisTable {
            n_modes: n,
            values,
            symmetric: true,
        }
    }

    /// The `n_modes` values at grid point `k` (1-based).
    pub fn row(&self, k: u64) -> &[f64] {
        let i = (k - 1) as usize * self.n_modes;
        &self.values[i..i + self.n_modes]
    }

    /// The bytes of a table of `points` rows of `n_modes` values.
    pub fn bytes(points: u64, n_modes: usize) -> u128 {
        points as u128 * n_modes as u128 * 8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn um(v: i64) -> Length {
        Length::from_um(v)
    }

    #[test]
    fn paper_grid_has_159_points_per_axis() {
        let g = Grid::new(um(5), um(800), 2).unwrap();
        assert_eq!((g.step, g.period, g.points), (1, 160, 159));
        assert_eq!(g.cells(), Some(25_281));
        assert_eq!(g.position_um(1), 5.0);
        assert_eq!(g.position_um(159), 795.0);
        let g7 = Grid::new(um(7), um(800), 2).unwrap();
        assert_eq!((g7.step, g7.period, g7.points), (7, 800, 114));
        let fine = Grid::new(Length::parse("0.1um").unwrap(), um(800), 2).unwrap();
        assert_eq!(fine.points, 7_999);
    }

    #[test]
    fn spacing_outside_the_channel_is_refused() {
        assert!(
            Grid::new(um(900), um(800), 2)
                .unwrap_err()
                .to_string()
                .contains("not inside the channel")
        );
        assert!(Grid::new(um(800), um(800), 2).is_err());
        assert!(
            Grid::new(um(0), um(800), 2)
                .unwrap_err()
                .to_string()
                .contains("positive")
        );
        assert!(
            Grid::new(um(5), um(-800), 2)
                .unwrap_err()
                .to_string()
                .contains("positive")
        );
    }

    #[test]
    fn exact_sine_has_exact_zeros_and_antisymmetry() {
        for m in [2u64, 3, 7, 160, 320, 8000, 12345] {
            assert_eq!(exact_sine(0, m), 0.0);
            if m % 2 == 0 {
                assert_eq!(exact_sine(m / 2, m), 0.0);
            }
            for r in 1..m.min(5000) {
                assert_eq!(exact_sine(m - r, m), -exact_sine(r, m), "m={m} r={r}");
                if m % 2 == 0 {
                    assert_eq!(exact_sine((r + m / 2) % m, m), -exact_sine(r, m), "m={m} r={r}");
                }
                if m % 4 == 0 && r < m / 2 {
                    assert_eq!(exact_sine(m / 2 - r, m), exact_sine(r, m), "m={m} r={r}");
                }
                let want = (2.0 * PI * r as f64 / m as f64).sin();
                assert!((exact_sine(r, m) - want).abs() < 1e-12, "m={m} r={r}");
            }
        }
    }
}
