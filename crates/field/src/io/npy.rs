//! `.npy` volumes in, coefficient and active-cell arrays out.

use std::fs::File;
use std::path::Path;

use npyz::{DType, Order, WriterBuilder};
use rayon::prelude::*;

use crate::{ActiveCells, FieldError, PaddedVolume, Spline, Volume};

/// The largest coefficient array [`write_coefficients_npy`] writes: 8 GiB.
pub const MAX_EXPORT_BYTES: u64 = 8 << 30;

/// Reads a cell-centred volume: f32 or f64 (either byte order), C order,
/// shape (nx, ny, nz), finite.
pub fn read_volume_npy(path: &Path) -> Result<Volume, FieldError> {
    read_volume_npy_padded(path).map(|padded| padded.to_volume())
}

/// [`read_volume_npy`] straight into the array that the in-place fit takes
/// ([`crate::fit_volume_in_place`]): planes read in parallel at their offsets,
/// so that the file's samples are held once, never as a byte copy beside them.
pub fn read_volume_npy_padded(path: &Path) -> Result<PaddedVolume, FieldError> {
    let file = File::open(path).map_err(|e| FieldError::io(path, e))?;
    let len = file.metadata().map_err(|e| FieldError::io(path, e))?.len();
    read_npy(&Source::File(&file), len, path)
}

/// [`read_volume_npy`] of a file's bytes; `path` only names the file in errors.
pub fn read_volume_npy_bytes(bytes: &[u8], path: &Path) -> Result<Volume, FieldError> {
    read_npy(&Source::Bytes(bytes), bytes.len() as u64, path).map(|padded| padded.to_volume())
}

/// Where a `.npy`'s bytes are read from, at any offset, from any thread.
enum Source<'a> {
    File(&'a File),
    Bytes(&'a [u8]),
}

impl Source<'_> {
    fn read_at(&self, offset: u64, buf: &mut [u8]) -> std::io::Result<()> {
        match self {
            Source::File(file) => read_exact_at(file, buf, offset),
            Source::Bytes(bytes) => {
                let start = usize::try_from(offset).unwrap_or(usize::MAX);
                let part = bytes.get(start..).and_then(|rest| rest.get(..buf.len()));
                let part = part.ok_or(std::io::ErrorKind::UnexpectedEof)?;
                buf.copy_from_slice(part);
                Ok(())
            }
        }
    }
}

#[cfg(unix)]
fn read_exact_at(file: &File, buf: &mut [u8], offset: u64) -> std::io::Result<()> {
    std::os::unix::fs::FileExt::read_exact_at(file, buf, offset)
}

#[cfg(windows)]
fn read_exact_at(file: &File, mut buf: &mut [u8], mut offset: u64) -> std::io::Result<()> {
    use std::os::windows::fs::FileExt;
    while !buf.is_empty() {
        match file.seek_read(buf, offset) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => {
                buf = &mut buf[n..];
                offset += n as u64;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// The longest header read: numpy writes a few hundred bytes.
const MAX_HEADER_BYTES: usize = 1 << 20;

/// Bytes read at once per thread: whole rows, at least one.
const READ_BYTES: usize = 1 << 20;

/// What the header says about the data.
struct Layout {
    dims: [u32; 3],
    /// Bytes per sample: 4 or 8.
    item: usize,
    little_endian: bool,
    /// Where the data starts.
    offset: u64,
}

fn read_npy(source: &Source, file_len: u64, path: &Path) -> Result<PaddedVolume, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    let layout = read_layout(source, file_len).map_err(bad)?;
    let samples: u64 = layout.dims.iter().map(|&d| u64::from(d)).product();
    let data_bytes = samples.saturating_mul(layout.item as u64);
    if file_len - layout.offset < data_bytes {
        return Err(bad(format!(
            "data could not be read (shape {:?} needs {data_bytes} bytes, the file has {}); is the file truncated?",
            layout.dims,
            file_len - layout.offset
        )));
    }
    let mut volume = PaddedVolume::zeroed(layout.dims).map_err(|e| bad(e.to_string()))?;
    let [_, ny, nz] = layout.dims.map(|d| d as usize);
    let row_bytes = nz * layout.item;
    let rows_per_read = (READ_BYTES / row_bytes).clamp(1, ny);
    let buffer = || vec![0u8; rows_per_read * row_bytes];
    volume
        .par_planes_mut()
        .enumerate()
        .try_for_each_init(buffer, |buf, (i, mut plane)| {
            for first in (0..ny).step_by(rows_per_read) {
                let rows = rows_per_read.min(ny - first);
                let bytes = &mut buf[..rows * row_bytes];
                let offset = layout.offset + ((i * ny + first) * row_bytes) as u64;
                source
                    .read_at(offset, bytes)
                    .map_err(|e| bad(format!("data could not be read ({e}); is the file truncated?")))?;
                for (r, encoded) in bytes.chunks_exact(row_bytes).enumerate() {
                    let row = plane.row_mut(first + r);
                    decode_row(encoded, &layout, row);
                    if !all_finite(row)
                        && let Some(k) = row.iter().position(|v| !v.is_finite())
                    {
                        return Err(bad(format!(
                            "sample [{i}, {}, {k}] is {}; expected finite values",
                            first + r,
                            row[k]
                        )));
                    }
                }
            }
            Ok(())
        })?;
    Ok(volume)
}

/// Whether every value is finite, tested in blocks without an early exit, so
/// that the test runs on vectors.
fn all_finite(values: &[f32]) -> bool {
    values
        .chunks(64)
        .all(|block| block.iter().fold(true, |finite, v| finite & v.is_finite()))
}

/// Decodes one row of samples into `row`, rounding f64 to f32.
fn decode_row(bytes: &[u8], layout: &Layout, row: &mut [f32]) {
    let le = layout.little_endian;
    if layout.item == 4 {
        for (v, b) in row.iter_mut().zip(bytes.chunks_exact(4)) {
            let b = [b[0], b[1], b[2], b[3]];
            *v = if le {
                f32::from_le_bytes(b)
            } else {
                f32::from_be_bytes(b)
            };
        }
    } else {
        for (v, b) in row.iter_mut().zip(bytes.chunks_exact(8)) {
            let b = [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]];
            *v = (if le {
                f64::from_le_bytes(b)
            } else {
                f64::from_be_bytes(b)
            }) as f32;
        }
    }
}

/// Reads and checks the header: a 3-axis C-order array of f32 or f64.
fn read_layout(source: &Source, file_len: u64) -> Result<Layout, String> {
    let mut prefix = vec![0u8; 12.min(file_len as usize)];
    source
        .read_at(0, &mut prefix)
        .map_err(|e| format!("not a .npy file ({e})"))?;
    let (start, len) = header_span(&prefix).map_err(|m| format!("not a .npy file ({m})"))?;
    if len > MAX_HEADER_BYTES {
        return Err(format!(
            "not a .npy file (a header of {len} bytes; expected at most {MAX_HEADER_BYTES})"
        ));
    }
    let end = (start + len) as u64;
    if end > file_len {
        return Err(format!("not a .npy file (the header of {len} bytes is cut short)"));
    }
    let mut header = vec![0u8; start + len];
    source
        .read_at(0, &mut header)
        .map_err(|e| format!("not a .npy file ({e})"))?;
    check_header(&header[start..], file_len - end).map_err(|m| format!("not a .npy file ({m})"))?;
    let npy = npyz::NpyFile::new(&header[..]).map_err(|e| format!("not a .npy file ({e})"))?;
    if npy.order() != Order::C {
        return Err("Fortran order; expected a C-order array (numpy.ascontiguousarray)".into());
    }
    let shape = npy.shape().to_vec();
    if shape.len() != 3 {
        return Err(format!(
            "{} dimensions {shape:?}; expected 3, shape (nx, ny, nz)",
            shape.len()
        ));
    }
    if shape.iter().any(|&n| n == 0 || n > u64::from(u32::MAX)) {
        return Err(format!(
            "shape {shape:?} has an empty or huge axis; expected 1 or more samples each"
        ));
    }
    let type_str = match npy.dtype() {
        DType::Plain(t) => t.to_string(),
        other => return Err(format!("dtype {}; expected float32 or float64", other.descr())),
    };
    let item = match &type_str[1..] {
        "f4" => 4,
        "f8" => 8,
        _ => return Err(format!("dtype {type_str}; expected float32 or float64")),
    };
    let little_endian = match type_str.as_bytes()[0] {
        b'>' => false,
        b'=' => cfg!(target_endian = "little"),
        _ => true,
    };
    Ok(Layout {
        dims: [shape[0] as u32, shape[1] as u32, shape[2] as u32],
        item,
        little_endian,
        offset: end,
    })
}

/// Where the header's dict lies: (its start, its length), from the magic
/// bytes, the version and the length field.
fn header_span(bytes: &[u8]) -> Result<(usize, usize), String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("no .npy magic bytes at the start".into());
    }
    match bytes[6] {
        1 => Ok((10, usize::from(u16::from_le_bytes([bytes[8], bytes[9]])))),
        2 | 3 if bytes.len() >= 12 => Ok((
            12,
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
        )),
        v => Err(format!("format version {v}; expected 1, 2 or 3")),
    }
}

/// The deepest nesting of brackets in a header cellmarch reads: the dict, then
/// the shape's tuple.
const MAX_HEADER_NESTING: usize = 2;

/// Checks the header's dict, in one pass, before npyz parses it: its Python
/// literal parser backtracks exponentially on deeply nested brackets (found by
/// `cargo fuzz`). A volume's header holds quoted strings, `True`/`False`, whole
/// numbers and at most a tuple inside the dict. `data` is the bytes after it.
fn check_header(header: &[u8], data: u64) -> Result<(), String> {
    let (mut depth, mut quote) = (0usize, None);
    for &b in header {
        match (quote, b) {
            (Some(q), _) if b == q => quote = None,
            (Some(_), _) => {}
            (None, b'\'' | b'"') => quote = Some(b),
            (None, b'{' | b'(' | b'[') => {
                depth += 1;
                if depth > MAX_HEADER_NESTING {
                    return Err(format!("the header nests brackets deeper than {MAX_HEADER_NESTING}"));
                }
            }
            (None, b'}' | b')' | b']') => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    check_shape(header, data)
}

/// Checks that the header's shape is a tuple of whole numbers with as many
/// samples as `data` bytes can hold at 4 bytes or more each: npyz multiplies
/// the axes without a check (an overflow panic, found by `cargo fuzz`).
fn check_shape(header: &[u8], data: u64) -> Result<(), String> {
    let text = String::from_utf8_lossy(header);
    let Some(tuple) = text
        .split_once("'shape'")
        .and_then(|(_, rest)| rest.split_once('('))
        .and_then(|(_, rest)| rest.split_once(')'))
        .map(|(tuple, _)| tuple)
    else {
        return Ok(());
    };
    // Whole numbers only (Python 2 wrote a trailing L): npyz also evaluates
    // sums and differences there, such as 777777777777777777-77776.
    let axes: Result<Vec<u64>, _> = (tuple.split(',').map(str::trim).filter(|a| !a.is_empty()))
        .map(|a| a.strip_suffix('L').unwrap_or(a).parse::<u64>())
        .collect();
    let Ok(axes) = axes else {
        return Err(format!("shape ({tuple}) is not a tuple of whole numbers"));
    };
    let samples = axes.iter().try_fold(1u64, |n, &a| n.checked_mul(a));
    match samples {
        Some(n) if n.saturating_mul(4) <= data => Ok(()),
        Some(n) => Err(format!(
            "shape {axes:?} needs {n} samples and the file has {data} bytes of data: truncated?"
        )),
        None => Err(format!("shape {axes:?} has more samples than 64 bits count")),
    }
}

/// Writes the coefficients as f32 of shape (nx+2, ny+2, nz+2), `C[a,b,c] = c_{a-1,b-1,c-1}`,
/// NaN where a band-limited field stores none.
pub fn write_coefficients_npy(spline: &Spline, path: &Path) -> Result<(), FieldError> {
    let extent = spline.coefficients().extent();
    let bytes = extent.iter().map(|&e| u64::from(e)).product::<u64>() * 4;
    if bytes > MAX_EXPORT_BYTES {
        return Err(FieldError::TooLarge {
            what: format!("{} (coefficients of shape {extent:?})", path.display()),
            needed: bytes,
            limit: MAX_EXPORT_BYTES,
        });
    }
    let shape = extent.map(u64::from);
    super::write_atomically(path, |w| {
        let mut writer = npyz::WriteOptions::<f32>::new()
            .default_dtype()
            .shape(&shape)
            .writer(w)
            .begin_nd()?;
        let mut row = Vec::with_capacity(extent[2] as usize);
        for a in 0..i64::from(extent[0]) {
            for b in 0..i64::from(extent[1]) {
                row.clear();
                row.extend((0..i64::from(extent[2])).map(|c| spline.coefficients().get([a, b, c])));
                writer.extend(row.iter().copied())?;
            }
        }
        writer.finish()
    })
}

/// Writes the active cells' indices as int32 of shape (n, 3), rows (i, j, k) in key order.
pub fn write_active_cells_npy(active: &ActiveCells, path: &Path) -> Result<(), FieldError> {
    super::write_atomically(path, |w| {
        let shape = [active.len() as u64, 3];
        let mut writer = npyz::WriteOptions::<i32>::new()
            .default_dtype()
            .shape(&shape)
            .writer(w)
            .begin_nd()?;
        for n in 0..active.len() {
            writer.extend(active.cell_index(n).map(|v| v as i32))?;
        }
        writer.finish()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_npy<T: npyz::AutoSerialize + Copy>(path: &Path, shape: &[u64], data: &[T], order: Order) {
        let mut buf = Vec::new();
        let mut w = npyz::WriteOptions::<T>::new()
            .default_dtype()
            .shape(shape)
            .order(order)
            .writer(&mut buf)
            .begin_nd()
            .unwrap();
        w.extend(data.iter().copied()).unwrap();
        w.finish().unwrap();
        std::fs::write(path, buf).unwrap();
    }

    #[test]
    fn reads_f32_and_f64_volumes() {
        let dir = tempfile::tempdir().unwrap();
        let data: Vec<f64> = (0..24).map(|i| i as f64 * 0.25).collect();
        let p64 = dir.path().join("v64.npy");
        write_npy(&p64, &[2, 3, 4], &data, Order::C);
        let v = read_volume_npy(&p64).unwrap();
        assert_eq!(v.dims, [2, 3, 4]);
        assert_eq!(v.get(1, 2, 3), 5.75);
        let p32 = dir.path().join("v32.npy");
        let data32: Vec<f32> = data.iter().map(|&x| x as f32).collect();
        write_npy(&p32, &[2, 3, 4], &data32, Order::C);
        assert_eq!(read_volume_npy(&p32).unwrap(), v);
    }

    #[test]
    fn reads_big_endian_samples_and_the_padded_array_holds_the_same_samples() {
        let dir = tempfile::tempdir().unwrap();
        let values: Vec<f64> = (0..2 * 3 * 5).map(|i| f64::from(i) * 0.5 - 3.0).collect();
        for (descr, item) in [("'>f4'", 4), ("'>f8'", 8), ("'<f8'", 8)] {
            let mut data = Vec::new();
            for &v in &values {
                match (descr.as_bytes()[1], item) {
                    (b'>', 4) => data.extend_from_slice(&(v as f32).to_be_bytes()),
                    (b'>', _) => data.extend_from_slice(&v.to_be_bytes()),
                    _ => data.extend_from_slice(&v.to_le_bytes()),
                }
            }
            let path = dir.path().join("v.npy");
            let dict = format!("{{'descr': {descr}, 'fortran_order': False, 'shape': (2, 3, 5), }}");
            write_raw_npy(&path, &dict, &data);
            let volume = read_volume_npy(&path).unwrap();
            assert_eq!(
                volume.data,
                values.iter().map(|&v| v as f32).collect::<Vec<_>>(),
                "{descr}"
            );
            let padded = read_volume_npy_padded(&path).unwrap();
            assert_eq!(padded.dims(), [2, 3, 5]);
            assert_eq!(padded.get(1, 2, 4), volume.get(1, 2, 4));
            assert_eq!(padded.to_volume(), volume);
            let bytes = std::fs::read(&path).unwrap();
            assert_eq!(read_volume_npy_bytes(&bytes, &path).unwrap(), volume);
        }
    }

    /// A version 1 `.npy` of the header `dict` (as written) and `data`.
    fn write_raw_npy(path: &Path, dict: &str, data: &[u8]) {
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(dict.len() as u16 + 1).to_le_bytes());
        b.extend_from_slice(dict.as_bytes());
        b.push(b'\n');
        b.extend_from_slice(data);
        std::fs::write(path, b).unwrap();
    }

    #[test]
    fn refuses_bad_volumes_with_a_reason() {
        let dir = tempfile::tempdir().unwrap();
        type Make = Box<dyn Fn(&Path)>;
        let cases: Vec<(&str, Make, &str)> = vec![
            (
                "fortran",
                Box::new(|p| write_npy(p, &[2, 2, 2], &[0f32; 8], Order::Fortran)),
                "Fortran",
            ),
            (
                "dims",
                Box::new(|p| write_npy(p, &[4, 2], &[0f32; 8], Order::C)),
                "expected 3",
            ),
            (
                "int",
                Box::new(|p| write_npy(p, &[2, 2, 2], &[0i32; 8], Order::C)),
                "expected float32",
            ),
            (
                "zero",
                Box::new(|p| write_npy(p, &[2, 0, 2], &[0f32; 0], Order::C)),
                "empty",
            ),
            (
                "nan",
                Box::new(|p| write_npy(p, &[1, 1, 2], &[0.0f32, f32::NAN], Order::C)),
                "finite",
            ),
            (
                "magic",
                Box::new(|p| std::fs::write(p, b"not numpy at all").unwrap()),
                "not a .npy",
            ),
            (
                "nested",
                Box::new(|p| {
                    // Found by cargo fuzz: npyz's header parser took exponential time on it.
                    let dict = format!(
                        "{{'descr': '<f4', 'fortran_order': False, 'shape': {}(2,), }}",
                        "{".repeat(300)
                    );
                    write_raw_npy(p, &dict, &[0; 8]);
                }),
                "nests brackets",
            ),
            (
                "overflow",
                Box::new(|p| {
                    // Found by cargo fuzz: npyz's product of the axes overflowed.
                    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (4294967296, 4294967296, 4), }";
                    write_raw_npy(p, dict, &[]);
                }),
                "64 bits",
            ),
            (
                "expression",
                Box::new(|p| {
                    // Found by cargo fuzz: npyz evaluates the difference, then overflows.
                    let dict = "{'descr': '<f4', 'fortran_order': False, 'shape': (777777777777777777-77776, 6, 6), }";
                    write_raw_npy(p, dict, &[]);
                }),
                "whole numbers",
            ),
            (
                "truncated",
                Box::new(|p| {
                    write_npy(p, &[4, 4, 4], &[1f32; 64], Order::C);
                    let b = std::fs::read(p).unwrap();
                    std::fs::write(p, &b[..b.len() - 10]).unwrap();
                }),
                "truncated",
            ),
        ];
        for (name, make, expect) in cases {
            let path = dir.path().join(format!("{name}.npy"));
            make(&path);
            let err = read_volume_npy(&path).unwrap_err().to_string();
            assert!(
                err.contains(expect) && err.contains(&format!("{name}.npy")),
                "{name}: {err}"
            );
        }
    }
}
