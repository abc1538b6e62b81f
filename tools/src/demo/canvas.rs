//! A small Braille-dot canvas for drawing a plane path in the terminal: each
//! character cell holds 2 × 4 dots, so dots are square on a usual terminal.

/// Bit of the dot at (column `dx` 0..2, row `dy` 0..4) of a Braille cell.
const DOT_BITS: [[u8; 4]; 2] = [[0x01, 0x02, 0x04, 0x40], [0x08, 0x10, 0x20, 0x80]];

/// A grid of Braille cells.
#[derive(Debug, Clone)]
pub struct Canvas {
    cols: usize,
    rows: usize,
    cells: Vec<u8>,
}

impl Canvas {
    /// A blank canvas of `cols` × `rows` characters.
    pub fn new(cols: usize, rows: usize) -> Self {
        Canvas {
            cols,
            rows,
            cells: vec![0; cols * rows],
        }
    }

    /// Width in dots.
    pub fn dot_width(&self) -> usize {
        self.cols * 2
    }

    /// Height in dots.
    pub fn dot_height(&self) -> usize {
        self.rows * 4
    }

    /// Sets the dot at (`x`, `y`), dots from the top left; outside is ignored.
    pub fn set(&mut self, x: f64, y: f64) {
        if !(x.is_finite() && y.is_finite()) || x < 0.0 || y < 0.0 {
            return;
        }
        let (x, y) = (x as usize, y as usize);
        if x >= self.dot_width() || y >= self.dot_height() {
            return;
        }
        self.cells[(y / 4) * self.cols + x / 2] |= DOT_BITS[x % 2][y % 4];
    }

    /// Draws a straight line between two dot positions.
    pub fn line(&mut self, from: (f64, f64), to: (f64, f64)) {
        let steps = ((to.0 - from.0).abs().max((to.1 - from.1).abs()) * 2.0).ceil();
        let steps = if steps.is_finite() {
            steps.clamp(1.0, 10_000.0) as usize
        } else {
            1
        };
        for i in 0..=steps {
            let t = i as f64 / steps as f64;
            self.set(from.0 + t * (to.0 - from.0), from.1 + t * (to.1 - from.1));
        }
    }

    /// The canvas as text lines. A blank cell is the empty Braille pattern
    /// (U+2800), not a space, so every line has the same width in any font.
    pub fn lines(&self) -> Vec<String> {
        self.cells
            .chunks(self.cols.max(1))
            .map(|row| {
                row.iter()
                    .map(|&bits| char::from_u32(0x2800 + u32::from(bits)).unwrap_or(' '))
                    .collect()
            })
            .collect()
    }
}

/// Maps plane points (metres) onto a canvas seen from above with the robot
/// base below it: +x up the screen, +y to the left.
#[derive(Debug, Clone, Copy)]
pub struct TopView {
    x_max: f64,
    y_max: f64,
    metres_per_dot: f64,
}

impl TopView {
    /// A view whose top-left corner is plane point (`x_max`, `y_max`).
    pub fn new(x_max: f64, y_max: f64, metres_per_dot: f64) -> Self {
        TopView {
            x_max,
            y_max,
            metres_per_dot,
        }
    }

    /// The dot position of plane point `p`.
    pub fn dot(&self, p: [f64; 2]) -> (f64, f64) {
        (
            (self.y_max - p[1]) / self.metres_per_dot,
            (self.x_max - p[0]) / self.metres_per_dot,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dots_land_in_their_cells() {
        let mut c = Canvas::new(2, 1);
        c.set(0.0, 0.0);
        c.set(3.0, 3.0);
        c.set(9.0, 9.0);
        assert_eq!(c.lines(), vec!["\u{2801}\u{2880}".to_owned()]);
        let mut c = Canvas::new(1, 1);
        c.line((0.0, 0.0), (0.0, 3.0));
        assert_eq!(c.lines(), vec!["\u{2847}".to_owned()]);
    }

    #[test]
    fn top_view_puts_plus_x_up_and_plus_y_left() {
        let v = TopView::new(1.0, 0.5, 0.1);
        assert_eq!(v.dot([1.0, 0.5]), (0.0, 0.0));
        let (col, row) = v.dot([0.5, -0.5]);
        assert!((col - 10.0).abs() < 1e-9 && (row - 5.0).abs() < 1e-9);
    }
}
