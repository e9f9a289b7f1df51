//! Rendering to SVG and PNG, and writing the files.
//!
//! The SVG comes from plotters' `SVGBackend` writing into a string. The PNG
//! is drawn by plotters' `BitMapBackend` into an RGB buffer at
//! [`SUPERSAMPLE`] times the requested size, averaged down to that size
//! (antialiasing lines and markers, which the bitmap backend draws aliased),
//! and encoded with the `png` crate. Both are built in memory; only then are
//! files written, so every I/O error names its path.

use std::io::Cursor;
use std::path::{Path, PathBuf};

use plotters::prelude::{BitMapBackend, DrawingBackend, IntoDrawingArea, SVGBackend};

use super::canvas::{Canvas, Target};
use super::palette::WHITE;
use super::PlotError;

/// Device pixels per output pixel (per axis) when rendering the PNG.
pub const SUPERSAMPLE: u32 = 3;

/// SVG user units per output pixel. plotters writes integer coordinates;
/// drawing at 4 units per pixel inside a `viewBox` of the scaled size keeps
/// quarter-pixel precision (smooth curves and dashes) at the requested size.
const SVG_UNITS_PER_PIXEL: u32 = 4;

/// Largest accepted width or height, in pixels.
const MAX_SIDE: u32 = 16_384;

/// Something that draws itself on a canvas: a chart or a figure.
pub(crate) trait Render {
    /// Output size in pixels.
    fn size(&self) -> (u32, u32);
    /// Draws onto `canvas`, whose logical size is [`Render::size`] (or the
    /// panel's size inside a figure).
    fn render<DB: DrawingBackend>(&self, canvas: &Canvas<DB>) -> Result<RenderReport, PlotError>;
}

/// What rendering noticed about the data.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct RenderReport {
    pub skipped_points: usize,
}

impl std::ops::Add for RenderReport {
    type Output = RenderReport;
    fn add(self, other: RenderReport) -> RenderReport {
        RenderReport {
            skipped_points: self.skipped_points + other.skipped_points,
        }
    }
}

/// The files written by a `save` call.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SavedChart {
    /// Path of the SVG file.
    pub svg: PathBuf,
    /// Path of the PNG file.
    pub png: PathBuf,
    /// Points that could not be shown and were skipped (non-finite, or
    /// non-positive on a log axis), summed over all series and panels.
    pub skipped_points: usize,
}

fn check_size((w, h): (u32, u32)) -> Result<(), PlotError> {
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(PlotError::InvalidChart(format!(
            "size {w} x {h} must be between 1 and {MAX_SIDE} pixels on each side"
        )));
    }
    Ok(())
}

/// Renders `r` as an SVG document.
pub(crate) fn render_svg<R: Render>(r: &R) -> Result<(String, RenderReport), PlotError> {
    let (w, h) = r.size();
    check_size((w, h))?;
    let k = SVG_UNITS_PER_PIXEL;
    let mut svg = String::new();
    let report = {
        let area = SVGBackend::with_string(&mut svg, (w * k, h * k)).into_drawing_area();
        area.fill(&WHITE)?;
        let report = r.render(&Canvas::new(area.clone(), f64::from(k), Target::Svg))?;
        area.present()?;
        report
    };
    // Replace the opening tag so the document has the requested size.
    let open_end = svg.find('>').ok_or_else(|| {
        PlotError::Render("the SVG backend wrote no opening <svg> tag".to_string())
    })?;
    let header = format!(
        "<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {} {}\" xmlns=\"http://www.w3.org/2000/svg\">",
        w * k,
        h * k
    );
    svg.replace_range(..=open_end, &header);
    Ok((svg, report))
}

/// Renders `r` into an RGB8 buffer of its size (row-major, no padding).
pub(crate) fn render_rgb<R: Render>(r: &R) -> Result<(Vec<u8>, RenderReport), PlotError> {
    let (w, h) = r.size();
    check_size((w, h))?;
    let s = SUPERSAMPLE;
    let (dw, dh) = (w * s, h * s);
    let mut big = vec![255u8; dw as usize * dh as usize * 3];
    let report = {
        let area = BitMapBackend::with_buffer(&mut big, (dw, dh)).into_drawing_area();
        area.fill(&WHITE)?;
        let report = r.render(&Canvas::new(area.clone(), f64::from(s), Target::Bitmap))?;
        area.present()?;
        report
    };
    Ok((downsample(&big, w as usize, h as usize, s as usize), report))
}

/// Box-filters an RGB8 image of `(w*s) x (h*s)` down to `w x h`.
fn downsample(big: &[u8], w: usize, h: usize, s: usize) -> Vec<u8> {
    let dw = w * s;
    let n = (s * s) as u32;
    let mut out = vec![0u8; w * h * 3];
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0u32; 3];
            for sy in 0..s {
                let row = (y * s + sy) * dw;
                for sx in 0..s {
                    let i = (row + x * s + sx) * 3;
                    for c in 0..3 {
                        acc[c] += u32::from(big[i + c]);
                    }
                }
            }
            let o = (y * w + x) * 3;
            for c in 0..3 {
                out[o + c] = ((acc[c] + n / 2) / n) as u8;
            }
        }
    }
    out
}

/// Encodes an RGB8 buffer as PNG.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(Cursor::new(&mut bytes), w, h);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().map_err(PlotError::PngEncode)?;
        writer.write_image_data(rgb).map_err(PlotError::PngEncode)?;
        writer.finish().map_err(PlotError::PngEncode)?;
    }
    Ok(bytes)
}

/// Renders `r` as a PNG file in memory.
pub(crate) fn render_png<R: Render>(r: &R) -> Result<(Vec<u8>, RenderReport), PlotError> {
    let (rgb, report) = render_rgb(r)?;
    let (w, h) = r.size();
    Ok((encode_png(&rgb, w, h)?, report))
}

/// Writes `<dir>/<stem>.svg` and `<dir>/<stem>.png`.
pub(crate) fn save<R: Render>(r: &R, dir: &Path, stem: &str) -> Result<SavedChart, PlotError> {
    if stem.is_empty()
        || stem == "."
        || stem == ".."
        || stem.contains(['/', '\\'])
        || stem.contains('\0')
    {
        return Err(PlotError::InvalidChart(format!(
            "file stem {stem:?} must be a plain, non-empty file name"
        )));
    }
    let (svg, report) = render_svg(r)?;
    let (png, _) = render_png(r)?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    for (path, bytes) in [(&svg_path, svg.as_bytes()), (&png_path, &png[..])] {
        std::fs::write(path, bytes).map_err(|source| PlotError::Io {
            path: path.clone(),
            source,
        })?;
    }
    Ok(SavedChart {
        svg: svg_path,
        png: png_path,
        skipped_points: report.skipped_points,
    })
}
