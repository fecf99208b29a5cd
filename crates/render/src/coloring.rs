//! Colouring a frame's hits by a quantity at the hit: the surface's curvature
//! from the field's analytic gradient and Hessian, or a second field's value,
//! through a colour map of the `colorous` crate, lit as the surface is.
//!
//! It runs on the host after any renderer has drawn the frame
//! ([`color_hits`]), from the renderer's quantities at its hits or from the
//! frame's depth (the hit on each pixel's ray), so every renderer colours
//! alike; the range and map come back as a [`Legend`]. The CPU traversal
//! colours its own hits the same way as it draws the frame (`color_bands`,
//! [`crate::HitQuantities::colored`]).

use std::sync::OnceLock;

use cellmarch_field::{Derivatives, Spline};
use glam::{DMat3, DVec3, Mat3A, Vec3A};
use rayon::prelude::*;

use crate::RenderError;
use crate::camera::Camera;
use crate::legend::Legend;
use crate::march::{from_srgb8, light_factor, lit_pixel, lit_unit_by};
use crate::output::{ColoredHits, RenderOutput};
use crate::percentiles::{float_key, range_of_f32, range_of_parts};
use crate::settings::{ColorBy, Curvature, RenderSettings};

/// A colour map of the `colorous` crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ColorMap {
    /// Perceptually uniform, dark blue to yellow.
    Viridis,
    /// Perceptually uniform, black to light yellow through magenta.
    Magma,
    /// Perceptually uniform, black to pale yellow through red.
    Inferno,
    /// Perceptually uniform, blue to yellow through magenta.
    Plasma,
    /// Viridis for colour-vision deficiency.
    Cividis,
    /// Rainbow-like, perceptually improved.
    Turbo,
    /// Diverging: red (low) through white to blue (high).
    RedBlue,
    /// Diverging: purple through white to orange.
    PurpleOrange,
    /// Diverging: red through yellow to blue.
    Spectral,
}

impl ColorMap {
    /// Every map, as the command line names them.
    pub const ALL: [ColorMap; 9] = [
        Self::Viridis,
        Self::Magma,
        Self::Inferno,
        Self::Plasma,
        Self::Cividis,
        Self::Turbo,
        Self::RedBlue,
        Self::PurpleOrange,
        Self::Spectral,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Viridis => "viridis",
            Self::Magma => "magma",
            Self::Inferno => "inferno",
            Self::Plasma => "plasma",
            Self::Cividis => "cividis",
            Self::Turbo => "turbo",
            Self::RedBlue => "red-blue",
            Self::PurpleOrange => "purple-orange",
            Self::Spectral => "spectral",
        }
    }

    /// The map called `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Whether the map diverges from a neutral middle (ranges taken from a
    /// frame are then symmetric about 0).
    pub fn is_diverging(self) -> bool {
        matches!(self, Self::RedBlue | Self::PurpleOrange | Self::Spectral)
    }

    fn gradient(self) -> colorous::Gradient {
        match self {
            Self::Viridis => colorous::VIRIDIS,
            Self::Magma => colorous::MAGMA,
            Self::Inferno => colorous::INFERNO,
            Self::Plasma => colorous::PLASMA,
            Self::Cividis => colorous::CIVIDIS,
            Self::Turbo => colorous::TURBO,
            Self::RedBlue => colorous::RED_BLUE,
            Self::PurpleOrange => colorous::PURPLE_ORANGE,
            Self::Spectral => colorous::SPECTRAL,
        }
    }

    /// The 8-bit sRGB colour at `t` in 0..1 (clamped; NaN gives the low end).
    pub fn srgb8(self, t: f64) -> [u8; 3] {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let c = self.gradient().eval_continuous(t);
        [c.r, c.g, c.b]
    }

    /// The map's linear RGB at `LOOKUP_STEPS` evenly spaced points of 0..1,
    /// made once per map.
    fn linear_lookup(self) -> &'static [[f64; 3]] {
        static LOOKUPS: [OnceLock<Vec<[f64; 3]>>; ColorMap::ALL.len()] =
            [const { OnceLock::new() }; ColorMap::ALL.len()];
        let at = Self::ALL.iter().position(|&m| m == self).expect("every map is in ALL");
        LOOKUPS[at].get_or_init(|| {
            (0..LOOKUP_STEPS)
                .map(|k| self.srgb8(k as f64 / (LOOKUP_STEPS - 1) as f64).map(from_srgb8))
                .collect()
        })
    }
}

/// Points of a colour map looked up per pixel: finer than its 8-bit output.
const LOOKUP_STEPS: usize = 1024;

/// The curvature `kind` of the level set of `spline` through `x` (world
/// units; convex, as seen from where f < level, is positive), from the analytic
/// gradient and Hessian; `None` outside the field or where the gradient vanishes.
pub fn surface_curvature(spline: &Spline, x: DVec3, kind: Curvature) -> Option<f64> {
    let d = CellCache::new(spline).derivatives(x)?;
    curvature_of(d.gradient, d.hessian, kind)
}

/// The B-spline coefficients of the last few cells evaluated, so that
/// neighbouring pixels' hits in a cell fetch them once.
struct CellCache<'a> {
    spline: &'a Spline,
    cells: [Option<CachedCell>; CACHED_CELLS],
    next: usize,
}

/// A cell and its coefficients (`None` where not all are stored).
type CachedCell = ([u32; 3], Option<[f64; 27]>);

/// Cells a [`CellCache`] holds: a tile of 8x8 pixels meets a few.
const CACHED_CELLS: usize = 8;

impl<'a> CellCache<'a> {
    fn new(spline: &'a Spline) -> Self {
        Self {
            spline,
            cells: [None; CACHED_CELLS],
            next: 0,
        }
    }

    fn derivatives(&mut self, x: DVec3) -> Option<Derivatives> {
        let spline = self.spline;
        let (c, u) = self.cell_at(x)?;
        Some(spline.local_derivatives(c, u))
    }

    /// f at `x`.
    fn value(&mut self, x: DVec3) -> Option<f64> {
        let (c, u) = self.cell_at(x)?;
        Some(Spline::local_value(c, u))
    }

    /// The coefficients of `x`'s cell and its local point there.
    fn cell_at(&mut self, x: DVec3) -> Option<(&[f64; 27], DVec3)> {
        let (cell, u) = self.spline.grid().locate(x)?;
        let slot = match self.cells.iter().position(|c| c.is_some_and(|(c, _)| c == cell)) {
            Some(slot) => slot,
            None => {
                let slot = self.next;
                self.next = (self.next + 1) % CACHED_CELLS;
                self.cells[slot] = Some((cell, self.spline.cell_bspline(cell)));
                slot
            }
        };
        let (_, coefficients) = self.cells[slot].as_ref()?;
        Some((coefficients.as_ref()?, u))
    }
}

/// The curvature `kind` from f's gradient `g` and Hessian `h` (f grows
/// inwards), in the precision of their type: one body for both precisions.
macro_rules! curvature_from {
    ($g:expr, $h:expr, $kind:expr) => {{
        let (g, h) = ($g, $h);
        let g2 = g.length_squared();
        if g2.is_nan() || g2 <= 1e-24 || g2.is_infinite() {
            return None;
        }
        // Only the kind asked: a frame finds one at every hit.
        let mean = || {
            let trace = h.x_axis.x + h.y_axis.y + h.z_axis.z;
            // Goldman 2005, for F = -f (which grows outwards): H = div(n) / 2.
            -(g2 * trace - g.dot(h * g)) / (2.0 * g2 * g2.sqrt())
        };
        let gaussian = || {
            // g^T adj(H) g: the rows of the adjugate are cross products of the columns.
            let adj_g = g.with_x(h.y_axis.cross(h.z_axis).dot(g));
            let adj_g = adj_g.with_y(h.z_axis.cross(h.x_axis).dot(g));
            let adj_g = adj_g.with_z(h.x_axis.cross(h.y_axis).dot(g));
            g.dot(adj_g) / (g2 * g2)
        };
        let value = match $kind {
            Curvature::Mean => mean(),
            Curvature::Gaussian => gaussian(),
            Curvature::Max => {
                let m = mean();
                m.abs() + (m * m - gaussian()).max(0.0).sqrt()
            }
        };
        value.is_finite().then_some(value)
    }};
}

/// [`surface_curvature`] from f's gradient `g` and Hessian `h` (f grows inwards).
pub fn curvature_of(g: DVec3, h: DMat3, kind: Curvature) -> Option<f64> {
    curvature_from!(g, h, kind)
}

/// [`curvature_of`] in single precision, as the sparse traversals find it
/// at their hits (from single-precision derivatives).
#[inline]
pub(crate) fn curvature_of_f32(g: Vec3A, h: Mat3A, kind: Curvature) -> Option<f32> {
    curvature_from!(g, h, kind)
}

/// The fields a mapped colouring reads at the hits.
#[derive(Clone, Copy)]
pub struct HitFields<'a> {
    /// The field whose level the frame shows (curvature).
    pub shape: &'a Spline,
    /// The second field of [`ColorBy::Field`], on the same grid.
    pub values: Option<&'a Spline>,
}

/// The world position of pixel `n`'s hit, from its view-axis depth: its ray
/// unnormalized ([`crate::camera::PixelRays::linear`]) has unit view depth.
fn hit_point(camera: &Camera, rays: &crate::camera::LinearRays, n: usize, depth: f32) -> DVec3 {
    let w = camera.width as usize;
    let (px, py) = ((n % w) as f64 + 0.5, (n / w) as f64 + 0.5);
    camera.eye + (rays.base + rays.x * px + rays.y * py) * f64::from(depth)
}

/// Recolours the hit pixels of `output` (drawn with `camera`) by
/// `settings.shading.color_by` when it is mapped ([`ColorBy::is_mapped`]), lit
/// with the frame's normals; returns the legend, or `None` when the colouring
/// is not mapped. A hit where the quantity has no value (a vanishing gradient)
/// stays as the renderer drew it, as do the caps it drew. The quantity is the
/// renderer's where it found it ([`RenderOutput::quantities`]), else computed
/// here from the hits' depths. A frame whose hits are coloured already with
/// the same shading ([`crate::HitQuantities::colored`]) is left as it is; where they
/// are coloured otherwise, they are first shaded as the surface again.
pub fn color_hits(
    output: &mut RenderOutput,
    camera: &Camera,
    settings: &RenderSettings,
    fields: HitFields<'_>,
) -> Result<Option<Legend>, RenderError> {
    let shading = &settings.shading;
    let mut found = output.quantities.take();
    if let Some(q) = &mut found
        && let Some(colored) = q.colored.take()
    {
        if colored.shading == *shading && q.pixels() == output.depth.len() {
            // Coloured as asked.
            let legend = colored.legend.clone();
            q.colored = Some(colored);
            output.quantities = found;
            return Ok(Some(legend));
        }
        shade_as_surface(output, q.values(), camera, settings);
    }
    let Some((title, map)) = mapping(settings) else {
        output.quantities = found;
        return Ok(None);
    };
    // Found by the renderer in the hit's cell, or else here.
    let found = found.filter(|q| q.of == shading.color_by && q.pixels() == output.depth.len());
    let host_values;
    let values = match &found {
        Some(q) => q.values(),
        None => {
            host_values = quantities(output, camera, shading.color_by, fields)?;
            &host_values
        }
    };
    let range = (shading.color_range).unwrap_or_else(|| range_of_f32(values, map.is_diverging()));
    let colors = HitColors::new(map, range, settings.light_direction(&camera.frame()), shading.ambient);
    output
        .color
        .par_chunks_mut(MAP_CHUNK)
        .zip(values.par_chunks(MAP_CHUNK))
        .zip(output.normals.par_chunks(MAP_CHUNK))
        .for_each(|((pixels, values), normals)| {
            for ((pixel, &v), normal) in pixels.iter_mut().zip(values).zip(normals) {
                if !v.is_nan() {
                    *pixel = colors.color(v, *normal);
                }
            }
        });
    let legend = Legend { title, map, range };
    // The renderer's values stay with its frame; the host's are not kept.
    output.quantities = found.map(|mut q| {
        q.colored = Some(ColoredHits {
            shading: *shading,
            legend: legend.clone(),
        });
        q
    });
    Ok(Some(legend))
}

/// Shades the hits where `values` has a value as the surface, lit with the
/// frame's normals: undoes a colouring.
fn shade_as_surface(output: &mut RenderOutput, values: &[f32], camera: &Camera, settings: &RenderSettings) {
    let light = settings.light_direction(&camera.frame());
    let sh = &settings.shading;
    let (color, normals) = (&mut output.color, &output.normals);
    for ((pixel, &v), normal) in color.iter_mut().zip(values).zip(normals) {
        if !v.is_nan() {
            *pixel = lit_pixel(DVec3::from(normal.map(f64::from)), light, sh.ambient, sh.color);
        }
    }
}

/// The title and map of `settings`' colouring, where it is mapped.
fn mapping(settings: &RenderSettings) -> Option<(String, ColorMap)> {
    let shading = &settings.shading;
    match shading.color_by {
        ColorBy::Curvature(kind) => Some((curvature_title(kind), shading.color_map.unwrap_or(ColorMap::RedBlue))),
        ColorBy::Field => Some(("field".to_string(), shading.color_map.unwrap_or(ColorMap::Viridis))),
        ColorBy::Surface | ColorBy::Work => None,
    }
}

/// The hits of a band of rows a renderer left for its colouring to colour:
/// their quantities apart, which the range reads alone, and their pixels and
/// light factors, so that the colouring reads them in turn rather than
/// gathered from the frame.
#[derive(Debug, Clone, Default)]
pub(crate) struct FoundHits {
    pub values: Vec<f32>,
    pub hits: Vec<FoundHit>,
}

/// A hit of [`FoundHits`]: its pixel in its band and its light factor
/// ([`hit_light`] of the normal the frame keeps).
#[derive(Debug, Clone, Copy)]
pub(crate) struct FoundHit {
    pub at: u32,
    pub light: f32,
}

impl FoundHits {
    /// Lists the hit at pixel `at` of the band, of quantity `value` and
    /// normal `normal` (as the frame keeps it), lit from `light` with `ambient`.
    #[inline(always)]
    pub(crate) fn push(&mut self, at: usize, value: f32, normal: [f32; 3], light: DVec3, ambient: f64) {
        self.values.push(value);
        self.hits.push(FoundHit {
            at: at as u32,
            light: hit_light(normal, light, ambient),
        });
    }

    /// The hits listed, each with its quantity.
    pub(crate) fn iter(&self) -> impl Iterator<Item = (&FoundHit, f32)> {
        self.hits.iter().zip(self.values.iter().copied())
    }
}

/// The light factor ([`light_factor`]) of a frame's `normal`, in single
/// precision as [`FoundHit`] keeps it, for the host's colouring and the
/// renderer's alike.
#[inline(always)]
fn hit_light(normal: [f32; 3], light: DVec3, ambient: f64) -> f32 {
    light_factor(DVec3::from(normal.map(f64::from)), light, ambient) as f32
}

/// A renderer's hits coloured by the quantity it found at them, in bands of
/// rows ([`color_bands`]).
pub(crate) struct FoundBand<'a> {
    /// The band's colours.
    pub color: &'a mut [[u8; 4]],
    /// The hits in the band with a quantity, which the renderer left uncoloured.
    pub found: &'a FoundHits,
}

/// Colours the hits `found` of each band by the quantity there as `settings`
/// map it (its range given, or the 2nd and 98th percentiles of every band's
/// values), lit as the surface; returns how, `None` where `settings` map
/// nothing.
pub(crate) fn color_bands(
    bands: Vec<FoundBand<'_>>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<ColoredHits> {
    let (title, map) = mapping(settings)?;
    let range = settings.shading.color_range.unwrap_or_else(|| {
        let parts: Vec<&[f32]> = bands.iter().map(|b| &b.found.values[..]).collect();
        range_of_parts(&parts, |&v| float_key(f64::from(v)), map.is_diverging())
    });
    let colors = HitColors::new(
        map,
        range,
        settings.light_direction(&camera.frame()),
        settings.shading.ambient,
    );
    bands.into_par_iter().for_each(|b| {
        for (hit, v) in b.found.iter() {
            b.color[hit.at as usize] = colors.lit(v, hit.light);
        }
    });
    Some(ColoredHits {
        shading: settings.shading,
        legend: Legend { title, map, range },
    })
}

/// A colour map's lit colours of values in a range.
struct HitColors {
    lookup: &'static [[f64; 3]],
    /// The lookup step of a value: (v - lo) * scale, clamped to 0..=last.
    lo: f64,
    scale: f64,
    last: f64,
    light: DVec3,
    ambient: f64,
}

impl HitColors {
    fn new(map: ColorMap, range: [f64; 2], light: DVec3, ambient: f64) -> Self {
        let last = (LOOKUP_STEPS - 1) as f64;
        Self {
            lookup: map.linear_lookup(),
            lo: range[0],
            scale: last / (range[1] - range[0]),
            last,
            light,
            ambient,
        }
    }

    /// The colour of value `v` (not NaN) lit on a surface of `normal`.
    #[inline(always)]
    fn color(&self, v: f32, normal: [f32; 3]) -> [u8; 4] {
        self.lit(v, hit_light(normal, self.light, self.ambient))
    }

    /// The colour of value `v` (not NaN) lit by the light factor `k`
    /// ([`hit_light`]).
    #[inline(always)]
    fn lit(&self, v: f32, k: f32) -> [u8; 4] {
        // Clamped first, so that the cast rounds a value in 0..=last.
        let step = ((f64::from(v) - self.lo) * self.scale).clamp(0.0, self.last) + 0.5;
        // The map's linear colours are in [0, 1].
        lit_unit_by(f64::from(k), self.lookup[step as u32 as usize])
    }
}

fn curvature_title(kind: Curvature) -> String {
    match kind {
        Curvature::Mean => "mean curvature".into(),
        Curvature::Gaussian => "Gaussian curvature".into(),
        Curvature::Max => "max |principal curvature|".into(),
    }
}

/// The colouring's quantity at each pixel's hit, computed from the field at
/// the hit point (in f32); `None` where nothing is hit and on the caps a
/// renderer drew.
pub fn hit_values(
    output: &RenderOutput,
    camera: &Camera,
    color_by: ColorBy,
    fields: HitFields<'_>,
) -> Result<Vec<Option<f64>>, RenderError> {
    let values = quantities(output, camera, color_by, fields)?;
    Ok(values
        .into_iter()
        .map(|v| (!v.is_nan()).then_some(f64::from(v)))
        .collect())
}

/// [`hit_values`] with NaN for `None` (and for the caps a renderer drew): the
/// hit pixels of each 8x8 tile in turn, so that a tile's hits in a cell fetch
/// its coefficients once.
fn quantities(
    output: &RenderOutput,
    camera: &Camera,
    color_by: ColorBy,
    fields: HitFields<'_>,
) -> Result<Vec<f32>, RenderError> {
    let values = match (color_by, fields.values) {
        (ColorBy::Field, None) => {
            return Err(RenderError::BadSetting {
                what: "--color-by field",
                message: "no second field was given to colour by".into(),
            });
        }
        (ColorBy::Field, Some(v)) => v,
        _ => fields.shape,
    };
    let grid = values.grid();
    let (lo, hi) = (grid.min, grid.max());
    let rays = camera.pixel_rays().linear();
    let w = camera.width as usize;
    let band = QUANTITY_TILE * w;
    let quantity = |cache: &mut CellCache, x: DVec3| match color_by {
        ColorBy::Curvature(kind) => cache
            .derivatives(x)
            .and_then(|d| curvature_of(d.gradient, d.hessian, kind)),
        _ => cache.value(x).filter(|v| v.is_finite()),
    };
    let mut out = vec![f32::NAN; output.depth.len()];
    out.par_chunks_mut(band)
        .zip(output.depth.par_chunks(band))
        .enumerate()
        .for_each(|(n, (out, depths))| {
            let mut cache = CellCache::new(values);
            let rows = depths.len() / w;
            for x0 in (0..w).step_by(QUANTITY_TILE) {
                for row in 0..rows {
                    for k in row * w + x0..row * w + (x0 + QUANTITY_TILE).min(w) {
                        let depth = depths[k];
                        if !depth.is_finite() || output.is_cap(n * band + k) {
                            continue;
                        }
                        // A hit on the domain's face may round just outside it.
                        let x = hit_point(camera, &rays, n * band + k, depth).clamp(lo, hi);
                        if let Some(v) = quantity(&mut cache, x) {
                            out[k] = v as f32;
                        }
                    }
                }
            }
        });
    Ok(out)
}

/// Pixels per side of the tiles [`quantities`] visits in turn.
const QUANTITY_TILE: usize = 8;

/// Pixels per parallel task of [`color_hits`]' mapping.
const MAP_CHUNK: usize = 16 * 1024;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_ball_has_mean_curvature_one_over_r_and_gaussian_one_over_r_squared() {
        // f = r - |x| near x = (r, 0, 0): g = -x/|x|, H = -(I - n n^T) / r.
        let r = 0.8;
        let n = DVec3::new(0.6, 0.0, 0.8);
        let g = -n;
        let h = -(DMat3::IDENTITY - DMat3::from_cols(n * n.x, n * n.y, n * n.z)) / r;
        let mean = curvature_of(g, h, Curvature::Mean).unwrap();
        let gauss = curvature_of(g, h, Curvature::Gaussian).unwrap();
        let max = curvature_of(g * 3.0, h * 3.0, Curvature::Max).unwrap();
        assert!((mean - 1.0 / r).abs() < 1e-12, "{mean}");
        assert!((gauss - 1.0 / (r * r)).abs() < 1e-12, "{gauss}");
        assert!((max - 1.0 / r).abs() < 1e-12, "scale-free: {max}");
    }

    #[test]
    fn a_saddle_has_negative_gaussian_curvature() {
        // f = y - (x^2 - z^2) / 2 at the origin: principal curvatures +-1.
        let g = DVec3::Y;
        let h = DMat3::from_diagonal(DVec3::new(-1.0, 0.0, 1.0));
        assert!((curvature_of(g, h, Curvature::Gaussian).unwrap() + 1.0).abs() < 1e-12);
        assert!(curvature_of(g, h, Curvature::Mean).unwrap().abs() < 1e-12);
        assert!((curvature_of(g, h, Curvature::Max).unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(curvature_of(DVec3::ZERO, h, Curvature::Mean), None);
    }

    #[test]
    fn the_single_precision_curvature_is_the_double_one() {
        // A ball of radius 0.8 and a saddle, as in the tests above, and a
        // general point: every kind agrees to f32's precision.
        let n = DVec3::new(0.6, 0.0, 0.8);
        let ball = (
            -n,
            -(DMat3::IDENTITY - DMat3::from_cols(n * n.x, n * n.y, n * n.z)) / 0.8,
        );
        let saddle = (DVec3::Y, DMat3::from_diagonal(DVec3::new(-1.0, 0.0, 1.0)));
        let general = (
            DVec3::new(0.3, -1.2, 0.5),
            DMat3::from_cols_array(&[0.7, 0.2, -0.1, 0.2, -0.4, 0.3, -0.1, 0.3, 1.1]),
        );
        for (g, h) in [ball, saddle, general] {
            for kind in [Curvature::Mean, Curvature::Gaussian, Curvature::Max] {
                let double = curvature_of(g, h, kind).expect("a curvature");
                let single = curvature_of_f32(g.as_vec3a(), Mat3A::from(h.as_mat3()), kind).expect("a curvature");
                assert!(
                    (f64::from(single) - double).abs() <= 1e-6 * (1.0 + double.abs()),
                    "{kind:?}: {single} {double}"
                );
            }
        }
        assert_eq!(curvature_of_f32(Vec3A::ZERO, Mat3A::IDENTITY, Curvature::Mean), None);
    }

    #[test]
    fn colour_maps_have_their_names_and_ends() {
        for m in ColorMap::ALL {
            assert_eq!(ColorMap::from_name(m.name()), Some(m));
        }
        assert_ne!(ColorMap::Viridis.srgb8(0.0), ColorMap::Viridis.srgb8(1.0));
        assert_eq!(ColorMap::Viridis.srgb8(f64::NAN), ColorMap::Viridis.srgb8(0.0));
        assert_eq!(ColorMap::Viridis.srgb8(7.0), ColorMap::Viridis.srgb8(1.0));
    }
}
