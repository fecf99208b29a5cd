//! Clipping: up to [`MAX_CLIP_PLANES`] half-spaces n . x <= d and a box, whose
//! intersection (convex) is the part of space that is drawn. Every renderer
//! clips each ray to the one interval it has in that region before it seeks a
//! root ([`Clip::span`], `clip_span` in `shaders/common.wgsl`), and the cut
//! faces are shown: where a ray enters the region through a clip plane inside
//! the solid (f >= 0 there), the pixel shows the plane, flat in the cap colour,
//! at that depth. The sparse traversals settle that themselves where their
//! cells are complete ([`RenderOutput::caps`]); [`cap_cuts`] settles the rest.

use glam::DVec3;
use rayon::prelude::*;

use crate::RenderError;
use crate::camera::Camera;
use crate::march::lit_pixel;
use crate::output::{CapState, RenderOutput};
use crate::settings::RenderSettings;
use cellmarch_field::Spline;

/// Most clip planes besides the clip box.
pub const MAX_CLIP_PLANES: usize = 6;
/// Most half-spaces of a clip: its planes and the box's six faces (the GPU's
/// uniform array holds this many).
pub const MAX_HALF_SPACES: usize = MAX_CLIP_PLANES + 6;

/// The half-space normal . x <= offset (world units) that a clip keeps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClipPlane {
    /// The plane's normal, pointing out of the kept side.
    pub normal: DVec3,
    /// The plane's offset: it is normal . x = offset.
    pub offset: f64,
}

impl ClipPlane {
    /// The same half-space with a unit normal (its offset then a distance from
    /// the origin); an error naming `--clip` for a zero or non-finite normal or
    /// a non-finite offset.
    pub fn normalized(self) -> Result<Self, RenderError> {
        let length = self.normal.length();
        if !(self.normal.is_finite() && length > 0.0 && length.is_finite() && self.offset.is_finite()) {
            return Err(RenderError::BadSetting {
                what: "--clip",
                message: format!(
                    "{},{},{},{}; expected a finite, non-zero normal nx,ny,nz and a finite offset d",
                    self.normal.x, self.normal.y, self.normal.z, self.offset
                ),
            });
        }
        Ok(Self {
            normal: self.normal / length,
            offset: self.offset / length,
        })
    }
}

/// The part of one ray o + t d (t >= 0) that a clip keeps: [near, far], empty
/// where near > far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipSpan {
    /// Where the ray enters the kept region (0 where the eye is in it).
    pub near: f64,
    /// Where it leaves it (+inf where it does not).
    pub far: f64,
    /// The unit normal of the clip face through which the ray enters, pointing
    /// back towards the eye; `None` where it starts in the region.
    pub entered: Option<DVec3>,
}

impl ClipSpan {
    /// All of a ray: no clip.
    pub const WHOLE: ClipSpan = ClipSpan {
        near: 0.0,
        far: f64::INFINITY,
        entered: None,
    };

    /// Whether the ray keeps any of its length.
    pub fn is_empty(&self) -> bool {
        self.near.is_nan() || self.far.is_nan() || self.near > self.far
    }
}

/// What is drawn: the intersection of the clip planes and the clip box;
/// everything when both are absent ([`Clip::default`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clip {
    planes: [ClipPlane; MAX_CLIP_PLANES],
    count: usize,
    bounds: Option<[DVec3; 2]>,
    /// Linear RGB of the caps, the cut faces through the solid.
    pub cap_color: [f64; 3],
}

impl Default for Clip {
    fn default() -> Self {
        Self {
            planes: [ClipPlane::default(); MAX_CLIP_PLANES],
            count: 0,
            bounds: None,
            cap_color: [0.55, 0.62, 0.72],
        }
    }
}

impl Clip {
    /// The clip keeping `planes` (at most [`MAX_CLIP_PLANES`]) and the box
    /// `bounds` (min, max corners, world units); errors name `--clip` or
    /// `--clip-box` and what was expected.
    pub fn new(planes: &[ClipPlane], bounds: Option<[DVec3; 2]>) -> Result<Self, RenderError> {
        if planes.len() > MAX_CLIP_PLANES {
            return Err(RenderError::BadSetting {
                what: "--clip",
                message: format!("{} planes; expected at most {MAX_CLIP_PLANES}", planes.len()),
            });
        }
        if let Some([lo, hi]) = bounds
            && !(lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all())
        {
            return Err(RenderError::BadSetting {
                what: "--clip-box",
                message: format!(
                    "{},{},{},{},{},{}; expected finite min x,y,z below max x,y,z",
                    lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                ),
            });
        }
        let mut clip = Self {
            bounds,
            count: planes.len(),
            ..Self::default()
        };
        for (slot, plane) in clip.planes.iter_mut().zip(planes) {
            *slot = plane.normalized()?;
        }
        Ok(clip)
    }

    /// The clip planes, unit normals.
    pub fn planes(&self) -> &[ClipPlane] {
        &self.planes[..self.count]
    }

    /// The clip box (min, max corners).
    pub fn bounds(&self) -> Option<[DVec3; 2]> {
        self.bounds
    }

    /// Whether anything is clipped away.
    pub fn is_active(&self) -> bool {
        self.count > 0 || self.bounds.is_some()
    }

    /// Every half-space the clip keeps: its planes, then the box's faces.
    pub fn half_spaces(&self) -> impl Iterator<Item = ClipPlane> + '_ {
        let faces = self.bounds.into_iter().flat_map(|[lo, hi]| {
            (0..3).flat_map(move |axis| {
                let n = DVec3::AXES[axis];
                [
                    ClipPlane {
                        normal: n,
                        offset: hi[axis],
                    },
                    ClipPlane {
                        normal: -n,
                        offset: -lo[axis],
                    },
                ]
            })
        });
        self.planes().iter().copied().chain(faces)
    }

    /// The kept part of the ray from `eye` along the unit direction `d`.
    pub fn span(&self, eye: DVec3, d: DVec3) -> ClipSpan {
        self.seen_from(eye).span(d)
    }

    /// The clip's half-spaces relative to `eye`, for the spans of many rays
    /// from it.
    pub fn seen_from(&self, eye: DVec3) -> EyeClip {
        let mut clip = EyeClip {
            planes: [(DVec3::ZERO, 0.0); MAX_HALF_SPACES],
            count: 0,
        };
        for (slot, plane) in clip.planes.iter_mut().zip(self.half_spaces()) {
            *slot = (plane.normal, plane.offset - plane.normal.dot(eye));
            clip.count += 1;
        }
        clip
    }
}

/// A clip's half-spaces relative to an eye ([`Clip::seen_from`]): (n, e)
/// keeps eye + x with n . x <= e, as the shaders get them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EyeClip {
    planes: [(DVec3, f64); MAX_HALF_SPACES],
    count: usize,
}

impl EyeClip {
    /// The half-spaces (n, e).
    pub fn half_spaces(&self) -> &[(DVec3, f64)] {
        &self.planes[..self.count]
    }

    /// The kept part of the ray from the eye along the unit direction `d`
    /// (`clip_span` of `shaders/common.wgsl`).
    pub fn span(&self, d: DVec3) -> ClipSpan {
        let mut span = ClipSpan::WHOLE;
        for &(normal, room) in &self.planes[..self.count] {
            let along = normal.dot(d);
            if along > 0.0 {
                span.far = span.far.min(room / along);
            } else if along < 0.0 {
                let t = room / along;
                if t > span.near {
                    span.near = t;
                    span.entered = Some(normal);
                }
            } else if room < 0.0 {
                span.far = f64::NEG_INFINITY;
            }
        }
        span
    }
}

/// Draws the caps of `settings.clip` into `output` (drawn with `camera`):
/// each pixel whose ray enters the kept region through a clip face at a point
/// inside `shape`'s domain where f >= 0 (inside the solid, the renderers'
/// side of a crossing; [`Spline::is_inside`], also beyond a band-limited
/// field's stored band) shows that face: depth there, the face's normal, the
/// cap colour lit as the surface is. Pixels whose cap the renderer settled
/// itself ([`RenderOutput::caps`]) are left as they are. Returns the number of
/// cap pixels drawn.
///
/// Tiles of `CAP_TILE` (8) pixels square whose corner rays enter through one
/// face are decided at once where the face's part under them lies beyond the
/// field's stored band ([`Spline::side_of_box`]): the region where one face is
/// the entry is convex in the image, and the tile's entry points lie in the
/// hull of its corners'.
pub fn cap_cuts(output: &mut RenderOutput, camera: &Camera, settings: &RenderSettings, shape: &Spline) -> usize {
    if !settings.clip.is_active() {
        return 0;
    }
    let grid = shape.grid();
    let caps = Caps::new(camera, settings, shape);
    // Only the pixels whose rays can meet the domain.
    let rect = camera.box_pixels(grid.min, grid.max());
    let w = camera.width as usize;
    let band = CAP_TILE * w;
    // Only a full record of the frame's pixels counts.
    let full_record = output.caps.len() == output.depth.len();
    output
        .color
        .par_chunks_mut(band)
        .zip(output.depth.par_chunks_mut(band))
        .zip(output.normals.par_chunks_mut(band))
        .enumerate()
        .map(|(n, ((color, depth), normals))| {
            let top = (n * CAP_TILE) as u32;
            let rows = top.max(rect.y.start)..(top + (color.len() / w) as u32).min(rect.y.end);
            let start = n * band;
            let settled = match full_record {
                true => &output.caps[start..start + color.len()],
                false => &[][..],
            };
            let mut pixels = CapPixels {
                color,
                depth,
                normals,
                settled,
                top,
                width: w,
            };
            (rect.x.start..rect.x.end)
                .step_by(CAP_TILE)
                .map(|x0| {
                    let cols = x0..(x0 + CAP_TILE as u32).min(rect.x.end);
                    caps.tile(&mut pixels, cols, rows.clone())
                })
                .sum::<usize>()
        })
        .sum()
}

/// Where a ray can show a cap: its entry into the kept region through a clip
/// face, inside the field's domain.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CapFaces {
    domain: [DVec3; 2],
    /// How far outside the domain an entry point may round.
    slack: f64,
}

impl CapFaces {
    pub(crate) fn new(camera: &Camera, grid: &cellmarch_field::Grid) -> Self {
        Self {
            domain: [grid.min, grid.max()],
            slack: 1e-9 * (grid.diagonal() + (camera.eye - grid.min).length()),
        }
    }

    /// The point where the ray from `eye` along `d` with clip span `span`
    /// enters the kept region through a clip face inside the domain. A point
    /// within the slack outside is taken as on the domain's face (a clip face
    /// on the domain's own rounds to either side).
    pub(crate) fn entry(&self, eye: DVec3, d: DVec3, span: &ClipSpan) -> Option<DVec3> {
        span.entered?;
        if span.is_empty() {
            return None;
        }
        let x = eye + d * span.near;
        let [lo, hi] = self.domain;
        let inside = x.cmpge(lo - self.slack).all() && x.cmple(hi + self.slack).all();
        inside.then(|| x.clamp(lo, hi))
    }
}

/// How cap pixels look: the cap colour lit as the surface is.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CapLook {
    forward: DVec3,
    light: DVec3,
    ambient: f64,
    color: [f64; 3],
}

impl CapLook {
    pub(crate) fn new(camera: &Camera, settings: &RenderSettings) -> Self {
        let frame = camera.frame();
        Self {
            forward: frame.forward,
            light: settings.light_direction(&frame),
            ambient: settings.shading.ambient,
            color: settings.clip.cap_color,
        }
    }

    /// The colour, view-axis depth and normal of the cap pixel whose ray `d`
    /// enters through the face of normal `normal` at distance `t`.
    pub(crate) fn pixel(&self, d: DVec3, t: f64, normal: DVec3) -> ([u8; 4], f32, [f32; 3]) {
        (
            lit_pixel(normal, self.light, self.ambient, self.color),
            (t * d.dot(self.forward)) as f32,
            normal.as_vec3().to_array(),
        )
    }
}

/// Pixels per side of the tiles [`cap_cuts`] decides at once.
const CAP_TILE: usize = 8;

/// What every cap pixel needs.
struct Caps<'a> {
    camera: &'a Camera,
    rays: crate::camera::PixelRays,
    seen: EyeClip,
    look: CapLook,
    faces: CapFaces,
    shape: &'a Spline,
}

/// One band of rows of the frame.
struct CapPixels<'a> {
    color: &'a mut [[u8; 4]],
    depth: &'a mut [f32],
    normals: &'a mut [[f32; 3]],
    /// What the renderer settled (empty: nothing).
    settled: &'a [CapState],
    top: u32,
    width: usize,
}

impl CapPixels<'_> {
    /// Whether every pixel of the tile was settled by the renderer.
    fn all_settled(&self, cols: &std::ops::Range<u32>, rows: &std::ops::Range<u32>) -> bool {
        !self.settled.is_empty()
            && rows.clone().all(|py| {
                let row = (py - self.top) as usize * self.width;
                self.settled[row + cols.start as usize..row + cols.end as usize]
                    .iter()
                    .all(|&c| c != CapState::Open)
            })
    }

    fn is_settled(&self, at: usize) -> bool {
        self.settled.get(at).is_some_and(|&c| c != CapState::Open)
    }
}

/// How a tile's pixels are decided.
#[derive(Clone, Copy, PartialEq)]
enum TileSide {
    /// None is a cap: the face under the tile is outside the solid.
    Outside,
    /// Every pixel entering through the face is a cap.
    Inside,
    /// Each pixel by the field at its entry point.
    EachPixel,
}

impl<'a> Caps<'a> {
    fn new(camera: &'a Camera, settings: &RenderSettings, shape: &'a Spline) -> Self {
        Self {
            camera,
            rays: camera.pixel_rays(),
            seen: settings.clip.seen_from(camera.eye),
            look: CapLook::new(camera, settings),
            faces: CapFaces::new(camera, shape.grid()),
            shape,
        }
    }

    /// Where the ray of pixel (px, py) enters the kept region through a clip
    /// face inside the domain ([`CapFaces::entry`]): (ray, distance, face
    /// normal, point).
    fn entry(&self, px: u32, py: u32) -> Option<(DVec3, f64, DVec3, DVec3)> {
        let d = self.rays.ray(px, py);
        let span = self.seen.span(d);
        let x = self.faces.entry(self.camera.eye, d, &span)?;
        Some((d, span.near, span.entered?, x))
    }

    /// How the tile's pixels are decided, from its corners' rays.
    fn tile_side(&self, cols: &std::ops::Range<u32>, rows: &std::ops::Range<u32>) -> TileSide {
        let corners = [
            (cols.start, rows.start),
            (cols.end - 1, rows.start),
            (cols.start, rows.end - 1),
            (cols.end - 1, rows.end - 1),
        ];
        let mut face = None;
        let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
        for (px, py) in corners {
            let d = self.rays.ray(px, py);
            let span = self.seen.span(d);
            match span.entered {
                Some(n) if !span.is_empty() && face.is_none_or(|f| f == n) => face = Some(n),
                _ => return TileSide::EachPixel,
            }
            let x = self.camera.eye + d * span.near;
            (lo, hi) = (lo.min(x), hi.max(x));
        }
        match self.shape.side_of_box(lo, hi) {
            Some(true) => TileSide::Inside,
            Some(false) => TileSide::Outside,
            None => TileSide::EachPixel,
        }
    }

    /// Draws the caps of one tile; returns how many.
    fn tile(&self, pixels: &mut CapPixels<'_>, cols: std::ops::Range<u32>, rows: std::ops::Range<u32>) -> usize {
        if cols.is_empty() || rows.is_empty() || pixels.all_settled(&cols, &rows) {
            return 0;
        }
        let side = self.tile_side(&cols, &rows);
        if side == TileSide::Outside {
            return 0;
        }
        let mut caps = 0;
        for py in rows {
            let mut inside = self.shape.inside_cursor();
            for px in cols.clone() {
                let at = (py - pixels.top) as usize * pixels.width + px as usize;
                if pixels.is_settled(at) {
                    continue;
                }
                let Some((d, t, normal, x)) = self.entry(px, py) else {
                    continue;
                };
                if side == TileSide::EachPixel && inside.is_inside(x) != Some(true) {
                    continue;
                }
                (pixels.color[at], pixels.depth[at], pixels.normals[at]) = self.look.pixel(d, t, normal);
                caps += 1;
            }
        }
        caps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(n: [f64; 3], d: f64) -> ClipPlane {
        ClipPlane {
            normal: DVec3::from_array(n),
            offset: d,
        }
    }

    #[test]
    fn a_ray_keeps_the_part_inside_every_half_space() {
        let clip = Clip::new(&[plane([0.0, 0.0, 2.0], 1.0)], Some([DVec3::splat(-1.0), DVec3::ONE])).unwrap();
        assert_eq!(clip.planes()[0], plane([0.0, 0.0, 1.0], 0.5), "normalized");
        assert_eq!(clip.half_spaces().count(), 7);
        // Down the z axis from z = 5: enters through z = 0.5 (the plane), leaves through z = -1.
        let s = clip.span(DVec3::new(0.0, 0.0, 5.0), DVec3::NEG_Z);
        assert_eq!((s.near, s.far, s.entered), (4.5, 6.0, Some(DVec3::Z)));
        // Along x at z = 0: the box's faces x = -1 and x = 1.
        let s = clip.span(DVec3::new(-3.0, 0.0, 0.0), DVec3::X);
        assert_eq!((s.near, s.far, s.entered), (2.0, 4.0, Some(DVec3::NEG_X)));
        // Parallel to the plane above it: nothing.
        assert!(clip.span(DVec3::new(-3.0, 0.0, 0.7), DVec3::X).is_empty());
        // From inside: all of it up to the exit, no entry face.
        let s = clip.span(DVec3::ZERO, DVec3::Y);
        assert_eq!((s.near, s.far, s.entered), (0.0, 1.0, None));
        // Away from the region: empty.
        assert!(clip.span(DVec3::new(0.0, 0.0, 5.0), DVec3::Z).is_empty());
    }

    /// The tiles decided at once give the caps of the field at each pixel's
    /// entry point, with two planes and a box over the holey sphere (caps
    /// near the band) and the ball (caps far inside it too).
    #[test]
    fn tiled_caps_are_the_caps_of_each_pixel() {
        use cellmarch_field::{NoProgress, Scene, fit_scene};
        let clip = Clip::new(
            &[plane([0.2, 0.1, 1.0], 0.1), plane([-1.0, 0.3, 0.0], 0.35)],
            Some([DVec3::new(-0.9, -0.6, -1.0), DVec3::new(0.8, 1.0, 0.9)]),
        )
        .unwrap();
        let ball = fit_scene(Scene::Sphere, 64, &NoProgress).unwrap();
        let g = ball.grid();
        let framing = Camera::framing(g.min, g.max(), 161, 123);
        let holey = fit_scene(Scene::HoleySphere, 64, &NoProgress).unwrap();
        caps_match_each_pixels(&holey, &framing, clip, 80);
        caps_match_each_pixels(&ball, &framing, clip, 1000);
        // Straight down on the ball's centre plane: whole tiles far inside the band.
        let above = Camera {
            eye: DVec3::new(0.0, 0.0, 3.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            ..framing
        };
        let halves = Clip::new(&[plane([0.0, 0.0, 1.0], 0.0)], None).unwrap();
        caps_match_each_pixels(&ball, &above, halves, 5000);
    }

    fn caps_match_each_pixels(shape: &Spline, camera: &Camera, clip: Clip, least: usize) {
        let (w, h) = (camera.width, camera.height);
        let settings = RenderSettings {
            clip,
            ..Default::default()
        };
        let mut out = RenderOutput::empty(w, h, [0, 0, 0, 255]);
        let caps = cap_cuts(&mut out, camera, &settings, shape);
        let seen = clip.seen_from(camera.eye);
        let mut expected = 0;
        for py in 0..h {
            for px in 0..w {
                let d = camera.ray(px, py);
                let span = seen.span(d);
                let x = camera.eye + d * span.near;
                let cap = span.entered.is_some() && !span.is_empty() && shape.is_inside(x) == Some(true);
                expected += usize::from(cap);
                assert_eq!(out.is_hit((py * w + px) as usize), cap, "({px}, {py})");
            }
        }
        assert_eq!(caps, expected);
        assert!(caps > least, "{caps} caps");
    }

    #[test]
    fn bad_clips_name_their_flag() {
        let zero = Clip::new(&[plane([0.0; 3], 1.0)], None).unwrap_err().to_string();
        assert!(zero.starts_with("--clip: 0,0,0,1;"), "{zero}");
        let huge = Clip::new(&[plane([1e200, 1e200, 0.0], 1.0)], None);
        assert!(huge.is_err(), "a normal too long to normalize");
        let many = Clip::new(&[plane([1.0, 0.0, 0.0], 0.0); 7], None)
            .unwrap_err()
            .to_string();
        assert!(many.contains("at most 6"), "{many}");
        let flat = Clip::new(&[], Some([DVec3::ZERO, DVec3::new(1.0, 0.0, 1.0)]))
            .unwrap_err()
            .to_string();
        assert!(flat.starts_with("--clip-box: 0,0,0,1,0,1;"), "{flat}");
        assert!(!Clip::default().is_active());
    }
}
