//! The look every figure of mimic shares (`mimic-learner modes`, `mimic
//! plot`, the demo's figures): the embedded DejaVu Sans, registered once per
//! process, and the Tableau 10 colours. Behind the `figures` feature, with
//! plotters and the font.

use std::sync::OnceLock;

use plotters::style::{FontStyle, IntoFont, RGBColor, TextStyle, register_font};

/// The font family every text uses (the embedded DejaVu Sans, once
/// [`register_fonts`] has run).
pub const FONT: &str = "sans-serif";

/// Tableau 10, in its order.
pub const TABLEAU10: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Tableau 10's blue.
pub const BLUE: RGBColor = TABLEAU10[0];
/// Tableau 10's orange.
pub const ORANGE: RGBColor = TABLEAU10[1];
/// Tableau 10's green.
pub const GREEN: RGBColor = TABLEAU10[2];
/// Tableau 10's red.
pub const RED: RGBColor = TABLEAU10[3];
/// Tableau 10's purple.
pub const PURPLE: RGBColor = TABLEAU10[4];

/// The embedded font could not be registered with plotters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the embedded font could not be loaded")]
pub struct FontError;

/// Registers the embedded DejaVu Sans (regular and bold) as [`FONT`] with
/// plotters; the first call does the work, later calls return its result.
pub fn register_fonts() -> Result<(), FontError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok { Ok(()) } else { Err(FontError) }
}

/// [`FONT`] at `size` pixels.
pub fn font(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font())
}

/// [`FONT`] in bold at `size` pixels.
pub fn bold(size: f64) -> TextStyle<'static> {
    TextStyle::from((FONT, size, FontStyle::Bold).into_font())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_font_registers_and_twice_is_fine() {
        assert_eq!(register_fonts(), Ok(()));
        assert_eq!(register_fonts(), Ok(()));
        assert_eq!(font(12.0).font.get_name(), FONT);
    }
}
