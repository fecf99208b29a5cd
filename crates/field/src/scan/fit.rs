//! Choosing and running a scan's fit.

use crate::{Convergence, FieldError, Grid, PointsFitOptions, Progress, Scan, Spline, fit_distance, fit_points};

/// The two ways of fitting a scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FitMethod {
    /// The signed distance to the triangles (meshes).
    Distance,
    /// Least squares to oriented points (point clouds, or a mesh's vertices).
    Points,
}

impl FitMethod {
    /// The method for `scan` when none is asked for: `distance` for a mesh, `points` for a cloud.
    pub fn for_scan(scan: &Scan) -> Self {
        if scan.triangles().is_empty() {
            Self::Points
        } else {
            Self::Distance
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Distance => "distance",
            Self::Points => "points",
        }
    }
}

/// How to fit a scan.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ScanFitOptions {
    /// The method; `None` picks [`FitMethod::for_scan`].
    pub method: Option<FitMethod>,
    /// The points fit's weights and limits.
    pub points: PointsFitOptions,
}

/// What a scan's fit did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitReport {
    /// The method used.
    pub method: FitMethod,
    /// The solver's figures (points fit only).
    pub convergence: Option<Convergence>,
}

/// Fits `scan` on `grid` (see [`Scan::domain`] for the default grid).
pub fn fit_scan(
    scan: &Scan,
    grid: Grid,
    options: &ScanFitOptions,
    progress: &dyn Progress,
) -> Result<(Spline, FitReport), FieldError> {
    let method = options.method.unwrap_or_else(|| FitMethod::for_scan(scan));
    match method {
        FitMethod::Distance => {
            let spline = fit_distance(scan, grid, progress)?;
            Ok((
                spline,
                FitReport {
                    method,
                    convergence: None,
                },
            ))
        }
        FitMethod::Points => {
            let normals = scan.vertex_normals()?;
            let (spline, convergence) = fit_points(scan.positions(), &normals, grid, &options.points, progress)?;
            Ok((
                spline,
                FitReport {
                    method,
                    convergence: Some(convergence),
                },
            ))
        }
    }
}
