//! The grid of cells: dimensions, bounds and cell edges.

use glam::DVec3;

use crate::FieldError;

/// A box of `dims` cells starting at `min`, each of edges `h`.
///
/// Cell (i, j, k) covers `min + (i, j, k) * h .. min + (i + 1, j + 1, k + 1) * h`;
/// its centre is `min + (i + 1/2, j + 1/2, k + 1/2) * h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Cells along x, y, z.
    pub dims: [u32; 3],
    /// The corner of the domain with the smallest coordinates.
    pub min: DVec3,
    /// The edges of one cell.
    pub h: DVec3,
}

/// The largest number of cells along one axis (Morton keys have 21 bits per axis).
pub const MAX_CELLS_PER_AXIS: u32 = 1 << 20;

impl Grid {
    /// A grid of `dims` cells filling the box `min..max`.
    pub fn new(dims: [u32; 3], min: DVec3, max: DVec3) -> Result<Self, FieldError> {
        for (axis, &n) in dims.iter().enumerate() {
            if n == 0 || n > MAX_CELLS_PER_AXIS {
                return Err(FieldError::bad_parameter(
                    "dims",
                    format!("axis {axis} has {n} cells; expected 1 to {MAX_CELLS_PER_AXIS}"),
                ));
            }
        }
        let size = max - min;
        if !size.is_finite() || !min.is_finite() || size.min_element() <= 0.0 {
            return Err(FieldError::bad_parameter(
                "bounds",
                format!("{min} .. {max} is not a box of positive, finite size"),
            ));
        }
        let h = size / DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64);
        Ok(Self { dims, min, h })
    }

    /// A grid with cubic cells around `min..max`: `res` cells along the longest side,
    /// the other sides rounded up to whole cells and centred on the box.
    pub fn cubic(res: u32, min: DVec3, max: DVec3) -> Result<Self, FieldError> {
        if res == 0 {
            return Err(FieldError::bad_parameter("res", "0 cells; expected at least 1"));
        }
        let size = max - min;
        let edge = size.max_element() / res as f64;
        let n = (size / edge).ceil().max(DVec3::ONE);
        let dims = [n.x as u32, n.y as u32, n.z as u32];
        let centre = (min + max) * 0.5;
        let half = n * edge * 0.5;
        Self::new(dims, centre - half, centre + half)
    }

    /// The corner of the domain with the largest coordinates.
    pub fn max(&self) -> DVec3 {
        self.min + self.h * self.dims_f64()
    }

    /// The dimensions as floating point.
    pub fn dims_f64(&self) -> DVec3 {
        DVec3::new(self.dims[0] as f64, self.dims[1] as f64, self.dims[2] as f64)
    }

    /// The number of cells.
    pub fn cell_count(&self) -> u64 {
        self.dims.iter().map(|&n| u64::from(n)).product()
    }

    /// The length of the domain's diagonal (the paper's dia_Omega).
    pub fn diagonal(&self) -> f64 {
        (self.max() - self.min).length()
    }

    /// The centre of cell `cell` (indices may lie outside the grid).
    pub fn cell_centre(&self, cell: [i64; 3]) -> DVec3 {
        let c = DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64) + 0.5;
        self.min + c * self.h
    }

    /// Grid coordinates t = (x - min) / h of a point.
    pub fn to_grid(&self, x: DVec3) -> DVec3 {
        (x - self.min) / self.h
    }

    /// The cell holding `x` and the cell-local coordinates u in [0, 1]^3, or `None`
    /// outside the domain. Points on the far faces belong to the last cell.
    pub fn locate(&self, x: DVec3) -> Option<([u32; 3], DVec3)> {
        let t = self.to_grid(x);
        let mut cell = [0u32; 3];
        let mut u = DVec3::ZERO;
        for axis in 0..3 {
            let n = self.dims[axis] as f64;
            if !(t[axis] >= 0.0 && t[axis] <= n) {
                return None;
            }
            let c = t[axis].floor().min(n - 1.0);
            cell[axis] = c as u32;
            u[axis] = t[axis] - c;
        }
        Some((cell, u))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_grid_covers_box_with_cubic_cells() {
        let g = Grid::cubic(10, DVec3::new(0.0, 0.0, 0.0), DVec3::new(2.0, 1.05, 0.5)).unwrap();
        assert_eq!(g.dims, [10, 6, 3]);
        assert!((g.h - DVec3::splat(0.2)).abs().max_element() < 1e-12);
        assert!(g.min.y <= 0.0 && g.max().y >= 1.05);
    }

    #[test]
    fn locate_gives_cell_and_local_coordinates() {
        let g = Grid::new([4, 4, 4], DVec3::ZERO, DVec3::ONE).unwrap();
        let (cell, u) = g.locate(DVec3::new(0.3, 0.5, 1.0)).unwrap();
        assert_eq!(cell, [1, 2, 3]);
        assert!((u - DVec3::new(0.2, 0.0, 1.0)).abs().max_element() < 1e-12);
        assert!(g.locate(DVec3::new(-0.1, 0.5, 0.5)).is_none());
        assert_eq!(g.cell_centre([0, 0, 0]), DVec3::splat(0.125));
    }

    #[test]
    fn rejects_empty_grids_and_boxes() {
        assert!(Grid::new([0, 1, 1], DVec3::ZERO, DVec3::ONE).is_err());
        assert!(Grid::new([1, 1, 1], DVec3::ONE, DVec3::ZERO).is_err());
        assert!(Grid::new([1, 1, 1], DVec3::ZERO, DVec3::new(1.0, f64::NAN, 1.0)).is_err());
    }
}
