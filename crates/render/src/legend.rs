//! A colour bar with its range, drawn into a frame (PNG) or read by the viewer.

use font8x8::UnicodeFonts;

use crate::coloring::ColorMap;
use crate::output::RenderOutput;

/// What a mapped colouring shows: its title, map and the values at the map's ends.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Legend {
    /// What the colour shows, e.g. "mean curvature".
    pub title: String,
    /// The map.
    pub map: ColorMap,
    /// The values at its low and high ends.
    pub range: [f64; 2],
}

/// Pixels of one glyph of the 8x8 font, at scale 1.
const GLYPH: usize = 8;

impl Legend {
    /// The value at `t` in 0..1 along the bar.
    pub fn value_at(&self, t: f64) -> f64 {
        self.range[0] + (self.range[1] - self.range[0]) * t
    }

    /// The range's ends as the legend prints them.
    pub fn labels(&self) -> [String; 2] {
        self.range.map(short_number)
    }

    /// Draws the legend into the bottom-left corner of `output` on a dark
    /// panel: the title, the bar and the two ends' values (glyphs twice as
    /// large on frames 512 pixels wide or more). Returns `false`, drawing
    /// nothing, when the frame is too small to hold it (under 96 x 48 pixels).
    pub fn draw(&self, output: &mut RenderOutput) -> bool {
        let (w, h) = (output.width as usize, output.height as usize);
        let scale = if w >= 512 { 2 } else { 1 };
        let glyph = GLYPH * scale;
        let margin = 4 * scale;
        let panel_h = margin * 4 + glyph * 3;
        if w < 96 || h < 48 || panel_h + margin > h {
            return false;
        }
        let panel_w = (w - 2 * margin).min(64 * glyph / 2);
        let (x0, y0) = (margin, h - margin - panel_h);
        let mut canvas = Canvas { output, scale };
        canvas.darken(x0, y0, panel_w, panel_h);
        let inner = panel_w - 2 * margin;
        canvas.text(x0 + margin, y0 + margin, &self.title, inner);
        let bar_y = y0 + 2 * margin + glyph;
        for dx in 0..inner {
            let [r, g, b] = self.map.srgb8(dx as f64 / (inner - 1) as f64);
            for dy in 0..glyph {
                canvas.put(x0 + margin + dx, bar_y + dy, [r, g, b]);
            }
        }
        let [lo, hi] = self.labels();
        let label_y = bar_y + glyph + margin;
        canvas.text(x0 + margin, label_y, &lo, inner / 2);
        let hi_w = hi.chars().count() * glyph;
        canvas.text(x0 + margin + inner.saturating_sub(hi_w), label_y, &hi, inner / 2);
        true
    }
}

/// A value in at most about 5 significant characters: fixed point between
/// 0.01 and 10^4, else scientific.
fn short_number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (0.01..1e4).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).clamp(0, 4) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

struct Canvas<'a> {
    output: &'a mut RenderOutput,
    scale: usize,
}

impl Canvas<'_> {
    fn put(&mut self, x: usize, y: usize, [r, g, b]: [u8; 3]) {
        let w = self.output.width as usize;
        if x < w && y < self.output.height as usize {
            self.output.color[y * w + x] = [r, g, b, 255];
        }
    }

    fn darken(&mut self, x0: usize, y0: usize, w: usize, h: usize) {
        let width = self.output.width as usize;
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                let p = &mut self.output.color[y * width + x];
                for c in &mut p[..3] {
                    *c /= 4;
                }
                p[3] = 255;
            }
        }
    }

    /// White text from (x, y), cut off past `max_width` pixels.
    fn text(&mut self, x: usize, y: usize, text: &str, max_width: usize) {
        let scale = self.scale;
        let glyph = GLYPH * scale;
        for (k, ch) in text.chars().take(max_width / glyph).enumerate() {
            let rows = font8x8::BASIC_FONTS.get(ch).unwrap_or([0; 8]);
            for (row, bits) in rows.iter().enumerate() {
                for col in 0..GLYPH {
                    if bits & (1 << col) != 0 {
                        for (sy, sx) in (0..scale).flat_map(|a| (0..scale).map(move |b| (a, b))) {
                            let px = x + k * glyph + col * scale + sx;
                            self.put(px, y + row * scale + sy, [255; 3]);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short() {
        assert_eq!(short_number(1.25), "1.250");
        assert_eq!(short_number(-0.0312), "-0.0312");
        assert_eq!(short_number(1234.5), "1234");
        assert_eq!(short_number(0.0), "0");
        assert_eq!(short_number(2.5e-5), "2.50e-5");
        assert_eq!(short_number(1e6), "1.00e6");
    }

    #[test]
    fn the_legend_draws_its_bar_in_the_corner_and_skips_tiny_frames() {
        let legend = Legend {
            title: "field".into(),
            map: ColorMap::Viridis,
            range: [0.0, 2.0],
        };
        let background = [100, 100, 100, 255];
        let mut out = RenderOutput::empty(200, 100, background);
        assert!(legend.draw(&mut out));
        let changed: Vec<usize> = (0..out.color.len()).filter(|&n| out.color[n] != background).collect();
        assert!(
            changed.iter().all(|&n| n % 200 < 200 - 4 && n / 200 >= 100 - 4 - 44),
            "bottom-left"
        );
        let [r, g, b] = ColorMap::Viridis.srgb8(0.0);
        assert!(out.color.contains(&[r, g, b, 255]), "the bar's low end");
        assert!(out.color.contains(&[255, 255, 255, 255]), "text");
        let mut tiny = RenderOutput::empty(40, 40, background);
        assert!(!legend.draw(&mut tiny));
        assert!(tiny.color.iter().all(|&c| c == background));
    }
}
