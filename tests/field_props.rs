//! Property tests of the field reader's layouts (issue 29): one field written with random
//! whitespace around its cells, LF, CRLF or CR line endings, a byte-order mark or none, comment
//! lines and blank lines anywhere, quoted header cells, any of the separators, and (in the long
//! layout) its columns in any order, reads back as the same field, and the map on it is the
//! same map. A negative control: a changed value is another field.

#![allow(clippy::unwrap_used, reason = "test code: its helpers are not #[test] functions")]

use gridmap::analysis::map::{Visit, run_map_on};
use gridmap::field::read::{ReadOptions, parse_field};
use gridmap::field::{Field, Outside, Tabulated};
use gridmap::kernels::backend::Backend;
use gridmap::physics::grid::Grid;
use gridmap::physics::model::ModeSet;
use gridmap::physics::units::Length;
use proptest::prelude::*;
use std::sync::Arc;

const MODES: usize = 3;

fn options() -> ReadOptions {
    ReadOptions {
        units: Default::default(),
        viscosity_pa_s: 0.89e-3,
        reference_radius_um: 1.0,
        outside: Outside::Refuse,
    }
}

/// The field: positions every 40 um over the 800 um channel and a profile that is no sinusoid.
fn samples() -> (Vec<f64>, Vec<[f64; MODES]>) {
    let x: Vec<f64> = (0..=20).map(|k| 40.0 * k as f64).collect();
    let v = x
        .iter()
        .map(|&x| {
            let t = x / 800.0;
            [1.0, 2.0, 3.0]
                .map(|u: f64| (-t).exp() * ((std::f64::consts::TAU * u * t).sin() + 0.3 * (2.0 * u * t + 1.0).cos()))
        })
        .collect();
    (x, v)
}

/// How one file is written.
#[derive(Debug, Clone)]
struct Style {
    long: bool,
    /// 0: comma, 1: semicolon, 2: tab, 3: spaces.
    sep: usize,
    /// Whitespace before and after each cell (tabs too where the separator is a comma or a
    /// semicolon; spaces only where it is a tab or spaces, whose lines a tab would change).
    pads: Vec<(String, String)>,
    /// 0: LF, 1: CRLF, 2: CR.
    ending: usize,
    bom: bool,
    /// (line index, comment) pairs to insert; a comment starting with `#` or `%`, or a blank.
    comments: Vec<(usize, String)>,
    quote_header: bool,
    /// The long layout's column order: a permutation of mode, x, value.
    order: Vec<usize>,
}

fn style() -> impl Strategy<Value = Style> {
    let pad = "[ \t]{0,3}";
    (
        any::<bool>(),
        0usize..4,
        prop::collection::vec((pad, pad), 64),
        0usize..3,
        any::<bool>(),
        prop::collection::vec((0usize..80, "[#%][ a-zA-Z0-9=.,;()]{0,24}|[ \t]{0,3}"), 0..6),
        any::<bool>(),
        Just(vec![0usize, 1, 2]).prop_shuffle(),
    )
        .prop_map(|(long, sep, pads, ending, bom, comments, quote_header, order)| Style {
            long,
            sep,
            pads,
            ending,
            bom,
            comments,
            quote_header,
            order,
        })
}

fn write(style: &Style, change: Option<usize>) -> String {
    let (x, v) = samples();
    let sep = [",", ";", "\t", " "][style.sep];
    let mut pads = style.pads.iter().cycle();
    let mut cell = |c: &str| {
        let (a, b) = pads.next().unwrap();
        let (a, b) = match style.sep {
            0 | 1 => (a.clone(), b.clone()),
            _ => (a.replace('\t', " "), b.replace('\t', " ")),
        };
        // Spaces are the separator itself in the space layout: pad with at least one there.
        match style.sep {
            3 => format!("{a}{c}{b} "),
            _ => format!("{a}{c}{b}"),
        }
    };
    // Spaces separate the space layout's header cells too: there its names have none.
    let head = |c: &str| {
        let c = if style.sep == 3 {
            c.replace(' ', "")
        } else {
            c.to_string()
        };
        if style.quote_header { format!("\"{c}\"") } else { c }
    };
    let mut lines: Vec<String> = Vec::new();
    if style.long {
        let names = ["mode", "x (um)", "value (um/s)"];
        let header: Vec<String> = style.order.iter().map(|&c| cell(&head(names[c]))).collect();
        lines.push(header.join(sep));
        let mut row = 0;
        for u in 0..MODES {
            for (&xk, vk) in x.iter().zip(&v) {
                let value = if change == Some(row) { vk[u] + 0.25 } else { vk[u] };
                let cells = [format!("{}", u + 1), format!("{xk}"), format!("{value}")];
                let row_cells: Vec<String> = style.order.iter().map(|&c| cell(&cells[c])).collect();
                lines.push(row_cells.join(sep));
                row += 1;
            }
        }
    } else {
        let mut header = vec![cell(&head("x (um)"))];
        header.extend((1..=MODES).map(|u| cell(&head(&format!("{u} (um/s)")))));
        lines.push(header.join(sep));
        for (k, (&xk, vk)) in x.iter().zip(&v).enumerate() {
            let mut row = vec![cell(&format!("{xk}"))];
            for (u, &vu) in vk.iter().enumerate() {
                let value = if change == Some(k * MODES + u) { vu + 0.25 } else { vu };
                row.push(cell(&format!("{value}")));
            }
            lines.push(row.join(sep));
        }
    }
    // Comments and blank lines anywhere (inserted from the back, so indices stay valid).
    let mut comments = style.comments.clone();
    comments.sort_by_key(|c| std::cmp::Reverse(c.0));
    for (at, text) in comments {
        lines.insert(at.min(lines.len()), text);
    }
    let end = ["\n", "\r\n", "\r"][style.ending];
    let text = lines.join(end) + end;
    if style.bom { format!("\u{feff}{text}") } else { text }
}

fn canonical() -> Tabulated {
    let plain = Style {
        long: false,
        sep: 0,
        pads: vec![(String::new(), String::new())],
        ending: 0,
        bom: false,
        comments: vec![],
        quote_header: false,
        order: vec![0, 1, 2],
    };
    parse_field(write(&plain, None).as_bytes(), "f.csv", &options()).unwrap()
}

fn map(t: &Tabulated) -> Vec<u8> {
    let grid = Grid::new(Length::from_um(40), Length::from_um(800), 2).unwrap();
    let field = Field::Tabulated(Arc::new(t.clone()));
    run_map_on(
        &Backend::Cpu,
        &grid,
        &ModeSet::first(MODES as u32).unwrap(),
        &field,
        Visit::Classes,
        &|_| {},
    )
    .unwrap()
    .classes
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_layout_reads_the_same_field_and_map(style in style()) {
        let want = canonical();
        let text = write(&style, None);
        let got = parse_field(text.as_bytes(), "f.csv", &options());
        prop_assert!(got.is_ok(), "{style:?}\n{text:?}\n{:?}", got.err());
        let got = got.unwrap();
        prop_assert_eq!(&got, &want, "{:?}", style);
        prop_assert_eq!(map(&got), map(&want));
    }

    #[test]
    fn a_changed_value_is_another_field(style in style(), row in 0usize..(21 * MODES)) {
        // The negative control: the comparison above sees a change of one value.
        let got = parse_field(write(&style, Some(row)).as_bytes(), "f.csv", &options()).unwrap();
        prop_assert_ne!(got, canonical());
    }
}
