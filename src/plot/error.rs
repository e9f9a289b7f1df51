//! The one error type of the charting module.

use std::fmt;
use std::path::PathBuf;

/// Everything that can go wrong while building, rendering or saving a chart.
///
/// Errors that concern a file always carry its path, so a caller can report
/// `cannot write plots/phase.png: Permission denied` without extra context.
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// Creating a directory or writing a file failed.
    Io {
        /// The directory or file that could not be created or written.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The PNG encoder rejected the rendered image.
    PngEncode(png::EncodingError),
    /// The embedded font could not be parsed or registered with plotters.
    Font(String),
    /// A plotters backend failed while drawing (not expected with the
    /// in-memory backends used here).
    Render(String),
    /// The chart description is inconsistent: an explicit range that is
    /// empty, not finite or not positive on a log axis, a reference line that
    /// cannot be shown on its axis, a zero-sized figure, or an invalid file
    /// stem. The message names the offending parameter and value.
    InvalidChart(String),
    /// The output file exists and was not written by microscatter (it carries no
    /// generator mark), so it is left alone rather than overwritten.
    WouldOverwrite {
        /// The existing file.
        path: PathBuf,
    },
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlotError::Io { path, source } => {
                write!(f, "cannot write {}: {source}", path.display())
            }
            PlotError::PngEncode(e) => write!(f, "PNG encoding failed: {e}"),
            PlotError::Font(msg) => write!(f, "font error: {msg}"),
            PlotError::Render(msg) => write!(f, "rendering failed: {msg}"),
            PlotError::InvalidChart(msg) => write!(f, "invalid chart: {msg}"),
            PlotError::WouldOverwrite { path } => write!(
                f,
                "refusing to overwrite {}: it exists and was not written by microscatter \
                 (move it away or write the charts to another directory)",
                path.display()
            ),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io { source, .. } => Some(source),
            PlotError::PngEncode(e) => Some(e),
            _ => None,
        }
    }
}

impl<E> From<plotters::drawing::DrawingAreaErrorKind<E>> for PlotError
where
    E: std::error::Error + Send + Sync,
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        PlotError::Render(e.to_string())
    }
}
