//! The parts of a sharded sweep (`--shard K/M`): each part's file (`SweepPart`, keyed by its
//! sweep's parameters, `SweepKey`) and their merge into the whole sweep's counts
//! (`merge_parts`), refusing parts of different sweeps, missing or repeated parts and rows
//! that do not add up. Re-exported by [`crate::analysis::sweep`].

use crate::analysis::sweep::{SweepCount, SweepSpec, shard_range};
use crate::field::Field;
use crate::kernels::class::Hull;
use crate::physics::grid::Grid;
use crate::physics::sampling::Positions;

/// The parameters of a sweep as written into a shard's file, to refuse merging parts of
/// different sweeps. Lengths are kept as their exact decimal text. A key with a field this
/// version does not know is refused (a merge keeps every field or none).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepKey {
    /// The particle counts p, `lo..=hi`.
    pub particles: (u32, u32),
    /// The mode counts N, `lo..=hi`.
    pub modes: (u32, u32),
    /// Samples per (p, N) cell, over all parts.
    pub samples: u64,
    /// The seed of the sample streams.
    pub seed: u64,
    /// How the positions are drawn.
    pub positions: Positions,
    /// Which points count as locally controllable (eq. (13)'s interior, or the closed hull).
    pub hull: Hull,
    /// The grid spacing, its exact decimal text.
    pub spacing: String,
    /// The height H, exact decimal text.
    pub height: String,
    /// The tabulated field's source and fingerprint, when the sweep ran on one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
}

impl SweepKey {
    /// The key of a sweep on the ideal field (eq. (4)).
    pub fn of(spec: &SweepSpec) -> SweepKey {
        SweepKey {
            particles: spec.particles,
            modes: spec.modes,
            samples: spec.samples,
            seed: spec.seed,
            positions: spec.positions,
            hull: spec.hull,
            spacing: spec.grid.spacing.to_string(),
            height: spec.grid.height.to_string(),
            field: None,
        }
    }

    /// The key of a sweep on a field.
    pub fn on(spec: &SweepSpec, field: &Field) -> SweepKey {
        SweepKey {
            field: field.tabulated().map(|t| t.fingerprint()),
            ..SweepKey::of(spec)
        }
    }

    /// The spec the key was written from, its grid rebuilt from the exact lengths.
    pub fn spec(&self) -> Result<SweepSpec, String> {
        let spacing = crate::physics::units::Length::parse(&self.spacing).map_err(|e| e.to_string())?;
        let height = crate::physics::units::Length::parse(&self.height).map_err(|e| e.to_string())?;
        Ok(SweepSpec {
            particles: self.particles,
            modes: self.modes,
            samples: self.samples,
            seed: self.seed,
            positions: self.positions,
            hull: self.hull,
            grid: Grid::new(spacing, height, 2).map_err(|e| e.to_string())?,
        })
    }
}

/// Part `shard.0` of `shard.1` of a sweep: the file `--shard K/M -o` writes. A part with a
/// field this version does not know is refused: the merge would drop it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepPart {
    /// Marks the file as a gridmap sweep part.
    pub gridmap_sweep_part: u32,
    /// The sweep this is a part of.
    pub sweep: SweepKey,
    /// `(k, m)`: part k of m, `1 <= k <= m`.
    pub shard: (u64, u64),
    /// (particles, modes, samples, controllable) of this part.
    pub counts: Vec<(u32, u32, u64, u64)>,
    /// The uncertain samples of each row, where the part's backend checked certificates (the
    /// CPU path); absent where it did not (a GPU). Parts with and without it do not merge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertain: Option<Vec<u64>>,
}

/// Version of the part format.
pub const PART_FORMAT: u32 = 1;

impl SweepPart {
    /// The part `shard` of the sweep `spec`, with its counts.
    pub fn new(spec: &SweepSpec, shard: (u64, u64), counts: &[SweepCount]) -> SweepPart {
        SweepPart {
            gridmap_sweep_part: PART_FORMAT,
            sweep: SweepKey::of(spec),
            shard,
            counts: counts
                .iter()
                .map(|c| (c.particles, c.modes, c.samples, c.controllable))
                .collect(),
            uncertain: counts.iter().map(|c| c.uncertain).collect(),
        }
    }
}

/// Why parts cannot be merged; each names the part (its file) and, for a bad row, the row.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MergeError {
    /// The list of parts is empty.
    #[error("no parts to merge")]
    NoParts,
    /// A part's `gridmap_sweep_part` is not [`PART_FORMAT`].
    #[error("{part}: part format {found} is not {PART_FORMAT}")]
    Format {
        /// The part (its file).
        part: String,
        /// The format it gives.
        found: u32,
    },
    /// A part's sweep parameters differ from the first part's.
    #[error("{part} is a part of a different sweep than {first}: its {field} is {theirs}, not {ours}")]
    DifferentSweep {
        /// The part (its file).
        part: String,
        /// The first part, the one compared against.
        first: String,
        /// The first parameter that differs ([`SweepKey::difference`]).
        field: &'static str,
        /// Its value in this part.
        theirs: String,
        /// Its value in the first part.
        ours: String,
    },
    /// A particle or mode range `lo..hi` with `lo > hi`.
    #[error("{part}: its {field} range {lo}..{hi} runs backwards")]
    Backwards {
        /// The part (its file).
        part: String,
        /// `particle` or `mode`.
        field: &'static str,
        /// The range's start.
        lo: u32,
        /// The range's end.
        hi: u32,
    },
    /// Part `k/of` is not a part of the first part's split into `m`.
    #[error("{part}: part {k}/{of} does not belong to a split into {m} parts")]
    WrongSplit {
        /// The part (its file).
        part: String,
        /// Its number.
        k: u64,
        /// The number of parts it says the sweep has.
        of: u64,
        /// The number of parts of the split.
        m: u64,
    },
    /// Part `k/m` appears more than once.
    #[error("{part}: part {k}/{m} is given twice")]
    Twice {
        /// The second part (its file) with this number.
        part: String,
        /// Its number.
        k: u64,
        /// The number of parts.
        m: u64,
    },
    /// No part `k/m` is given.
    #[error("part {k}/{m} is missing")]
    Missing {
        /// The smallest missing number.
        k: u64,
        /// The number of parts.
        m: u64,
    },
    /// A part has not one row per (p, N) of its sweep.
    #[error("{part}: has {found} rows, but a sweep over p = {p}, N = {n} has {expected}")]
    RowCount {
        /// The part (its file).
        part: String,
        /// Its number of rows.
        found: usize,
        /// The number of (p, N) cells of the sweep.
        expected: u128,
        /// The particle range, `lo..hi`.
        p: String,
        /// The mode range, `lo..hi`.
        n: String,
    },
    /// Row `index` is not the (p, N) cell the sweep writes there.
    #[error("{part}: row {index} is (p = {p}, N = {n}), expected (p = {want_p}, N = {want_n})")]
    RowCell {
        /// The part (its file).
        part: String,
        /// The row, from 0.
        index: usize,
        /// Its particle count.
        p: u32,
        /// Its mode count.
        n: u32,
        /// The particle count expected there.
        want_p: u32,
        /// The mode count expected there.
        want_n: u32,
    },
    /// A row counts more controllable samples than samples.
    #[error("{part}: row (p = {p}, N = {n}) counts {controllable} controllable of only {samples} samples")]
    TooManyControllable {
        /// The part (its file).
        part: String,
        /// The row's particle count.
        p: u32,
        /// The row's mode count.
        n: u32,
        /// Its controllable samples.
        controllable: u64,
        /// Its samples.
        samples: u64,
    },
    /// A part's `uncertain` list has not one count per row.
    #[error("{part}: its uncertain list has {found} counts, but it has {rows} rows (one count per row)")]
    UncertainLength {
        /// The part (its file).
        part: String,
        /// The length of its `uncertain` list.
        found: usize,
        /// Its rows.
        rows: usize,
    },
    /// A row counts more uncertain samples than samples.
    #[error("{part}: row (p = {p}, N = {n}) counts {uncertain} uncertain of only {samples} samples")]
    TooManyUncertain {
        /// The part (its file).
        part: String,
        /// The row's particle count.
        p: u32,
        /// The row's mode count.
        n: u32,
        /// Its uncertain samples.
        uncertain: u64,
        /// Its samples.
        samples: u64,
    },
    /// One part counts uncertain verdicts and another does not: the merged rows would lose them.
    #[error(
        "{without} has no uncertain counts (its backend checked no certificates: a GPU), but {with} has them; \
         the merged rows would lose them: merge parts that all ran on the CPU (--backend cpu) or all on a GPU"
    )]
    UncertainMixed {
        /// A part with uncertain counts.
        with: String,
        /// A part without them.
        without: String,
    },
    /// A row's samples are not this part's share of the sweep ([`shard_range`]).
    #[error(
        "{part}: row (p = {p}, N = {n}) has {samples} samples, but part {k}/{m} of a {total}-sample sweep has {expected}"
    )]
    SampleCount {
        /// The part (its file).
        part: String,
        /// The row's particle count.
        p: u32,
        /// The row's mode count.
        n: u32,
        /// Its samples.
        samples: u64,
        /// The part's number.
        k: u64,
        /// The number of parts.
        m: u64,
        /// The sweep's samples.
        total: u64,
        /// The part's share of them.
        expected: u64,
    },
}

impl SweepKey {
    fn field_name(&self) -> String {
        self.field.clone().unwrap_or_else(|| "ideal".into())
    }

    /// The first parameter in which two sweeps differ: (name, this value, the other's).
    pub fn difference(&self, other: &SweepKey) -> Option<(&'static str, String, String)> {
        let range = |r: (u32, u32)| format!("{}..{}", r.0, r.1);
        let fields = [
            ("particle range", range(self.particles), range(other.particles)),
            ("mode range", range(self.modes), range(other.modes)),
            ("sample count", self.samples.to_string(), other.samples.to_string()),
            ("seed", self.seed.to_string(), other.seed.to_string()),
            ("positions", self.positions.name().into(), other.positions.name().into()),
            ("hull", self.hull.name().into(), other.hull.name().into()),
            ("spacing", self.spacing.clone(), other.spacing.clone()),
            ("height", self.height.clone(), other.height.clone()),
            ("field", self.field_name(), other.field_name()),
        ];
        fields.into_iter().find(|(_, a, b)| a != b)
    }
}

impl SweepPart {
    /// Reads a part file's text. Only the format is checked here; [`merge_parts`] checks the
    /// rows against the header.
    pub fn from_json(text: &str) -> Result<SweepPart, String> {
        serde_json::from_str(text).map_err(|e| format!("not {}: {e}", crate::wording::SWEEP_PART))
    }

    /// Checks the rows against the header: one row per (p, N) of the sweep, in the order
    /// the sweep writes them, each with this part's number of samples and no more
    /// controllable samples than samples.
    pub fn validate(&self, name: &str) -> Result<(), MergeError> {
        let key = &self.sweep;
        let part = || name.to_string();
        for (field, (lo, hi)) in [("particle", key.particles), ("mode", key.modes)] {
            if lo > hi {
                return Err(MergeError::Backwards {
                    part: part(),
                    field,
                    lo,
                    hi,
                });
            }
        }
        let (k, m) = self.shard;
        if k == 0 || k > m {
            return Err(MergeError::WrongSplit {
                part: part(),
                k,
                of: m,
                m,
            });
        }
        // Up to 2^64 rows: counted in u128.
        let expected_rows =
            ((key.particles.1 - key.particles.0) as u128 + 1) * ((key.modes.1 - key.modes.0) as u128 + 1);
        if self.counts.len() as u128 != expected_rows {
            return Err(MergeError::RowCount {
                part: part(),
                found: self.counts.len(),
                expected: expected_rows,
                p: format!("{}..{}", key.particles.0, key.particles.1),
                n: format!("{}..{}", key.modes.0, key.modes.1),
            });
        }
        if let Some(u) = &self.uncertain
            && u.len() != self.counts.len()
        {
            return Err(MergeError::UncertainLength {
                part: part(),
                found: u.len(),
                rows: self.counts.len(),
            });
        }
        let (start, end) = shard_range(key.samples, k, m);
        let cells = (key.particles.0..=key.particles.1).flat_map(|p| (key.modes.0..=key.modes.1).map(move |n| (p, n)));
        for (index, (&(p, n, samples, controllable), (want_p, want_n))) in self.counts.iter().zip(cells).enumerate() {
            if (p, n) != (want_p, want_n) {
                return Err(MergeError::RowCell {
                    part: part(),
                    index,
                    p,
                    n,
                    want_p,
                    want_n,
                });
            }
            if samples != end - start {
                return Err(MergeError::SampleCount {
                    part: part(),
                    p,
                    n,
                    samples,
                    k,
                    m,
                    total: key.samples,
                    expected: end - start,
                });
            }
            if controllable > samples {
                return Err(MergeError::TooManyControllable {
                    part: part(),
                    p,
                    n,
                    controllable,
                    samples,
                });
            }
            if let Some(&uncertain) = self.uncertain.as_ref().and_then(|u| u.get(index))
                && uncertain > samples
            {
                return Err(MergeError::TooManyUncertain {
                    part: part(),
                    p,
                    n,
                    uncertain,
                    samples,
                });
            }
        }
        Ok(())
    }
}

/// Adds up the parts of one sweep: every part 1..=M exactly once, all of the same sweep,
/// each valid by itself ([`SweepPart::validate`]). The error says which part is wrong and why.
pub fn merge_parts(parts: &[(String, SweepPart)]) -> Result<(SweepKey, Vec<SweepCount>), MergeError> {
    let (first_name, first) = parts.first().ok_or(MergeError::NoParts)?;
    let m = first.shard.1;
    let mut seen = std::collections::BTreeSet::new();
    let mut total: Vec<SweepCount> = Vec::new();
    for (name, part) in parts {
        if part.gridmap_sweep_part != PART_FORMAT {
            return Err(MergeError::Format {
                part: name.clone(),
                found: part.gridmap_sweep_part,
            });
        }
        if let Some((field, theirs, ours)) = part.sweep.difference(&first.sweep) {
            return Err(MergeError::DifferentSweep {
                part: name.clone(),
                first: first_name.clone(),
                field,
                theirs,
                ours,
            });
        }
        let (k, mk) = part.shard;
        if mk != m || k == 0 || k > m {
            return Err(MergeError::WrongSplit {
                part: name.clone(),
                k,
                of: mk,
                m,
            });
        }
        if !seen.insert(k) {
            return Err(MergeError::Twice {
                part: name.clone(),
                k,
                m,
            });
        }
        part.validate(name)?;
        if part.uncertain.is_some() != first.uncertain.is_some() {
            let (with, without) = if first.uncertain.is_some() {
                (first_name, name)
            } else {
                (name, first_name)
            };
            return Err(MergeError::UncertainMixed {
                with: with.clone(),
                without: without.clone(),
            });
        }
        // Every part has the same (p, N) rows: validate checked them against the common key.
        if total.is_empty() {
            total = part
                .counts
                .iter()
                .enumerate()
                .map(|(i, &(particles, modes, samples, controllable))| SweepCount {
                    particles,
                    modes,
                    samples,
                    controllable,
                    uncertain: part_uncertain(part, i),
                })
                .collect();
        } else {
            for (i, (a, &(_, _, samples, controllable))) in total.iter_mut().zip(&part.counts).enumerate() {
                // No overflow: the parts' samples are disjoint shares of the sweep's u64
                // sample count, and controllable <= samples in each.
                a.samples += samples;
                a.controllable += controllable;
                // Every part has uncertain counts or none (checked above), one per row.
                a.uncertain = a.uncertain.zip(part_uncertain(part, i)).map(|(x, y)| x + y);
            }
        }
    }
    // The smallest k not given (the set holds 1..=m at most, so this ends within len + 1).
    if let Some(missing) = (1..=m).find(|k| !seen.contains(k)) {
        return Err(MergeError::Missing { k: missing, m });
    }
    Ok((first.sweep.clone(), total))
}

/// The uncertain count of row `i` of a part, where it has them ([`SweepPart::validate`]
/// checked one per row).
fn part_uncertain(part: &SweepPart, i: usize) -> Option<u64> {
    part.uncertain.as_ref().and_then(|u| u.get(i).copied())
}
