//! A rendered frame and its files: PNG colour, EXR depth `Z`, EXR normals.

use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use cellmarch_field::io::write_atomically;

use crate::RenderError;
use crate::coloring::FoundHits;
use crate::settings::ColorBy;

/// One rendered frame, rows from the top.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOutput {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 8-bit sRGB colour with alpha.
    pub color: Vec<[u8; 4]>,
    /// View-axis depth forward . (hit - eye); +inf where nothing is hit.
    pub depth: Vec<f32>,
    /// World-space unit outward normal; 0 where nothing is hit.
    pub normals: Vec<[f32; 3]>,
    /// Per pixel, whether the renderer settled the pixel's cap itself
    /// ([`CapState`]); empty where it left every pixel to [`crate::cap_cuts`].
    pub caps: Vec<CapState>,
    /// The colouring's quantity at the hits, where the renderer found it
    /// itself ([`HitQuantities`]); `None` leaves it to [`crate::color_hits`].
    pub quantities: Option<HitQuantities>,
}

/// How a renderer settled a pixel's cap, the face of a clip plane where the
/// ray enters the kept region inside the solid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CapState {
    /// Not settled: [`crate::cap_cuts`] decides.
    #[default]
    Open,
    /// The pixel shows the cap, drawn by the renderer.
    Cap,
    /// The pixel shows no cap.
    NoCap,
}

/// The colouring's quantity at each pixel's hit, as a renderer found it in
/// the hit's cell.
#[derive(Debug, Clone)]
pub struct HitQuantities {
    /// What it is ([`ColorBy::is_mapped`]).
    pub of: ColorBy,
    /// How the hits with a value are coloured, where they are
    /// ([`crate::color_hits`], or the renderer itself); `None` where they
    /// are not yet.
    pub colored: Option<ColoredHits>,
    /// The pixels of the frame.
    pixels: usize,
    /// Per pixel, where made: from `found` when first asked.
    values: OnceLock<Vec<f32>>,
    /// The hits with a value in each band of `band_pixels` pixels, as a
    /// renderer listed them; empty where `values` was given.
    found: Vec<FoundHits>,
    band_pixels: usize,
}

impl HitQuantities {
    /// The quantity `of`, per pixel `values` (NaN where nothing is hit or
    /// the quantity has no value), coloured as `colored` says.
    pub fn new(of: ColorBy, values: Vec<f32>, colored: Option<ColoredHits>) -> Self {
        Self {
            of,
            colored,
            pixels: values.len(),
            values: OnceLock::from(values),
            found: Vec::new(),
            band_pixels: 0,
        }
    }

    /// The quantity `of` at the hits `found` in each band of `band_pixels`
    /// of a frame's `pixels` (pixel numbers within the band), NaN elsewhere:
    /// per pixel only when asked ([`Self::values`]), which a frame
    /// coloured as it is drawn seldom is.
    pub(crate) fn from_bands(
        of: ColorBy,
        found: Vec<FoundHits>,
        band_pixels: usize,
        pixels: usize,
        colored: Option<ColoredHits>,
    ) -> Self {
        Self {
            of,
            colored,
            pixels,
            values: OnceLock::new(),
            found,
            band_pixels,
        }
    }

    /// Per pixel; NaN where nothing is hit or the quantity has no value.
    pub fn values(&self) -> &[f32] {
        self.values.get_or_init(|| {
            let mut values = vec![f32::NAN; self.pixels];
            for (band, found) in values.chunks_mut(self.band_pixels.max(1)).zip(&self.found) {
                for (hit, v) in found.iter() {
                    band[hit.at as usize] = v;
                }
            }
            values
        })
    }

    /// The pixels of the frame the quantity is of.
    pub fn pixels(&self) -> usize {
        self.pixels
    }
}

impl PartialEq for HitQuantities {
    /// The same quantity, colouring and values, however they are held.
    fn eq(&self, other: &Self) -> bool {
        self.of == other.of && self.colored == other.colored && self.values() == other.values()
    }
}

/// How a frame's hits with a value were coloured ([`HitQuantities::colored`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ColoredHits {
    /// The shading asked: the map, the range given (or none: the frame's),
    /// the light.
    pub shading: crate::Shading,
    /// The legend: the map and the range taken.
    pub legend: crate::Legend,
}

impl RenderOutput {
    /// An empty frame: background colour, no hits.
    pub fn empty(width: u32, height: u32, background: [u8; 4]) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            color: vec![background; n],
            depth: vec![f32::INFINITY; n],
            normals: vec![[0.0; 3]; n],
            caps: Vec::new(),
            quantities: None,
        }
    }

    /// Whether pixel `n` shows a cap the renderer drew.
    pub fn is_cap(&self, n: usize) -> bool {
        self.caps.get(n) == Some(&CapState::Cap)
    }

    /// Whether pixel `n` shows the surface.
    pub fn is_hit(&self, n: usize) -> bool {
        self.depth[n].is_finite()
    }

    /// The number of pixels that show the surface.
    pub fn hit_count(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }

    /// Writes the colour as an 8-bit sRGB PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let bytes: Vec<u8> = self.color.iter().flatten().copied().collect();
        let img = image::RgbaImage::from_raw(self.width, self.height, bytes).expect("size matches");
        let mut buf = Cursor::new(Vec::new());
        img.write_to(&mut buf, image::ImageFormat::Png)
            .map_err(|e| write_error(path, e))?;
        write_file(path, buf.get_ref())
    }

    /// Writes the depth as an EXR with one f32 channel `Z`.
    pub fn write_depth_exr(&self, path: &Path) -> Result<(), RenderError> {
        use exr::prelude::*;
        let w = self.width as usize;
        let channels = SpecificChannels::build()
            .with_channel("Z")
            .with_pixel_fn(|p: Vec2<usize>| (self.depth[p.y() * w + p.x()],));
        let image = Image::from_channels((w, self.height as usize), channels);
        let mut buf = Cursor::new(Vec::new());
        image.write().to_buffered(&mut buf).map_err(|e| write_error(path, e))?;
        write_file(path, buf.get_ref())
    }

    /// Writes the normals as an EXR with f32 channels `N.X`, `N.Y`, `N.Z`.
    pub fn write_normals_exr(&self, path: &Path) -> Result<(), RenderError> {
        use exr::prelude::*;
        let w = self.width as usize;
        let channels = SpecificChannels::build()
            .with_channel("N.X")
            .with_channel("N.Y")
            .with_channel("N.Z")
            .with_pixel_fn(|p: Vec2<usize>| {
                let n = self.normals[p.y() * w + p.x()];
                (n[0], n[1], n[2])
            });
        let image = Image::from_channels((w, self.height as usize), channels);
        let mut buf = Cursor::new(Vec::new());
        image.write().to_buffered(&mut buf).map_err(|e| write_error(path, e))?;
        write_file(path, buf.get_ref())
    }
}

fn write_error(path: &Path, e: impl std::fmt::Display) -> RenderError {
    RenderError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    write_atomically(path, |w| w.write_all(bytes)).map_err(|e| RenderError::Write {
        path: path.to_path_buf(),
        message: match e {
            cellmarch_field::FieldError::Io { cause, .. } => cause.to_string(),
            other => other.to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listed_quantities_are_the_per_pixel_ones() {
        // Two bands of 3 pixels, and a third band with no list.
        let mut bands = vec![FoundHits::default(), FoundHits::default()];
        let light = glam::DVec3::Z;
        bands[0].push(2, 0.5, [0.0, 0.0, 1.0], light, 0.2);
        bands[1].push(0, -1.0, [0.0, 1.0, 0.0], light, 0.2);
        bands[1].push(1, 4.0, [0.0, 1.0, 0.0], light, 0.2);
        let listed = HitQuantities::from_bands(ColorBy::Field, bands, 3, 8, None);
        let nan = f32::NAN;
        let want = [nan, nan, 0.5, -1.0, 4.0, nan, nan, nan];
        assert_eq!(listed.pixels(), 8);
        let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(listed.values()), bits(&want));
        // Equal to the same values given per pixel, where every pixel has one.
        let mut full = vec![FoundHits::default(); 2];
        for (n, band) in full.iter_mut().enumerate() {
            band.push(1, n as f32, [0.0, 0.0, 1.0], light, 0.2);
            band.push(0, 2.0, [0.0, 0.0, 1.0], light, 0.2);
        }
        let listed = HitQuantities::from_bands(ColorBy::Field, full, 2, 4, None);
        assert_eq!(
            listed,
            HitQuantities::new(ColorBy::Field, vec![2.0, 0.0, 2.0, 1.0], None)
        );
        assert_ne!(
            listed,
            HitQuantities::new(ColorBy::Field, vec![2.0, 0.0, 2.0, 2.0], None)
        );
    }

    #[test]
    fn exr_files_read_back_with_their_channels() {
        use exr::prelude::*;
        let mut out = RenderOutput::empty(3, 2, [0, 0, 0, 255]);
        out.depth[4] = 1.5;
        out.normals[4] = [0.0, 0.6, 0.8];
        let dir = tempfile::tempdir().unwrap();
        let (dp, np) = (dir.path().join("d.exr"), dir.path().join("n.exr"));
        out.write_depth_exr(&dp).unwrap();
        out.write_normals_exr(&np).unwrap();
        let depth = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required("Z")
            .collect_pixels(
                |r, _| vec![0.0f32; r.width() * r.height()],
                |v, p, (z,): (f32,)| v[p.y() * 3 + p.x()] = z,
            )
            .first_valid_layer()
            .all_attributes()
            .from_file(&dp)
            .unwrap();
        let z = &depth.layer_data.channel_data.pixels;
        assert_eq!(z[4], 1.5);
        assert!(z[0].is_infinite());
        let normals = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required("N.X")
            .required("N.Y")
            .required("N.Z")
            .collect_pixels(
                |r, _| vec![[0.0f32; 3]; r.width() * r.height()],
                |v, p, (x, y, z): (f32, f32, f32)| v[p.y() * 3 + p.x()] = [x, y, z],
            )
            .first_valid_layer()
            .all_attributes()
            .from_file(&np)
            .unwrap();
        assert_eq!(normals.layer_data.channel_data.pixels[4], [0.0, 0.6, 0.8]);
    }

    #[test]
    fn png_round_trips() {
        let mut out = RenderOutput::empty(4, 3, [10, 20, 30, 255]);
        out.color[5] = [200, 100, 50, 255];
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.png");
        out.write_png(&p).unwrap();
        let img = image::open(&p).unwrap().to_rgba8();
        assert_eq!(img.get_pixel(1, 1).0, [200, 100, 50, 255]);
        assert_eq!(img.get_pixel(0, 0).0, [10, 20, 30, 255]);
    }
}
