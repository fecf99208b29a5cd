//! Scans in: Wavefront `.obj` (through `tobj`) and `.ply` (through `ply-rs-bw`).

use std::path::Path;

use glam::DVec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};

use crate::{FieldError, Scan};

/// Reads a mesh or point cloud from an `.obj` or `.ply` file (by extension).
pub fn read_scan(path: &Path) -> Result<Scan, FieldError> {
    match extension(path).as_deref() {
        Some("obj") => read_obj(path),
        Some("ply") => read_ply(path),
        _ => Err(FieldError::bad_file(path, "unknown scan type; expected .obj or .ply")),
    }
}

/// The lower-case extension of `path`.
pub(crate) fn extension(path: &Path) -> Option<String> {
    path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase)
}

/// Reads an `.obj`: every object's triangles (polygons fanned), with its `vn` normals if
/// every vertex has one.
pub fn read_obj(path: &Path) -> Result<Scan, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    read_obj_bytes(&bytes, path)
}

/// [`read_obj`] of a file's bytes; `path` only names the file in errors.
pub fn read_obj_bytes(bytes: &[u8], path: &Path) -> Result<Scan, FieldError> {
    check_obj_indices(bytes).map_err(|m| FieldError::bad_file(path, m))?;
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut &*bytes, &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| FieldError::bad_file(path, format!("not a readable .obj file ({e})")))?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    let mut normals = Vec::new();
    let mut all_normals = true;
    for m in &models {
        let mesh = &m.mesh;
        let base = positions.len() as u32;
        positions.extend(mesh.positions.chunks_exact(3).map(|p| DVec3::new(p[0], p[1], p[2])));
        let count = mesh.positions.len() / 3;
        if mesh.normals.len() == mesh.positions.len() {
            normals.extend(mesh.normals.chunks_exact(3).map(|n| DVec3::new(n[0], n[1], n[2])));
        } else {
            all_normals = false;
        }
        for t in mesh.indices.chunks_exact(3) {
            if let Some(&bad) = t.iter().find(|&&i| i as usize >= count) {
                return Err(FieldError::bad_file(
                    path,
                    format!("a face refers to vertex {} but the object has {count}", bad + 1),
                ));
            }
            triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    let normals = (all_normals && !normals.is_empty()).then_some(normals);
    Scan::new(positions, triangles, normals).map_err(|e| FieldError::bad_file(path, e.to_string()))
}

/// Checks every index of a face, line or point element before tobj reads
/// them: it multiplies them unchecked, so a 20-digit index, or a relative
/// (negative) one reaching before the first vertex, overflowed (found by
/// `cargo fuzz`). Indices must fit in 32 bits, relative ones within the
/// positions, texture coordinates or normals given so far.
fn check_obj_indices(bytes: &[u8]) -> Result<(), String> {
    const KINDS: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let mut seen = [0u64; 3];
    for (n, line) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = String::from_utf8_lossy(line);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some("f" | "l" | "p") => {
                for (kind, part) in words.flat_map(|w| w.split('/').enumerate()) {
                    check_obj_index(part, seen[kind.min(2)])
                        .map_err(|why| format!("line {}: {} index {part} {why}", n + 1, KINDS[kind.min(2)]))?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Why the index `part` of an element with `seen` given so far is refused.
fn check_obj_index(part: &str, seen: u64) -> Result<(), String> {
    let Ok(i) = part.parse::<i64>() else {
        if !part.is_empty() && part.bytes().all(|b| b.is_ascii_digit() || b == b'-') {
            return Err(format!("is out of range; expected at most {}", u32::MAX));
        }
        // Empty (f 1//1) or not a number: tobj's to judge.
        return Ok(());
    };
    if i.unsigned_abs() > u64::from(u32::MAX) {
        return Err(format!("is out of range; expected at most {}", u32::MAX));
    }
    if i < 0 && i.unsigned_abs() > seen {
        return Err(format!("counts back past the first of the {seen} given before it"));
    }
    Ok(())
}

/// Checks that the elements a `.ply` header declares fit in the data after it
/// (at the least bytes each can take) before ply-rs reads them: it reads as
/// many as declared, so a count of 10^17 never ended (found by `cargo fuzz`).
fn check_ply_counts(bytes: &[u8]) -> Result<(), String> {
    let Some(end) = bytes.windows(10).position(|w| w == b"end_header") else {
        return Ok(());
    };
    let data = (bytes.len() - end - 10) as u64;
    let header = String::from_utf8_lossy(&bytes[..end]);
    let ascii = header.lines().any(|l| l.split_whitespace().nth(1) == Some("ascii"));
    // (name, count, least bytes of one element)
    let mut elements: Vec<(String, u64, u64)> = Vec::new();
    for line in header.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["element", name, count] => {
                let Ok(count) = count.parse::<u64>() else { return Ok(()) };
                elements.push(((*name).to_string(), count, 0));
            }
            ["property", kind, ..] => {
                // A list takes at least its count; ascii at least a digit and a space.
                let kind = if *kind == "list" {
                    words.get(2).copied().unwrap_or("")
                } else {
                    kind
                };
                let least = if ascii { 2 } else { ply_type_bytes(kind) };
                if let Some(last) = elements.last_mut() {
                    last.2 += least;
                }
            }
            _ => {}
        }
    }
    let mut needed = 0u64;
    for (name, count, least) in &elements {
        // An element of no properties still takes a line, or (binary) a byte to be honest about.
        needed = count
            .checked_mul((*least).max(1))
            .and_then(|b| needed.checked_add(b))
            .filter(|&b| b <= data)
            .ok_or_else(|| {
                format!("element '{name}' declares {count}, more than the {data} bytes after the header can hold")
            })?;
    }
    Ok(())
}

/// Bytes of a `.ply` scalar type (1 for an unknown name: ply-rs judges those).
fn ply_type_bytes(kind: &str) -> u64 {
    match kind {
        "short" | "int16" | "ushort" | "uint16" => 2,
        "int" | "int32" | "uint" | "uint32" | "float" | "float32" => 4,
        "double" | "float64" => 8,
        _ => 1,
    }
}

/// Reads a `.ply` (ascii, binary little or big endian): `vertex` with `x y z` and
/// optionally `nx ny nz`, and optionally `face` with `vertex_indices` (or `vertex_index`).
pub fn read_ply(path: &Path) -> Result<Scan, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    read_ply_bytes(&bytes, path)
}

/// [`read_ply`] of a file's bytes; `path` only names the file in errors.
pub fn read_ply_bytes(bytes: &[u8], path: &Path) -> Result<Scan, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    check_ply_counts(bytes).map_err(bad)?;
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut &*bytes)
        .map_err(|e| bad(format!("not a readable .ply file ({e})")))?;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| bad("no 'vertex' element; expected one with x, y, z".into()))?;
    let vector = |v: &DefaultElement, n: usize, keys: [&str; 3]| -> Result<DVec3, FieldError> {
        let get = |key: &str| {
            v.get(key).and_then(scalar).ok_or_else(|| {
                bad(format!(
                    "vertex {n} has no number '{key}'; expected {}",
                    keys.join(", ")
                ))
            })
        };
        Ok(DVec3::new(get(keys[0])?, get(keys[1])?, get(keys[2])?))
    };
    let positions = (vertices.iter().enumerate())
        .map(|(n, v)| vector(v, n, ["x", "y", "z"]))
        .collect::<Result<Vec<_>, _>>()?;
    let has_normals = vertices.first().is_some_and(|v| v.contains_key("nx"));
    let normals = has_normals
        .then(|| {
            (vertices.iter().enumerate())
                .map(|(n, v)| vector(v, n, ["nx", "ny", "nz"]))
                .collect::<Result<Vec<_>, _>>()
        })
        .transpose()?;
    let mut triangles = Vec::new();
    for (n, face) in ply.payload.get("face").into_iter().flatten().enumerate() {
        let list = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .and_then(index_list)
            .ok_or_else(|| bad(format!("face {n} has no index list 'vertex_indices'")))?;
        if list.iter().any(|&i| i < 0 || i as usize >= positions.len()) {
            return Err(bad(format!(
                "face {n} refers to vertices {list:?} but there are {} (0 to {})",
                positions.len(),
                positions.len().saturating_sub(1)
            )));
        }
        // A polygon becomes a fan of triangles; a face of fewer than 3 vertices adds none.
        for k in 1..list.len().saturating_sub(1) {
            triangles.push([list[0] as u32, list[k] as u32, list[k + 1] as u32]);
        }
    }
    Scan::new(positions, triangles, normals).map_err(|e| bad(e.to_string()))
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => f64::from(v),
        Property::UChar(v) => f64::from(v),
        Property::Short(v) => f64::from(v),
        Property::UShort(v) => f64::from(v),
        Property::Int(v) => f64::from(v),
        Property::UInt(v) => f64::from(v),
        Property::Float(v) => f64::from(v),
        Property::Double(v) => v,
        _ => return None,
    })
}

fn index_list(p: &Property) -> Option<Vec<i64>> {
    Some(match p {
        Property::ListChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUChar(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUShort(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        Property::ListUInt(v) => v.iter().map(|&i| i64::from(i)).collect(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ply_rs_bw::ply::{Addable, ElementDef, Encoding, Ply, PropertyDef, PropertyType, ScalarType};
    use ply_rs_bw::writer::Writer;

    const TETRA: [[f64; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    const FACES: [[i32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    fn write_ply(path: &Path, encoding: Encoding, faces: bool, normals: bool) {
        let mut ply = Ply::<DefaultElement>::new();
        ply.header.encoding = encoding;
        let mut vertex = ElementDef::new("vertex".to_string());
        let mut names = vec!["x", "y", "z"];
        if normals {
            names.extend(["nx", "ny", "nz"]);
        }
        for n in &names {
            vertex
                .properties
                .add(PropertyDef::new(n.to_string(), PropertyType::Scalar(ScalarType::Float)));
        }
        ply.header.elements.add(vertex);
        let rows: Vec<DefaultElement> = TETRA
            .iter()
            .map(|p| {
                let mut e = DefaultElement::new();
                for (k, n) in names.iter().enumerate() {
                    let v = if k < 3 { p[k] } else { p[k - 3] - 0.25 };
                    e.insert(n.to_string(), Property::Float(v as f32));
                }
                e
            })
            .collect();
        ply.payload.insert("vertex".to_string(), rows);
        if faces {
            let mut face = ElementDef::new("face".to_string());
            face.properties.add(PropertyDef::new(
                "vertex_indices".to_string(),
                PropertyType::List(ScalarType::UChar, ScalarType::Int),
            ));
            ply.header.elements.add(face);
            let rows = FACES
                .iter()
                .map(|f| {
                    let mut e = DefaultElement::new();
                    e.insert("vertex_indices".to_string(), Property::ListInt(f.to_vec()));
                    e
                })
                .collect();
            ply.payload.insert("face".to_string(), rows);
        }
        let mut file = std::fs::File::create(path).unwrap();
        Writer::new().write_ply(&mut file, &mut ply).unwrap();
    }

    #[test]
    fn ply_in_every_encoding_reads_the_same() {
        let dir = tempfile::tempdir().unwrap();
        for (name, enc) in [
            ("a", Encoding::Ascii),
            ("le", Encoding::BinaryLittleEndian),
            ("be", Encoding::BinaryBigEndian),
        ] {
            for (faces, normals) in [(true, false), (false, true), (true, true)] {
                let path = dir.path().join(format!("{name}{faces}{normals}.ply"));
                write_ply(&path, enc, faces, normals);
                let scan = read_scan(&path).unwrap();
                assert_eq!(scan.positions().len(), 4);
                assert_eq!(scan.positions()[3], DVec3::Z);
                assert_eq!(scan.triangles().len(), if faces { 4 } else { 0 });
                assert_eq!(scan.file_normals().is_some(), normals, "{path:?}");
            }
        }
    }

    #[test]
    fn obj_reads_polygons_as_triangles() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("q.obj");
        std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        let scan = read_scan(&path).unwrap();
        assert_eq!(scan.triangles().len(), 2);
        assert!(scan.file_normals().is_none());
    }

    #[test]
    fn broken_files_name_the_problem() {
        let dir = tempfile::tempdir().unwrap();
        let obj = dir.path().join("bad.obj");
        std::fs::write(&obj, "v 0 0 0\nf 1 2 3\n").unwrap();
        let e = read_scan(&obj).unwrap_err().to_string();
        assert!(e.contains("bad.obj"), "{e}");
        let ply = dir.path().join("bad.ply");
        std::fs::write(&ply, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n3 0 1 2\n").unwrap();
        let e = read_scan(&ply).unwrap_err().to_string();
        assert!(e.contains("face 0") && e.contains("bad.ply"), "{e}");
        let garbage = dir.path().join("g.ply");
        std::fs::write(&garbage, [0u8, 159, 146, 150, 1, 2]).unwrap();
        assert!(read_scan(&garbage).unwrap_err().to_string().contains("g.ply"));
        let garbage = dir.path().join("g.obj");
        std::fs::write(&garbage, [0u8, 159, 146, 150, 1, 2, b'\n', b'f', b' ', 0xff]).unwrap();
        assert!(read_scan(&garbage).unwrap_err().to_string().contains("g.obj"));
        // Found by cargo fuzz: tobj multiplied a 20-digit index with overflow.
        let huge = dir.path().join("huge.obj");
        std::fs::write(
            &huge,
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//99999999999999999999\n",
        )
        .unwrap();
        let e = read_scan(&huge).unwrap_err().to_string();
        assert!(
            e.contains("huge.obj") && e.contains("line 5") && e.contains("out of range"),
            "{e}"
        );
    }
}
