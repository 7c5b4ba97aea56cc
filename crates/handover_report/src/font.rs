//! The embedded font. Plotters' `ab_glyph` backend draws text only with registered fonts, so
//! DejaVu Sans (license: `assets/fonts/LICENSE.dejavu`) is compiled in and registered once as
//! `sans-serif`; no system font is needed.

use std::sync::OnceLock;

use plotters::style::{FontStyle, register_font};

use crate::ReportError;

/// DejaVu Sans, from `assets/fonts/DejaVuSans.ttf` at the workspace root.
static DEJAVU_SANS: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The family name every figure uses.
pub(crate) const FAMILY: &str = "sans-serif";

/// Registers the embedded font (idempotent, thread-safe).
pub(crate) fn ensure_font() -> Result<(), ReportError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_ok()
            && register_font(FAMILY, FontStyle::Bold, DEJAVU_SANS).is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::Font) }
}
