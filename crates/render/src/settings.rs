//! The settings of a render: one plain struct shared by every front end.

use glam::DVec3;

use crate::RenderError;
use crate::clip::Clip;
use crate::coloring::ColorMap;

/// Which rendering method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Ren & Nakata 2024: rasterize the active cells, march inside one cell.
    Proposed,
    /// Nakata et al. 2012: march every ray through the whole domain.
    Conventional,
    /// Rasterize the active cells (compact layout) and find the first root in
    /// each cell exactly, by Bernstein sign variations: no step size.
    Exact,
}

/// How `proposed` lays out its data on the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// The paper's Sect. 3.2: 27 f32 monomial coefficients per cell in a storage
    /// buffer, and 36 vertices of 7 f32 (position, normal, index) per cell: 1116 bytes.
    Paper,
    /// The cube made in the vertex shader from the vertex and instance index;
    /// per cell 27 f32 Bernstein values and the cell index in 24 bits (32 on
    /// grids of more than 2^24 cells, 64 past 2^32): at most 111 bytes (112,
    /// 116), over as many storage bindings as the device's binding size needs.
    Compact,
}

/// How the GPU finds a pixel's active cells for `proposed` and `exact`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum GpuPath {
    /// Rasterize each active cell's cube (or surface box): a frame costs what
    /// its cells cost.
    Raster,
    /// A compute pass walks each pixel's ray through the bricks and cells of
    /// the sparse grid to its first hit (`crate::SparseCells`' algorithm on the
    /// device), the coefficients shared by neighbouring cells: a frame costs
    /// what its pixels cost. Writes the hit's depth.
    #[default]
    Traversal,
}

/// The precision of the traversal's stored B-spline coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// 32-bit floats.
    #[default]
    F32,
    /// 16-bit floats (half the store; values beyond +-65504 are clamped).
    F16,
}

/// In which order the active cells are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum DrawOrder {
    /// Nearest cell first (by distance of the cell centre from the eye, sorted
    /// once at upload), so that early depth testing rejects hidden cells.
    FrontToBack,
    /// Morton order of the cell index, as the search produced them.
    Index,
}

/// What a pixel's colour shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorBy {
    /// The lit surface.
    #[default]
    Surface,
    /// The work the pixel's drawn fragment cost, on a log scale from dark blue
    /// (none) through green and yellow to white (2^16): field samples and
    /// bisection steps, and `exact`'s evaluations while refining a root and
    /// its subdivided pieces. `conventional` also colours the rays that hit
    /// nothing (its costly ones); the active-cell methods show the fragment
    /// that hit. GPU only: the CPU renderers shade.
    Work,
    /// The surface's curvature at the hit, from the field's analytic gradient
    /// and Hessian (world units), on [`Shading::color_map`] (a diverging map
    /// unless given), lit: every renderer. The sparse traversals (the CPU's
    /// and the GPU's) find it in the hit's cell; for the other renderers the
    /// host computes it from the frame's hits ([`crate::color_hits`]).
    Curvature(Curvature),
    /// A second field's value at the hit (the same spline machinery on the
    /// same grid), on [`Shading::color_map`], lit: every renderer, as
    /// [`ColorBy::Curvature`]. The field is given to [`crate::color_hits`].
    Field,
}

/// Which curvature [`ColorBy::Curvature`] shows; convex is positive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Curvature {
    /// The mean of the principal curvatures (1/r on a ball of radius r).
    #[default]
    Mean,
    /// Their product (1/r^2 on a ball; negative at saddles).
    Gaussian,
    /// The larger of their absolute values.
    Max,
}

impl ColorBy {
    /// Whether the colour comes from a quantity at the hit, mapped through a
    /// colour map on the host after the frame is drawn (with a legend).
    pub fn is_mapped(self) -> bool {
        matches!(self, Self::Curvature(_) | Self::Field)
    }
}

/// Which depth the cells' fragments leave in the depth buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthMode {
    /// The paper's: the depth of the rasterized cell face (`exact`: of its
    /// surface box). It orders the cells among themselves, so cellmarch's own
    /// images are right, and keeps early depth testing; against a host's
    /// geometry it is right only where that geometry does not reach into the
    /// cells' cubes (boxes).
    #[default]
    Face,
    /// The depth of the hit itself, written as `frag_depth`: right against any
    /// geometry in the same depth buffer, but the depth test then runs after
    /// the fragment shader (no early rejection of hidden cells).
    /// `proposed` with the compact layout, and `exact`.
    Hit,
}

/// Lambert plus ambient shading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shading {
    /// Direction towards the light, world space; `None`: from over the camera's
    /// right shoulder, normalize(0.3 right + 0.6 up - forward).
    pub light: Option<DVec3>,
    /// The ambient share, 0..1.
    pub ambient: f64,
    /// Linear RGB of the surface.
    pub color: [f64; 3],
    /// Linear RGB where no surface is hit (alpha 1).
    pub background: [f64; 3],
    /// What the colour shows.
    pub color_by: ColorBy,
    /// The colour map of a mapped colouring; `None`: red-blue (diverging) for
    /// curvature, viridis for a field.
    pub color_map: Option<ColorMap>,
    /// The values at the ends of the colour map; `None`: from the frame's 2nd
    /// and 98th percentiles (symmetric about 0 on a diverging map).
    pub color_range: Option<[f64; 2]>,
}

impl Default for Shading {
    fn default() -> Self {
        Self {
            light: None,
            ambient: 0.15,
            color: [0.8, 0.55, 0.3],
            background: [0.02, 0.02, 0.03],
            color_by: ColorBy::Surface,
            color_map: None,
            color_range: None,
        }
    }
}

/// Everything that decides a picture besides the field and the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// The method.
    pub method: Method,
    /// The layout of `proposed`.
    pub layout: Layout,
    /// M: the step is dd = (domain diagonal) / M.
    pub steps: u32,
    /// Bisection iterations after a sign change.
    pub bisection: u32,
    /// Draw order of the active cells.
    pub order: DrawOrder,
    /// `exact`: the root's tolerance, in cell units.
    pub tolerance: f64,
    /// Shading.
    pub shading: Shading,
    /// The depth written to the depth buffer (the raster path's choice; the
    /// traversal always writes the hit's).
    pub depth: DepthMode,
    /// How the GPU finds the active cells of `proposed` and `exact`.
    pub gpu_path: GpuPath,
    /// The traversal's coefficient precision.
    pub precision: Precision,
    /// Anti-aliasing: N x N rays per pixel, box-filtered; 1 is off
    /// ([`crate::render_antialiased`]).
    pub aa: u32,
    /// What is drawn: every ray is clipped to it before a root is sought,
    /// and its cut faces are capped (by the sparse traversals themselves
    /// where they can, else [`crate::cap_cuts`]).
    pub clip: Clip,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            method: Method::Proposed,
            layout: Layout::Compact,
            steps: 500,
            bisection: 10,
            order: DrawOrder::FrontToBack,
            tolerance: crate::exact::DEFAULT_TOLERANCE,
            shading: Shading::default(),
            depth: DepthMode::Face,
            gpu_path: GpuPath::default(),
            precision: Precision::default(),
            aa: 1,
            clip: Clip::default(),
        }
    }
}

/// Most marching steps of one ray, whatever M is: keeps every loop bounded. Above
/// 10^7, and f32 still counts every step exactly up to it.
pub const MAX_STEPS: u32 = 1 << 24;
/// Most bisection iterations.
pub const MAX_BISECTION: u32 = 64;
/// Most rays per pixel along each axis of [`RenderSettings::aa`].
pub const MAX_AA: u32 = 8;

impl RenderSettings {
    /// Checks the ranges, naming the flag that is wrong.
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.steps == 0 || self.steps > MAX_STEPS {
            return Err(RenderError::BadSetting {
                what: "--steps",
                message: format!("{}; expected 1 to {MAX_STEPS}", self.steps),
            });
        }
        if self.bisection > MAX_BISECTION {
            return Err(RenderError::BadSetting {
                what: "--bisection",
                message: format!("{}; expected 0 to {MAX_BISECTION}", self.bisection),
            });
        }
        if !(self.tolerance >= 1e-7 && self.tolerance <= 0.5) {
            return Err(RenderError::BadSetting {
                what: "--tolerance",
                message: format!("{}; expected 1e-7 to 0.5 (cell units)", self.tolerance),
            });
        }
        if let Some(l) = self.shading.light
            && !(l.is_finite() && l.length() > 0.0)
        {
            return Err(RenderError::BadSetting {
                what: "--light",
                message: format!("{l} is not a direction"),
            });
        }
        if self.aa == 0 || self.aa > MAX_AA {
            return Err(RenderError::BadSetting {
                what: "--aa",
                message: format!("{}; expected 1 to {MAX_AA} (rays per pixel along each axis)", self.aa),
            });
        }
        if let Some([lo, hi]) = self.shading.color_range
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(RenderError::BadSetting {
                what: "--color-range",
                message: format!("{lo},{hi}; expected two finite numbers, the first below the second"),
            });
        }
        let cap = self.clip.cap_color;
        if !cap.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(RenderError::BadSetting {
                what: "--cap-color",
                message: format!("{},{},{}; expected three numbers from 0 to 1", cap[0], cap[1], cap[2]),
            });
        }
        if self.depth == DepthMode::Hit && !self.draws_compact_cells() {
            return Err(RenderError::BadSetting {
                what: "--depth-mode hit",
                message: format!(
                    "{:?} with the {:?} layout writes the face's depth only; hit depth needs proposed (compact layout) or exact",
                    self.method, self.layout
                ),
            });
        }
        Ok(())
    }

    /// Whether a frame is finished on the host after it is drawn: a mapped
    /// colouring, anti-aliasing or a clip's caps ([`crate::render_antialiased`]).
    pub fn finishes_on_host(&self) -> bool {
        self.shading.color_by.is_mapped() || self.aa > 1 || self.clip.is_active()
    }

    /// Whether the GPU walks the sparse cells (`proposed`, compact layout, or
    /// `exact`, with [`GpuPath::Traversal`]) rather than rasterizing them.
    pub fn traverses(&self) -> bool {
        self.gpu_path == GpuPath::Traversal && self.draws_compact_cells()
    }

    /// Whether the method draws the compact layout's cells (`proposed` with
    /// the compact layout, or `exact`): those offer [`DepthMode::Hit`] and
    /// drawing into a host's pass.
    pub fn draws_compact_cells(&self) -> bool {
        match self.method {
            Method::Exact => true,
            Method::Proposed => self.layout == Layout::Compact,
            Method::Conventional => false,
        }
    }

    /// The unit direction towards the light for a camera frame.
    pub fn light_direction(&self, frame: &crate::camera::Frame) -> DVec3 {
        match self.shading.light {
            Some(l) => l.normalize(),
            None => (frame.right * 0.3 + frame.up * 0.6 - frame.forward).normalize(),
        }
    }
}
