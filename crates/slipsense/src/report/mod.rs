//! Tables, figures and the self-contained HTML report (paper Sec. III data analysis, Figs. 6-13,
//! 15, 17; Sec. V results, Table II and Figs. 19-25).
//!
//! - [`plot`]: declarative, data-only [`plot::Figure`]s (XY series, colour-mapped lines and
//!   scatter with a colour bar, grouped bars with reference markers, box plots, grids of panels,
//!   vertical lines, shaded spans and labelled points), rendered to SVG ([`plot::render_svg`]) and
//!   PNG ([`plot::render_png`]) by the same drawing code, and written with
//!   [`plot::write_figure`].
//! - [`table`]: [`table::Table`]s whose cells may pair our value with the paper's.
//! - [`html`]: the [`html::Report`] builder, which renders one `index.html` that references
//!   nothing outside itself: figures are inline SVG (or PNG `data:` URIs), and the embedded font
//!   is a base64 `@font-face` in the page's CSS.
//! - [`color`]: the series palette (tab10) and the viridis colour map.
//!
//! Text in figures is drawn with DejaVu Sans 2.37, embedded in the library
//! (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence in `assets/fonts/LICENSE-DejaVu.txt`),
//! so no system font is needed to render a PNG, and the HTML report shows the SVG text in the
//! same font that plotters used to measure it.

pub mod color;
pub mod evaluation;
mod draw;
pub mod html;
pub mod paper;
pub mod plot;
pub mod results;
pub mod table;

pub use draw::FONT_FAMILY;
pub use html::Report;
pub use plot::{render_png, render_svg, write_figure, Figure};
pub use table::{Cell, Table};

use std::path::PathBuf;

/// Errors of tables, figures and the report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure description is unusable (size out of range, mismatched vector lengths).
    #[error("figure '{figure}': {reason}")]
    InvalidFigure {
        /// The figure's title (or first panel's).
        figure: String,
        /// What is wrong, naming the panel, series and lengths or value.
        reason: String,
    },
    /// The embedded font could not be parsed or registered with plotters.
    #[error("the embedded DejaVu Sans font could not be registered with plotters")]
    Font,
    /// plotters failed while drawing.
    #[error("figure '{figure}': drawing on the {backend} backend failed: {message}")]
    Draw {
        /// The figure's title.
        figure: String,
        /// `"svg"` or `"bitmap"`.
        backend: &'static str,
        /// plotters' error message.
        message: String,
    },
    /// PNG encoding failed.
    #[error("figure '{figure}': PNG encoding failed: {source}")]
    PngEncode {
        /// The figure's title.
        figure: String,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// Writing a figure or report file failed.
    #[error("writing {}: {source}", path.display())]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The IO error.
        #[source]
        source: std::io::Error,
    },
}
