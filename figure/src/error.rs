//! Why a figure could not be drawn: the one error of the font and the plots.

use std::path::Path;

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("the bundled font could not be loaded")]
    Font,
    #[error("figure {path}: {message}")]
    Draw { path: String, message: String },
    #[error("figure {path}: nothing to draw ({what})")]
    Empty { path: String, what: &'static str },
}

/// The drawing backend's error for the figure at `path`.
pub fn draw_error(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> PlotError + '_ {
    move |e| PlotError::Draw {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}
