//! NIfTI-1 volumes (`.nii`, `.nii.gz`): the header through the `nifti` crate,
//! the samples decoded here, row by row, with the file's scaling.

use std::io::Read;
use std::path::Path;

use glam::DVec3;
use nifti::{Endianness, NiftiHeader, NiftiType};

use crate::FieldError;
use crate::io::scalar::{ScalarType, decode_scalars, first_non_finite, sample_range};
use crate::io::{DenseVolumeFile, FileSamples, VolumeKind, VolumeMetadata, VoxelFrame};

/// Bytes of a NIfTI-1 header.
const HEADER_BYTES: usize = 348;

/// The two bytes every gzip stream starts with.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// Reads volume `volume` (0 for a 3D file; the k-th of a 4D file's volumes) of
/// a NIfTI-1 single file, gzipped or not: u8, i8, i16, u16, i32, u32, i64,
/// u64, f32 or f64 in either byte order, scaled by `scl_slope` and
/// `scl_inter`, placed by the sform (else the qform, else the voxel sizes).
pub fn read_nifti(path: &Path, volume: u32) -> Result<DenseVolumeFile, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    read_nifti_bytes(&bytes, path, volume)
}

/// [`read_nifti`] of a file's bytes; `path` only names the file in errors.
pub fn read_nifti_bytes(bytes: &[u8], path: &Path, volume: u32) -> Result<DenseVolumeFile, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    if bytes.starts_with(&GZIP_MAGIC) {
        let mut decoder = flate2::read::MultiGzDecoder::new(bytes);
        let header_bytes = read_up_to(&mut decoder, HEADER_BYTES as u64).map_err(&bad)?;
        let layout = Layout::of(&header_bytes, volume).map_err(&bad)?;
        let wanted = layout.data_end() - HEADER_BYTES as u64;
        check_memory(path, &layout)?;
        let mut data = header_bytes;
        data.extend(read_up_to(&mut decoder, wanted).map_err(&bad)?);
        decode(&data, &layout).map_err(bad)
    } else {
        let layout = Layout::of(bytes, volume).map_err(&bad)?;
        check_memory(path, &layout)?;
        decode(bytes, &layout).map_err(bad)
    }
}

/// At most `limit` bytes of a gzip stream (all of them if it is shorter).
fn read_up_to(decoder: &mut impl Read, limit: u64) -> Result<Vec<u8>, String> {
    let mut out = Vec::new();
    decoder
        .take(limit)
        .read_to_end(&mut out)
        .map_err(|e| format!("the gzip stream could not be decompressed ({e})"))?;
    Ok(out)
}

fn check_memory(path: &Path, layout: &Layout) -> Result<(), FieldError> {
    crate::memory::check_available(
        || format!("reading {} ({:?} voxels)", path.display(), layout.dims),
        layout.data_end().saturating_add(layout.voxels() * 4),
    )
}

/// What the header says about one volume's samples.
struct Layout {
    header: NiftiHeader,
    dims: [u32; 3],
    datatype: NiftiType,
    sample: ScalarType,
    item: usize,
    /// Where the chosen volume's samples start.
    offset: u64,
    volumes: u32,
    volume: u32,
}

impl Layout {
    fn of(bytes: &[u8], volume: u32) -> Result<Self, String> {
        if bytes.len() < HEADER_BYTES {
            return Err(format!(
                "not a NIfTI-1 file ({} bytes; a header alone has {HEADER_BYTES}); is the file truncated?",
                bytes.len()
            ));
        }
        let header =
            NiftiHeader::from_reader(&bytes[..HEADER_BYTES]).map_err(|e| format!("not a NIfTI-1 file ({e})"))?;
        if &header.magic != b"n+1\0" {
            return Err(format!(
                "magic {:?}; expected \"n+1\" (a single .nii file; .hdr/.img pairs are not read)",
                String::from_utf8_lossy(&header.magic).trim_end_matches('\0')
            ));
        }
        let (dims, volumes) = spatial_dims(&header.dim)?;
        if volume >= volumes {
            return Err(format!(
                "--volume {volume}: the file holds {volumes} volume(s); expected 0 to {}",
                volumes - 1
            ));
        }
        let datatype = header
            .data_type()
            .map_err(|_| format!("datatype code {} is not a NIfTI type", header.datatype))?;
        let sample = scalar_type(datatype)?;
        let item = sample.bytes() as usize;
        let vox_offset = header.vox_offset;
        if !(vox_offset.is_finite() && vox_offset >= HEADER_BYTES as f32 && vox_offset < 1e12) {
            return Err(format!(
                "vox_offset {vox_offset}; expected the data to start at or after byte {HEADER_BYTES}"
            ));
        }
        let voxels: u64 = dims.iter().map(|&d| u64::from(d)).product();
        let offset = vox_offset as u64 + voxels * item as u64 * u64::from(volume);
        Ok(Self {
            header,
            dims,
            datatype,
            sample,
            item,
            offset,
            volumes,
            volume,
        })
    }

    fn voxels(&self) -> u64 {
        self.dims.iter().map(|&d| u64::from(d)).product()
    }

    fn data_end(&self) -> u64 {
        self.offset + self.voxels() * self.item as u64
    }
}

/// The three spatial sizes and the number of volumes (`dim[4]`, 1 for 3D).
fn spatial_dims(dim: &[u16; 8]) -> Result<([u32; 3], u32), String> {
    let rank = usize::from(dim[0]);
    if !(1..=7).contains(&rank) {
        return Err(format!("dim[0] = {}; expected 1 to 7 dimensions", dim[0]));
    }
    let size = |axis: usize| if axis <= rank { u32::from(dim[axis]) } else { 1 };
    if (1..=rank).any(|axis| dim[axis] == 0 || dim[axis] > i16::MAX as u16) {
        return Err(format!(
            "dimensions {:?}; expected 1 to {} voxels each",
            &dim[1..=rank],
            i16::MAX
        ));
    }
    if (5..=7).any(|axis| size(axis) > 1) {
        return Err(format!(
            "{rank} dimensions {:?}; expected a 3D volume or a 4D series of them",
            &dim[1..=rank]
        ));
    }
    Ok(([size(1), size(2), size(3)], size(4)))
}

/// The scalar type of a NIfTI datatype; others (complex, RGB, float128) are refused.
fn scalar_type(datatype: NiftiType) -> Result<ScalarType, String> {
    Ok(match datatype {
        NiftiType::Uint8 => ScalarType::U8,
        NiftiType::Int8 => ScalarType::I8,
        NiftiType::Int16 => ScalarType::I16,
        NiftiType::Uint16 => ScalarType::U16,
        NiftiType::Int32 => ScalarType::I32,
        NiftiType::Uint32 => ScalarType::U32,
        NiftiType::Float32 => ScalarType::F32,
        NiftiType::Int64 => ScalarType::I64,
        NiftiType::Uint64 => ScalarType::U64,
        NiftiType::Float64 => ScalarType::F64,
        other => {
            return Err(format!(
                "datatype {other:?} is not read; expected a scalar type (u8, i8, i16, u16, i32, u32, i64, u64, f32, f64)"
            ));
        }
    })
}

/// The chosen volume's samples, scaled, and the file's metadata.
fn decode(bytes: &[u8], layout: &Layout) -> Result<DenseVolumeFile, String> {
    let start = usize::try_from(layout.offset).unwrap_or(usize::MAX);
    let len = (layout.voxels() * layout.item as u64) as usize;
    let data = bytes.get(start..).and_then(|rest| rest.get(..len)).ok_or_else(|| {
        format!(
            "the data ends after {} of the {len} bytes that {:?} voxels of {:?} need; is the file truncated?",
            bytes.len().saturating_sub(start).min(len),
            layout.dims,
            layout.datatype
        )
    })?;
    let (slope, inter) = scaling(&layout.header);
    let mut values = vec![0.0f32; layout.voxels() as usize];
    let little = layout.header.endianness == Endianness::Little;
    decode_scalars(data, layout.sample, little, &mut values, |v| (v * slope + inter) as f32);
    if let Some(bad) = first_non_finite(&values) {
        let [nx, ny, _] = layout.dims.map(|d| d as usize);
        return Err(format!(
            "voxel [{}, {}, {}] is {} after scaling; expected finite values",
            bad % nx,
            bad / nx % ny,
            bad / (nx * ny),
            values[bad]
        ));
    }
    let (frame, source) = frame(&layout.header)?;
    let value_range = sample_range(&values);
    let metadata = VolumeMetadata {
        format: "NIfTI-1",
        datatype: type_name(layout.datatype).to_string(),
        dims: layout.dims,
        frame,
        value_range,
        kind: VolumeKind::Intensity,
        details: details(layout, source, slope, inter),
    };
    Ok(DenseVolumeFile {
        samples: FileSamples {
            dims: layout.dims,
            values,
        },
        metadata,
    })
}

/// `scl_slope` and `scl_inter`, or (1, 0) where the slope is zero or not finite.
fn scaling(header: &NiftiHeader) -> (f64, f64) {
    let (slope, inter) = (f64::from(header.scl_slope), f64::from(header.scl_inter));
    if slope != 0.0 && slope.is_finite() && inter.is_finite() {
        (slope, inter)
    } else {
        (1.0, 0.0)
    }
}

fn type_name(datatype: NiftiType) -> &'static str {
    match datatype {
        NiftiType::Uint8 => "uint8",
        NiftiType::Int8 => "int8",
        NiftiType::Int16 => "int16",
        NiftiType::Uint16 => "uint16",
        NiftiType::Int32 => "int32",
        NiftiType::Uint32 => "uint32",
        NiftiType::Int64 => "int64",
        NiftiType::Uint64 => "uint64",
        NiftiType::Float32 => "float32",
        _ => "float64",
    }
}

/// Which of the header's transforms placed the voxels.
#[derive(Debug, Clone, Copy)]
enum FrameSource {
    Sform,
    Qform,
    VoxelSizes,
}

/// Voxel centres from the sform where its code is set, else the qform, else
/// the voxel sizes alone (NIfTI's "method 1").
fn frame(header: &NiftiHeader) -> Result<(VoxelFrame, FrameSource), String> {
    let (frame, source) = if header.sform_code > 0 {
        let rows = [header.srow_x, header.srow_y, header.srow_z].map(|r| r.map(f64::from));
        let column = |a: usize| DVec3::new(rows[0][a], rows[1][a], rows[2][a]);
        let frame = VoxelFrame {
            origin: column(3),
            axes: [column(0), column(1), column(2)],
        };
        (frame, FrameSource::Sform)
    } else if header.qform_code > 0 {
        (qform_frame(header), FrameSource::Qform)
    } else {
        let pixdim = header.pixdim.map(|p| f64::from(p).abs());
        let frame = VoxelFrame {
            origin: DVec3::ZERO,
            axes: [DVec3::X * pixdim[1], DVec3::Y * pixdim[2], DVec3::Z * pixdim[3]],
        };
        (frame, FrameSource::VoxelSizes)
    };
    let usable = frame.origin.is_finite() && frame.axes.iter().all(|a| a.is_finite() && a.length() > 0.0);
    if !usable {
        return Err(format!(
            "the {source:?} gives voxel axes {:?} and origin {}; expected finite axes of positive length",
            frame.axes, frame.origin
        ));
    }
    Ok((frame, source))
}

/// The qform: a rotation from the quaternion (b, c, d), the voxel sizes, qfac
/// (pixdim[0], -1 flips the third axis) and the offset.
fn qform_frame(header: &NiftiHeader) -> VoxelFrame {
    let [b, c, d] = [header.quatern_b, header.quatern_c, header.quatern_d].map(f64::from);
    let a2 = 1.0 - (b * b + c * c + d * d);
    let (a, b, c, d) = if a2 < 1e-7 {
        let norm = (b * b + c * c + d * d).sqrt().max(f64::MIN_POSITIVE);
        (0.0, b / norm, c / norm, d / norm)
    } else {
        (a2.sqrt(), b, c, d)
    };
    let rotation = [
        DVec3::new(
            a * a + b * b - c * c - d * d,
            2.0 * (b * c + a * d),
            2.0 * (b * d - a * c),
        ),
        DVec3::new(
            2.0 * (b * c - a * d),
            a * a + c * c - b * b - d * d,
            2.0 * (c * d + a * b),
        ),
        DVec3::new(
            2.0 * (b * d + a * c),
            2.0 * (c * d - a * b),
            a * a + d * d - c * c - b * b,
        ),
    ];
    let qfac = if header.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
    let pixdim = header.pixdim.map(|p| f64::from(p).abs());
    VoxelFrame {
        origin: DVec3::new(
            header.quatern_x.into(),
            header.quatern_y.into(),
            header.quatern_z.into(),
        ),
        axes: [
            rotation[0] * pixdim[1],
            rotation[1] * pixdim[2],
            rotation[2] * pixdim[3] * qfac,
        ],
    }
}

fn details(layout: &Layout, source: FrameSource, slope: f64, inter: f64) -> Vec<(String, String)> {
    let h = &layout.header;
    let unit = match h.xyzt_units & 0x07 {
        1 => "m",
        2 => "mm",
        3 => "um",
        _ => "unknown",
    };
    let mut details = vec![
        (
            "placed by".to_string(),
            match source {
                FrameSource::Sform => format!("sform (code {})", h.sform_code),
                FrameSource::Qform => format!("qform (code {})", h.qform_code),
                FrameSource::VoxelSizes => "voxel sizes (no sform or qform)".to_string(),
            },
        ),
        ("spatial unit".to_string(), unit.to_string()),
        ("scl_slope".to_string(), slope.to_string()),
        ("scl_inter".to_string(), inter.to_string()),
        (
            "byte order".to_string(),
            if h.endianness == Endianness::Little {
                "little-endian"
            } else {
                "big-endian"
            }
            .to_string(),
        ),
        ("volume".to_string(), format!("{} of {}", layout.volume, layout.volumes)),
    ];
    let description = String::from_utf8_lossy(&h.descrip)
        .trim_end_matches('\0')
        .trim()
        .to_string();
    if !description.is_empty() {
        details.push(("description".to_string(), description));
    }
    details
}
