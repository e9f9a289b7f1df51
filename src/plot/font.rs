//! The embedded font: DejaVu Sans, registered once with plotters.
//!
//! plotters is built with its `ab_glyph` font backend, which has no access to
//! system fonts: every family it draws must be registered from bytes first.
//! The charts use one face, DejaVu Sans regular (see
//! `assets/fonts/README.md` for its provenance and licence), under the family
//! name [`FONT_FAMILY`] (`"sans-serif"`), plotters' default family.
//!
//! # Sizes
//! A text size here is what plotters calls the font size: with `ab_glyph` it
//! is the pixel distance from the font's ascender to its descender line, i.e.
//! about 1.16 em for DejaVu Sans. The metric constants below are fractions of
//! that size.

use std::sync::OnceLock;

use plotters::style::{FontDesc, FontFamily, FontStyle};

use super::PlotError;

/// The family name under which the embedded font is registered.
pub const FONT_FAMILY: &str = "sans-serif";

/// DejaVu Sans 2.35, regular.
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The outcome of the one registration attempt.
static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Height of a capital letter (and of the digits) above the baseline, as a
/// fraction of the text size: DejaVu's cap height is 1493 units and its
/// ascender-to-descender height 2384 units (of 2048 per em).
pub(crate) const CAP_HEIGHT: f64 = 1493.0 / 2384.0;

/// Registers the embedded DejaVu Sans with plotters as [`FONT_FAMILY`].
///
/// Runs once per process; later calls return the first outcome. Every
/// rendering entry point of this module calls it, so callers only need it
/// when they draw text with plotters directly (e.g. `("sans-serif", 20)`).
pub fn register_fonts() -> Result<(), PlotError> {
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, DEJAVU_SANS).map_err(
                |_| "the embedded DejaVuSans.ttf could not be parsed by ab_glyph".to_string(),
            )
        })
        .clone()
        .map_err(PlotError::Font)
}

/// The font description for text of `size` pixels.
pub(crate) fn font_desc(size: f64) -> FontDesc<'static> {
    FontDesc::new(FontFamily::SansSerif, size, FontStyle::Normal)
}

/// Advance width in pixels of `text` at `size`, as the renderer will lay it
/// out. Measured at ten times the size to avoid integer rounding. Returns an
/// estimate (0.6 em per character) if the font is unavailable, so layout code
/// never fails; drawing will then report the font error.
pub(crate) fn text_width(text: &str, size: f64) -> f64 {
    const OVERSAMPLE: f64 = 10.0;
    match font_desc(size * OVERSAMPLE).box_size(text) {
        Ok((w, _)) => f64::from(w) / OVERSAMPLE,
        Err(_) => 0.52 * size * text.chars().count() as f64,
    }
}
