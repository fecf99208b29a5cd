//! Anti-aliasing for every renderer: N x N rays per pixel, one frame per
//! sub-pixel sample (the camera's [`Camera::pixel_offset`]), averaged in linear
//! light: the same rays as a frame N times the size box-filtered, without its
//! memory or the device's texture limits. The samples are the centres of the
//! pixel's N x N sub-squares: of the patterns tried (this grid, rotated and
//! rank-1 lattices), the one whose worst error over every straight edge through
//! a pixel is least, 1/(2N) (`docs/methods.md`). Depth and normals stay one
//! sample per pixel, the pixel-centre ray's (for even N from one more frame).

use crate::RenderError;
use crate::camera::Camera;
use crate::clip::cap_cuts;
use crate::coloring::{HitFields, color_hits};
use crate::legend::Legend;
use crate::levels::composite_levels;
use crate::march::{from_srgb8, to_srgb8};
use crate::output::RenderOutput;
use crate::settings::RenderSettings;

/// The N x N sub-pixel offsets of [`render_antialiased`], in pixels from the
/// pixel centre: sample (i, j) at ((i + 1/2) / N - 1/2, (j + 1/2) / N - 1/2),
/// row by row; for odd N the middle one is the centre.
pub fn sample_offsets(n: u32) -> Vec<[f64; 2]> {
    let n = n.max(1);
    let at = |k: u32| (f64::from(k) + 0.5) / f64::from(n) - 0.5;
    (0..n).flat_map(|j| (0..n).map(move |i| [at(i), at(j)])).collect()
}

/// The picture of `settings` seen by `camera`, drawn by `render` (any
/// renderer, called with the cameras it is to draw), each frame coloured
/// ([`color_hits`]) and capped ([`cap_cuts`]): the frame at the pixel
/// centres, which gives depth, normals and a mapped colouring's range and
/// legend, and under `settings.aa = N > 1` the other sub-pixel frames (all
/// N x N for even N) whose colours, each coloured with that range, are
/// averaged with the centre's (odd N) in linear light.
pub fn render_antialiased<E: From<RenderError>>(
    camera: &Camera,
    settings: &RenderSettings,
    fields: HitFields<'_>,
    mut render: impl FnMut(&Camera) -> Result<RenderOutput, E>,
) -> Result<(RenderOutput, Option<Legend>), E> {
    let layer = LevelLayer {
        fields,
        settings: *settings,
        opacity: 1.0,
    };
    let mut colouring = Colouring::default();
    let out = antialias(camera, settings.aa, |cam, centre| -> Result<RenderOutput, E> {
        let frame = render(cam)?;
        Ok(colouring.finish(frame, &layer, cam, centre)?)
    })?;
    Ok((out, colouring.legend))
}

/// One level of [`render_levels`]: the field shifted to it (and a second
/// field to colour by), its settings (its colour) and its opacity.
#[derive(Clone, Copy)]
pub struct LevelLayer<'a> {
    /// The level's fields.
    pub fields: HitFields<'a>,
    /// Its settings: the picture's, in the level's colour.
    pub settings: RenderSettings,
    /// Its opacity.
    pub opacity: f64,
}

/// The picture of several levels seen by `camera`: for every sub-pixel
/// sample of `aa` ([`render_antialiased`]), each level's frame drawn by
/// `render(level, camera)`, coloured and capped with that level's fields,
/// and the levels composited front to back over `background` (linear RGB,
/// [`composite_levels`]); so that anti-aliased edges composite right. A mapped
/// colouring takes the first level's centre frame's range for every level
/// and sample; its legend is returned.
pub fn render_levels<E: From<RenderError>>(
    camera: &Camera,
    aa: u32,
    background: [f64; 3],
    layers: &[LevelLayer<'_>],
    mut render: impl FnMut(usize, &Camera) -> Result<RenderOutput, E>,
) -> Result<(RenderOutput, Option<Legend>), E> {
    let mut colouring = Colouring::default();
    let out = antialias(camera, aa, |cam, centre| -> Result<RenderOutput, E> {
        let mut frames = Vec::with_capacity(layers.len());
        for (k, layer) in layers.iter().enumerate() {
            let frame = render(k, cam)?;
            let frame = colouring.finish(frame, layer, cam, centre && k == 0)?;
            frames.push((frame, layer.opacity));
        }
        Ok(composite_levels(&frames, background)?)
    })?;
    Ok((out, colouring.legend))
}

/// A mapped colouring's legend, from the first frame coloured, whose range
/// every later frame takes.
#[derive(Default)]
struct Colouring {
    legend: Option<Legend>,
}

impl Colouring {
    /// `frame` of `layer` coloured and capped; where `first`, its legend kept.
    fn finish(
        &mut self,
        mut frame: RenderOutput,
        layer: &LevelLayer<'_>,
        camera: &Camera,
        first: bool,
    ) -> Result<RenderOutput, RenderError> {
        let mut settings = layer.settings;
        if let Some(l) = &self.legend {
            settings.shading.color_range = Some(l.range);
        }
        let legend = color_hits(&mut frame, camera, &settings, layer.fields)?;
        if first {
            self.legend = legend;
        }
        cap_cuts(&mut frame, camera, &settings, layer.fields.shape);
        Ok(frame)
    }
}

/// The frame `sample(camera, centre)` gives at the pixel centres (`centre`
/// true), which keeps its depth and normals, with the colours of the `aa` x
/// `aa` sub-pixel samples averaged in linear light where `aa` > 1.
fn antialias<E>(
    camera: &Camera,
    aa: u32,
    mut sample: impl FnMut(&Camera, bool) -> Result<RenderOutput, E>,
) -> Result<RenderOutput, E> {
    let centre_camera = Camera {
        pixel_offset: [0.0; 2],
        ..*camera
    };
    let mut out = sample(&centre_camera, true)?;
    if aa <= 1 {
        return Ok(out);
    }
    let mut sum = vec![[0.0f64; 4]; out.color.len()];
    let offsets = sample_offsets(aa);
    for offset in &offsets {
        if *offset == [0.0; 2] {
            accumulate(&mut sum, &out);
            continue;
        }
        let sample_camera = Camera {
            pixel_offset: *offset,
            ..centre_camera
        };
        accumulate(&mut sum, &sample(&sample_camera, false)?);
    }
    let weight = 1.0 / offsets.len() as f64;
    for (pixel, s) in out.color.iter_mut().zip(&sum) {
        let [r, g, b, a] = s.map(|v| v * weight);
        *pixel = [to_srgb8(r), to_srgb8(g), to_srgb8(b), (a * 255.0).round() as u8];
    }
    Ok(out)
}

/// Adds a frame's colours, in linear light (alpha as it is), to `sum`.
fn accumulate(sum: &mut [[f64; 4]], frame: &RenderOutput) {
    for (s, c) in sum.iter_mut().zip(&frame.color) {
        for k in 0..3 {
            s[k] += from_srgb8(c[k]);
        }
        s[3] += f64::from(c[3]) / 255.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coloring::HitFields;

    #[test]
    fn the_samples_are_the_sub_squares_centres() {
        assert_eq!(sample_offsets(1), vec![[0.0, 0.0]]);
        assert_eq!(
            sample_offsets(2),
            vec![[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
        );
        for n in 2..=8u32 {
            let s = sample_offsets(n);
            assert_eq!(s.len(), (n * n) as usize);
            assert!(s.iter().flatten().all(|o| o.abs() < 0.5));
            assert_eq!(s.contains(&[0.0, 0.0]), n % 2 == 1, "the centre for odd n");
            let mean = s.iter().fold([0.0; 2], |m, o| [m[0] + o[0], m[1] + o[1]]);
            assert!(mean.iter().all(|m| m.abs() < 1e-12), "centred");
        }
    }

    #[test]
    fn an_offset_camera_shifts_each_ray_by_its_offset() {
        let c = Camera::framing(glam::DVec3::splat(-1.0), glam::DVec3::ONE, 30, 20);
        let shifted = Camera {
            pixel_offset: [0.5, -0.5],
            ..c
        };
        // Pixel (7, 5) shifted right and up by half a pixel: the corner it shares with (8, 4).
        let corner = shifted.ray(7, 5);
        let between = (c.ray(7, 4) + c.ray(8, 4) + c.ray(7, 5) + c.ray(8, 5)).normalize();
        assert!((corner - between).length() < 1e-4, "{corner} {between}");
        let l = shifted.pixel_rays().linear();
        let d = (l.base + l.x * 7.5 + l.y * 5.5).normalize();
        assert!((d - corner).length() < 1e-12);
    }

    #[test]
    fn n_samples_render_n_squared_frames_and_the_centre_for_even_n() {
        let (lo, hi) = (glam::DVec3::splat(-1.0), glam::DVec3::ONE);
        let spline = crate::test_fields::random_spline(1, 0.0, [2, 2, 2], lo, hi);
        let c = Camera::framing(lo, hi, 4, 3);
        let fields = HitFields {
            shape: &spline,
            values: None,
        };
        for (aa, want) in [(1, 1), (3, 9), (4, 17)] {
            let settings = RenderSettings {
                aa,
                ..Default::default()
            };
            let mut calls = 0;
            let (out, legend) = render_antialiased::<RenderError>(&c, &settings, fields, |cam| {
                calls += 1;
                assert_eq!((cam.width, cam.height), (4, 3));
                Ok(RenderOutput::empty(4, 3, [255, 0, 0, 255]))
            })
            .unwrap();
            assert_eq!((calls, legend), (want, None));
            assert_eq!(out.color[0], [255, 0, 0, 255], "the average of equal samples");
        }
    }
}
