//! The embedded font: DejaVu Sans (licence in `assets/fonts/DejaVuSans-LICENSE.txt`), compiled
//! into the binary and registered with plotters' ab_glyph renderer, so that PNGs carry text on
//! a machine with no system fonts.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use super::FigureError;

/// The family name every figure asks for. plotters resolves it to the embedded font only (for
/// PNGs); SVGs carry it as their CSS `font-family`, so a viewer uses DejaVu Sans or falls back
/// to its sans-serif font.
pub const FAMILY: &str = "DejaVu Sans, sans-serif";

/// The bytes of `assets/fonts/DejaVuSans.ttf`.
static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();

/// Registers the embedded font under [`FAMILY`] (once per process; later calls are free).
pub fn ensure_registered() -> Result<(), FigureError> {
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS)
                .map_err(|_| "DejaVuSans.ttf is not a valid font".to_string())
        })
        .clone()
        .map_err(FigureError::Font)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_registers_and_is_the_dejavu_file() {
        // A TrueType file starts with the sfnt version 0x00010000.
        assert_eq!(&DEJAVU_SANS[..4], &[0, 1, 0, 0]);
        assert!(DEJAVU_SANS.len() > 500_000, "DejaVu Sans is ~750 kB");
        ensure_registered().unwrap();
        ensure_registered().unwrap();
    }
}
