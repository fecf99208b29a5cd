//! A rendered frame and its files: PNG colour, EXR depth `Z`, EXR normals.

use std::io::Cursor;
use std::path::Path;

use cellmarch_field::io::write_atomically;

use crate::RenderError;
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
#[derive(Debug, Clone, PartialEq)]
pub struct HitQuantities {
    /// What it is ([`ColorBy::is_mapped`]).
    pub of: ColorBy,
    /// Per pixel; NaN where nothing is hit or the quantity has no value.
    pub values: Vec<f32>,
    /// How the hits with a value are coloured, where they are
    /// ([`crate::color_hits`], or the renderer itself); `None` where they
    /// are not yet.
    pub colored: Option<ColoredHits>,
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
