//! The colour palette: Okabe & Ito's colour-blind-safe qualitative set.
//!
//! Okabe, M. & Ito, K. (2008), "Color Universal Design (CUD): how to make
//! figures and presentations that are friendly to colorblind people". The
//! eight colours stay distinguishable under protanopia, deuteranopia and
//! tritanopia. They are ordered here for contrast on white, with yellow last
//! (it is faint on white and best kept for the ninth series onwards).
//! Series are also given distinct marker shapes (see
//! [`Marker::for_index`](super::Marker::for_index)) so charts remain readable in
//! greyscale.

pub use plotters::style::RGBColor;

/// Okabe-Ito blue, `#0072B2`.
pub const BLUE: RGBColor = RGBColor(0x00, 0x72, 0xB2);
/// Okabe-Ito vermillion, `#D55E00`.
pub const VERMILLION: RGBColor = RGBColor(0xD5, 0x5E, 0x00);
/// Okabe-Ito bluish green, `#009E73`.
pub const BLUISH_GREEN: RGBColor = RGBColor(0x00, 0x9E, 0x73);
/// Okabe-Ito reddish purple, `#CC79A7`.
pub const REDDISH_PURPLE: RGBColor = RGBColor(0xCC, 0x79, 0xA7);
/// Okabe-Ito orange, `#E69F00`.
pub const ORANGE: RGBColor = RGBColor(0xE6, 0x9F, 0x00);
/// Okabe-Ito sky blue, `#56B4E9`.
pub const SKY_BLUE: RGBColor = RGBColor(0x56, 0xB4, 0xE9);
/// Black, `#000000`.
pub const BLACK: RGBColor = RGBColor(0x00, 0x00, 0x00);
/// Okabe-Ito yellow, `#F0E442`.
pub const YELLOW: RGBColor = RGBColor(0xF0, 0xE4, 0x42);

/// The series colours in the order they are assigned.
pub const PALETTE: [RGBColor; 8] = [
    BLUE,
    VERMILLION,
    BLUISH_GREEN,
    REDDISH_PURPLE,
    ORANGE,
    SKY_BLUE,
    BLACK,
    YELLOW,
];

/// The colour of the `index`-th series (cycling after eight).
pub fn series_colour(index: usize) -> RGBColor {
    PALETTE[index % PALETTE.len()]
}

/// Greys used for the chart furniture.
pub(crate) const TEXT: RGBColor = RGBColor(0x1A, 0x1A, 0x1A);
pub(crate) const FRAME: RGBColor = RGBColor(0x26, 0x26, 0x26);
pub(crate) const GRID_MAJOR: RGBColor = RGBColor(0xDD, 0xDD, 0xDD);
pub(crate) const GRID_MINOR: RGBColor = RGBColor(0xF0, 0xF0, 0xF0);
pub(crate) const REFERENCE: RGBColor = RGBColor(0x4D, 0x4D, 0x4D);
pub(crate) const LEGEND_BORDER: RGBColor = RGBColor(0xBB, 0xBB, 0xBB);
pub(crate) const WHITE: RGBColor = RGBColor(0xFF, 0xFF, 0xFF);
