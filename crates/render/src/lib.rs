//! The renderers of cellmarch.
//!
//! Three methods: `proposed` (Ren & Nakata 2024) rasterizes the active cells'
//! cubes and marches each fragment inside its one cell; `conventional` marches
//! every ray through the whole domain; `exact` rasterizes like `proposed` but
//! finds each cell's first root exactly ([`exact`]). All run on wgpu
//! ([`GpuRenderer`]) and on the CPU ([`render_cpu`], the per-cell oracle, and
//! [`render_sparse`], the fast traversal of [`SparseCells`]), from the same
//! description, so that each checks the other.

mod accuracy;
mod antialias;
mod camera;
mod choice;
mod clip;
mod coloring;
mod cpu;
mod dense;
mod error;
pub mod exact;
#[cfg(feature = "gpu")]
mod gpu;
mod legend;
mod levels;
mod march;
mod output;
mod percentiles;
mod settings;
mod sparse;
#[cfg(test)]
mod test_fields;

pub use accuracy::{Accuracy, MISMATCH_CELLS};
pub use antialias::{LevelLayer, render_antialiased, render_levels, sample_offsets};
pub use camera::{Camera, Frame, HostMatrices, LinearRays, MAX_PIXEL_SPAN, PixelRays, PixelRect};
pub use cellmarch_field as field;
pub use choice::{RendererChoice, RendererKind, choose_renderer};
pub use clip::{Clip, ClipPlane, ClipSpan, EyeClip, MAX_CLIP_PLANES, MAX_HALF_SPACES, cap_cuts};
pub use coloring::{ColorMap, HitFields, color_hits, curvature_of, hit_values, surface_curvature};
pub use cpu::{
    CpuScene, PixelHit, RaySpan, SegmentSolver, WHOLE_RAY, render_cpu, trace_active, trace_dense, visit_cells,
};
pub use dense::{check_dense_memory, dense_cell_bytes, dense_cells, dense_cells_checked, linear_index};
pub use error::RenderError;
#[cfg(feature = "gpu")]
pub use gpu::{
    AdapterChoice, BufferBytes, CellGeometry, FragmentCount, FrameTiming, GpuContext, GpuRenderer, HostDrawing,
    HostTarget, StoreLayout, StoreReport, TimingSource, adapter_label, choose_display_adapter, is_software,
    missing_capabilities,
};
pub use legend::Legend;
pub use levels::{Level, MAX_LEVELS, categorical_color, composite_levels};
pub use march::{from_srgb8, march_segment, to_srgb8};
pub use output::{CapState, ColoredHits, HitQuantities, RenderOutput};
pub use percentiles::frame_range;
pub use settings::{
    ColorBy, Curvature, DepthMode, DrawOrder, GpuPath, Layout, MAX_AA, MAX_BISECTION, MAX_STEPS, Method, Precision,
    RenderSettings, Shading,
};
pub use sparse::{SPARSE_BRICK_EDGE_CELLS, SparseCells, render_sparse};
