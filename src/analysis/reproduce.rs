//! The paper's claims beside gridmap's numbers (`gridmap reproduce`): given the JSON reports
//! of the commands that regenerate the paper's figures, the rows of REPORT.md and
//! report.json, each with whether it agrees and why not.

use serde::Serialize;
use serde_json::Value;

/// One figure: its label in the paper, the file written, the command that made it.
#[derive(Clone, Debug, Serialize)]
pub struct FigureRecord {
    /// The figure's label in the paper (`fig:grid`).
    pub figure: String,
    /// The file written.
    pub file: String,
    /// The command that made it.
    pub command: String,
}

/// `timings.json` of `gridmap reproduce`: how long each step took. Kept out of `report.json`
/// and `REPORT.md` so that a rerun on the same commit leaves those files as they were (the
/// committed `out/` stays clean); `out/timings.json` is not committed.
#[derive(Clone, Debug, Serialize)]
pub struct Timings {
    /// Each step: the figure it is for (or the table), its command, its wall time.
    pub steps: Vec<StepTiming>,
    /// Wall time of the whole run, s.
    pub elapsed_s: f64,
}

/// The wall time of one step of `gridmap reproduce`.
#[derive(Clone, Debug, Serialize)]
pub struct StepTiming {
    /// The figure the step is for, in the paper's label (`fig:grid`).
    pub figure: String,
    /// The command it ran.
    pub command: String,
    /// How long it took, s.
    pub seconds: f64,
}

/// One number the paper states, beside gridmap's.
#[derive(Clone, Debug, Serialize)]
pub struct ClaimRow {
    /// The figure the claim is about.
    pub figure: String,
    /// The claim, in words.
    pub claim: String,
    /// The paper's value.
    pub paper: String,
    /// gridmap's value under the strict hull (the paper's definition), where it applies.
    pub strict: Option<String>,
    /// ... and under the closed hull (what a Delaunay test reports).
    pub closed: Option<String>,
    /// gridmap's value where strict/closed does not apply.
    pub gridmap: Option<String>,
    /// Whether gridmap's value agrees with the paper's.
    pub agrees: bool,
    /// Why it agrees or not.
    pub note: String,
}

/// `report.json` of `gridmap reproduce`: the figures made and the claims checked.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// gridmap's version.
    pub version: &'static str,
    /// The backend the steps ran on.
    pub backend: String,
    /// The GPU adapter, where one ran them.
    pub adapter: Option<String>,
    /// The seed of the sampled steps.
    pub seed: u64,
    /// Whether it was the quick run (fewer samples).
    pub quick: bool,
    /// Samples per (p, N) cell of the sweeps.
    pub samples_per_cell: u64,
    /// The figures made.
    pub figures: Vec<FigureRecord>,
    /// The claims checked.
    pub rows: Vec<ClaimRow>,
}

/// "About X %" agrees with a value within this many percentage points.
pub const ABOUT: f64 = 2.5;

fn pct(v: f64) -> String {
    format!("{v:.2} %")
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or(f64::NAN)
}

/// The JSON reports of the steps the claims are read from, each as its command printed it.
pub struct Results {
    /// `gridmap map --json` on the paper's grid.
    pub map: Value,
    /// `gridmap modes --json`.
    pub modes: Value,
    /// `gridmap sweep --json` (`fig:multiple_part`).
    pub sweep: Value,
    /// `gridmap graph --json` of `G_9` without the paper's edges.
    pub no_diag: Value,
    /// The same with the paper's four edges (fig:with-diag).
    pub with_diag: Value,
    /// The same with switching edges.
    pub switching: Value,
    /// The p = 10, N = 20 sweep with continuous positions.
    pub continuous: Value,
    /// `gridmap steer --trials K --json` at p = 10, N = 100 (the follow-up paper's claim).
    pub steering: Value,
}

impl Results {
    /// The row of `gridmap modes` for N modes.
    fn modes_row(&self, n: u64) -> Value {
        self.modes["rows"]
            .as_array()
            .and_then(|rows| rows.iter().find(|r| r["modes"] == n).cloned())
            .unwrap_or(Value::Null)
    }

    /// The sweep record of (p, N).
    fn sweep_cell(&self, p: u64, n: u64) -> Value {
        self.sweep
            .as_array()
            .and_then(|a| a.iter().find(|r| r["particles"] == p && r["modes"] == n).cloned())
            .unwrap_or(Value::Null)
    }

    /// Every claim of the paper that has a number behind it, in the report's order.
    pub fn claims(&self) -> Vec<ClaimRow> {
        let mut rows = self.grid_claims();
        rows.extend(self.sweep_claims());
        rows.extend(self.graph_claims());
        rows.push(self.followup_claim());
        rows
    }

    /// The follow-up paper's claim (arXiv 2510.06116, not the seed paper's): steered success S
    /// close to 1 - P/M. It agrees where 1 - P/M lies in S's 95 % Wilson interval.
    fn followup_claim(&self) -> ClaimRow {
        let cell = self.steering["cells"].get(0).cloned().unwrap_or(Value::Null);
        let (p, n) = (f(&cell, "particles"), f(&cell, "modes"));
        let expected = f(&cell, "one_minus_p_over_n");
        let s = f(&cell, "success");
        let ci = |key: &str, i: usize| cell[key][i].as_f64().unwrap_or(f64::NAN);
        let (lo, hi) = (ci("success_ci95", 0), ci("success_ci95", 1));
        let agrees = lo <= expected && expected <= hi;
        ClaimRow {
            figure: "follow-up paper (arXiv 2510.06116), not the seed paper".into(),
            claim: format!(
                "steered success S about 1 - P/M: P = {p}, M = {n}, {} trials, same-side targets, noise off (the follow-up's P = 60, M = 600: docs/steering.md)",
                f(&cell, "trials")
            ),
            paper: format!("about {}", pct(100.0 * expected)),
            strict: None,
            closed: None,
            gridmap: Some(format!(
                "S = {} (95 % Wilson {:.1}-{:.1} %), R = {}",
                pct(100.0 * s),
                100.0 * lo,
                100.0 * hi,
                pct(100.0 * f(&cell, "controllable"))
            )),
            agrees,
            note: if agrees {
                String::new()
            } else if s > expected {
                "S lies above 1 - P/M beyond its interval: with M = 10 P nearly every start reaches its target, \
                 including starts that are not locally controllable (R), through the fallback's single modes \
                 (docs/steering.md, \"Trials\")."
                    .into()
            } else {
                "S lies below 1 - P/M beyond its interval: the policy, not the modes, falls short \
                 (docs/steering.md, \"Trials\")."
                    .into()
            },
        }
    }

    fn grid_claims(&self) -> Vec<ClaimRow> {
        let map = &self.map;
        let (s5, c5) = (f(map, "percent_strict"), f(map, "percent_closed"));
        let row10 = self.modes_row(10);
        let (s10, c10) = (f(&row10, "percent_strict"), f(&row10, "percent_closed"));
        // The paper states a threshold ("at least N = 10 modes were necessary for this number
        // to reach 80 %"; the conclusion: "10 modes achieve 80 %"), not an "about": it agrees
        // only if the first N reaching 80 % is 10. `first_reaching_target` is under the strict
        // hull; the closed one is read off the rows.
        let first80 = self.modes["first_reaching_target"].as_u64();
        let first80_closed = self.modes["rows"].as_array().and_then(|rows| {
            rows.iter()
                .find(|r| f(r, "percent_closed") >= 80.0)
                .and_then(|r| r["modes"].as_u64())
        });
        let name = |n: Option<u64>| n.map(|n| n.to_string()).unwrap_or_else(|| "none up to 20".into());
        vec![
            ClaimRow {
                figure: "fig:grid".into(),
                claim: "share of locally controllable states, N = 5, 159 x 159 grid".into(),
                paper: "58.4 %".into(),
                strict: Some(format!("{} ({} cells)", pct(s5), map["interior"])),
                closed: Some(format!(
                    "{} ({} cells)",
                    pct(c5),
                    map["interior"].as_u64().unwrap_or(0) + map["boundary"].as_u64().unwrap_or(0)
                )),
                gridmap: None,
                agrees: (c5 - 58.4).abs() < 0.05,
                note: "The paper's number is the closed count (boundary cells included), what a Delaunay \
                       point-in-hull test reports; the strict interior of eq. (13) is 0.3 points lower."
                    .into(),
            },
            ClaimRow {
                figure: "fig:grid".into(),
                claim: "10 modes reach 80 % (the first N to reach it)".into(),
                paper: "N = 10".into(),
                strict: Some(format!("N = 10: {}", pct(s10))),
                closed: Some(format!("N = 10: {}", pct(c10))),
                gridmap: Some(format!(
                    "first N reaching 80 %: {} (strict), {} (closed)",
                    name(first80),
                    name(first80_closed)
                )),
                agrees: first80 == Some(10),
                note: format!(
                    "Does not hold on the paper's grid: N = 10 gives {} strict and {} closed, and the first N to \
                     reach 80 % is {} (strict) and {} (closed). The paper words this as a threshold, not as \
                     \"about\", so the {ABOUT}-point band does not apply.",
                    pct(s10),
                    pct(c10),
                    name(first80),
                    name(first80_closed)
                ),
            },
        ]
    }

    fn sweep_claims(&self) -> Vec<ClaimRow> {
        let c23 = self.sweep_cell(2, 3);
        let p23 = f(&c23, "percent");
        let c1020 = self.sweep_cell(10, 20);
        let p1020 = f(&c1020, "percent");
        let cont = self
            .continuous
            .as_array()
            .and_then(|a| a.first())
            .cloned()
            .unwrap_or(Value::Null);
        let pc = f(&cont, "percent");
        let wilson = |c: &Value, p: f64| {
            format!(
                "{} (95 % Wilson {:.1}-{:.1} %)",
                pct(p),
                f(c, "wilson_low"),
                f(c, "wilson_high")
            )
        };
        vec![
            ClaimRow {
                figure: "fig:multiple_part".into(),
                claim: "p = 2, N = 3".into(),
                paper: "about 30 %".into(),
                strict: Some(wilson(&c23, p23)),
                closed: None,
                gridmap: None,
                agrees: (p23 - 30.0).abs() <= ABOUT,
                note: format!(
                    "The whole 159 x 159 grid gives {} for N = 3 (`gridmap modes`, every cell), so the sampled value \
                     is right and the paper's \"about 30 %\" reads its plot a few points low.",
                    pct(f(&self.modes_row(3), "percent_strict"))
                ),
            },
            ClaimRow {
                figure: "fig:multiple_part".into(),
                claim: "p = 10, N = 20".into(),
                paper: "below 30 %".into(),
                strict: Some(wilson(&c1020, p1020)),
                closed: None,
                gridmap: None,
                agrees: p1020 < 30.0,
                note: "About half of the p = 10 grid samples lie on the degenerate hyperplanes (DESIGN.md section 3), \
                       so this curve cannot pass about 52 % whatever N."
                    .into(),
            },
            ClaimRow {
                figure: "fig:multiple_part".into(),
                claim: "p = 10, N = 20, positions uniform in ]0, 1[^10 (continuous), not on the grid".into(),
                paper: "below 30 %".into(),
                strict: Some(wilson(&cont, pc)),
                closed: None,
                gridmap: Some(format!("1 - p/N = {}", pct(100.0 * (1.0 - 10.0 / 20.0)))),
                agrees: pc < 30.0,
                note: "The paper's \"shy of 30 %\" is an artefact of sampling the 5 um grid, where about half \
                       of the p = 10 samples are degenerate: with continuous positions (the same sweep \
                       with positions continuous, same seed and sample count) the share is near 1 - p/N = 50 %, \
                       not below 30 %."
                    .into(),
            },
        ]
    }

    fn graph_claims(&self) -> Vec<ClaimRow> {
        let tri = region(&self.no_diag, "triangle");
        let inv = ["x1-half", "x2-half"]
            .iter()
            .all(|r| region(&self.no_diag, r)["invariant"] == true);
        let quarter = region(&self.with_diag, "quarter");
        let quarter_sw = region(&self.switching, "quarter");
        vec![
            ClaimRow {
                figure: "fig:noDiag".into(),
                claim: "N = 9, no extra edges: the equilibria in {0 < x1 < 1/2, x2 < x1} are mutually reachable".into(),
                paper: "one strongly connected component".into(),
                strict: None,
                closed: None,
                gridmap: Some(format!("{} vertices in {} SCC(s)", tri["vertices"], tri["sccs"])),
                agrees: tri["one_scc"] == true,
                note: String::new(),
            },
            ClaimRow {
                figure: "fig:noDiag".into(),
                claim: "the lines x_i = 1/2 are invariant (no edge leaves them)".into(),
                paper: "invariant".into(),
                strict: None,
                closed: None,
                gridmap: Some(if inv { "invariant" } else { "not invariant" }.into()),
                agrees: inv,
                note: String::new(),
            },
            ClaimRow {
                figure: "fig:with-diag N9".into(),
                claim: "N = 9 with the paper's four extra edges: ]0, 1/2[^2 becomes strongly connected".into(),
                paper: "strongly connected".into(),
                strict: None,
                closed: None,
                gridmap: Some(format!(
                    "{} vertices in {} SCCs (with every switching edge: {} SCC(s))",
                    quarter["vertices"], quarter["sccs"], quarter_sw["sccs"]
                )),
                agrees: quarter["one_scc"] == true,
                note: "Does not hold as computed: E3(1,2) = (1/6, 1/2) lies on the invariant line x2 = 1/2, so of \
                       the four edges only E6(3,3) -> E6(3,2) links the diagonal, and only to the lower triangle; \
                       the upper triangle stays apart. With every one-switch edge (the graph with switching edges) the \
                       quarter is one SCC, which is what the paper's argument needs."
                    .into(),
            },
        ]
    }
}

/// The report of one region in a graph's JSON.
fn region(g: &Value, name: &str) -> Value {
    g["regions"]
        .as_array()
        .and_then(|a| a.iter().find(|r| r["region"] == name).cloned())
        .unwrap_or(Value::Null)
}
