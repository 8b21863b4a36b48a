//! Control authority, beyond the paper: how fast mode mixing can move a two-particle state in
//! its worst direction. Under mixing, `dx/dt` ranges over `co F(x)` (eq. (16)); the speed
//! available in every direction is the radius of the largest disc about 0 inside `co F(x)`,
//! i.e. the distance from 0 to the hull's boundary. It is positive exactly where `x` is
//! locally controllable (eq. (13)) and is 0 elsewhere. In physical units: the vectors are
//! `H A_{i,u} u sin(2 pi u x_i)`, micrometres per second.

use crate::field::{Field, FieldError, Tabulated, particle_scale};
use crate::kernels::class::Class;
use crate::kernels::cpu::interior2d::classify_vectors;
use crate::physics::equilibria::{Fraction, to_f64};
use crate::physics::grid::{AxisTable, Grid, exact_sine_at};
use crate::physics::model::{ModeSet, Physics};
use glam::DVec2;
use rayon::prelude::*;
use serde::Serialize;

/// The convex hull of `points`, counter-clockwise, without repeated or collinear points
/// (Andrew's monotone chain). Fewer than three points come back as they are (deduplicated).
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut p: Vec<DVec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The distance from 0 to the boundary of `co(vectors)` when 0 is in its interior (the
/// verdict of `classify_vectors`, exact on the degenerate lines), else 0.
pub fn authority(vectors: &[DVec2]) -> f64 {
    if classify_vectors(vectors.iter().copied()) != Class::Interior {
        return 0.0;
    }
    let hull = convex_hull(vectors);
    (0..hull.len())
        .map(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            // 0 is inside, so the distance to the edge's line is a.perp_dot(b) / |b - a| >= 0.
            a.perp_dot(b).abs() / (b - a).length()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The physical mode vectors at a point, um/s: `f_u(x) = H A_{i,u} u sin(2 pi u x_i)`, one
/// per mode of the set, from the sines `sines[j][i] = sin(2 pi u_j x_i)`.
pub fn physical_vectors(physics: &Physics, modes: &ModeSet, sines: &[[f64; 2]]) -> Vec<DVec2> {
    let h_um = physics.height.micrometers();
    modes
        .modes()
        .iter()
        .enumerate()
        .map(|(j, &u)| {
            let v = physics.velocity(j, u, &sines[j]);
            DVec2::new(v[0], v[1]) * h_um
        })
        .collect()
}

/// The authority at every cell of the two-particle grid, um/s, `i1 * points + i2`.
pub fn authority_map(grid: &Grid, modes: &ModeSet, physics: &Physics) -> Vec<f64> {
    let table = AxisTable::new(grid, modes);
    let p = grid.points as usize;
    let n = modes.len();
    (0..p)
        .into_par_iter()
        .flat_map_iter(|i1| {
            let a = table.row(i1 as u64 + 1).to_vec();
            let table = &table;
            (0..p).map(move |i2| {
                let b = table.row(i2 as u64 + 1);
                let sines: Vec<[f64; 2]> = (0..n).map(|j| [a[j], b[j]]).collect();
                authority(&physical_vectors(physics, modes, &sines))
            })
        })
        .collect()
}

/// The authority on a field: the ideal one (`authority_map`), or a tabulated one, whose mode
/// vectors are `(s_1 v_u(X_1), s_2 v_u(X_2))` um/s with the particle scales `s_i`.
pub fn authority_map_on(
    grid: &Grid,
    modes: &ModeSet,
    physics: &Physics,
    field: &Field,
) -> Result<Vec<f64>, FieldError> {
    let Some(t) = field.tabulated() else {
        return Ok(authority_map(grid, modes, physics));
    };
    let scale = [0, 1].map(|i| particle_scale(physics, i, t.reference_radius_um));
    let table = physical_table(grid, modes, |u, x| t.velocity(u, x))?;
    Ok(per_cell(grid, modes.len(), &table, |a, b| {
        let vectors: Vec<DVec2> = a
            .iter()
            .zip(b)
            .map(|(&va, &vb)| DVec2::new(scale[0] * va, scale[1] * vb))
            .collect();
        authority(&vectors)
    }))
}

/// The uncertainty of the mode vectors at every cell, um/s: the largest
/// `|(s_1 std_u(X_1), s_2 std_u(X_2))|` over the modes (the field's std column); `None` when
/// the field has none.
pub fn uncertainty_map(
    grid: &Grid,
    modes: &ModeSet,
    physics: &Physics,
    t: &Tabulated,
) -> Result<Option<Vec<f64>>, FieldError> {
    if t.profiles.iter().any(|p| p.std_um_s.is_none()) {
        return Ok(None);
    }
    let scale = [0, 1].map(|i| particle_scale(physics, i, t.reference_radius_um));
    let table = physical_table(grid, modes, |u, x| Ok(t.profile(u)?.std_at(x).unwrap_or(0.0)))?;
    Ok(Some(per_cell(grid, modes.len(), &table, |a, b| {
        a.iter()
            .zip(b)
            .map(|(&sa, &sb)| DVec2::new(scale[0] * sa, scale[1] * sb).length())
            .fold(0.0, f64::max)
    })))
}

/// `value(u, X)` for every grid point (rows) and mode of the set (columns).
fn physical_table(
    grid: &Grid,
    modes: &ModeSet,
    value: impl Fn(u32, f64) -> Result<f64, FieldError>,
) -> Result<Vec<f64>, FieldError> {
    let mut table = Vec::with_capacity(grid.points as usize * modes.len());
    for k in 1..=grid.points {
        for &u in modes.modes() {
            table.push(value(u, grid.position_um(k))?);
        }
    }
    Ok(table)
}

/// `f(row of x1, row of x2)` at every cell, `i1 * points + i2`, in parallel.
fn per_cell(grid: &Grid, n: usize, table: &[f64], f: impl Fn(&[f64], &[f64]) -> f64 + Sync) -> Vec<f64> {
    let p = grid.points as usize;
    (0..p)
        .into_par_iter()
        .flat_map_iter(|i1| {
            let a = &table[i1 * n..(i1 + 1) * n];
            let f = &f;
            (0..p).map(move |i2| f(a, &table[i2 * n..(i2 + 1) * n]))
        })
        .collect()
}

/// The distribution of the authority over a grid.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AuthoritySummary {
    /// Cells of the grid.
    pub points: usize,
    /// Cells with a positive authority (locally controllable, strict hull).
    pub controllable: usize,
    /// `controllable` in % of `points`.
    pub percent_controllable: f64,
    /// Over the controllable cells, um/s.
    pub max_um_per_s: f64,
    /// The mean over the controllable cells, um/s.
    pub mean_um_per_s: f64,
    /// The median, um/s.
    pub median_um_per_s: f64,
    /// The 10th percentile, um/s.
    pub p10_um_per_s: f64,
    /// The 90th percentile, um/s.
    pub p90_um_per_s: f64,
    /// Where the largest value is, um; none where no cell is controllable.
    pub argmax_um: Option<[f64; 2]>,
    /// Counts of controllable cells per bin of width `max / bins`, from 0 up.
    pub histogram: Vec<usize>,
    /// The width of a histogram bin, um/s.
    pub histogram_bin_um_per_s: f64,
}

pub(crate) fn summarise(grid: &Grid, values: &[f64], bins: usize) -> AuthoritySummary {
    let mut pos: Vec<f64> = values.iter().copied().filter(|&v| v > 0.0).collect();
    pos.sort_by(f64::total_cmp);
    let quantile = |q: f64| {
        if pos.is_empty() {
            0.0
        } else {
            pos[((pos.len() - 1) as f64 * q).round() as usize]
        }
    };
    let max = pos.last().copied().unwrap_or(0.0);
    let arg = values
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    let p = grid.points as usize;
    let bin = if max > 0.0 { max / bins as f64 } else { 0.0 };
    let mut histogram = vec![0usize; bins];
    for &v in &pos {
        histogram[((v / bin) as usize).min(bins - 1)] += 1;
    }
    AuthoritySummary {
        points: values.len(),
        controllable: pos.len(),
        percent_controllable: 100.0 * pos.len() as f64 / values.len().max(1) as f64,
        max_um_per_s: max,
        mean_um_per_s: if pos.is_empty() {
            0.0
        } else {
            pos.iter().sum::<f64>() / pos.len() as f64
        },
        median_um_per_s: quantile(0.5),
        p10_um_per_s: quantile(0.1),
        p90_um_per_s: quantile(0.9),
        argmax_um: (!pos.is_empty()).then(|| {
            [
                grid.position_um((arg / p) as u64 + 1),
                grid.position_um((arg % p) as u64 + 1),
            ]
        }),
        histogram,
        histogram_bin_um_per_s: bin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn hull_drops_inner_and_collinear_points() {
        let h = convex_hull(&[
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(0.5, 0.0),
            v(1.0, 1.0),
            v(0.0, 1.0),
            v(0.5, 0.5),
        ]);
        assert_eq!(h, vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]);
    }

    #[test]
    fn authority_is_the_inscribed_radius_about_zero() {
        // The square [-1,1]^2: 1 in every direction.
        let sq = [v(1.0, 1.0), v(-1.0, 1.0), v(-1.0, -1.0), v(1.0, -1.0)];
        assert!((authority(&sq) - 1.0).abs() < 1e-15);
        // Shifted right by 0.5: the nearest side is at 0.5.
        let shifted: Vec<DVec2> = sq.iter().map(|p| *p + v(0.5, 0.0)).collect();
        assert!((authority(&shifted) - 0.5).abs() < 1e-15);
        // 0 on the boundary, outside, or a flat hull: no authority.
        assert_eq!(authority(&[v(0.0, 1.0), v(1.0, 0.0), v(-1.0, 0.0)]), 0.0);
        assert_eq!(authority(&[v(1.0, 1.0), v(2.0, 1.0), v(1.0, 2.0)]), 0.0);
        assert_eq!(authority(&[v(1.0, 1.0), v(-1.0, -1.0)]), 0.0);
        // A triangle about 0: the distance to its nearest side.
        let tri = [v(1.0, 0.0), v(-1.0, 1.0), v(-1.0, -1.0)];
        // Its nearest sides are x + 2y = 1 and x - 2y = 1, at 1/sqrt(5) (x = -1 is at 1).
        assert!(
            (authority(&tri) - 1.0 / 5f64.sqrt()).abs() < 1e-12,
            "{}",
            authority(&tri)
        );
    }
}

/// The mode vectors and their hull at one two-particle state for modes `1..=modes`
/// (`gridmap hull`, the paper's fig:example_cvxhull).
#[derive(Clone, Debug)]
pub struct HullPanel {
    /// The mode count N (modes `1..=N`).
    pub modes: u32,
    /// f_u(x), um/s, u = 1..modes.
    pub vectors: Vec<DVec2>,
    /// co F(x), counter-clockwise.
    pub hull: Vec<DVec2>,
    /// Where 0 lies against the hull.
    pub class: Class,
    /// um/s.
    pub authority: f64,
}

impl HullPanel {
    /// The panel of the first `modes` modes' vectors: their hull, authority and verdict.
    pub fn of(modes: u32, vectors: Vec<DVec2>) -> HullPanel {
        HullPanel {
            modes,
            hull: convex_hull(&vectors),
            authority: authority(&vectors),
            class: classify_vectors(vectors.iter().copied()),
            vectors,
        }
    }
}

/// One panel per mode count at the exact state `x` (two coordinates in `]0, 1[`); `physics`
/// holds an energy per mode `1..=max(counts)`.
///
/// ```
/// use gridmap::analysis::authority::hull_panels;
/// use gridmap::physics::equilibria::frac;
/// use gridmap::physics::model::Physics;
/// let physics = Physics::with_defaults(2, 4).unwrap();
/// let panels = hull_panels(&[frac(305, 800), frac(120, 800)], &[3, 4], &physics);
/// assert_eq!(panels[0].authority, 0.0);
/// assert!(panels[1].authority > 0.0);
/// ```
pub fn hull_panels(x: &[Fraction], counts: &[u32], physics: &Physics) -> Vec<HullPanel> {
    counts
        .iter()
        .filter_map(|&n| {
            let modes = ModeSet::first(n).ok()?;
            let sines: Vec<[f64; 2]> = (1..=n)
                .map(|u| [0, 1].map(|i| exact_sine_at(*x[i].numer(), *x[i].denom(), u)))
                .collect();
            let vectors = physical_vectors(physics, &modes, &sines);
            Some(HullPanel::of(n, vectors))
        })
        .collect()
}

/// `hull_panels` on a field: for a tabulated one the vectors are
/// `(s_1 v_u(X_1), s_2 v_u(X_2))` um/s, `X_i = x_i H`.
pub fn hull_panels_on(
    x: &[Fraction],
    counts: &[u32],
    physics: &Physics,
    field: &Field,
) -> Result<Vec<HullPanel>, FieldError> {
    let Some(t) = field.tabulated() else {
        return Ok(hull_panels(x, counts, physics));
    };
    let h_um = physics.height.micrometers();
    let at: Vec<f64> = x
        .iter()
        .map(|&f| crate::physics::equilibria::to_f64(f) * h_um)
        .collect();
    let scale = [0, 1].map(|i| particle_scale(physics, i, t.reference_radius_um));
    counts
        .iter()
        .map(|&n| {
            let vectors = (1..=n)
                .map(|u| {
                    Ok(DVec2::new(
                        scale[0] * t.velocity(u, at[0])?,
                        scale[1] * t.velocity(u, at[1])?,
                    ))
                })
                .collect::<Result<Vec<DVec2>, FieldError>>()?;
            Ok(HullPanel::of(n, vectors))
        })
        .collect()
}

/// What a program reads (`gridmap hull --json`).
#[derive(Clone, Debug, Serialize)]
pub struct HullReport {
    /// The state, scaled.
    pub at: Vec<f64>,
    /// The state, um.
    pub at_um: Vec<f64>,
    /// One panel per mode count.
    pub panels: Vec<HullPanelReport>,
}

/// One panel of `gridmap hull --json`: the mode vectors of modes `1..=N` and where 0 lies.
#[derive(Clone, Debug, Serialize)]
pub struct HullPanelReport {
    /// The mode count N.
    pub modes: u32,
    /// Where 0 lies against the hull of the vectors.
    pub class: Class,
    /// Whether 0 is in the interior (eq. (13)).
    pub locally_controllable: bool,
    /// The control authority: the distance from 0 to the hull's border, um/s.
    pub authority_um_per_s: f64,
    /// The mode vectors f_u(x), um/s.
    pub vectors_um_per_s: Vec<[f64; 2]>,
}

impl HullReport {
    /// The report of `panels` at the exact state `x`.
    pub fn new(x: &[Fraction], height_um: f64, panels: &[HullPanel]) -> HullReport {
        let at: Vec<f64> = x.iter().map(|f| to_f64(*f)).collect();
        HullReport {
            at_um: at.iter().map(|v| v * height_um).collect(),
            at,
            panels: panels
                .iter()
                .map(|p| HullPanelReport {
                    modes: p.modes,
                    class: p.class,
                    locally_controllable: p.class == Class::Interior,
                    authority_um_per_s: p.authority,
                    vectors_um_per_s: p.vectors.iter().map(|v| [v.x, v.y]).collect(),
                })
                .collect(),
        }
    }
}

/// `gridmap authority --json`: the distribution, with the modes and the grid.
#[derive(Clone, Debug, Serialize)]
pub struct AuthorityReport {
    /// The distribution over the grid.
    #[serde(flatten)]
    pub summary: AuthoritySummary,
    /// The modes of the set.
    pub modes: Vec<u32>,
    /// Points per axis.
    pub grid: [u64; 2],
    /// Wall time, ms.
    pub elapsed_ms: f64,
    /// The tabulated field it ran on (absent for the ideal field).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<crate::field::FieldReport>,
    /// With `--robust K`: the cells whose authority exceeds K times the uncertainty of the
    /// mode vectors.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustCount>,
}

/// The cells that stay locally controllable under the field's uncertainty.
#[derive(Clone, Debug, Serialize)]
pub struct RobustCount {
    /// K: the ball around 0 the hull keeps, in standard deviations of the mode vectors.
    pub k: f64,
    /// Cells whose authority exceeds K times the uncertainty.
    pub cells: usize,
    /// `cells` in % of the grid.
    pub percent: f64,
}

/// Counts the cells with `authority > k * uncertainty` (and a positive authority).
pub fn robust_count(values: &[f64], uncertainty: &[f64], k: f64) -> RobustCount {
    let cells = values
        .iter()
        .zip(uncertainty)
        .filter(|&(&a, &s)| a > 0.0 && a > k * s)
        .count();
    RobustCount {
        k,
        cells,
        percent: 100.0 * cells as f64 / values.len().max(1) as f64,
    }
}

/// The authority over the two-particle grid, its distribution (`bins` histogram bins) and
/// the time it took.
pub fn authority_report(grid: &Grid, modes: &ModeSet, physics: &Physics, bins: usize) -> (Vec<f64>, AuthorityReport) {
    authority_report_on(grid, modes, physics, &Field::Ideal, bins).expect("the ideal field serves every grid")
}

/// `authority_report` on a field.
pub fn authority_report_on(
    grid: &Grid,
    modes: &ModeSet,
    physics: &Physics,
    field: &Field,
    bins: usize,
) -> Result<(Vec<f64>, AuthorityReport), FieldError> {
    let started = std::time::Instant::now();
    let values = authority_map_on(grid, modes, physics, field)?;
    let summary = summarise(grid, &values, bins);
    let report = AuthorityReport {
        summary,
        modes: modes.modes().to_vec(),
        grid: [grid.points, grid.points],
        elapsed_ms: started.elapsed().as_secs_f64() * 1e3,
        field: field.tabulated().map(|t| t.report(modes)),
        robust: None,
    };
    Ok((values, report))
}
