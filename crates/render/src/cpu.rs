//! The CPU renderer: the same three methods as the GPU, per pixel with rayon. It
//! is the oracle of the GPU tests and the fallback where no adapter exists.

use cellmarch_field::{ActiveCells, BernsteinCell, Grid};
use glam::DVec3;
use rayon::prelude::*;

use crate::camera::{Camera, PixelRect};
use crate::clip::{CapFaces, CapLook, ClipSpan};
use crate::coloring::{FoundBand, FoundHits, color_bands};
use crate::dense::linear_index;
use crate::march::{lit_pixel, march_cell, march_segment, ray_box, to_srgb8};
use crate::output::{CapState, HitQuantities, RenderOutput};
use crate::settings::{ColorBy, Method, RenderSettings};

/// A surface point seen by one pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelHit {
    /// Ray parameter (distance from the eye).
    pub t: f64,
    /// World-space unit outward normal.
    pub normal: DVec3,
}

/// How the segment of a ray inside one active cell is searched for the first
/// crossing from f < 0 to f >= 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentSolver {
    /// `proposed`: fixed steps of `step` (world units), then `bisection` halvings.
    March {
        /// The step dd.
        step: f64,
        /// Bisection iterations.
        bisection: u32,
    },
    /// `exact`: Bernstein root isolation to `tolerance` cells ([`crate::exact`]).
    Exact {
        /// Tolerance in cell units.
        tolerance: f64,
    },
}

impl SegmentSolver {
    /// The solver `settings` ask for on `grid` (the march for `proposed` and `conventional`).
    pub fn of(settings: &RenderSettings, grid: &Grid) -> Self {
        match settings.method {
            Method::Exact => Self::Exact {
                tolerance: settings.tolerance,
            },
            _ => Self::March {
                step: grid.diagonal() / f64::from(settings.steps),
                bisection: settings.bisection,
            },
        }
    }
}

/// What the CPU renderer marches through.
pub enum CpuScene<'a> {
    /// Only the active cells (`proposed`).
    Active(&'a ActiveCells),
    /// Every cell, densely at [`linear_index`] (`conventional`).
    Dense {
        /// The grid.
        grid: Grid,
        /// Every cell's Bernstein form.
        cells: &'a [BernsteinCell],
    },
}

impl CpuScene<'_> {
    fn grid(&self) -> &Grid {
        match self {
            CpuScene::Active(a) => a.grid(),
            CpuScene::Dense { grid, .. } => grid,
        }
    }
}

/// Renders `scene` with `settings` (its method must match the scene's kind).
pub fn render_cpu(scene: &CpuScene<'_>, camera: &Camera, settings: &RenderSettings) -> RenderOutput {
    let grid = *scene.grid();
    let dd = grid.diagonal() / f64::from(settings.steps);
    let solver = SegmentSolver::of(settings, &grid);
    let o = camera.eye - grid.min;
    debug_assert!(matches!(
        (settings.method, scene),
        (Method::Proposed | Method::Exact, CpuScene::Active(_)) | (Method::Conventional, CpuScene::Dense { .. })
    ));
    render_pixels(camera, settings, camera.all_pixels(), |d, keep| match scene {
        CpuScene::Active(active) => trace_active(active, o, d, keep, solver),
        CpuScene::Dense { cells, .. } => trace_dense(&grid, cells, o, d, keep, dd, settings.bisection),
    })
}

/// Pixels per side of the square tiles the CPU renderers trace in turn.
const TILE: usize = 8;

/// The image of `trace`'s hit (or none) along each pixel's ray direction
/// within the part of the ray that `settings.clip` keeps ([`Clip::span`]),
/// bands of [`TILE`] rows in parallel, tile by tile: colour, depth along the
/// view axis and normals, as the GPU writes them. Pixels outside `rect` show
/// the background untraced.
pub(crate) fn render_pixels(
    camera: &Camera,
    settings: &RenderSettings,
    rect: PixelRect,
    trace: impl Fn(DVec3, RaySpan) -> Option<PixelHit> + Sync,
) -> RenderOutput {
    render_traced(camera, settings, rect, Settles::NOTHING, |d, keep, _| {
        Traced::from(trace(d, keep))
    })
}

/// What a trace found along one pixel's ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Traced {
    /// The surface's first hit.
    pub hit: Option<PixelHit>,
    /// The colouring's quantity at the hit; NaN where none was asked or it has none.
    pub quantity: f32,
    /// The pixel's cap, where the trace settled it ([`CapState::Cap`]: no hit).
    pub cap: CapState,
}

impl From<Option<PixelHit>> for Traced {
    fn from(hit: Option<PixelHit>) -> Self {
        Self {
            hit,
            quantity: f32::NAN,
            cap: CapState::Open,
        }
    }
}

/// What a trace is asked beyond the hit, per ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Asked {
    /// The ray enters the kept region through a clip face inside the domain:
    /// settle its cap, from the side of f at that entry (where the trace
    /// knows it) or where the ray first meets an active cell (the cells
    /// before it hold no crossing, so f keeps one sign up to it).
    pub cap: bool,
    /// The colouring's quantity to find at the hit ([`ColorBy::is_mapped`]).
    pub quantity: Option<ColorBy>,
}

impl Asked {
    /// The hit alone.
    pub(crate) const HIT: Asked = Asked {
        cap: false,
        quantity: None,
    };
}

/// What a renderer's trace can settle itself: caps, and the colouring's
/// quantity at its hits.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Settles<'a> {
    /// The field's grid, where the trace settles caps.
    pub caps: Option<&'a Grid>,
    /// Whether the trace finds the curvature at its hits.
    pub curvature: bool,
    /// Whether the trace finds the second field's value at its hits.
    pub field: bool,
}

impl Settles<'_> {
    /// Nothing: the host's passes settle caps and colouring.
    pub(crate) const NOTHING: Settles<'static> = Settles {
        caps: None,
        curvature: false,
        field: false,
    };
}

/// [`render_pixels`] with a trace that may settle caps and find the
/// colouring's quantity itself (`settles`), recorded in
/// [`RenderOutput::caps`] and [`RenderOutput::quantities`]. The hits with a
/// quantity are coloured by it once every band is traced (the range may be
/// the frame's), so the trace leaves them unshaded.
pub(crate) fn render_traced(
    camera: &Camera,
    settings: &RenderSettings,
    rect: PixelRect,
    settles: Settles<'_>,
    trace: impl Fn(DVec3, RaySpan, Asked) -> Traced + Sync,
) -> RenderOutput {
    let clipped = settings.clip.is_active();
    let clip = settings.clip.seen_from(camera.eye);
    let frame = camera.frame();
    let rays = camera.pixel_rays();
    let light = settings.light_direction(&frame);
    let sh = settings.shading;
    let background = [sh.background[0], sh.background[1], sh.background[2]].map(to_srgb8);
    let mut out = RenderOutput::empty(
        camera.width,
        camera.height,
        [background[0], background[1], background[2], 255],
    );
    let faces = settles.caps.filter(|_| clipped).map(|grid| CapFaces::new(camera, grid));
    let cap_look = CapLook::new(camera, settings);
    let quantity = match sh.color_by {
        ColorBy::Curvature(_) if settles.curvature => Some(sh.color_by),
        ColorBy::Field if settles.field => Some(sh.color_by),
        _ => None,
    };
    let pixels = out.color.len();
    let mut caps = vec![CapState::Open; if faces.is_some() { pixels } else { 0 }];
    let w = camera.width as usize;
    let band = TILE * w;
    let bands: Vec<Band> = out
        .color
        .chunks_mut(band)
        .zip(out.depth.chunks_mut(band))
        .zip(out.normals.chunks_mut(band))
        .zip(chunks_or_none(&mut caps, band))
        .map(|(((color, depth), normals), caps)| Band {
            color,
            depth,
            normals,
            caps,
        })
        .collect();
    // Per band, the pixels with a quantity: coloured once it is mapped.
    let found: Vec<FoundHits> = bands
        .into_par_iter()
        .enumerate()
        .map(|(n, band)| {
            let mut found = FoundHits::default();
            let rows = (n * TILE) as u32..(n * TILE) as u32 + (band.color.len() / w) as u32;
            let rows = rows.start.max(rect.y.start)..rows.end.min(rect.y.end);
            // Tile by tile, so that neighbouring rays meet cells still in the cache.
            for x0 in (rect.x.start..rect.x.end).step_by(TILE) {
                for py in rows.clone() {
                    let row = (py as usize - n * TILE) * w;
                    for px in x0..(x0 + TILE as u32).min(rect.x.end) {
                        let d = rays.ray(px, py);
                        let keep = match clipped {
                            true => clip.span(d),
                            false => ClipSpan::WHOLE,
                        };
                        let asked = Asked {
                            cap: faces.is_some_and(|f| f.entry(camera.eye, d, &keep).is_some()),
                            quantity,
                        };
                        let traced = match keep.is_empty() {
                            true => Traced::from(None),
                            false => trace(d, (keep.near, keep.far), asked),
                        };
                        let at = row + px as usize;
                        if let Some(cap) = band.caps.get_mut(at) {
                            // A ray that enters no clip face in the domain shows no cap.
                            *cap = if asked.cap { traced.cap } else { CapState::NoCap };
                        }
                        if let (CapState::Cap, Some(normal)) = (traced.cap, keep.entered) {
                            (band.color[at], band.depth[at], band.normals[at]) = cap_look.pixel(d, keep.near, normal);
                            continue;
                        }
                        let Some(hit) = traced.hit else {
                            continue;
                        };
                        band.depth[at] = (hit.t * d.dot(frame.forward)) as f32;
                        let normal = hit.normal.as_vec3().to_array();
                        band.normals[at] = normal;
                        if quantity.is_some() && !traced.quantity.is_nan() {
                            // Coloured by its quantity below.
                            found.push(at, traced.quantity, normal, light, sh.ambient);
                            continue;
                        }
                        band.color[at] = lit_pixel(hit.normal, light, sh.ambient, sh.color);
                    }
                }
            }
            found
        })
        .collect();
    out.caps = caps;
    out.quantities = quantity.map(|of| {
        let found_bands = (out.color.chunks_mut(band))
            .zip(&found)
            .map(|(color, found)| FoundBand { color, found })
            .collect();
        let colored = color_bands(found_bands, camera, settings);
        HitQuantities::from_bands(of, found, band, pixels, colored)
    });
    out
}

/// One band of rows of a frame being traced; `caps` is empty where they are
/// not recorded.
struct Band<'a> {
    color: &'a mut [[u8; 4]],
    depth: &'a mut [f32],
    normals: &'a mut [[f32; 3]],
    caps: &'a mut [CapState],
}

/// `v` in chunks of `size`, or endless empty slices where `v` is empty.
fn chunks_or_none<T>(v: &mut [T], size: usize) -> Box<dyn Iterator<Item = &mut [T]> + '_> {
    match v.is_empty() {
        true => Box::new(std::iter::repeat_with(|| &mut [][..])),
        false => Box::new(v.chunks_mut(size)),
    }
}

/// The part (t_near, t_far) of a ray to search, from a clip ([`ClipSpan`]);
/// (0, +inf) for all of it.
pub type RaySpan = (f64, f64);

/// All of a ray.
pub const WHOLE_RAY: RaySpan = (0.0, f64::INFINITY);

/// The part of [t0, t1] ahead of the eye and in `keep`.
pub(crate) fn within(keep: RaySpan, t0: f64, t1: f64) -> (f64, f64) {
    (t0.max(0.0).max(keep.0), t1.min(keep.1))
}

/// The first hit of the ray o + t d (o relative to the grid's min corner)
/// with t in `keep` among the active cells, visiting cells front to back.
pub fn trace_active(
    active: &ActiveCells,
    o: DVec3,
    d: DVec3,
    keep: RaySpan,
    solver: SegmentSolver,
) -> Option<PixelHit> {
    let grid = active.grid();
    let mut found = None;
    visit_cells(grid, o, d, keep, |cell, t0, t1| {
        let Some(n) = active.find(cell) else { return false };
        let poly = &active.cells()[n];
        let lo = DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2])) * grid.h;
        let local = |t: f64| (o + d * t - lo) / grid.h;
        let hit = match solver {
            SegmentSolver::March { step, bisection } => {
                let overlap = crate::exact::FACE_OVERLAP_CELLS * grid.h.min_element();
                march_cell(|t| poly.eval(local(t)), t0, t1, step, bisection, overlap)
            }
            SegmentSolver::Exact { tolerance } => {
                // As the GPU draws it: the part of the ray in the cell's surface box.
                let Some(b) = poly.surface_box() else { return false };
                let (b0, b1) = ray_box(o, d, lo + b.lo() * grid.h, lo + b.hi() * grid.h);
                let (b0, b1) = (b0.max(t0), b1.min(t1));
                if b0.is_nan() || b1.is_nan() || b0 > b1 {
                    return false;
                }
                let overlap = crate::exact::FACE_OVERLAP_CELLS * grid.h.min_element();
                let (start, end) = (b0 - overlap, b1 + overlap);
                exact_segment(poly, local(start), local(end), tolerance).map(|s| start + s * (end - start))
            }
        };
        if let Some(t) = hit {
            let g = poly.gradient_local(local(t)) / grid.h;
            found = Some(PixelHit {
                t,
                normal: outward(g, d),
            });
            return true;
        }
        false
    });
    found
}

/// The first crossing along the segment from local point `p` to `q` of a cell,
/// as a fraction of the segment, to `tolerance` cells.
#[inline(always)]
pub(crate) fn exact_segment(poly: &BernsteinCell, p: DVec3, q: DVec3, tolerance: f64) -> Option<f64> {
    if !(p.is_finite() && q.is_finite()) {
        return None;
    }
    let g = crate::exact::segment_bernstein(&poly.to_f64(), p.to_array(), q.to_array());
    let length = (q - p).length().max(f64::MIN_POSITIVE);
    crate::exact::first_crossing(&g, tolerance / length)
}

/// The first hit of the ray with t in `keep` through the whole domain,
/// marching every cell.
pub fn trace_dense(
    grid: &Grid,
    cells: &[BernsteinCell],
    o: DVec3,
    d: DVec3,
    keep: RaySpan,
    dd: f64,
    bisection: u32,
) -> Option<PixelHit> {
    let (t0, t1) = ray_box(o, d, DVec3::ZERO, grid.h * grid.dims_f64());
    let (t0, t1) = within(keep, t0, t1);
    let at = |t: f64| {
        let p = (o + d * t) / grid.h;
        let cell = [0, 1, 2].map(|a| p[a].floor().clamp(0.0, f64::from(grid.dims[a] - 1)) as u32);
        let u = p - DVec3::new(f64::from(cell[0]), f64::from(cell[1]), f64::from(cell[2]));
        (&cells[linear_index(grid.dims, cell) as usize], u)
    };
    let t = march_segment(
        |t| {
            let (c, u) = at(t);
            c.eval(u)
        },
        t0,
        t1,
        dd,
        bisection,
    )?;
    let (c, u) = at(t);
    Some(PixelHit {
        t,
        normal: outward(c.gradient_local(u) / grid.h, d),
    })
}

/// -grad f / |grad f|; a vanishing gradient gives the normal facing the ray.
pub(crate) fn outward(grad: DVec3, d: DVec3) -> DVec3 {
    let n = -grad;
    if n.length() > 0.0 && n.is_finite() {
        n.normalize()
    } else {
        -d
    }
}

/// Calls `visit(cell, t_in, t_out)` for the cells along the ray inside the
/// domain with t in `keep`, front to back, until it returns true (3D DDA,
/// Amanatides & Woo).
pub fn visit_cells(grid: &Grid, o: DVec3, d: DVec3, keep: RaySpan, mut visit: impl FnMut([u32; 3], f64, f64) -> bool) {
    let size = grid.h * grid.dims_f64();
    let (t0, t1) = ray_box(o, d, DVec3::ZERO, size);
    let (t0, t1) = within(keep, t0, t1);
    if t0.is_nan() || t1.is_nan() || t0 >= t1 {
        return;
    }
    let start = (o + d * t0) / grid.h;
    let mut cell = [0, 1, 2].map(|a| start[a].floor().clamp(0.0, f64::from(grid.dims[a] - 1)) as i64);
    let step = [0, 1, 2].map(|a| if d[a] > 0.0 { 1i64 } else { -1 });
    let mut t_next = [0.0f64; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        if d[a] != 0.0 {
            let boundary = (cell[a] + i64::from(step[a] > 0)) as f64 * grid.h[a];
            t_next[a] = (boundary - o[a]) / d[a];
            t_delta[a] = grid.h[a] / d[a].abs();
        } else {
            t_next[a] = f64::INFINITY;
        }
    }
    let mut t = t0;
    let limit = grid.dims.iter().map(|&n| u64::from(n)).sum::<u64>() + 3;
    for _ in 0..limit {
        let a = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
            0
        } else if t_next[1] <= t_next[2] {
            1
        } else {
            2
        };
        let exit = t_next[a].min(t1);
        let c = cell.map(|v| v as u32);
        if visit(c, t, exit) || t_next[a] >= t1 {
            return;
        }
        t = exit;
        cell[a] += step[a];
        t_next[a] += t_delta[a];
        if cell[a] < 0 || cell[a] >= i64::from(grid.dims[a]) {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cellmarch_field::{ActiveSearch, NoProgress, Spline};
    use proptest::prelude::*;

    /// A random field on a grid of 6 x 5 x 7 cells that are not cubes.
    fn random_spline(seed: u64, offset: f32) -> Spline {
        let (min, max) = (DVec3::new(-1.0, -0.5, 0.0), DVec3::new(0.2, 0.5, 1.4));
        crate::test_fields::random_spline(seed, offset, [6, 5, 7], min, max)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// With a step far below the field's detail, marching only the active
        /// cells finds the same first crossing as marching the whole domain.
        #[test]
        fn active_cells_and_whole_domain_find_the_same_first_crossing(
            seed in 0u64..10_000,
            offset in -0.6f32..0.6,
            dir in proptest::array::uniform3(-1.0f64..1.0),
        ) {
            let spline = random_spline(seed, offset);
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            let cells = crate::dense_cells(&spline);
            let grid = *spline.grid();
            prop_assume!(DVec3::from_array(dir).length() > 0.1);
            let d = DVec3::from_array(dir).normalize();
            let size = grid.h * grid.dims_f64();
            let o = size * 0.5 - d * size.length();
            let dd = grid.h.min_element() / 400.0;
            let a = trace_active(&active, o, d, WHOLE_RAY, SegmentSolver::March { step: dd, bisection: 30 });
            let b = trace_dense(&grid, &cells, o, d, WHOLE_RAY, dd, 30);
            match (a, b) {
                (Some(a), Some(b)) => prop_assert!((a.t - b.t).abs() < 2.0 * dd, "{} vs {}", a.t, b.t),
                (None, None) => {}
                (a, b) => prop_assert!(false, "one method hit and the other not: {:?} {:?}", a, b),
            }
        }
    }

    #[test]
    fn random_fields_are_hit_by_most_central_rays() {
        let hits = (0..40u64)
            .filter(|&seed| {
                let spline = random_spline(seed, 0.0);
                let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
                let grid = spline.grid();
                let size = grid.h * grid.dims_f64();
                let d = DVec3::new(0.3, 0.2, 1.0).normalize();
                trace_active(
                    &active,
                    size * 0.5 - d * size.length(),
                    d,
                    WHOLE_RAY,
                    SegmentSolver::March {
                        step: 1e-3,
                        bisection: 10,
                    },
                )
                .is_some()
            })
            .count();
        assert!(
            hits > 30,
            "{hits} of 40 rays hit: the property test above would compare too few hits"
        );
    }

    #[test]
    fn dda_visits_the_cells_the_ray_crosses_in_order() {
        let grid = Grid::new([4, 4, 4], DVec3::ZERO, DVec3::splat(4.0)).unwrap();
        let mut seen = Vec::new();
        let o = DVec3::new(-1.0, 0.5, 0.5);
        let d = DVec3::new(1.0, 0.4, 0.0).normalize();
        visit_cells(&grid, o, d, WHOLE_RAY, |c, t0, t1| {
            assert!(t1 >= t0);
            let mid = (o + d * (0.5 * (t0 + t1))) / grid.h;
            assert_eq!(mid.floor().as_uvec3().to_array(), c, "the segment lies in the cell");
            seen.push(c);
            false
        });
        assert_eq!(seen.first(), Some(&[0, 0, 0]));
        assert_eq!(seen.last().map(|c| c[0]), Some(3));
        assert!(seen.windows(2).all(|w| w[0] != w[1]));
    }
}
