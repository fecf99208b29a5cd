//! Scans: triangle meshes and oriented point clouds, and their two fits.

mod bvh;
mod distance;
mod fit;
mod geometry;
mod measure;
mod points;

pub use bvh::TriangleBvh;
pub use distance::{TRUNCATION_CELLS, fit_distance};
pub use fit::{FitMethod, FitReport, ScanFitOptions, fit_scan};
pub use geometry::{Hole, SCAN_MARGIN_CELLS, Scan};
pub use measure::{SurfaceDistances, distance_to_surface, surface_distances};
pub use points::{Convergence, PointsFitOptions, fit_points};
