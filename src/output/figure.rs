//! Shared pieces of every picture: the embedded font, the palette, PNG encoding.
//!
//! Text is drawn with a font compiled into the binary (Ubuntu Light, shipped by the
//! `epaint_default_fonts` crate under the Ubuntu Font Licence), so figures render the same on
//! a fresh machine without system fonts.

use image::{ImageEncoder, RgbImage};
use std::io::{self, Write};
use std::sync::Once;

pub(crate) const FONT: &str = "sans-serif";

/// Registers the embedded font with plotters; call before drawing text.
pub fn ensure_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            FONT,
            plotters::style::FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        // Cannot fail on input: the font is compiled in, and a test renders with it.
        .unwrap_or_else(|_| panic!("the embedded font does not parse"));
    });
}

/// Locally controllable.
pub const GREEN: [u8; 3] = [46, 160, 67];
/// Not locally controllable.
pub const RED: [u8; 3] = [214, 39, 40];
/// Degenerate: co F(x) has no interior.
pub const BLUE: [u8; 3] = [40, 70, 160];
/// Outside the grid (between the last sample and the wall).
pub const BACKGROUND: [u8; 3] = [235, 235, 235];

/// Encodes an RGB image as PNG into `w`.
pub fn write_png(img: &RgbImage, w: &mut impl Write) -> io::Result<()> {
    image::codecs::png::PngEncoder::new(w)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .map_err(io::Error::other)
}

pub(crate) fn plot_error<E: std::fmt::Display>(e: E) -> io::Error {
    io::Error::other(format!("drawing the figure failed: {e}"))
}

/// `12345` as `12,345` (indicatif's `HumanCount`).
pub fn thousands(n: u64) -> String {
    indicatif::HumanCount(n).to_string()
}
