//! `.npy` volumes in, coefficient and active-cell arrays out.

use std::path::Path;

use npyz::{DType, Order, WriterBuilder};

use crate::{ActiveCells, FieldError, Spline, Volume};

/// The largest coefficient array [`write_coefficients_npy`] writes: 8 GiB.
pub const MAX_EXPORT_BYTES: u64 = 8 << 30;

/// Reads a cell-centred volume: f32 or f64, C order, shape (nx, ny, nz), finite.
pub fn read_volume_npy(path: &Path) -> Result<Volume, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    let npy = npyz::NpyFile::new(&bytes[..]).map_err(|e| bad(format!("not a .npy file ({e})")))?;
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
