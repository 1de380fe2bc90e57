//! The raster of the task area (model spec section 1).
//!
//! Local frame in metres: x east, y north, origin at the south-west corner.
//! Cells are squares of side `r`; cell `(cx, cy)` (0-based) has its centre at
//! `(r (cx + 0.5), r (cy + 0.5))` — eq. 25 in 0-based form. Cells are stored
//! row-major (`index = cy * nx + cx`), so a row of the map is contiguous.
//!
//! This module only does arithmetic on indices and coordinates.

use serde::Serialize;

/// The rectangular task area and its cells.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Grid {
    /// Side of a cell `r`, metres.
    pub cell: f64,
    /// Area length `L` (east-west), metres.
    pub width: f64,
    /// Area width `W` (north-south), metres.
    pub height: f64,
    /// `Lx = ceil(L / r)`.
    pub nx: i32,
    /// `Wy = ceil(W / r)`.
    pub ny: i32,
}

impl Grid {
    /// A grid over `width x height` metres with cells of side `cell`.
    pub fn new(width: f64, height: f64, cell: f64) -> Self {
        // A hair below the next integer is still that integer: 1600 / 4 must
        // give 400 cells, not 401 through rounding noise.
        let count = |len: f64| ((len / cell) - 1e-9).ceil().max(1.0) as i32;
        Grid {
            cell,
            width,
            height,
            nx: count(width),
            ny: count(height),
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx as usize * self.ny as usize
    }

    /// True when the grid has no cells (never, for a validated mission).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre of cell `(cx, cy)` in metres (eq. 25, 0-based).
    pub fn centre(&self, cx: i32, cy: i32) -> (f64, f64) {
        (self.cell * (cx as f64 + 0.5), self.cell * (cy as f64 + 0.5))
    }

    /// The cell that contains the point `(x, y)`; may lie outside the grid.
    pub fn cell_of(&self, x: f64, y: f64) -> (i32, i32) {
        (
            (x / self.cell).floor() as i32,
            (y / self.cell).floor() as i32,
        )
    }

    /// True when `(cx, cy)` is a cell of the grid.
    pub fn contains(&self, cx: i32, cy: i32) -> bool {
        cx >= 0 && cy >= 0 && cx < self.nx && cy < self.ny
    }

    /// Row-major index of an in-grid cell.
    pub fn index(&self, cx: i32, cy: i32) -> usize {
        debug_assert!(self.contains(cx, cy));
        cy as usize * self.nx as usize + cx as usize
    }

    /// The cell of a row-major index.
    pub fn cell_at(&self, index: usize) -> (i32, i32) {
        (
            (index % self.nx as usize) as i32,
            (index / self.nx as usize) as i32,
        )
    }

    /// Centre of the cell at a row-major index.
    pub fn centre_of_index(&self, index: usize) -> (f64, f64) {
        let (cx, cy) = self.cell_at(index);
        self.centre(cx, cy)
    }

    /// True when the point lies inside the task area (boundary included).
    pub fn inside(&self, x: f64, y: f64) -> bool {
        x >= 0.0 && y >= 0.0 && x <= self.width && y <= self.height
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_area_has_400_by_200_cells_with_eq25_centres() {
        let g = Grid::new(1600.0, 800.0, 4.0);
        assert_eq!((g.nx, g.ny, g.len()), (400, 200, 80_000));
        // eq. 25 (1-based): x = r (xg - 0.5); 0-based cell 0 is 1-based 1.
        assert_eq!(g.centre(0, 0), (2.0, 2.0));
        assert_eq!(g.centre(399, 199), (1598.0, 798.0));
        assert_eq!(g.cell_of(202.0, 102.0), (50, 25));
        assert_eq!(g.cell_at(g.index(50, 25)), (50, 25));
        assert!(!g.contains(400, 0) && !g.contains(-1, 0));
    }

    #[test]
    fn partial_cells_round_up() {
        let g = Grid::new(10.0, 9.0, 4.0);
        assert_eq!((g.nx, g.ny), (3, 3));
    }
}
