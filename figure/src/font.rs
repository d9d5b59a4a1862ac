//! The font every figure's text is drawn with, shipped in the repository
//! (DejaVu Sans, Bitstream Vera licence: assets/fonts/LICENSE-DejaVu.txt), so
//! that plots look the same on every machine and need no system fonts.

use plotters::style::FontStyle;
use std::sync::OnceLock;

/// The family name figures ask for.
pub const FAMILY: &str = "sans-serif";

static DEJAVU_SANS: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Registers the font with plotters once per process; later calls are free.
pub fn register() -> Result<(), crate::error::PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        [FontStyle::Normal, FontStyle::Bold]
            .into_iter()
            .all(|style| plotters::style::register_font(FAMILY, style, DEJAVU_SANS).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(crate::error::PlotError::Font)
    }
}
