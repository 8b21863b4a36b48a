//! Reading a field file, in either layout, detected from its content:
//!
//! - **wide**: comment lines starting with `%` or `#`, an optional header row, then rows
//!   `x, f_1, ..., f_N` separated by commas, tabs or spaces (COMSOL's cut-line export is this
//!   layout: its `% Length unit: um` line and the column line `% x  acpr.Frad_x (N) @ f=1.9e6`
//!   give the units and the mode labels);
//! - **long**: a CSV header `mode,x,value[,std]`, then one row per (mode, sample), each mode's
//!   rows together and in increasing x.
//!
//! Units come from the file (`x (um)`, `value (pN)`, COMSOL's header) or from
//! `--field-units x=um,value=um/s[,step=0.1s]`; a file whose units are neither is refused.
//! The value unit says the quantity: a speed (`um/s`), a force (`pN`), a potential energy
//! (`J`) or a displacement per step (`um/step`, with `step=DUR`).

pub use super::columns::from_columns;
pub use super::units::{FieldUnits, ValueUnit, length_name, length_unit, parse_units, value_unit};
use super::{FieldQuantity, Outside, Profile, Tabulated, ZERO_REL};
use crate::wording::FIELD_UNITS;
use std::path::Path;

/// The largest field file read: far above any measured table (100 modes at 10^5 samples is
/// about 100 MB of text), refused by its size before anything is allocated.
pub const MAX_FIELD_BYTES: u64 = 512 << 20;
/// The fewest samples per mode: fewer cannot place an equilibrium between two neighbours.
pub const MIN_SAMPLES: usize = 4;

/// A refused field file: where, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}{}: {message}", location(*line, *column))]
pub struct FieldFileError {
    /// The file, as named.
    pub file: String,
    /// 1-based; 0 when the error is about the whole file.
    pub line: usize,
    /// 1-based; 0 when the error is about the whole line.
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

fn location(line: usize, column: usize) -> String {
    match (line, column) {
        (0, _) => String::new(),
        (l, 0) => format!(":{l}"),
        (l, c) => format!(":{l}:{c}"),
    }
}

/// How to turn the file's values into the reference particle's velocity.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Units the file does not give.
    pub units: FieldUnits,
    /// Dynamic viscosity, Pa s (the Stokes drag of a force).
    pub viscosity_pa_s: f64,
    /// The reference particle's radius, um.
    pub reference_radius_um: f64,
    /// What the velocity is outside the measured range.
    pub outside: Outside,
}

/// Reads a field file (refused above `MAX_FIELD_BYTES` before reading).
pub fn read_field(path: &Path, options: &ReadOptions) -> Result<Tabulated, FieldFileError> {
    let name = path.display().to_string();
    let whole = |message: String| FieldFileError {
        file: name.clone(),
        line: 0,
        column: 0,
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| whole(format!("cannot read it: {e}")))?;
    if !meta.is_file() {
        return Err(whole("is not a regular file".into()));
    }
    if meta.len() > MAX_FIELD_BYTES {
        return Err(whole(format!(
            "is {} MB, more than the {} MB a field file may have",
            meta.len() >> 20,
            MAX_FIELD_BYTES >> 20
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| whole(format!("cannot read it: {e}")))?;
    parse_field(&bytes, &name, options)
}

/// One sample of a column: (x, value, std, line).
type Sample = (f64, f64, Option<f64>, usize);

/// A header cell's name and its unit, if it gives one.
type NameAndUnit = (String, Option<String>);

/// The columns of a file, before units: x per mode, values, optional std.
pub(super) struct RawTable {
    pub(super) labels: Vec<String>,
    /// (x, value, std, line) per mode.
    pub(super) columns: Vec<Vec<Sample>>,
    pub(super) x_unit: Option<String>,
    pub(super) value_unit: Option<String>,
}

/// Parses the bytes of a field file named `name`.
pub fn parse_field(bytes: &[u8], name: &str, options: &ReadOptions) -> Result<Tabulated, FieldFileError> {
    let err = |line: usize, column: usize, message: String| FieldFileError {
        file: name.to_string(),
        line,
        column,
        message,
    };
    if bytes.contains(&0) {
        return Err(err(0, 0, "is binary, not a text table".into()));
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        // Line breaks before the bad byte: LF, CRLF (once) or a lone CR, as `numbered_lines`.
        let before = &bytes[..e.valid_up_to()];
        let breaks = (0..before.len())
            .filter(|&i| before[i] == b'\n' || (before[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n')))
            .count();
        let line = breaks + 1;
        err(line, 0, "is not UTF-8 text".into())
    })?;
    // A UTF-8 byte-order mark (spreadsheets and Windows editors write one) is not text.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let raw = parse_table(text).map_err(|(l, c, m)| err(l, c, m))?;
    convert(raw, name, options).map_err(|(l, c, m)| err(l, c, m))
}

type Located<T> = Result<T, (usize, usize, String)>;

/// A header cell `name (unit)` or `name [unit]`: the name and the unit.
fn name_and_unit(cell: &str) -> (String, Option<String>) {
    let cell = unquote(cell);
    for (open, close) in [('(', ')'), ('[', ']')] {
        if let (Some(a), true) = (cell.rfind(open), cell.ends_with(close)) {
            let unit = cell[a + 1..cell.len() - 1].trim().to_string();
            return (cell[..a].trim().to_string(), Some(unit));
        }
    }
    (cell.to_string(), None)
}

#[derive(Clone, Copy)]
enum Sep {
    Semicolon,
    Comma,
    Tab,
    Space,
}

/// A cell without the double quotes a spreadsheet puts around it (`"x (um)"`), trimmed.
fn unquote(cell: &str) -> &str {
    let cell = cell.trim();
    cell.strip_prefix('"')
        .and_then(|c| c.strip_suffix('"'))
        .map_or(cell, str::trim)
}

/// The cells of a line: split at the separator outside double quotes, each trimmed and
/// unquoted (a quoted cell may hold the separator).
fn split(line: &str, sep: Sep) -> Vec<&str> {
    let is_sep = |c: char| match sep {
        Sep::Semicolon => c == ';',
        Sep::Comma => c == ',',
        Sep::Tab => c == '\t',
        Sep::Space => c.is_whitespace(),
    };
    let mut cells = Vec::new();
    let (mut start, mut quoted) = (0, false);
    for (i, c) in line.char_indices() {
        if c == '"' {
            quoted = !quoted;
        } else if !quoted && is_sep(c) {
            cells.push(&line[start..i]);
            start = i + c.len_utf8();
        }
    }
    cells.push(&line[start..]);
    let cells = cells.into_iter().map(unquote);
    match sep {
        // Runs of spaces are one separator.
        Sep::Space => cells.filter(|c| !c.is_empty()).collect(),
        _ => cells.collect(),
    }
}

/// The separator of a line: a semicolon (the CSV of locales with a decimal comma), a comma, a
/// tab, else spaces; outside double quotes.
fn separator(line: &str) -> Sep {
    let mut quoted = false;
    let (mut semicolon, mut comma, mut tab) = (false, false, false);
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ';' if !quoted => semicolon = true,
            ',' if !quoted => comma = true,
            '\t' if !quoted => tab = true,
            _ => {}
        }
    }
    match (semicolon, comma, tab) {
        (true, _, _) => Sep::Semicolon,
        (_, true, _) => Sep::Comma,
        (_, _, true) => Sep::Tab,
        _ => Sep::Space,
    }
}

/// The lines of a text with their numbers (from 1), ending at `\r\n`, `\n` or a lone `\r`
/// (old Mac files, and some instrument exports, end lines with CR only).
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut rest = Some(text);
    let mut no = 0;
    std::iter::from_fn(move || {
        let t = rest?;
        no += 1;
        match t.find(['\r', '\n']) {
            Some(i) => {
                let skip = if t[i..].starts_with("\r\n") { 2 } else { 1 };
                rest = Some(&t[i + skip..]).filter(|r| !r.is_empty());
                Some((no, &t[..i]))
            }
            None => {
                rest = None;
                Some((no, t))
            }
        }
    })
}

/// What the comment lines say: COMSOL's length unit, and its column line (the last comment).
#[derive(Default)]
struct Comments {
    length_unit: Option<String>,
    last: Option<(usize, String)>,
}

fn parse_table(text: &str) -> Located<RawTable> {
    let mut comments = Comments::default();
    let mut lines = numbered_lines(text);
    let mut first = None;
    for (no, line) in lines.by_ref() {
        let t = line.trim();
        if t.is_empty() {
            continue;
        }
        if let Some(body) = t.strip_prefix('%').or_else(|| t.strip_prefix('#')) {
            if let Some((key, value)) = body.split_once(':')
                && key.trim().eq_ignore_ascii_case("length unit")
            {
                comments.length_unit = Some(value.trim().to_string());
            }
            comments.last = Some((no, body.trim().to_string()));
            continue;
        }
        first = Some((no, t));
        break;
    }
    let Some((no, first)) = first else {
        return Err((0, 0, "has no data rows".into()));
    };
    let sep = separator(first);
    let cells = split(first, sep);
    // A row of numbers written with decimal commas (`0,5;1,2`) is data, refused where it is
    // read with the reason, not taken for a header.
    let decimal_comma = |c: &&str| c.contains(',') && c.replace(',', ".").parse::<f64>().is_ok();
    let is_header = cells.iter().any(|c| c.parse::<f64>().is_err()) && !cells.iter().all(decimal_comma);
    let rest = lines.filter(|(_, l)| {
        let t = l.trim();
        !t.is_empty() && !t.starts_with('%') && !t.starts_with('#')
    });
    if is_header {
        let names: Vec<(String, Option<String>)> = cells.iter().map(|c| name_and_unit(c)).collect();
        let lower: Vec<String> = names.iter().map(|(n, _)| n.to_ascii_lowercase()).collect();
        if lower.iter().any(|n| n == "mode") && lower.iter().any(|n| n == "value") {
            return parse_long(no, &names, &lower, sep, rest);
        }
        let rows = rest.collect::<Vec<_>>();
        return parse_wide(Some((no, names)), &comments, sep, rows.into_iter());
    }
    parse_wide(None, &comments, sep, std::iter::once((no, first)).chain(rest))
}

fn number(cell: &str, line: usize, column: usize) -> Located<f64> {
    let v: f64 = cell.parse().map_err(|_| {
        let hint = if cell.contains(',') && cell.replace(',', ".").parse::<f64>().is_ok() {
            " (a decimal comma: write the number with a decimal point)"
        } else {
            ""
        };
        (line, column, format!("'{cell}' is not a number{hint}"))
    })?;
    if !v.is_finite() {
        return Err((
            line,
            column,
            format!("'{cell}' is not finite (NaN and inf are refused)"),
        ));
    }
    Ok(v)
}

fn comsol_columns(comments: &Comments, values: usize) -> Located<(Vec<String>, Option<String>, Option<String>)> {
    // COMSOL's column line is the last comment and starts with the coordinate, `x`.
    let column_line = comments
        .last
        .as_ref()
        .filter(|(_, l)| l.split_whitespace().next().is_some_and(|t| t.eq_ignore_ascii_case("x")));
    let Some((no, line)) = column_line else {
        return Ok(((1..=values).map(|j| j.to_string()).collect(), None, None));
    };
    let units: Vec<String> = line
        .split('(')
        .skip(1)
        .filter_map(|p| p.split_once(')').map(|(u, _)| u.trim().to_string()))
        .collect();
    let mut labels: Vec<String> = line
        .split('@')
        .skip(1)
        .filter_map(|p| p.split_whitespace().next().map(str::to_string))
        .collect();
    if labels.len() != values {
        labels = (1..=values).map(|j| j.to_string()).collect();
    }
    let (x_unit, value_units) = match units.len() {
        0 => (None, &units[..]),
        n if n == values + 1 => (Some(units[0].clone()), &units[1..]),
        n if n == values || n == 1 => (None, &units[..]),
        n => {
            return Err((
                *no,
                0,
                format!("the column line names {n} units for {values} value columns"),
            ));
        }
    };
    if let Some(u) = value_units.iter().find(|u| **u != value_units[0]) {
        return Err((
            *no,
            0,
            format!(
                "the value columns have different units ('{}' and '{u}')",
                value_units[0]
            ),
        ));
    }
    Ok((labels, x_unit, value_units.first().cloned()))
}

fn parse_wide<'a>(
    header: Option<(usize, Vec<NameAndUnit>)>,
    comments: &Comments,
    sep: Sep,
    rows: impl Iterator<Item = (usize, &'a str)>,
) -> Located<RawTable> {
    let mut columns: Vec<Vec<Sample>> = Vec::new();
    let mut width = header.as_ref().map(|(_, h)| h.len());
    for (no, line) in rows {
        let cells = split(line.trim(), sep);
        let w = *width.get_or_insert(cells.len());
        if cells.len() != w {
            let what = if header.is_some() {
                "the header has"
            } else {
                "the first row has"
            };
            return Err((
                no,
                0,
                format!("{} columns, {what} {w} (ragged rows are refused)", cells.len()),
            ));
        }
        if w < 2 {
            return Err((no, 0, "needs x and at least one mode column".into()));
        }
        columns.resize_with(w - 1, Vec::new);
        let x = number(cells[0], no, 1)?;
        for (j, cell) in cells[1..].iter().enumerate() {
            columns[j].push((x, number(cell, no, j + 2)?, None, no));
        }
    }
    if columns.is_empty() {
        return Err((0, 0, "has no data rows".into()));
    }
    let (labels, x_unit, value_unit) = match header {
        Some((no, names)) => header_units(no, &names)?,
        None => comsol_columns(comments, columns.len())?,
    };
    let x_unit = x_unit.or_else(|| comments.length_unit.clone());
    Ok(RawTable {
        labels,
        columns,
        x_unit,
        value_unit,
    })
}

fn header_units(
    no: usize,
    names: &[(String, Option<String>)],
) -> Located<(Vec<String>, Option<String>, Option<String>)> {
    if let Some(j) = names.iter().position(|(n, _)| n.eq_ignore_ascii_case("particle")) {
        return Err((
            no,
            j + 1,
            "a 'particle' column is read only in the long layout (mode,x,value[,std]), which \
             refuses it too for now: give one reference particle's table (the others are scaled from it)"
                .into(),
        ));
    }
    let x_unit = names[0].1.clone();
    let values = &names[1..];
    let value_unit = values.first().and_then(|(_, u)| u.clone());
    if let Some((j, (n, u))) = values.iter().enumerate().find(|(_, (_, u))| *u != value_unit) {
        return Err((
            no,
            j + 2,
            format!(
                "column '{n}' {}, the first value column {}: give every value column one unit",
                unit_words(u.as_deref()),
                unit_words(value_unit.as_deref())
            ),
        ));
    }
    Ok((values.iter().map(|(n, _)| n.clone()).collect(), x_unit, value_unit))
}

fn parse_long<'a>(
    no: usize,
    names: &[(String, Option<String>)],
    lower: &[String],
    sep: Sep,
    rows: impl Iterator<Item = (usize, &'a str)>,
) -> Located<RawTable> {
    let col = |name: &str| lower.iter().position(|n| n == name);
    if let Some(p) = col("particle") {
        return Err((
            no,
            p + 1,
            "a 'particle' column (one table per particle type) is not supported yet: give one reference table".into(),
        ));
    }
    let (mode, x, value) = match (col("mode"), col("x"), col("value")) {
        (Some(m), Some(x), Some(v)) => (m, x, v),
        _ => {
            return Err((
                no,
                0,
                "a long table needs the columns mode, x and value (and optionally std)".into(),
            ));
        }
    };
    let std = col("std");
    if let Some((n, u)) = names
        .iter()
        .find(|(n, u)| n.eq_ignore_ascii_case("std") && *u != names[value].1)
    {
        return Err((
            no,
            0,
            format!(
                "column '{n}' {}, the value column {}: give the std in the value's unit",
                unit_words(u.as_deref()),
                unit_words(names[value].1.as_deref())
            ),
        ));
    }
    let mut labels: Vec<String> = Vec::new();
    let mut columns: Vec<Vec<Sample>> = Vec::new();
    for (line, text) in rows {
        let cells = split(text.trim(), sep);
        if cells.len() != names.len() {
            return Err((
                line,
                0,
                format!("{} columns, the header has {}", cells.len(), names.len()),
            ));
        }
        let label = cells[mode].to_string();
        if labels.last() != Some(&label) {
            if let Some(k) = labels.iter().position(|l| *l == label) {
                let first = columns[k][0].3;
                return Err((
                    line,
                    mode + 1,
                    format!("mode '{label}' is listed twice (its rows start at line {first} and again here)"),
                ));
            }
            labels.push(label);
            columns.push(Vec::new());
        }
        let s = match std {
            Some(c) => {
                let s = number(cells[c], line, c + 1)?;
                if s < 0.0 {
                    return Err((line, c + 1, format!("std {s} is negative")));
                }
                Some(s)
            }
            None => None,
        };
        let row = (
            number(cells[x], line, x + 1)?,
            number(cells[value], line, value + 1)?,
            s,
            line,
        );
        columns.last_mut().expect("a new label pushes its column").push(row);
    }
    if columns.is_empty() {
        return Err((0, 0, "has no data rows".into()));
    }
    Ok(RawTable {
        labels,
        columns,
        x_unit: names[x].1.clone(),
        value_unit: names[value].1.clone(),
    })
}

/// A column's unit in words: `is in 'pN'`, or `has no unit`.
fn unit_words(unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("is in '{u}'"),
        None => "has no unit".into(),
    }
}

/// Resolves one unit from the file and the command line: either may give it; both must agree.
fn resolve<T: PartialEq + Copy>(
    what: &str,
    from_file: Option<&String>,
    parse: impl Fn(&str) -> Option<T>,
    given: Option<T>,
    hint: &str,
) -> Located<T> {
    let file = match from_file {
        Some(u) => Some(parse(u).ok_or_else(|| (0, 0, format!("unknown {what} unit '{u}' in the header")))?),
        None => None,
    };
    match (file, given) {
        (Some(f), Some(g)) if f != g => Err((0, 0, format!("the header's {what} unit and {FIELD_UNITS} disagree"))),
        (Some(u), _) | (None, Some(u)) => Ok(u),
        (None, None) => Err((
            0,
            0,
            format!("no {what} unit in the header: give it with {FIELD_UNITS} {hint}"),
        )),
    }
}

pub(super) fn convert(raw: RawTable, name: &str, options: &ReadOptions) -> Located<Tabulated> {
    let x_um = resolve("x", raw.x_unit.as_ref(), length_unit, options.units.x_um, "x=um")?;
    let x_unit = match &raw.x_unit {
        Some(u) => format!("{}, from the file", u.trim()),
        None => format!("{}, from {FIELD_UNITS}", length_name(x_um)),
    };
    let unit = resolve(
        "value",
        raw.value_unit.as_ref(),
        value_unit,
        options.units.value,
        "value=um/s (or pN, J, um/step)",
    )?;
    let mut seen = std::collections::HashSet::new();
    let mut profiles = Vec::with_capacity(raw.labels.len());
    for (label, column) in raw.labels.into_iter().zip(raw.columns) {
        let line = column.first().map_or(0, |c| c.3);
        if !seen.insert(label.clone()) {
            return Err((line, 0, format!("mode '{label}' is listed twice")));
        }
        if column.len() < MIN_SAMPLES {
            return Err((
                line,
                0,
                format!(
                    "mode '{label}' has {} samples; at least {MIN_SAMPLES} are needed",
                    column.len()
                ),
            ));
        }
        for w in column.windows(2) {
            if w[1].0 <= w[0].0 {
                let what = if w[1].0 == w[0].0 { "repeats" } else { "comes after" };
                return Err((
                    w[1].3,
                    0,
                    format!("x is not strictly increasing: {} {what} {}", w[1].0, w[0].0),
                ));
            }
        }
        let x: Vec<f64> = column.iter().map(|c| c.0 * x_um).collect();
        if let Some(k) = (0..x.len()).find(|&k| !x[k].is_finite() || (k > 0 && x[k] <= x[k - 1])) {
            return Err((
                column[k].3,
                0,
                format!(
                    "x = {} in the file's unit is {} um, not a distinct finite position",
                    column[k].0, x[k]
                ),
            ));
        }
        let (velocity, shape, peak) = normalised_velocity(&label, &column, unit, &x, options)?;
        let std_um_s = match (column[0].2.is_some(), unit.quantity) {
            (true, FieldQuantity::Potential) => {
                return Err((
                    line,
                    0,
                    "a std column is not supported for a potential (its derivative's spread is unknown)".into(),
                ));
            }
            (true, _) => {
                let per = unit.factor * velocity_factor(unit.quantity, options).map_err(|m| (line, 0, m))?;
                let mut out = Vec::with_capacity(column.len());
                for c in &column {
                    let s = c.2.unwrap_or(0.0) * per;
                    if !s.is_finite() {
                        return Err((
                            c.3,
                            0,
                            format!("std {} is {s} um/s: past the largest number", c.2.unwrap_or(0.0)),
                        ));
                    }
                    out.push(s);
                }
                Some(out)
            }
            (false, _) => None,
        };
        profiles.push(Profile::from_shape(label, x, velocity, shape, peak, std_um_s));
    }
    Ok(Tabulated {
        source: name.to_string(),
        quantity: unit.quantity,
        profiles,
        reference_radius_um: options.reference_radius_um,
        outside: options.outside,
        x_unit,
    })
}

/// One mode's velocity samples (um/s), their shape (`velocity / peak`, in `[-1, 1]`) and the
/// peak, from the file's values, **normalised first**: the values are divided by their largest
/// |value| in the file's own unit before any arithmetic that could overflow (a unit factor, the
/// Stokes mobility, a derivative, a difference of samples), so that the shape, and the map read
/// from it, is the same at any scale. Refused, saying so: a value the normalisation would read
/// with lost precision (a subnormal one, below `f64::MIN_POSITIVE`, that is not negligible
/// next to the mode's peak), and a peak velocity past the range of a float.
fn normalised_velocity(
    label: &str,
    column: &[Sample],
    unit: ValueUnit,
    x_um: &[f64],
    options: &ReadOptions,
) -> Located<(Vec<f64>, Vec<f64>, f64)> {
    let line = column.first().map_or(0, |c| c.3);
    let peak_raw = column.iter().fold(0.0, |m: f64, c| m.max(c.1.abs()));
    if let Some(c) = column
        .iter()
        .find(|c| c.1 != 0.0 && c.1.abs() < f64::MIN_POSITIVE && c.1.abs() > ZERO_REL * peak_raw)
    {
        return Err((
            c.3,
            0,
            format!(
                "mode '{label}': the value {:e} is subnormal (below {:e}: it keeps fewer than a float's 53 bits), \
                 so normalising the mode (largest |value| {peak_raw:e}) would lose precision: give the column \
                 in a smaller unit (a mode's scale changes no verdict)",
                c.1,
                f64::MIN_POSITIVE
            ),
        ));
    }
    if peak_raw == 0.0 {
        // Zero everywhere: `Tabulated::normalised` refuses it when an analysis plays it.
        return Ok((vec![0.0; column.len()], vec![0.0; column.len()], 0.0));
    }
    let shape: Vec<f64> = column.iter().map(|c| c.1 / peak_raw).collect();
    let per = unit.factor * velocity_factor(unit.quantity, options).map_err(|m| (line, 0, m))?;
    let too_large = |peak: f64| {
        (
            line,
            0,
            format!(
                "mode '{label}': its largest |value| {peak_raw:e} is {peak:e} um/s as a velocity, \
                 outside the range of a float ({:e} to {:e}): give the column in another unit",
                f64::MIN_POSITIVE,
                f64::MAX
            ),
        )
    };
    if unit.quantity != FieldQuantity::Potential {
        let peak = peak_raw * per;
        if !(peak.is_finite() && peak >= f64::MIN_POSITIVE) {
            return Err(too_large(peak));
        }
        // The samples times the factor, each no larger than the peak: finite.
        let velocity = column.iter().map(|c| c.1 * per).collect();
        return Ok((velocity, shape, peak));
    }
    // A potential: the force is -dU/dX, differentiated on the shape (values of at most 1, so
    // the difference quotients stay finite), then scaled.
    let x_m: Vec<f64> = x_um.iter().map(|x| x * 1e-6).collect();
    let slope: Vec<f64> = derivative(&x_m, &shape).iter().map(|d| -d).collect();
    let steepest = slope.iter().fold(0.0, |m: f64, d| m.max(d.abs()));
    if !steepest.is_finite() {
        return Err(too_large(f64::INFINITY));
    }
    if steepest == 0.0 {
        return Ok((vec![0.0; column.len()], vec![0.0; column.len()], 0.0));
    }
    let scale = peak_raw * per;
    let peak = steepest * scale;
    if !(peak.is_finite() && peak >= f64::MIN_POSITIVE) {
        return Err(too_large(peak));
    }
    let velocity = slope.iter().map(|d| d * scale).collect();
    let shape = slope.iter().map(|d| d / steepest).collect();
    Ok((velocity, shape, peak))
}

/// The factor from a value in base units (um/s, N, J, um) to the reference particle's velocity
/// in um/s: 1 for a speed, the Stokes mobility `1 / (6 pi eta a)` for a force (and for a
/// potential's force), `1 / step` for a displacement per step.
fn velocity_factor(quantity: FieldQuantity, options: &ReadOptions) -> Result<f64, String> {
    // Stokes drag 6 pi eta a: m/s per N, then to um/s.
    let mobility = 1e6 / (6.0 * std::f64::consts::PI * options.viscosity_pa_s * options.reference_radius_um * 1e-6);
    match quantity {
        FieldQuantity::Velocity => Ok(1.0),
        FieldQuantity::Force | FieldQuantity::Potential => Ok(mobility),
        FieldQuantity::Displacement => {
            let step = options
                .units
                .step_s
                .ok_or_else(|| format!("displacements need the step's duration: {FIELD_UNITS} step=0.2s"))?;
            Ok(1.0 / step)
        }
    }
}

/// dU/dx at every sample: the three-point formula on uneven samples (second order), one-sided
/// at the ends.
pub fn derivative(x: &[f64], u: &[f64]) -> Vec<f64> {
    let n = x.len();
    let three = |a: usize, b: usize, c: usize, at: usize| {
        // Derivative at x[at] of the parabola through the samples a, b, c.
        let (xa, xb, xc, x0) = (x[a], x[b], x[c], x[at]);
        u[a] * (2.0 * x0 - xb - xc) / ((xa - xb) * (xa - xc))
            + u[b] * (2.0 * x0 - xa - xc) / ((xb - xa) * (xb - xc))
            + u[c] * (2.0 * x0 - xa - xb) / ((xc - xa) * (xc - xb))
    };
    (0..n)
        .map(|i| match i {
            0 => three(0, 1, 2, 0),
            i if i == n - 1 => three(n - 3, n - 2, n - 1, n - 1),
            i => three(i - 1, i, i + 1, i),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(units: &str) -> ReadOptions {
        ReadOptions {
            units: parse_units(units).unwrap(),
            viscosity_pa_s: 1e-3,
            reference_radius_um: 1.0,
            outside: Outside::Refuse,
        }
    }

    fn parse(text: &str, units: &str) -> Result<Tabulated, FieldFileError> {
        parse_field(text.as_bytes(), "f.csv", &options(units))
    }

    #[test]
    fn units_parse() {
        assert_eq!(length_unit("mm"), Some(1e3));
        assert_eq!(value_unit("um/s").unwrap().quantity, FieldQuantity::Velocity);
        assert_eq!(value_unit("mm/s").unwrap().factor, 1e3);
        let f = value_unit("pN").unwrap();
        assert_eq!((f.quantity, f.factor), (FieldQuantity::Force, 1e-12));
        assert_eq!(value_unit("fJ").unwrap().quantity, FieldQuantity::Potential);
        assert_eq!(value_unit("um/step").unwrap().quantity, FieldQuantity::Displacement);
        assert_eq!(value_unit("furlong"), None);
        assert_eq!(parse_units("x=um,value=um/step,step=200ms").unwrap().step_s, Some(0.2));
        assert!(parse_units("x=parsec").is_err());
        assert!(parse_units("speed=um/s").is_err());
    }

    #[test]
    fn wide_with_units_in_the_header() {
        let t = parse("# test\nx (um),a (um/s),b (um/s)\n0,0,1\n10,1,2\n20,0,3\n30,-1,4\n", "").unwrap();
        assert_eq!(t.profiles.len(), 2);
        assert_eq!(t.profiles[0].label, "a");
        assert_eq!(t.profiles[1].velocity_um_s, vec![1.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn long_with_std_and_frequency_labels() {
        let text = "mode,x,value,std\n1.93MHz,0,0,0.1\n1.93MHz,1,1,0.1\n1.93MHz,2,0,0.1\n1.93MHz,3,-1,0.1\n3.86MHz,0,1,0\n3.86MHz,1,0,0\n3.86MHz,2,-1,0\n3.86MHz,3,0,0\n";
        let t = parse(text, "x=mm,value=um/s").unwrap();
        assert_eq!(t.profiles[0].label, "1.93MHz");
        assert_eq!(t.profiles[0].x_um, vec![0.0, 1e3, 2e3, 3e3]);
        assert_eq!(t.profiles[0].std_um_s.as_ref().unwrap()[0], 0.1);
    }

    #[test]
    fn comsol_header_gives_units_and_labels() {
        let text = "% Model: chip.mph\n% Version: COMSOL 6.1\n% Dimension: 1\n% Length unit: um\n\
                    % x                 acpr.Frad_x (pN) @ f=1.9e6       acpr.Frad_x (pN) @ f=3.8e6\n\
                    0 0 0\n10 1 2\n20 0 0\n30 -1 -2\n";
        let t = parse(text, "").unwrap();
        assert_eq!(t.quantity, FieldQuantity::Force);
        assert_eq!(t.profiles[1].label, "f=3.8e6");
        // 1 pN on a 1 um particle in 1 mPa s: 1e-12 / (6 pi 1e-3 1e-6) m/s.
        let v = 1e-12 / (6.0 * std::f64::consts::PI * 1e-9) * 1e6;
        assert!((t.profiles[0].velocity_um_s[1] - v).abs() < 1e-12 * v);
    }

    #[test]
    fn potential_is_differentiated() {
        // U = -x^2 (J, x in um): F = -dU/dX = 2 X (X in m) exactly for the 3-point formula.
        let text = "x (um),U (J)\n0,0\n1,-1\n3,-9\n4,-16\n6,-36\n";
        let t = parse(text, "").unwrap();
        let mobility = 1e6 / (6.0 * std::f64::consts::PI * 1e-9);
        for (x, v) in t.profiles[0].x_um.iter().zip(&t.profiles[0].velocity_um_s) {
            let want = 2.0 * x * 1e6 * mobility;
            assert!((v - want).abs() <= 1e-9 * want.abs().max(1.0), "{x}: {v} vs {want}");
        }
    }

    fn refused(text: &str, units: &str) -> FieldFileError {
        parse(text, units).unwrap_err()
    }

    #[test]
    fn bad_files_are_refused_with_their_place() {
        let u = "x=um,value=um/s";
        let e = refused("0,1\n2,1\n1,1\n3,1\n", u);
        assert_eq!((e.line, e.column), (3, 0));
        assert!(e.message.contains("strictly increasing"), "{e}");
        assert!(refused("0,1\n1,1\n1,1\n3,1\n", u).message.contains("repeats"));
        let e = refused("0,1\n1,NaN\n2,1\n3,1\n", u);
        assert_eq!((e.line, e.column), (2, 2));
        let e = refused("0,1\n1,inf\n2,1\n3,1\n", u);
        assert!(e.message.contains("finite"));
        let e = refused("0,1,2\n1,1\n2,1,1\n", u);
        assert_eq!(e.line, 2);
        assert!(e.message.contains("ragged"));
        assert!(refused("", u).message.contains("no data"));
        assert!(refused("# only\n", u).message.contains("no data"));
        assert!(refused("0,1\n1,1\n2,1\n", u).message.contains("at least 4"));
        assert!(refused("0,1\n1,1\n2,1\n3,1\n", "").message.contains(FIELD_UNITS));
        assert!(
            refused("x (um),a (um/s),a (um/s)\n0,1,1\n1,1,1\n2,1,1\n3,1,1\n", "")
                .message
                .contains("twice")
        );
        let long = "mode,x (um),value (um/s),std (um/s)\n1,0,1,0\n1,1,1,-0.5\n";
        let e = refused(long, "");
        assert_eq!((e.line, e.column), (3, 4));
        let twice = "mode,x (um),value (um/s)\n1,0,1\n1,1,1\n2,0,1\n1,2,1\n";
        assert!(refused(twice, "").message.contains("listed twice"));
        assert!(
            parse_field(b"\x00\x01garbage", "f", &options(u))
                .unwrap_err()
                .message
                .contains("binary")
        );
        let e = parse_field(b"0,1\n\xff\xfe,1\n", "f", &options(u)).unwrap_err();
        assert!(e.message.contains("UTF-8") && e.line == 2, "{e}");
        // Lines ended by CR only (or CRLF) are counted the same way.
        assert_eq!(
            parse_field(b"0,1\r1,1\r\xff,1\r", "f", &options(u)).unwrap_err().line,
            3
        );
        assert_eq!(
            parse_field(b"0,1\r\n1,1\r\n\xff,1\r\n", "f", &options(u))
                .unwrap_err()
                .line,
            3
        );
        assert!(refused("0,1\n1,zz\n2,1\n3,1\n", u).message.contains("not a number"));
        let disagree = "x (mm),a (um/s)\n0,1\n1,1\n2,1\n3,1\n";
        assert!(refused(disagree, "x=um").message.contains("disagree"));
        assert!(
            refused("0,1\n1,1\n2,1\n3,1\n", "x=um,value=um/step")
                .message
                .contains("step")
        );
    }

    #[test]
    fn derivative_is_exact_on_parabolas() {
        let x = [0.0, 0.5, 2.0, 2.5, 4.0];
        let u: Vec<f64> = x.iter().map(|x| 3.0 * x * x - x + 2.0).collect();
        for (xi, d) in x.iter().zip(derivative(&x, &u)) {
            assert!((d - (6.0 * xi - 1.0)).abs() < 1e-12, "{xi}: {d}");
        }
    }

    #[test]
    fn columns_give_the_field_their_file_gives() {
        let text = "x (um), 1 (pN), 2 (pN)\n0,1,-2\n200,0.5,0\n400,0,2\n600,-0.5,0\n800,-1,-2\n";
        let file = parse_field(text.as_bytes(), "t.csv", &options("")).unwrap();
        let x = vec![0.0, 200.0, 400.0, 600.0, 800.0];
        let columns = vec![vec![1.0, 0.5, 0.0, -0.5, -1.0], vec![-2.0, 0.0, 2.0, 0.0, -2.0]];
        let pn = value_unit("pN").unwrap();
        let arrays = from_columns("t.csv", &x, &columns, None, None, pn, &options("")).unwrap();
        assert_eq!(arrays, file);
        // Negative control: the same columns read as velocities are another field.
        let v = from_columns(
            "t.csv",
            &x,
            &columns,
            None,
            None,
            value_unit("um/s").unwrap(),
            &options(""),
        )
        .unwrap();
        assert_ne!(v, file);
        // The file's checks hold: x must increase.
        let back = vec![0.0, 200.0, 100.0, 600.0, 800.0];
        let e = from_columns("a", &back, &columns, None, None, pn, &options("")).unwrap_err();
        assert!(e.to_string().contains("strictly increasing"), "{e}");
    }
}
