//! A tabulated field from arrays in memory (the Python package's `Field.from_arrays`), through
//! the same checks and conversions as a file's.

use super::Tabulated;
use super::read::{FieldFileError, RawTable, ReadOptions, ValueUnit, convert};

/// A field from arrays in memory (the Python package's `Field.from_arrays`): the positions
/// `x_um` (um) shared by every mode, one column of values per mode in `unit`, optionally one
/// std column per mode, and the modes' labels (`1..=N` when `None`). The same checks and
/// conversions as a file's (`parse_field`): at least `MIN_SAMPLES` finite samples, strictly
/// increasing x, a force or potential turned into the reference particle's velocity. An
/// error's line is the sample's row, from 1.
pub fn from_columns(
    name: &str,
    x_um: &[f64],
    columns: &[Vec<f64>],
    std: Option<&[Vec<f64>]>,
    labels: Option<Vec<String>>,
    unit: ValueUnit,
    options: &ReadOptions,
) -> Result<Tabulated, FieldFileError> {
    let err = |line: usize, message: String| FieldFileError {
        file: name.to_string(),
        line,
        column: 0,
        message,
    };
    if columns.is_empty() {
        return Err(err(0, "has no mode columns".into()));
    }
    let labels = labels.unwrap_or_else(|| (1..=columns.len()).map(|j| j.to_string()).collect());
    if labels.len() != columns.len() {
        return Err(err(0, format!("{} labels for {} modes", labels.len(), columns.len())));
    }
    if std.is_some_and(|s| s.len() != columns.len()) {
        return Err(err(
            0,
            format!("{} std columns for {} modes", std.map_or(0, <[_]>::len), columns.len()),
        ));
    }
    let mut table = Vec::with_capacity(columns.len());
    for (j, column) in columns.iter().enumerate() {
        let s = std.map(|s| &s[j]);
        if column.len() != x_um.len() || s.is_some_and(|s| s.len() != x_um.len()) {
            return Err(err(
                0,
                format!(
                    "mode '{}' has {} values for {} positions",
                    labels[j],
                    column.len(),
                    x_um.len()
                ),
            ));
        }
        let mut rows = Vec::with_capacity(x_um.len());
        for (i, (&x, &v)) in x_um.iter().zip(column).enumerate() {
            let sd = s.map(|s| s[i]);
            if let Some(bad) = [Some(x), Some(v), sd].into_iter().flatten().find(|a| !a.is_finite()) {
                return Err(err(i + 1, format!("{bad} is not finite (NaN and inf are refused)")));
            }
            if let Some(sd) = sd.filter(|&sd| sd < 0.0) {
                return Err(err(i + 1, format!("std {sd} is negative")));
            }
            rows.push((x, v, sd, i + 1));
        }
        table.push(rows);
    }
    let raw = RawTable {
        labels,
        columns: table,
        x_unit: None,
        value_unit: None,
    };
    let mut options = options.clone();
    options.units.x_um = Some(1.0);
    options.units.value = Some(unit);
    convert(raw, name, &options).map_err(|(l, c, m)| FieldFileError {
        file: name.to_string(),
        line: l,
        column: c,
        message: m,
    })
}
