//! The `.cmf` file: a fitted spline, versioned and checksummed.
//!
//! Layout, all little-endian (version 2):
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `CMFIELD\0` |
//! | 4 | version, u32 = 2 |
//! | 12 | dims (nx, ny, nz), u32 each |
//! | 24 | min corner (x, y, z), f64 each |
//! | 24 | cell edges (hx, hy, hz), f64 each |
//! | 4 | brick edge, u32 = 8 |
//! | 8 | brick count n, u64 |
//! | n * 2124 | per brick: its coordinates (3 u32), a mask of 512 bits (64 bytes, bit m of byte m / 8 for coefficient m: stored), then 512 f32 coefficients at m = `((a % 8) * 8 + b % 8) * 8 + c % 8` (see [`crate::CoefficientBricks`]) |
//! | 4 | CRC-32 (IEEE) of every byte before it |
//!
//! Stored coefficients must be finite and inside the extent (nx + 2, ny + 2,
//! nz + 2); the values of the others are written as 0 and read as not stored
//! (a fit may store part of a brick, as the points fit does at its band's edge).
//! Bricks not stored are outside the field's band. Version 1 (no mask, every
//! coefficient inside the extent stored) is still read.

use std::io::Write;
use std::path::Path;

use glam::DVec3;

use crate::bricks::BRICK_EDGE_COEFFICIENTS;
use crate::{CoefficientBricks, FieldError, Grid, Spline};

/// The first eight bytes of every `.cmf` file.
pub const CMF_MAGIC: &[u8; 8] = b"CMFIELD\0";
/// The version this build writes and the newest it reads.
pub const CMF_VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 12 + 24 + 24 + 4 + 8;
const BRICK_LEN: usize = BRICK_EDGE_COEFFICIENTS.pow(3);
const MASK_BYTES: usize = BRICK_LEN / 8;
const BRICK_BYTES_V1: usize = 12 + 4 * BRICK_LEN;
const BRICK_BYTES: usize = 12 + MASK_BYTES + 4 * BRICK_LEN;

/// Saves `spline` to `path` (atomically).
pub fn save_cmf(spline: &Spline, path: &Path) -> Result<(), FieldError> {
    super::write_atomically(path, |w| {
        let mut out = CrcWriter {
            inner: w,
            crc: crc32fast::Hasher::new(),
        };
        let g = spline.grid();
        let store = spline.coefficients();
        out.write_all(CMF_MAGIC)?;
        out.write_all(&CMF_VERSION.to_le_bytes())?;
        for d in g.dims {
            out.write_all(&d.to_le_bytes())?;
        }
        for v in g.min.to_array().into_iter().chain(g.h.to_array()) {
            out.write_all(&v.to_le_bytes())?;
        }
        out.write_all(&(BRICK_EDGE_COEFFICIENTS as u32).to_le_bytes())?;
        out.write_all(&(store.brick_count() as u64).to_le_bytes())?;
        let mut buf = Vec::with_capacity(BRICK_BYTES);
        for &coord in store.brick_coords() {
            buf.clear();
            coord.iter().for_each(|c| buf.extend_from_slice(&c.to_le_bytes()));
            let values = store.brick(coord).expect("listed bricks are stored");
            let mut mask = [0u8; MASK_BYTES];
            for (m, v) in values.iter().enumerate() {
                if !v.is_nan() {
                    mask[m / 8] |= 1 << (m % 8);
                }
            }
            buf.extend_from_slice(&mask);
            values
                .iter()
                .for_each(|v| buf.extend_from_slice(&if v.is_nan() { 0.0f32 } else { *v }.to_le_bytes()));
            out.write_all(&buf)?;
        }
        let crc = out.crc.clone().finalize();
        out.inner.write_all(&crc.to_le_bytes())
    })
}

struct CrcWriter<'a> {
    inner: &'a mut dyn Write,
    crc: crc32fast::Hasher,
}

impl Write for CrcWriter<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.crc.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Loads a spline saved by [`save_cmf`], checking magic, version, size, checksum and values.
pub fn load_cmf(path: &Path) -> Result<Spline, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    load_cmf_bytes(&bytes, path)
}

/// [`load_cmf`] of a file's bytes; `path` only names the file in errors.
pub fn load_cmf_bytes(bytes: &[u8], path: &Path) -> Result<Spline, FieldError> {
    parse_cmf(bytes).map_err(|m| FieldError::bad_file(path, m))
}

fn parse_cmf(bytes: &[u8]) -> Result<Spline, String> {
    if bytes.len() < 12 || &bytes[..8] != CMF_MAGIC {
        return Err("not a cellmarch field (expected the magic bytes CMFIELD at the start of a .cmf file)".into());
    }
    let mut r = Reader { bytes, at: 8 };
    let version = r.u32();
    if version > CMF_VERSION {
        return Err(format!(
            "version {version} is newer than this build reads (up to {CMF_VERSION}); update cellmarch"
        ));
    }
    if version == 0 {
        return Err("version 0 is not a valid .cmf version".into());
    }
    if bytes.len() < HEADER + 4 {
        return Err(format!(
            "truncated: {} bytes, the header alone needs {}",
            bytes.len(),
            HEADER + 4
        ));
    }
    let dims = [r.u32(), r.u32(), r.u32()];
    let min = DVec3::new(r.f64(), r.f64(), r.f64());
    let h = DVec3::new(r.f64(), r.f64(), r.f64());
    let brick = r.u32();
    let count = r.u64();
    if brick as usize != BRICK_EDGE_COEFFICIENTS {
        return Err(format!("brick edge {brick}; expected {BRICK_EDGE_COEFFICIENTS}"));
    }
    let brick_bytes = if version == 1 { BRICK_BYTES_V1 } else { BRICK_BYTES };
    let expected = (HEADER as u128) + u128::from(count) * brick_bytes as u128 + 4;
    if expected != bytes.len() as u128 {
        return Err(format!(
            "truncated or oversized: {} bricks need {expected} bytes, the file has {}",
            count,
            bytes.len()
        ));
    }
    let stored = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().expect("4 bytes"));
    let actual = crc32fast::hash(&bytes[..bytes.len() - 4]);
    if stored != actual {
        return Err(format!(
            "bad checksum (stored {stored:08x}, computed {actual:08x}): the file is damaged"
        ));
    }
    let grid = Grid::new(
        dims,
        min,
        min + h * DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64),
    )
    .map_err(|e| e.to_string())?;
    let mut store = CoefficientBricks::new(dims.map(|n| n + 2));
    let extent = store.extent();
    let brick_extent = store.brick_extent();
    let mut values = vec![0.0f32; BRICK_LEN];
    for _ in 0..count {
        let coord = [r.u32(), r.u32(), r.u32()];
        if (0..3).any(|d| coord[d] >= brick_extent[d]) {
            return Err(format!(
                "brick {coord:?} lies outside the grid's {brick_extent:?} bricks"
            ));
        }
        if store.brick(coord).is_some() {
            return Err(format!("brick {coord:?} is stored twice"));
        }
        let mask: [u8; MASK_BYTES] = if version == 1 { [0xff; MASK_BYTES] } else { r.take() };
        for (n, v) in values.iter_mut().enumerate() {
            *v = r.f32();
            let a = [0, 1, 2].map(|d| coord[d] as usize * BRICK_EDGE_COEFFICIENTS + [n / 64, n / 8 % 8, n % 8][d]);
            let inside = (0..3).all(|d| a[d] < extent[d] as usize);
            let cell = a.map(|x| x as i64 - 1);
            let stored = mask[n / 8] >> (n % 8) & 1 == 1;
            if !stored || !inside {
                if stored && version > 1 {
                    return Err(format!(
                        "coefficient c{cell:?} is marked stored but lies outside the grid"
                    ));
                }
                *v = f32::NAN;
                continue;
            }
            if !v.is_finite() {
                return Err(format!("coefficient c{cell:?} is {v}; expected a finite value"));
            }
        }
        store.insert_brick(coord, &values);
    }
    Spline::new(grid, store).map_err(|e| e.to_string())
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let out = self.bytes[self.at..self.at + N]
            .try_into()
            .expect("length checked before reading");
        self.at += N;
        out
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoProgress, Scene, fit_scene};

    fn saved() -> (tempfile::TempDir, std::path::PathBuf, Spline) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.cmf");
        let s = fit_scene(Scene::Torus, 20, &NoProgress).unwrap();
        save_cmf(&s, &path).unwrap();
        (dir, path, s)
    }

    #[test]
    fn round_trip_is_exact() {
        let (_dir, path, s) = saved();
        assert_eq!(load_cmf(&path).unwrap(), s);
    }

    #[test]
    fn partly_stored_bricks_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.cmf");
        let grid = Grid::cubic(12, DVec3::ZERO, DVec3::ONE).unwrap();
        let mut store = CoefficientBricks::new([14; 3]);
        let values: Vec<f32> = (0..BRICK_LEN)
            .map(|m| if m % 3 == 0 { f32::NAN } else { m as f32 })
            .collect();
        store.insert_brick([0, 1, 0], &values);
        let s = Spline::new(grid, store).unwrap();
        save_cmf(&s, &path).unwrap();
        let back = load_cmf(&path).unwrap();
        assert_eq!(back, s);
        assert!(back.coefficients().get([0, 8, 0]).is_nan(), "m = 0 was not stored");
        assert_eq!(back.coefficients().get([0, 8, 1]), 1.0);
    }

    #[test]
    fn version_1_files_are_still_read() {
        let (_dir, path, s) = saved();
        let v2 = std::fs::read(&path).unwrap();
        // Rewrite as version 1: drop each brick's mask.
        let count = (v2.len() - HEADER - 4) / BRICK_BYTES;
        let mut v1 = v2[..HEADER].to_vec();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        for b in 0..count {
            let at = HEADER + b * BRICK_BYTES;
            v1.extend_from_slice(&v2[at..at + 12]);
            v1.extend_from_slice(&v2[at + 12 + MASK_BYTES..at + BRICK_BYTES]);
        }
        let crc = crc32fast::hash(&v1);
        v1.extend_from_slice(&crc.to_le_bytes());
        std::fs::write(&path, &v1).unwrap();
        assert_eq!(load_cmf(&path).unwrap(), s);
    }

    #[test]
    fn damaged_files_are_refused_with_a_reason() {
        let (_dir, path, _) = saved();
        let good = std::fs::read(&path).unwrap();
        let mut cases: Vec<(Vec<u8>, &str)> = Vec::new();
        let mut m = good.clone();
        m[0] = b'X';
        cases.push((m, "magic"));
        let mut v = good.clone();
        v[8..12].copy_from_slice(&7u32.to_le_bytes());
        cases.push((v, "newer"));
        let mut c = good.clone();
        c[HEADER + 100] ^= 0x55;
        cases.push((c, "checksum"));
        cases.push((good[..good.len() - 100].to_vec(), "truncated"));
        cases.push((good[..20].to_vec(), "truncated"));
        for (bytes, expect) in cases {
            std::fs::write(&path, &bytes).unwrap();
            let err = load_cmf(&path).unwrap_err().to_string();
            assert!(err.contains(expect) && err.contains("t.cmf"), "{expect}: {err}");
        }
    }

    #[test]
    fn non_finite_coefficients_are_refused_naming_the_coefficient() {
        let (_dir, path, _) = saved();
        let mut bytes = std::fs::read(&path).unwrap();
        // First value of the first brick, then fix the checksum.
        let at = HEADER + 12 + MASK_BYTES;
        bytes[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let n = bytes.len();
        let crc = crc32fast::hash(&bytes[..n - 4]);
        bytes[n - 4..].copy_from_slice(&crc.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let err = load_cmf(&path).unwrap_err().to_string();
        assert!(err.contains("coefficient c[") && err.contains("inf"), "{err}");
    }
}
