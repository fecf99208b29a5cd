//! `.npy` volumes in, coefficient and active-cell arrays out.

use std::path::Path;

use npyz::{DType, Order, WriterBuilder};

use crate::{ActiveCells, FieldError, Spline, Volume};

/// The largest coefficient array [`write_coefficients_npy`] writes: 8 GiB.
pub const MAX_EXPORT_BYTES: u64 = 8 << 30;

/// Reads a cell-centred volume: f32 or f64, C order, shape (nx, ny, nz), finite.
pub fn read_volume_npy(path: &Path) -> Result<Volume, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    read_volume_npy_bytes(&bytes, path)
}

/// [`read_volume_npy`] of a file's bytes; `path` only names the file in errors.
pub fn read_volume_npy_bytes(bytes: &[u8], path: &Path) -> Result<Volume, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    check_header(bytes).map_err(|m| bad(format!("not a .npy file ({m})")))?;
    let npy = npyz::NpyFile::new(bytes).map_err(|e| bad(format!("not a .npy file ({e})")))?;
    if npy.order() != Order::C {
        return Err(bad(
            "Fortran order; expected a C-order array (numpy.ascontiguousarray)".into()
        ));
    }
    let shape = npy.shape().to_vec();
    if shape.len() != 3 {
        return Err(bad(format!(
            "{} dimensions {shape:?}; expected 3, shape (nx, ny, nz)",
            shape.len()
        )));
    }
    if shape.iter().any(|&n| n == 0 || n > u64::from(u32::MAX)) {
        return Err(bad(format!(
            "shape {shape:?} has an empty or huge axis; expected 1 or more samples each"
        )));
    }
    let dims = [shape[0] as u32, shape[1] as u32, shape[2] as u32];
    let type_str = match npy.dtype() {
        DType::Plain(t) => t.to_string(),
        other => return Err(bad(format!("dtype {}; expected float32 or float64", other.descr()))),
    };
    let data: Vec<f32> = match &type_str[1..] {
        "f4" => npy.into_vec::<f32>(),
        "f8" => npy.into_vec::<f64>().map(|v| v.into_iter().map(|x| x as f32).collect()),
        _ => return Err(bad(format!("dtype {type_str}; expected float32 or float64"))),
    }
    .map_err(|e| bad(format!("data could not be read ({e}); is the file truncated?")))?;
    Volume::new(dims, data).map_err(|e| bad(e.to_string()))
}

/// The deepest nesting of brackets in a header cellmarch reads: the dict, then
/// the shape's tuple.
const MAX_HEADER_NESTING: usize = 2;

/// Checks the header's dict, in one pass, before npyz parses it: its Python
/// literal parser backtracks exponentially on deeply nested brackets (found by
/// `cargo fuzz`). A volume's header holds quoted strings, `True`/`False`, whole
/// numbers and at most a tuple inside the dict.
fn check_header(bytes: &[u8]) -> Result<(), String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("no .npy magic bytes at the start".into());
    }
    let (start, len) = match bytes[6] {
        1 => (10usize, usize::from(u16::from_le_bytes([bytes[8], bytes[9]]))),
        2 | 3 if bytes.len() >= 12 => (
            12,
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
        ),
        v => return Err(format!("format version {v}; expected 1, 2 or 3")),
    };
    let header = bytes
        .get(start..start.saturating_add(len))
        .ok_or_else(|| format!("the header of {len} bytes is cut short"))?;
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
    check_shape(header, bytes.len() - (start + len))
}

/// Checks that the header's shape is a tuple of whole numbers with as many
/// samples as `data` bytes can hold at 4 bytes or more each: npyz multiplies
/// the axes without a check (an overflow panic, found by `cargo fuzz`).
fn check_shape(header: &[u8], data: usize) -> Result<(), String> {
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
        Some(n) if n.saturating_mul(4) <= data as u64 => Ok(()),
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
