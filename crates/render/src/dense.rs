//! Every cell's polynomial, densely, for the conventional method.

use std::collections::VecDeque;

use cellmarch_field::{BRICK_EDGE_COEFFICIENTS, BernsteinCell, FieldError, Grid, Spline};

/// The linear index of cell (i, j, k): x fastest, `(k * ny + j) * nx + i`.
pub fn linear_index(dims: [u32; 3], cell: [u32; 3]) -> u64 {
    (u64::from(cell[2]) * u64::from(dims[1]) + u64::from(cell[1])) * u64::from(dims[0]) + u64::from(cell[0])
}

/// Host bytes [`dense_cells`] takes for `grid`: 27 f32 per cell.
pub fn dense_cell_bytes(grid: &Grid) -> u64 {
    grid.cell_count().saturating_mul(size_of::<BernsteinCell>() as u64)
}

/// Refuses [`dense_cells`] of `grid` where they would not fit in the host's
/// available memory (`cellmarch_field::available_memory`, which counts a
/// control group's limit), naming the grid and the bytes.
pub fn check_dense_memory(grid: &Grid) -> Result<(), FieldError> {
    cellmarch_field::check_available(
        || {
            let [x, y, z] = grid.dims;
            format!("conventional on the CPU: every cell of the {x}x{y}x{z} grid (27 f32 each)")
        },
        dense_cell_bytes(grid),
    )
}

/// [`dense_cells`], refused by [`check_dense_memory`] before anything is allocated.
pub fn dense_cells_checked(spline: &Spline) -> Result<Vec<BernsteinCell>, FieldError> {
    check_dense_memory(spline.grid())?;
    Ok(dense_cells(spline))
}

/// The Bernstein form of every cell, at [`linear_index`]. A band-limited field
/// stores no coefficients far from its surface; such cells, which cannot hold a
/// zero, get the constant sign of the nearest stored cell (a breadth-first fill
/// from the band), so that a march through them sees the right side of the surface.
pub fn dense_cells(spline: &Spline) -> Vec<BernsteinCell> {
    let dims = spline.grid().dims;
    let n = dims.iter().map(|&d| d as usize).product::<usize>();
    let mut cells = vec![BernsteinCell([f32::NAN; 27]); n];
    let blocks = dims.map(|d| d.div_ceil(BRICK_EDGE_COEFFICIENTS as u32));
    const S: usize = BRICK_EDGE_COEFFICIENTS + 2;
    let mut block = vec![0.0f32; S * S * S];
    for bz in 0..blocks[2] {
        for by in 0..blocks[1] {
            for bx in 0..blocks[0] {
                let origin = [bx, by, bz].map(|b| i64::from(b) * BRICK_EDGE_COEFFICIENTS as i64);
                spline.coefficients().gather(origin, S, &mut block);
                fill_block(&block, [bx, by, bz], dims, &mut cells);
            }
        }
    }
    fill_missing_by_sign(dims, &mut cells);
    cells
}

fn fill_block(block: &[f32], b: [u32; 3], dims: [u32; 3], cells: &mut [BernsteinCell]) {
    const S: usize = BRICK_EDGE_COEFFICIENTS + 2;
    for z in 0..BRICK_EDGE_COEFFICIENTS {
        for y in 0..BRICK_EDGE_COEFFICIENTS {
            for x in 0..BRICK_EDGE_COEFFICIENTS {
                let cell = [b[0] * 8 + x as u32, b[1] * 8 + y as u32, b[2] * 8 + z as u32];
                if (0..3).any(|d| cell[d] >= dims[d]) {
                    continue;
                }
                let mut c = [0.0f64; 27];
                let mut complete = true;
                for (m, v) in c.iter_mut().enumerate() {
                    let value = block[((x + m / 9) * S + y + m / 3 % 3) * S + z + m % 3];
                    complete &= !value.is_nan();
                    *v = f64::from(value);
                }
                if complete {
                    cells[linear_index(dims, cell) as usize] = BernsteinCell::from_bspline(&c);
                }
            }
        }
    }
}

fn fill_missing_by_sign(dims: [u32; 3], cells: &mut [BernsteinCell]) {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut queue: VecDeque<usize> = (0..cells.len()).filter(|&i| !cells[i].0[0].is_nan()).collect();
    if queue.is_empty() {
        cells.iter_mut().for_each(|c| *c = BernsteinCell([-1.0; 27]));
        return;
    }
    let sign = |c: &BernsteinCell| {
        if c.0.iter().map(|&v| f64::from(v)).sum::<f64>() >= 0.0 {
            1.0
        } else {
            -1.0
        }
    };
    while let Some(i) = queue.pop_front() {
        let s = sign(&cells[i]);
        let (x, y, z) = (i % nx, i / nx % ny, i / (nx * ny));
        let mut visit = |j: usize| {
            if cells[j].0[0].is_nan() {
                cells[j] = BernsteinCell([s; 27]);
                queue.push_back(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < nx {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - nx);
        }
        if y + 1 < ny {
            visit(i + nx);
        }
        if z > 0 {
            visit(i - nx * ny);
        }
        if z + 1 < nz {
            visit(i + nx * ny);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cellmarch_field::{NoProgress, Scene, fit_scene};
    use glam::DVec3;

    #[test]
    fn stored_cells_are_kept_and_far_cells_get_the_right_sign() {
        let s = fit_scene(Scene::Sphere, 48, &NoProgress).unwrap();
        let cells = dense_cells(&s);
        let dims = s.grid().dims;
        let centre = [24, 24, 24];
        let corner = [0, 0, 0];
        assert!(s.cell_bernstein(centre).is_none(), "the centre lies outside the band");
        assert!(
            cells[linear_index(dims, centre) as usize].0.iter().all(|&v| v > 0.0),
            "inside is positive"
        );
        assert!(
            cells[linear_index(dims, corner) as usize].0.iter().all(|&v| v < 0.0),
            "outside is negative"
        );
        let on_surface = s.grid().locate(DVec3::new(0.8, 0.0, 0.0)).unwrap().0;
        assert_eq!(
            Some(cells[linear_index(dims, on_surface) as usize]),
            s.cell_bernstein(on_surface)
        );
    }
}
