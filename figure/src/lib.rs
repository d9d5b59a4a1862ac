//! The project's figures, below both the studies and the benchmarks: the
//! font every figure's text is drawn with (`font`) and the plot primitives
//! (`plot`), so that every figure shares one look and no tool reaches into
//! another for them.

pub mod error;
pub mod font;
pub mod plot;

pub use error::PlotError;
