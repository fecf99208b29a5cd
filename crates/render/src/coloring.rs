//! Colouring a frame's hits by a quantity at the hit: the surface's curvature
//! from the field's analytic gradient and Hessian, or a second field's value,
//! through a colour map of the `colorous` crate, lit as the surface is.
//!
//! It runs on the host after any renderer has drawn the frame
//! ([`color_hits`]), from the renderer's quantities at its hits or from the
//! frame's depth (the hit on each pixel's ray), so every renderer colours
//! alike; the range and map come back as a [`Legend`]. The CPU traversal
//! colours its own hits the same way as it draws the frame (`color_bands`,
//! [`HitQuantities::colored`]).

use std::sync::OnceLock;

use cellmarch_field::{Derivatives, Spline};
use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::RenderError;
use crate::camera::Camera;
use crate::legend::Legend;
use crate::march::{from_srgb8, lit_pixel};
use crate::output::{ColoredHits, HitQuantities, RenderOutput};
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

/// [`surface_curvature`] from f's gradient `g` and Hessian `h` (f grows inwards).
pub fn curvature_of(g: DVec3, h: DMat3, kind: Curvature) -> Option<f64> {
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
        let adj_g = DVec3::new(
            h.y_axis.cross(h.z_axis).dot(g),
            h.z_axis.cross(h.x_axis).dot(g),
            h.x_axis.cross(h.y_axis).dot(g),
        );
        g.dot(adj_g) / (g2 * g2)
    };
    let value = match kind {
        Curvature::Mean => mean(),
        Curvature::Gaussian => gaussian(),
        Curvature::Max => {
            let m = mean();
            m.abs() + (m * m - gaussian()).max(0.0).sqrt()
        }
    };
    value.is_finite().then_some(value)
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
/// the same shading ([`HitQuantities::colored`]) is left as it is; where they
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
        if colored.shading == *shading && q.values.len() == output.depth.len() {
            // Coloured as asked.
            let legend = colored.legend.clone();
            q.colored = Some(colored);
            output.quantities = found;
            return Ok(Some(legend));
        }
        shade_as_surface(output, &q.values, camera, settings);
    }
    let Some((title, map)) = mapping(settings) else {
        output.quantities = found;
        return Ok(None);
    };
    let (values, from_renderer) = match found {
        // Found by the renderer in the hit's cell.
        Some(q) if q.of == shading.color_by && q.values.len() == output.depth.len() => (q.values, true),
        _ => (quantities(output, camera, shading.color_by, fields)?, false),
    };
    let range = (shading.color_range).unwrap_or_else(|| range_of_f32(&values, map.is_diverging()));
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
    output.quantities = from_renderer.then(|| HitQuantities {
        of: shading.color_by,
        values,
        colored: Some(ColoredHits {
            shading: *shading,
            legend: legend.clone(),
        }),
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

/// A renderer's hits coloured by the quantity it found at them, in bands of
/// rows ([`color_bands`]).
pub(crate) struct FoundBand<'a> {
    /// The band's colours and normals.
    pub color: &'a mut [[u8; 4]],
    pub normals: &'a [[f32; 3]],
    /// Its quantities (NaN where none).
    pub values: &'a [f32],
    /// The pixels in the band with a quantity, which the renderer left uncoloured.
    pub found: &'a [u32],
}

/// Colours the pixels `found` of each band by the quantity there as
/// `settings` map it (its range given, or the 2nd and 98th percentiles of
/// every band's values), lit with the normals; returns how, `None` where
/// `settings` map nothing.
pub(crate) fn color_bands(
    bands: Vec<FoundBand<'_>>,
    camera: &Camera,
    settings: &RenderSettings,
) -> Option<ColoredHits> {
    let (title, map) = mapping(settings)?;
    let range = settings.shading.color_range.unwrap_or_else(|| {
        let mut keys = Vec::with_capacity(bands.iter().map(|b| b.found.len()).sum());
        for b in &bands {
            keys.extend(b.found.iter().map(|&k| float_key(f64::from(b.values[k as usize]))));
        }
        range_of_keys(&mut keys, map.is_diverging())
    });
    let colors = HitColors::new(
        map,
        range,
        settings.light_direction(&camera.frame()),
        settings.shading.ambient,
    );
    bands.into_par_iter().for_each(|b| {
        for &k in b.found {
            let k = k as usize;
            b.color[k] = colors.color(b.values[k], b.normals[k]);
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
        // Clamped first, so that the cast rounds a value in 0..=last.
        let step = ((f64::from(v) - self.lo) * self.scale).clamp(0.0, self.last) + 0.5;
        let albedo = self.lookup[step as usize];
        lit_pixel(DVec3::from(normal.map(f64::from)), self.light, self.ambient, albedo)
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

/// The 2nd and 98th percentiles of the values (symmetric about 0 when
/// `symmetric`), widened where they coincide; (-1, 1) when there are none.
pub fn frame_range(values: &[Option<f64>], symmetric: bool) -> [f64; 2] {
    let mut keys: Vec<u64> = values.iter().flatten().map(|&v| float_key(v)).collect();
    range_of_keys(&mut keys, symmetric)
}

/// [`frame_range`] of the values `v` that are not NaN.
fn range_of_f32(v: &[f32], symmetric: bool) -> [f64; 2] {
    let mut keys: Vec<u64> = (v.par_iter().filter(|v| !v.is_nan()))
        .map(|&v| float_key(f64::from(v)))
        .collect();
    range_of_keys(&mut keys, symmetric)
}

/// [`frame_range`] of the values whose [`float_key`]s are `keys` (reordered).
fn range_of_keys(keys: &mut [u64], symmetric: bool) -> [f64; 2] {
    let [lo, hi] = percentile_keys(keys).map(|k| k.map(float_of_key));
    finish_range(lo, hi, symmetric)
}

/// The ranks of the 2nd and 98th percentiles among `n` values.
fn percentile_ranks(n: usize) -> [usize; 2] {
    let rank = |q: f64| (n.saturating_sub(1) as f64 * q).round() as usize;
    [rank(0.02), rank(0.98)]
}

/// The keys of the 2nd and 98th percentiles of `keys` (reordered), `None`
/// when there are none.
fn percentile_keys<K: Ord + Copy + Send>(keys: &mut [K]) -> [Option<K>; 2] {
    if keys.is_empty() {
        return [None, None];
    }
    let [k_lo, k_hi] = percentile_ranks(keys.len());
    // Each rank selected in its own copy, the two at once.
    let mut copy = keys.to_vec();
    let (lo, hi) = rayon::join(
        || *keys.select_nth_unstable(k_lo).1,
        || *copy.select_nth_unstable(k_hi).1,
    );
    [Some(lo), Some(hi)]
}

/// The range from the percentiles `lo` and `hi`: symmetric about 0 when
/// `symmetric`, widened where they coincide, (-1, 1) when there are none.
fn finish_range(lo: Option<f64>, hi: Option<f64>, symmetric: bool) -> [f64; 2] {
    let (Some(mut lo), Some(mut hi)) = (lo, hi) else {
        return [-1.0, 1.0];
    };
    if symmetric {
        let m = lo.abs().max(hi.abs());
        (lo, hi) = (-m, m);
    }
    if hi - lo <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let pad = 1e-3 * (1.0 + lo.abs());
        (lo, hi) = (lo - pad, hi + pad);
    }
    [lo, hi]
}

/// An integer ordered as `f64::total_cmp` orders the floats: integer
/// comparisons select faster than float ones.
fn float_key(v: f64) -> u64 {
    let bits = v.to_bits();
    // Negative floats order backwards: flip all their bits; positive ones
    // move above them.
    bits ^ (((bits as i64 >> 63) as u64) | 1 << 63)
}

/// The float of a [`float_key`].
fn float_of_key(k: u64) -> f64 {
    let bits = if k & 1 << 63 != 0 { k ^ 1 << 63 } else { !k };
    f64::from_bits(bits)
}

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
    fn frame_ranges_are_percentiles_symmetric_on_diverging_maps() {
        let v: Vec<Option<f64>> = (0..=100).map(|k| Some(f64::from(k))).chain([None]).collect();
        assert_eq!(frame_range(&v, false), [2.0, 98.0]);
        assert_eq!(frame_range(&v, true), [-98.0, 98.0]);
        let flat = [Some(2.0); 5];
        let [lo, hi] = frame_range(&flat, false);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(frame_range(&[None], false), [-1.0, 1.0]);
    }

    #[test]
    fn float_keys_order_as_the_floats_do() {
        let floats = [f64::NEG_INFINITY, -3.5, -1e-300, -0.0, 0.0, 1e-300, 2.0, f64::INFINITY];
        for pair in floats.windows(2) {
            assert!(float_key(pair[0]) < float_key(pair[1]), "{pair:?}");
        }
        for v in floats {
            assert_eq!(float_of_key(float_key(v)).to_bits(), v.to_bits());
        }
        let v: Vec<f32> = (0..=100).rev().map(|k| k as f32 - 50.0).chain([f32::NAN]).collect();
        assert_eq!(range_of_f32(&v, false), [-48.0, 48.0]);
        assert_eq!(range_of_f32(&[f32::NAN], true), [-1.0, 1.0]);
    }

    proptest::proptest! {
        /// The percentiles are those of the sorted keys.
        #[test]
        fn the_percentile_keys_are_the_sorted_ones(
            values in proptest::collection::vec(proptest::prop_oneof![
                proptest::num::f32::NORMAL | proptest::num::f32::SUBNORMAL | proptest::num::f32::ZERO | proptest::num::f32::INFINITE,
                proptest::strategy::Just(-0.01f32),
            ], 1..500),
        ) {
            let mut keys: Vec<u64> = values.iter().map(|&v| float_key(f64::from(v))).collect();
            let mut sorted = keys.clone();
            sorted.sort_unstable();
            let [k_lo, k_hi] = percentile_ranks(keys.len());
            proptest::prop_assert_eq!(percentile_keys(&mut keys), [Some(sorted[k_lo]), Some(sorted[k_hi])]);
        }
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
