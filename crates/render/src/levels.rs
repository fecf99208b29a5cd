//! Several isosurfaces in one picture: each level is drawn as its own frame
//! (by any renderer, on the field shifted to that level, in the level's
//! colour), and [`composite_levels`] composites the levels' hits of each
//! pixel front to back in the order the ray meets them. A pixel holds at most
//! one layer per level, the ray's first entry into that level's solid (the
//! renderers find crossings from f < c to f >= c), so at most [`MAX_LEVELS`]
//! layers; an opaque layer ends the ray.

use crate::RenderError;
use crate::march::{from_srgb8, to_srgb8};
use crate::output::RenderOutput;

/// Most levels of one picture (and so layers of one pixel).
pub const MAX_LEVELS: usize = 8;

/// Colour `k` of a categorical palette (the `colorous` crate's Tableau 10),
/// 8-bit sRGB: the default colours of levels after the first.
pub fn categorical_color(k: usize) -> [u8; 3] {
    let c = colorous::TABLEAU10[k % colorous::TABLEAU10.len()];
    [c.r, c.g, c.b]
}

/// One isosurface of a picture of several.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    /// The isovalue c: the surface f = c, inside where f > c.
    pub iso: f64,
    /// Its colour, linear RGB from 0 to 1.
    pub color: [f64; 3],
    /// Its opacity, from 0 (not drawn) to 1 (opaque: it ends the ray).
    pub opacity: f64,
}

impl Level {
    /// Checks the colour and opacity, naming `--colors` or `--opacity`.
    pub fn validate(&self) -> Result<(), RenderError> {
        if !self.iso.is_finite() {
            return Err(RenderError::BadSetting {
                what: "--iso",
                message: format!("{}; expected finite isovalues", self.iso),
            });
        }
        if !self.color.iter().all(|c| (0.0..=1.0).contains(c)) {
            let [r, g, b] = self.color;
            return Err(RenderError::BadSetting {
                what: "--colors",
                message: format!("{r},{g},{b}; expected three numbers from 0 to 1 per level"),
            });
        }
        if !(0.0..=1.0).contains(&self.opacity) {
            return Err(RenderError::BadSetting {
                what: "--opacity",
                message: format!("{}; expected a number from 0 to 1 per level", self.opacity),
            });
        }
        Ok(())
    }
}

/// The picture of several levels from each level's frame (the same camera
/// and size, each lit in its level's colour) and its opacity: per pixel the
/// hit layers sorted by depth, composited front to back in linear light, C =
/// sum_i T_i a_i c_i + T background with T_0 = 1 and T_(i+1) = T_i (1 - a_i),
/// up to the first opaque layer, over `background` (linear RGB). Depth and
/// normals are the nearest layer's (of opacity above 0).
pub fn composite_levels(frames: &[(RenderOutput, f64)], background: [f64; 3]) -> Result<RenderOutput, RenderError> {
    let Some((first, _)) = frames.first() else {
        return Err(RenderError::BadSetting {
            what: "--iso",
            message: "no level to draw".into(),
        });
    };
    if frames.len() > MAX_LEVELS {
        return Err(RenderError::BadSetting {
            what: "--iso",
            message: format!("{} levels; expected at most {MAX_LEVELS}", frames.len()),
        });
    }
    let (w, h) = (first.width, first.height);
    if frames.iter().any(|(f, _)| (f.width, f.height) != (w, h)) {
        return Err(RenderError::BadSetting {
            what: "composite_levels",
            message: "the levels' frames differ in size".into(),
        });
    }
    let mut out = first.clone();
    let mut layers: Vec<(f32, usize)> = Vec::with_capacity(frames.len());
    for n in 0..out.color.len() {
        layers.clear();
        layers.extend(
            frames
                .iter()
                .enumerate()
                .filter(|(_, (f, opacity))| f.is_hit(n) && *opacity > 0.0)
                .map(|(level, (f, _))| (f.depth[n], level)),
        );
        layers.sort_by(|a, b| a.0.total_cmp(&b.0));
        out.depth[n] = f32::INFINITY;
        out.normals[n] = [0.0; 3];
        if let Some(&(depth, level)) = layers.first() {
            out.depth[n] = depth;
            out.normals[n] = frames[level].0.normals[n];
        }
        out.color[n] = composite_pixel(&layers, frames, n, background);
    }
    Ok(out)
}

/// The front-to-back composite of one pixel's `layers` (depth, level).
fn composite_pixel(layers: &[(f32, usize)], frames: &[(RenderOutput, f64)], n: usize, background: [f64; 3]) -> [u8; 4] {
    let linear = |c: [u8; 4]| [from_srgb8(c[0]), from_srgb8(c[1]), from_srgb8(c[2])];
    let mut sum = [0.0f64; 3];
    let mut through = 1.0f64;
    for &(_, level) in layers {
        let (frame, opacity) = &frames[level];
        let c = linear(frame.color[n]);
        for k in 0..3 {
            sum[k] += through * opacity * c[k];
        }
        through *= 1.0 - opacity;
        if through <= 0.0 {
            break;
        }
    }
    let [r, g, bl] = [0, 1, 2].map(|k| to_srgb8(sum[k] + through * background[k]));
    [r, g, bl, 255]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(color: [u8; 4], depth: f32) -> RenderOutput {
        let mut f = RenderOutput::empty(2, 1, [10, 20, 30, 255]);
        f.color[0] = color;
        f.depth[0] = depth;
        f.normals[0] = [0.0, 0.0, 1.0];
        f
    }

    #[test]
    fn layers_composite_front_to_back_by_depth_whatever_the_order_of_the_levels() {
        let (red, blue) = ([255, 0, 0, 255], [0, 0, 255, 255]);
        // The blue level nearer, half opaque; the red one behind, opaque.
        let a = [(frame(red, 2.0), 1.0), (frame(blue, 1.0), 0.5)];
        let b = [(frame(blue, 1.0), 0.5), (frame(red, 2.0), 1.0)];
        let dark = [10, 20, 30].map(from_srgb8);
        let (a, b) = (composite_levels(&a, dark).unwrap(), composite_levels(&b, dark).unwrap());
        assert_eq!(a, b);
        let half = to_srgb8(0.5);
        assert_eq!(a.color[0], [half, 0, half, 255]);
        assert_eq!(a.depth[0], 1.0, "the nearest layer's depth");
        // Nothing hit: the background, no depth.
        assert_eq!(a.color[1], [10, 20, 30, 255]);
        assert!(!a.is_hit(1));
        // An opaque layer in front hides the rest.
        let c = composite_levels(&[(frame(red, 0.5), 1.0), (frame(blue, 1.0), 0.5)], dark).unwrap();
        assert_eq!(c.color[0], red);
        // Translucent layers only: the background shows through what they leave.
        let d = composite_levels(&[(frame(red, 0.5), 0.5), (frame(blue, 1.0), 0.5)], [0.0, 0.0, 1.0]).unwrap();
        assert_eq!(d.color[0], [to_srgb8(0.5), 0, to_srgb8(0.25 + 0.25), 255]);
    }

    #[test]
    fn bad_levels_name_their_flag() {
        let level = |iso, color, opacity| Level { iso, color, opacity };
        let e = level(0.0, [2.0, 0.0, 0.0], 1.0).validate().unwrap_err().to_string();
        assert!(e.starts_with("--colors"), "{e}");
        let e = level(0.0, [1.0; 3], 1.5).validate().unwrap_err().to_string();
        assert!(e.starts_with("--opacity"), "{e}");
        assert!(composite_levels(&[], [0.0; 3]).is_err());
        let many: Vec<_> = (0..9).map(|_| (frame([0; 4], 1.0), 1.0)).collect();
        assert!(
            composite_levels(&many, [0.0; 3])
                .unwrap_err()
                .to_string()
                .contains("at most 8")
        );
    }
}
