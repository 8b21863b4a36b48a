//! The controllability graph as a picture, in the style of the paper's fig:noDiag and
//! fig:with-diag N9: the vertices in the unit square, coloured by strongly connected
//! component (the ten largest with more than one vertex; the rest grey).

use super::figure::{ensure_font, plot_error};
use super::plot2d::{PALETTE, chart, legend, rgb};
use crate::analysis::graph::{ControllabilityGraph, Sccs, Witness};
use image::RgbImage;
use plotters::prelude::*;
use std::io;

const OTHER: [u8; 3] = [175, 175, 175];

/// A two-particle graph `G_N` over the plane, with its SCCs coloured.
pub fn figure(graph: &ControllabilityGraph, sccs: &Sccs) -> io::Result<RgbImage> {
    ensure_font();
    let (w, h) = (1160u32, 860u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let spec = graph.spec;
    let coloured = sccs
        .components
        .iter()
        .take(PALETTE.len())
        .filter(|c| c.len() > 1)
        .count();
    let colour_of = |v: usize| {
        let c = sccs.of_vertex[v];
        if c < coloured { PALETTE[c] } else { OTHER }
    };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let (left, right) = root.split_horizontally(850);
        let kind = match (spec.switching, spec.paper_edges) {
            (false, false) => "Step 1 edges",
            (true, false) => "with switching edges",
            (false, true) => "with the paper's four edges",
            (true, true) => "switching and paper edges",
        };
        let caption = format!("SCCs of G_{}, {kind}: {} SCCs", spec.modes, sccs.components.len());
        let axes = ("x\u{2081} = X\u{2081}/H", "x\u{2082} = X\u{2082}/H");
        let mut c = chart(&left, &caption, 0.0..1.0, 0.0..1.0, axes)?;
        let faint = RGBColor(220, 220, 220).stroke_width(1);
        c.draw_series([
            PathElement::new(vec![(0.5, 0.0), (0.5, 1.0)], faint),
            PathElement::new(vec![(0.0, 0.5), (1.0, 0.5)], faint),
            PathElement::new(vec![(0.0, 0.0), (1.0, 1.0)], faint),
        ])
        .map_err(plot_error)?;
        // Marker size shrinks as the vertices crowd (N = 12: spacing 1/24).
        let size = (260 / (2 * spec.modes as i32 + 4)).clamp(3, 12);
        // Grey first, so that the coloured components sit on top.
        for grey in [true, false] {
            c.draw_series(
                graph
                    .vertices
                    .iter()
                    .enumerate()
                    .filter(|(v, _)| (colour_of(*v) == OTHER) == grey)
                    .map(|(v, e)| {
                        let x = e.as_f64();
                        let r = if grey { size * 2 / 3 } else { size };
                        Circle::new((x[0], x[1]), r, rgb(colour_of(v)).filled())
                    }),
            )
            .map_err(plot_error)?;
        }
        let (entries, notes) = legend_text(graph, sccs, coloured);
        legend(&right, "Strongly connected components", &entries, &notes, 90)?;
        root.present().map_err(plot_error)?;
    }
    // Cannot fail: `buf` was allocated above as exactly w * h * 3 bytes.
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer sized for the image"))
}

/// The legend: one entry per coloured SCC and one for the rest, and the edge counts.
fn legend_text(graph: &ControllabilityGraph, sccs: &Sccs, coloured: usize) -> (Vec<([u8; 3], String)>, Vec<String>) {
    let spec = graph.spec;
    let mut entries: Vec<([u8; 3], String)> = sccs.components[..coloured]
        .iter()
        .enumerate()
        .map(|(i, m)| (PALETTE[i], format!("SCC {}: {} vertices", i + 1, m.len())))
        .collect();
    let rest = sccs.components.len() - coloured;
    if rest > 0 {
        let n: usize = sccs.components[coloured..].iter().map(Vec::len).sum();
        let plural = |k: usize, one: &str, many: &str| format!("{k} {}", if k == 1 { one } else { many });
        entries.push((
            OTHER,
            format!(
                "{} of {}",
                plural(rest, "other SCC", "other SCCs"),
                plural(n, "vertex", "vertices")
            ),
        ));
    }
    let count = |f: fn(&Witness) -> bool| graph.edges.iter().filter(|e| f(&e.witness)).count();
    let notes = vec![
        format!(
            "{} vertices (E^{}), {} edges",
            graph.vertices.len(),
            spec.modes,
            graph.edges.len()
        ),
        format!("  step 1: {}", count(|w| matches!(w, Witness::Settle { .. }))),
        format!("  switching: {}", count(|w| matches!(w, Witness::Switch { .. }))),
        format!("  paper: {}", count(|w| matches!(w, Witness::Paper))),
        format!("largest SCC: {} vertices", sccs.largest()),
        "grey lines: x = 1/2 and the diagonal".into(),
    ];
    (entries, notes)
}
