//! A rectangle of cells: the part of a costmap an update touched.

/// The half-open cell rectangle `[x_min, x_max) × [y_min, y_max)`; empty when either side is
/// empty. Coordinates are cell indices of one grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CellWindow {
    /// first column inside
    pub x_min: usize,
    /// first row inside
    pub y_min: usize,
    /// one past the last column inside
    pub x_max: usize,
    /// one past the last row inside
    pub y_max: usize,
}

impl CellWindow {
    /// The empty window (grows with [`CellWindow::include`]).
    pub const EMPTY: CellWindow = CellWindow {
        x_min: usize::MAX,
        y_min: usize::MAX,
        x_max: 0,
        y_max: 0,
    };

    /// The whole of a `width × height` grid.
    pub fn full(width: usize, height: usize) -> Self {
        Self {
            x_min: 0,
            y_min: 0,
            x_max: width,
            y_max: height,
        }
    }

    /// Whether no cell is inside.
    pub fn is_empty(&self) -> bool {
        self.x_min >= self.x_max || self.y_min >= self.y_max
    }

    /// Columns inside.
    pub fn width(&self) -> usize {
        self.x_max.saturating_sub(self.x_min)
    }

    /// Rows inside.
    pub fn height(&self) -> usize {
        self.y_max.saturating_sub(self.y_min)
    }

    /// Grows the window to contain cell `(ix, iy)`.
    pub fn include(&mut self, ix: usize, iy: usize) {
        self.x_min = self.x_min.min(ix);
        self.y_min = self.y_min.min(iy);
        self.x_max = self.x_max.max(ix + 1);
        self.y_max = self.y_max.max(iy + 1);
    }

    /// The smallest window containing both.
    pub fn union(&self, other: &CellWindow) -> CellWindow {
        if self.is_empty() {
            return *other;
        }
        if other.is_empty() {
            return *self;
        }
        CellWindow {
            x_min: self.x_min.min(other.x_min),
            y_min: self.y_min.min(other.y_min),
            x_max: self.x_max.max(other.x_max),
            y_max: self.y_max.max(other.y_max),
        }
    }

    /// This window grown by `margin_cells` on every side, clipped to a `width × height` grid.
    /// The empty window stays empty.
    pub fn expanded(&self, margin_cells: usize, width: usize, height: usize) -> CellWindow {
        if self.is_empty() {
            return CellWindow::EMPTY;
        }
        CellWindow {
            x_min: self.x_min.saturating_sub(margin_cells),
            y_min: self.y_min.saturating_sub(margin_cells),
            x_max: self.x_max.saturating_add(margin_cells).min(width),
            y_max: self.y_max.saturating_add(margin_cells).min(height),
        }
    }

    /// Whether cell `(ix, iy)` is inside.
    pub fn contains(&self, ix: usize, iy: usize) -> bool {
        (self.x_min..self.x_max).contains(&ix) && (self.y_min..self.y_max).contains(&iy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn include_expand_and_clip() {
        let mut w = CellWindow::EMPTY;
        assert!(w.is_empty());
        assert!(w.expanded(3, 10, 10).is_empty());
        w.include(4, 5);
        w.include(2, 7);
        assert_eq!((w.x_min, w.y_min, w.x_max, w.y_max), (2, 5, 5, 8));
        assert!(w.contains(2, 7) && !w.contains(5, 7));
        let e = w.expanded(3, 6, 9);
        assert_eq!((e.x_min, e.y_min, e.x_max, e.y_max), (0, 2, 6, 9));
        assert_eq!(CellWindow::EMPTY.union(&w), w);
        assert_eq!(w.union(&CellWindow::full(1, 1)), CellWindow::full(5, 8));
    }
}
