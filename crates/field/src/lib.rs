//! The field of cellmarch: a uniform tri-quadratic B-spline on a grid of cubic
//! cells, fitted from sampled volumes or closures, reduced to per-cell
//! polynomials in cell-local coordinates, and searched for the cells that the
//! surface f(x) = 0 crosses.
//!
//! # Tutorial
//!
//! ```
//! use cellmarch_field::{ActiveSearch, Scene, fit_scene};
//!
//! // A built-in scene, fitted on a 32^3 grid in a narrow band around its surface.
//! let spline = fit_scene(Scene::Sphere, 32, &cellmarch_field::NoProgress).unwrap();
//! // The cells the surface crosses, each with its 27 cell-local Bernstein values.
//! let active = spline.active_cells(ActiveSearch::Exact, &cellmarch_field::NoProgress);
//! assert!(active.len() > 0);
//! // The spline itself can be evaluated anywhere in the domain where it is stored.
//! let inside = spline.eval(glam::DVec3::ZERO).unwrap();
//! assert!(inside > 0.0);
//! ```
//!
//! Scans (meshes and oriented point clouds from `.obj` and `.ply` files) are
//! fitted by [`fit_scan`]: the exact signed distance to the triangles, signed by
//! the generalized winding number ([`FitMethod::Distance`]), or least squares to
//! the points and normals with a smoothness energy ([`FitMethod::Points`]).
//!
//! ```
//! use cellmarch_field::{NoProgress, Scan, ScanFitOptions, fit_scan, surface_distances};
//!
//! let scan = Scan::uv_sphere(0.5, 24, 48); // or io::read_scan(path)
//! let grid = scan.domain(32).unwrap(); // a cube around it, 32 cells a side
//! let (spline, report) = fit_scan(&scan, grid, &ScanFitOptions::default(), &NoProgress).unwrap();
//! let d = surface_distances(&spline, scan.positions(), 4.0);
//! assert!(d.median < 0.1, "{report:?}: {d:?}"); // in cells
//! ```
//!
//! Conventions: f > 0 inside, f < 0 outside; volumes are cell-centred
//! (`V[i,j,k]` = f at the centre of cell (i,j,k)), indexed x fastest-varying
//! last (C order, shape (nx, ny, nz)).

mod active;
mod basis;
mod bricks;
mod cell_poly;
mod error;
mod fit_band;
mod fit_scene;
mod fit_volume;
mod grid;
pub mod io;
mod iso_index;
mod memory;
mod morton;
mod progress;
mod scan;
mod scene;
mod sides;
mod spline;
mod surface_box;
#[cfg(test)]
mod test_util;

pub use active::{ActiveCells, ActiveSearch, MemoryReport};
pub use basis::{bspline_basis, bspline_basis_derivative};
pub use bricks::{BRICK_EDGE_COEFFICIENTS, CoefficientBricks};
pub use cell_poly::{BernsteinCell, LanedCell, MonomialCell};
pub use error::FieldError;
pub use fit_band::{BandVolume, LEAF_EDGE_VOXELS, OffBand, WINDOW_MARGIN_VOXELS, band_grid, fit_band};
pub use fit_scene::{LIPSCHITZ_BAND_CELLS, fit_closure, fit_scene};
pub use fit_volume::{PaddedVolume, Volume, fit_volume, fit_volume_in_place};
pub use grid::Grid;
pub use iso_index::IsoIndex;
pub use memory::{available_memory, check_available, human as human_bytes, peak_memory};
pub use morton::{morton_decode, morton_encode};
pub use progress::{NoProgress, Progress};
pub use scan::{
    Convergence, FitMethod, FitReport, Hole, PointsFitOptions, SCAN_MARGIN_CELLS, Scan, ScanFitOptions,
    SurfaceDistances, TRUNCATION_CELLS, TriangleBvh, distance_to_surface, fit_distance, fit_points, fit_scan,
    surface_distances,
};
pub use scene::{Closure, Scene};
pub use spline::{Derivatives, InsideCursor, Spline};
pub use surface_box::{SURFACE_BOX_SLACK, SURFACE_BOX_STEPS, SurfaceBox, clip_box};
