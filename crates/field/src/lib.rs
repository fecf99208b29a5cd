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
//! Conventions: f > 0 inside, f < 0 outside; volumes are cell-centred
//! (`V[i,j,k]` = f at the centre of cell (i,j,k)), indexed x fastest-varying
//! last (C order, shape (nx, ny, nz)).

mod active;
mod basis;
mod bricks;
mod cell_poly;
mod error;
mod fit_scene;
mod fit_volume;
mod grid;
pub mod io;
mod morton;
mod progress;
mod scene;
mod spline;
#[cfg(test)]
mod test_util;

pub use active::{ActiveCells, ActiveSearch, MemoryReport};
pub use basis::{bspline_basis, bspline_basis_derivative};
pub use bricks::{BRICK, CoefficientBricks};
pub use cell_poly::{BernsteinCell, MonomialCell};
pub use error::FieldError;
pub use fit_scene::{LIPSCHITZ_BAND_CELLS, fit_closure, fit_scene};
pub use fit_volume::{Volume, fit_volume};
pub use grid::Grid;
pub use morton::{morton_decode, morton_encode};
pub use progress::{NoProgress, Progress};
pub use scene::{Closure, Scene};
pub use spline::Spline;
