//! NRRD volumes (teem's format: `.nrrd` with the data attached after the
//! header, `.nhdr` with it in a detached data file).
//!
//! Read: a `NRRD0001` to `NRRD0005` header of `field: value` lines (CRLF
//! tolerated, `#` comments skipped, `key:=value` pairs kept in the details),
//! every scalar type and its aliases, 3 axes (or 4 of which one has size 1),
//! raw, gzip and ascii encodings in either byte order, `line skip` and
//! `byte skip` (-1 for raw: the data is the file's last bytes), one detached
//! `data file`, and the frame from `space directions` (else `spacings`) and
//! `space origin`, in the space's own coordinates. Refused, each with what was
//! expected: `block` samples, bzip2 and hex data, lists and format strings of
//! data files, time spaces, non-finite samples or frames.

use std::borrow::Cow;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::FieldError;
use crate::io::scalar::{ScalarType as SampleType, decode_scalars, first_non_finite, sample_range};
use crate::io::{DenseVolumeFile, FileSamples, VolumeKind, VolumeMetadata, VoxelFrame};

/// Reads a NRRD volume: a `.nrrd` (header and data in one file) or a `.nhdr`
/// whose `data file` lies beside it.
pub fn read_nrrd(path: &Path) -> Result<DenseVolumeFile, FieldError> {
    let bytes = read_regular_file(path).map_err(|e| FieldError::io(path, e))?;
    read_nrrd_bytes(&bytes, path)
}

/// [`read_nrrd`] of the bytes of a `.nrrd` or `.nhdr`; `path` names the file
/// in errors and is where a detached header's data file is looked for (its
/// name relative to `path`'s folder).
pub fn read_nrrd_bytes(bytes: &[u8], path: &Path) -> Result<DenseVolumeFile, FieldError> {
    let bad = |message: String| FieldError::bad_file(path, message);
    let header = Header::parse(bytes).map_err(bad)?;
    let layout = Layout::from_header(&header).map_err(bad)?;
    let stored = stored_data(bytes, &header, &layout, path)?;
    let data = skip_lines(&stored, layout.line_skip).map_err(bad)?;
    let values = decode(data, &layout, path)?;
    if let Some(index) = first_non_finite(&values) {
        return Err(bad(format!(
            "voxel {:?} is {}; expected finite values (within f32's range)",
            voxel_of(index, layout.dims),
            values[index]
        )));
    }
    Ok(volume_file(values, header, layout))
}

/// The most bytes of any one detail's value kept (header lines can be long).
const MAX_DETAIL_CHARS: usize = 200;

/// The most `key:=value` pairs kept in the details.
const MAX_KEY_VALUES: usize = 8;

/// The header as written: its version line, its fields and its key/value pairs.
struct Header {
    /// The magic line, e.g. `NRRD0004`.
    version: String,
    /// (canonical field name, value), in the file's order.
    fields: Vec<(&'static str, String)>,
    /// `key:=value` pairs, in the file's order.
    key_values: Vec<(String, String)>,
    /// Where the attached data starts: after the blank line that ends the
    /// header, `None` where the header runs to the end of the bytes.
    data_start: Option<usize>,
}

/// NRRD's field names, the canonical spelling first and then its aliases.
const FIELDS: &[&[&str]] = &[
    &["content"],
    &["number"],
    &["type"],
    &["block size", "blocksize"],
    &["dimension"],
    &["space"],
    &["space dimension"],
    &["sizes"],
    &["space directions"],
    &["thicknesses"],
    &["axis mins", "axismins"],
    &["axis maxs", "axismaxs"],
    &["spacings"],
    &["centers", "centerings"],
    &["kinds"],
    &["labels"],
    &["units"],
    &["min"],
    &["max"],
    &["old min", "oldmin"],
    &["old max", "oldmax"],
    &["endian"],
    &["encoding"],
    &["line skip", "lineskip"],
    &["byte skip", "byteskip"],
    &["sample units", "sampleunits"],
    &["space units"],
    &["space origin"],
    &["measurement frame"],
    &["data file", "datafile"],
];

/// Fields kept in the details as written, beside those the reader interprets.
const DETAIL_FIELDS: &[&str] = &[
    "content",
    "kinds",
    "space units",
    "centers",
    "labels",
    "measurement frame",
];

/// The canonical name of a field (case and runs of spaces ignored), if NRRD has it.
fn canonical_field(name: &str) -> Option<&'static str> {
    let name = name
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .to_ascii_lowercase();
    FIELDS
        .iter()
        .find(|spellings| spellings.contains(&name.as_str()))
        .map(|spellings| spellings[0])
}

/// One line of the header, without its line end.
enum Line<'a> {
    Comment,
    End,
    Field(&'static str, &'a str),
    KeyValue(&'a str, &'a str),
    Unknown,
}

impl<'a> Line<'a> {
    /// Classifies a header line (number `number`, counted from 1, for messages).
    fn parse(text: &'a str, number: usize) -> Result<Self, String> {
        if text.is_empty() {
            return Ok(Line::End);
        }
        if text.starts_with('#') {
            return Ok(Line::Comment);
        }
        if let Some((name, value)) = text.split_once(':') {
            if let Some(value) = value.strip_prefix('=') {
                return Ok(Line::KeyValue(name, value));
            }
            if let Some(field) = canonical_field(name) {
                return Ok(Line::Field(field, value.trim()));
            }
        }
        if let Some((key, value)) = text.split_once(":=") {
            return Ok(Line::KeyValue(key, value));
        }
        if text.contains(':') {
            return Ok(Line::Unknown);
        }
        Err(format!(
            "header line {number} ('{}') is neither 'field: value' nor 'key:=value'; expected a NRRD header",
            shortened(text)
        ))
    }
}

impl Header {
    /// Reads the magic line and the header lines up to the blank line (or the end).
    fn parse(bytes: &[u8]) -> Result<Self, String> {
        let mut lines = HeaderLines { bytes, at: 0 };
        let version = lines.next_line().unwrap_or(b"");
        let version = check_magic(version)?;
        let mut header = Header {
            version,
            fields: Vec::new(),
            key_values: Vec::new(),
            data_start: None,
        };
        let mut number = 1;
        while let Some(line) = lines.next_line() {
            number += 1;
            let text = std::str::from_utf8(line)
                .map_err(|_| format!("header line {number} is not text (UTF-8); expected 'field: value'"))?;
            match Line::parse(text, number)? {
                Line::End => {
                    header.data_start = Some(lines.at);
                    break;
                }
                Line::Field(name, value) => header.add_field(name, value)?,
                Line::KeyValue(key, value) => header.key_values.push((key.to_string(), value.to_string())),
                Line::Comment | Line::Unknown => {}
            }
        }
        Ok(header)
    }

    /// Adds a field, refusing a second one of the same name.
    fn add_field(&mut self, name: &'static str, value: &str) -> Result<(), String> {
        if self.field(name).is_some() {
            return Err(format!("the field '{name}' is given twice; expected it once"));
        }
        self.fields.push((name, value.to_string()));
        Ok(())
    }

    /// The value of a field, by its canonical name.
    fn field(&self, name: &str) -> Option<&str> {
        self.fields.iter().find(|(n, _)| *n == name).map(|(_, v)| v.as_str())
    }

    /// The value of a field that must be there.
    fn required(&self, name: &str) -> Result<&str, String> {
        self.field(name)
            .ok_or_else(|| format!("the header has no '{name}' field; expected one"))
    }
}

/// The header's lines, each without its `\n` or `\r\n`.
struct HeaderLines<'a> {
    bytes: &'a [u8],
    /// Where the next line starts.
    at: usize,
}

impl<'a> HeaderLines<'a> {
    fn next_line(&mut self) -> Option<&'a [u8]> {
        let rest = self.bytes.get(self.at..).filter(|rest| !rest.is_empty())?;
        let (line, used) = match rest.iter().position(|&b| b == b'\n') {
            Some(end) => (&rest[..end], end + 1),
            None => (rest, rest.len()),
        };
        self.at += used;
        Some(line.strip_suffix(b"\r").unwrap_or(line))
    }
}

/// Checks the magic line, `NRRD0001` to `NRRD0005`, and returns it.
fn check_magic(line: &[u8]) -> Result<String, String> {
    let text = String::from_utf8_lossy(line);
    match line {
        [b'N', b'R', b'R', b'D', b'0', b'0', b'0', b'1'..=b'5'] => Ok(text.into_owned()),
        _ if line.starts_with(b"NRRD") => Err(format!(
            "the magic line '{}' names an unknown NRRD version; expected NRRD0001 to NRRD0005",
            shortened(&text)
        )),
        _ => Err("not a NRRD file: it does not start with a NRRD000X magic line".to_string()),
    }
}

/// `text`, cut to [`MAX_DETAIL_CHARS`] characters.
fn shortened(text: &str) -> String {
    match text.char_indices().nth(MAX_DETAIL_CHARS) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_string(),
    }
}

/// Every spelling of each type that NRRD accepts.
const TYPE_NAMES: &[(SampleType, &[&str])] = &[
    (SampleType::I8, &["signed char", "int8", "int8_t"]),
    (SampleType::U8, &["uchar", "unsigned char", "uint8", "uint8_t"]),
    (
        SampleType::I16,
        &[
            "short",
            "short int",
            "signed short",
            "signed short int",
            "int16",
            "int16_t",
        ],
    ),
    (
        SampleType::U16,
        &["ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"],
    ),
    (SampleType::I32, &["int", "signed int", "int32", "int32_t"]),
    (SampleType::U32, &["uint", "unsigned int", "uint32", "uint32_t"]),
    (
        SampleType::I64,
        &[
            "longlong",
            "long long",
            "long long int",
            "signed long long",
            "signed long long int",
            "int64",
            "int64_t",
        ],
    ),
    (
        SampleType::U64,
        &[
            "ulonglong",
            "unsigned long long",
            "unsigned long long int",
            "uint64",
            "uint64_t",
        ],
    ),
    (SampleType::F32, &["float"]),
    (SampleType::F64, &["double"]),
];

impl SampleType {
    /// The type a `type` field names (case and runs of spaces ignored).
    fn parse(value: &str) -> Result<Self, String> {
        let name = value
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
            .to_ascii_lowercase();
        if name == "block" {
            return Err("type 'block' (opaque blocks of bytes) is not supported; expected a scalar type".into());
        }
        TYPE_NAMES
            .iter()
            .find(|(_, names)| names.contains(&name.as_str()))
            .map(|(t, _)| *t)
            .ok_or_else(|| {
                format!(
                    "type '{}' is not a NRRD type; expected a scalar type such as uchar, short, ushort, int, float \
                     or double",
                    shortened(value)
                )
            })
    }

    /// The type's usual NRRD name.
    fn name(self) -> &'static str {
        match self {
            SampleType::I8 => "signed char",
            SampleType::U8 => "uchar",
            SampleType::I16 => "short",
            SampleType::U16 => "ushort",
            SampleType::I32 => "int",
            SampleType::U32 => "uint",
            SampleType::I64 => "longlong",
            SampleType::U64 => "ulonglong",
            SampleType::F32 => "float",
            SampleType::F64 => "double",
        }
    }

    /// The type's range where it is an integer type: (min, max).
    fn integer_range(self) -> Option<(i128, i128)> {
        match self {
            SampleType::I8 => Some((i8::MIN.into(), i8::MAX.into())),
            SampleType::U8 => Some((0, u8::MAX.into())),
            SampleType::I16 => Some((i16::MIN.into(), i16::MAX.into())),
            SampleType::U16 => Some((0, u16::MAX.into())),
            SampleType::I32 => Some((i32::MIN.into(), i32::MAX.into())),
            SampleType::U32 => Some((0, u32::MAX.into())),
            SampleType::I64 => Some((i64::MIN.into(), i64::MAX.into())),
            SampleType::U64 => Some((0, u64::MAX.into())),
            SampleType::F32 | SampleType::F64 => None,
        }
    }
}

/// How the data is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Raw,
    Gzip,
    Ascii,
}

impl Encoding {
    fn parse(value: &str) -> Result<Self, String> {
        match value.to_ascii_lowercase().as_str() {
            "raw" => Ok(Encoding::Raw),
            "gzip" | "gz" => Ok(Encoding::Gzip),
            "ascii" | "text" | "txt" => Ok(Encoding::Ascii),
            "bzip2" | "bz2" | "hex" => Err(format!(
                "encoding '{value}' is not supported; expected raw, gzip or ascii (e.g. unu save -e gzip)"
            )),
            _ => Err(format!(
                "encoding '{}' is not a NRRD encoding; expected raw, gzip or ascii",
                shortened(value)
            )),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Encoding::Raw => "raw",
            Encoding::Gzip => "gzip",
            Encoding::Ascii => "ascii",
        }
    }
}

/// Where the data's bytes start, after the line skip.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ByteSkip {
    /// This many bytes in (of the decompressed data, for gzip).
    Forward(u64),
    /// The data is the last bytes of the file (`byte skip: -1`, raw only).
    FromEnd,
}

/// What the header says about the samples and where they are.
struct Layout {
    sample: SampleType,
    /// Voxels along the three spatial axes.
    dims: [u32; 3],
    /// Samples in all (the product of every size).
    count: u64,
    /// The axis of size 1 dropped from a 4-axis file.
    dropped_axis: Option<usize>,
    encoding: Encoding,
    little_endian: bool,
    frame: VoxelFrame,
    line_skip: u64,
    byte_skip: ByteSkip,
    data_file: Option<String>,
}

impl Layout {
    fn from_header(header: &Header) -> Result<Self, String> {
        let sample = SampleType::parse(header.required("type")?)?;
        let dimension = parse_dimension(header.required("dimension")?)?;
        let sizes = parse_sizes(header.required("sizes")?, dimension)?;
        let count = sample_count(&sizes, sample)?;
        let encoding = Encoding::parse(header.required("encoding")?)?;
        let little_endian = parse_endian(header.field("endian"), sample, encoding)?;
        let space_dimension = parse_space(header)?;
        let directions = header
            .field("space directions")
            .map(|v| parse_directions(v, dimension, space_dimension))
            .transpose()?;
        let spacings = header
            .field("spacings")
            .map(|v| parse_spacings(v, dimension))
            .transpose()?;
        let (kept, dropped_axis) = spatial_axes(&sizes, directions.as_deref(), spacings.as_deref())?;
        let origin = header
            .field("space origin")
            .map(|v| parse_vector(v, space_dimension).map_err(|m| format!("space origin: {m}")))
            .transpose()?
            .unwrap_or(DVec3::ZERO);
        let axes = frame_axes(kept, directions.as_deref(), spacings.as_deref())?;
        let byte_skip = parse_byte_skip(header.field("byte skip"), encoding)?;
        Ok(Layout {
            sample,
            dims: kept.map(|a| sizes[a]),
            count,
            dropped_axis,
            encoding,
            little_endian,
            frame: VoxelFrame { origin, axes },
            line_skip: parse_count("line skip", header.field("line skip"))?,
            byte_skip,
            data_file: header.field("data file").map(parse_data_file).transpose()?,
        })
    }

    /// Bytes of the encoded samples (raw or decompressed).
    fn data_bytes(&self) -> u64 {
        // Cannot overflow: `sample_count` checked the product with the type's bytes.
        self.count * self.sample.bytes()
    }
}

/// The `dimension`: 3, or 4 where one axis has size 1.
fn parse_dimension(value: &str) -> Result<usize, String> {
    match value.parse::<usize>() {
        Ok(d @ (3 | 4)) => Ok(d),
        _ => Err(format!(
            "dimension '{}'; expected 3 axes (or 4 with one axis of size 1)",
            shortened(value)
        )),
    }
}

/// The `sizes`: one whole number from 1 to `u32::MAX` per axis.
fn parse_sizes(value: &str, dimension: usize) -> Result<Vec<u32>, String> {
    let sizes: Vec<&str> = value.split_whitespace().collect();
    if sizes.len() != dimension {
        return Err(format!(
            "sizes '{}' has {} numbers; expected one per axis ({dimension})",
            shortened(value),
            sizes.len()
        ));
    }
    sizes
        .iter()
        .enumerate()
        .map(|(axis, size)| match size.parse::<u32>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!(
                "sizes: axis {axis} has '{}' samples; expected a whole number from 1 to {}",
                shortened(size),
                u32::MAX
            )),
        })
        .collect()
}

/// The number of samples of `sizes`, refused where it or its bytes overflow 64 bits.
fn sample_count(sizes: &[u32], sample: SampleType) -> Result<u64, String> {
    sizes
        .iter()
        .try_fold(1u64, |n, &s| n.checked_mul(u64::from(s)))
        .filter(|n| n.checked_mul(sample.bytes()).is_some())
        .ok_or_else(|| format!("sizes {sizes:?} make more bytes of samples than 64 bits count; expected a real volume"))
}

/// Whether the data is little-endian: `endian` is required for multi-byte
/// samples stored as bytes.
fn parse_endian(value: Option<&str>, sample: SampleType, encoding: Encoding) -> Result<bool, String> {
    match value.map(str::to_ascii_lowercase).as_deref() {
        Some("little") => Ok(true),
        Some("big") => Ok(false),
        Some(_) => Err(format!(
            "endian '{}'; expected little or big",
            shortened(value.unwrap_or_default())
        )),
        None if sample.bytes() == 1 || encoding == Encoding::Ascii => Ok(true),
        None => Err(format!(
            "the header has no 'endian' field; expected 'endian: little' or 'endian: big' for {}-byte samples",
            sample.bytes()
        )),
    }
}

/// Spaces of three world coordinates (long and short names); the others of
/// NRRD add a time coordinate.
const SPACES_3D: &[&str] = &[
    "right-anterior-superior",
    "ras",
    "left-anterior-superior",
    "las",
    "left-posterior-superior",
    "lps",
    "scanner-xyz",
    "3d-right-handed",
    "3d-left-handed",
];

/// NRRD's spaces with a time coordinate.
const SPACES_WITH_TIME: &[&str] = &[
    "right-anterior-superior-time",
    "rast",
    "left-anterior-superior-time",
    "last",
    "left-posterior-superior-time",
    "lpst",
    "scanner-xyz-time",
    "3d-right-handed-time",
    "3d-left-handed-time",
];

/// The world's coordinates per vector (3) from `space` or `space dimension`,
/// refusing spaces of other dimensions.
fn parse_space(header: &Header) -> Result<usize, String> {
    if let Some(space) = header.field("space") {
        let name = space.to_ascii_lowercase();
        if SPACES_WITH_TIME.contains(&name.as_str()) {
            return Err(format!(
                "space '{space}' has a time coordinate; expected a 3D space such as left-posterior-superior"
            ));
        }
        if !SPACES_3D.contains(&name.as_str()) {
            return Err(format!(
                "space '{}' is not a NRRD space; expected e.g. left-posterior-superior, right-anterior-superior \
                 or 3D-right-handed",
                shortened(space)
            ));
        }
    }
    match header.field("space dimension") {
        None | Some("3") => Ok(3),
        Some(other) => Err(format!(
            "space dimension '{}'; expected 3 world coordinates",
            shortened(other)
        )),
    }
}

/// The `space directions`: a vector like `(1,0,0)` or `none` per axis.
fn parse_directions(value: &str, dimension: usize, space_dimension: usize) -> Result<Vec<Option<DVec3>>, String> {
    let mut directions = Vec::new();
    let mut rest = value.trim_start();
    while !rest.is_empty() {
        let (entry, after) = match rest.strip_prefix('(') {
            Some(inner) => {
                let end = inner
                    .find(')')
                    .ok_or_else(|| format!("space directions: '{}' has no ')'", shortened(rest)))?;
                (&rest[..end + 2], &inner[end + 1..])
            }
            None => rest.split_at(rest.find(char::is_whitespace).unwrap_or(rest.len())),
        };
        directions.push(parse_direction(entry, space_dimension)?);
        rest = after.trim_start();
    }
    if directions.len() != dimension {
        return Err(format!(
            "space directions '{}' has {} entries; expected one per axis ({dimension})",
            shortened(value),
            directions.len()
        ));
    }
    Ok(directions)
}

/// One entry of `space directions`: a vector of non-zero length, or `none`.
fn parse_direction(entry: &str, space_dimension: usize) -> Result<Option<DVec3>, String> {
    if entry.eq_ignore_ascii_case("none") {
        return Ok(None);
    }
    let vector = parse_vector(entry, space_dimension).map_err(|m| format!("space directions: {m}"))?;
    if vector.length() == 0.0 || !vector.length().is_finite() {
        return Err(format!(
            "space directions: '{entry}' has length {}; expected a step of non-zero finite length",
            vector.length()
        ));
    }
    Ok(Some(vector))
}

/// A vector `(x,y,z)` of finite numbers.
fn parse_vector(text: &str, space_dimension: usize) -> Result<DVec3, String> {
    let inner = text
        .trim()
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| format!("'{}' is not a vector; expected one like (1,0,0)", shortened(text)))?;
    let numbers: Vec<f64> = inner
        .split(',')
        .map(|c| c.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("'{}' is not a vector of finite numbers", shortened(text)))?;
    match numbers[..] {
        [x, y, z] if space_dimension == 3 => Ok(DVec3::new(x, y, z)),
        _ => Err(format!(
            "'{}' has {} coordinates; expected {space_dimension}",
            shortened(text),
            numbers.len()
        )),
    }
}

/// The `spacings`: a number (or `nan`, for a non-spatial axis) per axis.
fn parse_spacings(value: &str, dimension: usize) -> Result<Vec<f64>, String> {
    let spacings: Vec<f64> = value
        .split_whitespace()
        .map(|s| s.parse::<f64>().ok().filter(|v| !v.is_infinite()))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("spacings '{}' are not numbers", shortened(value)))?;
    if spacings.len() != dimension {
        return Err(format!(
            "spacings '{}' has {} numbers; expected one per axis ({dimension})",
            shortened(value),
            spacings.len()
        ));
    }
    Ok(spacings)
}

/// The three spatial axes and the dropped one of a 4-axis file: the axis of
/// size 1 that `space directions` (or `spacings`) mark as non-spatial, else
/// the first axis of size 1.
fn spatial_axes(
    sizes: &[u32],
    directions: Option<&[Option<DVec3>]>,
    spacings: Option<&[f64]>,
) -> Result<([usize; 3], Option<usize>), String> {
    if sizes.len() == 3 {
        return Ok(([0, 1, 2], None));
    }
    let marked: Vec<usize> = match (directions, spacings) {
        (Some(d), _) => (0..sizes.len()).filter(|&a| d[a].is_none()).collect(),
        (None, Some(s)) => (0..sizes.len()).filter(|&a| s[a].is_nan()).collect(),
        (None, None) => Vec::new(),
    };
    if marked.len() > 1 {
        return Err(format!(
            "axes {marked:?} are not spatial; expected 3 spatial axes of the 4"
        ));
    }
    let dropped = match marked.first() {
        Some(&axis) => axis,
        None => sizes.iter().position(|&s| s == 1).ok_or_else(|| {
            format!("dimension 4 with sizes {sizes:?}; expected 3 axes, or 4 with one axis of size 1")
        })?,
    };
    if sizes[dropped] != 1 {
        return Err(format!(
            "axis {dropped} is not spatial and has {} samples; expected 1 (one 3D volume)",
            sizes[dropped]
        ));
    }
    let mut kept = [0; 3];
    for (slot, axis) in kept.iter_mut().zip((0..4).filter(|&a| a != dropped)) {
        *slot = axis;
    }
    Ok((kept, Some(dropped)))
}

/// The step along each spatial axis: its space direction, else its spacing
/// along the unit axis (1 where neither is given).
fn frame_axes(
    kept: [usize; 3],
    directions: Option<&[Option<DVec3>]>,
    spacings: Option<&[f64]>,
) -> Result<[DVec3; 3], String> {
    let unit = [DVec3::X, DVec3::Y, DVec3::Z];
    let mut axes = unit;
    for (slot, (&axis, unit)) in axes.iter_mut().zip(kept.iter().zip(unit)) {
        *slot = match (directions, spacings) {
            (Some(d), _) => d[axis].ok_or_else(|| {
                format!("space directions: axis {axis} is none; expected a vector for each spatial axis")
            })?,
            (None, Some(s)) if s[axis].is_finite() && s[axis] != 0.0 => unit * s[axis],
            (None, Some(s)) => {
                return Err(format!(
                    "spacings: axis {axis} is {}; expected a finite, non-zero spacing",
                    s[axis]
                ));
            }
            (None, None) => unit,
        };
    }
    Ok(axes)
}

/// A whole number field (`line skip`), 0 where absent.
fn parse_count(name: &str, value: Option<&str>) -> Result<u64, String> {
    value.map_or(Ok(0), |v| {
        v.parse::<u64>()
            .map_err(|_| format!("{name} '{}'; expected a whole number", shortened(v)))
    })
}

/// The `byte skip`: 0 or more, or -1 for raw data at the end of the file.
fn parse_byte_skip(value: Option<&str>, encoding: Encoding) -> Result<ByteSkip, String> {
    match value {
        None => Ok(ByteSkip::Forward(0)),
        Some("-1") if encoding == Encoding::Raw => Ok(ByteSkip::FromEnd),
        Some("-1") => Err(format!(
            "byte skip -1 is only for raw data; expected 0 or more for {} data",
            encoding.name()
        )),
        Some(v) => v.parse::<u64>().map(ByteSkip::Forward).map_err(|_| {
            format!(
                "byte skip '{}'; expected a whole number (or -1 for raw data)",
                shortened(v)
            )
        }),
    }
}

/// The single file name of `data file`; its list and format-string forms are refused.
fn parse_data_file(value: &str) -> Result<String, String> {
    let words: Vec<&str> = value.split_whitespace().collect();
    match words[..] {
        [] => Err("data file is empty; expected the name of the file that holds the data".into()),
        ["LIST", ..] => {
            Err("data file LIST (the data in several files) is not supported; expected a single data file".into())
        }
        [first, _, ..] if first.contains('%') => Err(format!(
            "data file '{}' is a format string for several files, which is not supported; expected a single data \
             file",
            shortened(value)
        )),
        _ => Ok(value.to_string()),
    }
}

/// The bytes that hold the data: after the header's blank line, or the
/// detached data file's.
fn stored_data<'a>(
    bytes: &'a [u8],
    header: &Header,
    layout: &Layout,
    path: &Path,
) -> Result<Cow<'a, [u8]>, FieldError> {
    if let Some(name) = &layout.data_file {
        let data_path = data_file_path(path, name);
        return read_regular_file(&data_path).map(Cow::Owned).map_err(|e| {
            FieldError::bad_file(
                path,
                format!(
                    "the data file {} could not be read ({e}); expected it where 'data file: {}' names it, \
                     relative to the header's folder",
                    data_path.display(),
                    shortened(name)
                ),
            )
        });
    }
    match header.data_start {
        Some(start) => Ok(Cow::Borrowed(&bytes[start..])),
        None => Err(FieldError::bad_file(
            path,
            "the header ends without a blank line and names no data file; expected the data after a blank line, \
             or a 'data file' field",
        )),
    }
}

/// Where a detached header's data file is: `name` relative to the header's folder.
fn data_file_path(header: &Path, name: &str) -> PathBuf {
    header.parent().unwrap_or(Path::new("")).join(name)
}

/// The bytes of a regular file (never a device or a pipe, which could block
/// or never end), refused where they would not fit in the available memory.
fn read_regular_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let file = File::open(path)?;
    let metadata = file.metadata()?;
    if !metadata.is_file() {
        return Err(std::io::Error::other("not a regular file"));
    }
    let len = metadata.len();
    let available = crate::memory::available_memory();
    if len > available {
        return Err(std::io::Error::other(format!(
            "its {} exceed the {} of memory available",
            crate::memory::human(len),
            crate::memory::human(available)
        )));
    }
    let mut bytes = Vec::new();
    let capacity = usize::try_from(len).map_err(|_| std::io::Error::other("too large to address"))?;
    bytes
        .try_reserve_exact(capacity)
        .map_err(|_| std::io::Error::other("too large to hold in memory"))?;
    file.take(len).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// The data after `lines` line ends.
fn skip_lines(data: &[u8], lines: u64) -> Result<&[u8], String> {
    let mut rest = data;
    for skipped in 0..lines {
        let end = rest.iter().position(|&b| b == b'\n').ok_or_else(|| {
            format!("line skip {lines} passes the end of the data after {skipped} lines; expected that many lines")
        })?;
        rest = &rest[end + 1..];
    }
    Ok(rest)
}

/// The samples as f32, from the data after the line skip.
fn decode(data: &[u8], layout: &Layout, path: &Path) -> Result<Vec<f32>, FieldError> {
    let bad = |message: String| FieldError::bad_file(path, message);
    let needed = layout.data_bytes();
    match layout.encoding {
        Encoding::Raw => {
            let raw = raw_payload(data, layout.byte_skip, needed).map_err(bad)?;
            let mut values = sample_buffer(layout, path)?;
            decode_binary(raw, layout, &mut values);
            Ok(values)
        }
        Encoding::Gzip => {
            // Memory for both first, but nothing allocated from the declared
            // size until the decompressed data is there.
            check_memory(layout, needed, path)?;
            let skip = match layout.byte_skip {
                ByteSkip::Forward(skip) => skip,
                ByteSkip::FromEnd => 0,
            };
            let raw = gunzip(data, skip, needed).map_err(bad)?;
            let mut values = sample_buffer(layout, path)?;
            decode_binary(&raw, layout, &mut values);
            Ok(values)
        }
        Encoding::Ascii => {
            let skip = match layout.byte_skip {
                ByteSkip::Forward(skip) => usize::try_from(skip).unwrap_or(usize::MAX),
                ByteSkip::FromEnd => 0,
            };
            let text = data.get(skip..).ok_or_else(|| {
                bad(format!(
                    "byte skip {skip} passes the end of the data ({} bytes)",
                    data.len()
                ))
            })?;
            check_ascii_length(text, layout.count).map_err(bad)?;
            let mut values = sample_buffer(layout, path)?;
            parse_ascii(text, layout, &mut values).map_err(bad)?;
            Ok(values)
        }
    }
}

/// The `count` raw bytes of the samples, after the byte skip (or at the end).
fn raw_payload(data: &[u8], skip: ByteSkip, needed: u64) -> Result<&[u8], String> {
    let len = data.len() as u64;
    let start = match skip {
        ByteSkip::FromEnd if len < needed => {
            return Err(format!(
                "the data has {len} bytes, fewer than the {needed} that byte skip -1 takes from its end; is the \
                 file truncated?"
            ));
        }
        ByteSkip::FromEnd => len - needed,
        ByteSkip::Forward(skip) if skip > len => {
            return Err(format!("byte skip {skip} passes the end of the data ({len} bytes)"));
        }
        ByteSkip::Forward(skip) => skip,
    };
    let rest = &data[start as usize..];
    if (rest.len() as u64) < needed {
        return Err(format!(
            "the data ends after {} of {needed} bytes; is the file truncated?",
            rest.len()
        ));
    }
    Ok(&rest[..needed as usize])
}

/// Refuses a volume whose samples as f32 (and `extra` bytes besides, such as
/// the decompressed data) would not fit in the available memory.
fn check_memory(layout: &Layout, extra: u64, path: &Path) -> Result<(), FieldError> {
    let needed = layout.count.saturating_mul(4).saturating_add(extra);
    crate::memory::check_available(
        || {
            format!(
                "{}: the {} samples of a {:?} volume",
                path.display(),
                layout.count,
                layout.dims
            )
        },
        needed,
    )
}

/// Zeroed room for the samples, refused where they would not fit in the
/// available memory; called once the data for them is known to be there.
fn sample_buffer(layout: &Layout, path: &Path) -> Result<Vec<f32>, FieldError> {
    check_memory(layout, 0, path)?;
    let len = usize::try_from(layout.count).map_err(|_| {
        FieldError::bad_file(
            path,
            format!("{} samples are more than this machine addresses", layout.count),
        )
    })?;
    Ok(vec![0.0; len])
}

/// The `needed` bytes of gzip data after `skip` decompressed bytes: at most
/// `needed + 1` are decompressed, so that a small file cannot expand without
/// bound; shorter or longer data is refused.
fn gunzip(data: &[u8], skip: u64, needed: u64) -> Result<Vec<u8>, String> {
    let damaged =
        |e: std::io::Error| format!("the gzip data could not be decompressed ({e}); is the file truncated or damaged?");
    let mut decoder = flate2::read::GzDecoder::new(data);
    let skipped = std::io::copy(&mut (&mut decoder).take(skip), &mut std::io::sink()).map_err(damaged)?;
    if skipped < skip {
        return Err(format!(
            "the gzip data ends after {skipped} bytes, before its byte skip of {skip}; is the file truncated?"
        ));
    }
    let mut raw = Vec::new();
    decoder
        .take(needed.saturating_add(1))
        .read_to_end(&mut raw)
        .map_err(damaged)?;
    match (raw.len() as u64).cmp(&needed) {
        std::cmp::Ordering::Less => Err(format!(
            "the gzip data holds {} of {needed} bytes; is the file truncated?",
            raw.len()
        )),
        std::cmp::Ordering::Greater => Err(format!(
            "the gzip data holds more than the {needed} bytes that sizes and type declare; expected exactly that many"
        )),
        std::cmp::Ordering::Equal => Ok(raw),
    }
}

/// Raw or gunzipped samples in the header's type and byte order.
fn decode_binary(raw: &[u8], layout: &Layout, values: &mut [f32]) {
    decode_scalars(raw, layout.sample, layout.little_endian, values, |v| v as f32);
}

/// Whether ascii data of `text` can hold `count` values (each takes a
/// character and a separator) before room for them is made.
fn check_ascii_length(text: &[u8], count: u64) -> Result<(), String> {
    let most = (text.len() as u64).div_ceil(2);
    if count > most {
        return Err(format!(
            "the ascii data of {} bytes holds at most {most} values, fewer than the {count} that sizes declare; is \
             the file truncated?",
            text.len()
        ));
    }
    Ok(())
}

/// Parses ascii samples (separated by white space or commas) into `values`;
/// fewer or more than its length are refused.
fn parse_ascii(text: &[u8], layout: &Layout, values: &mut [f32]) -> Result<(), String> {
    let mut words = text
        .split(|b| b.is_ascii_whitespace() || *b == b',')
        .filter(|w| !w.is_empty());
    for (index, value) in values.iter_mut().enumerate() {
        let word = words.next().ok_or_else(|| {
            format!(
                "the ascii data ends after {index} of {} values; is the file truncated?",
                layout.count
            )
        })?;
        *value = parse_ascii_value(word, layout.sample)
            .map_err(|m| format!("voxel {:?}: {m}", voxel_of(index, layout.dims)))?;
    }
    if words.next().is_some() {
        return Err(format!(
            "the ascii data holds more than the {} values that sizes declare; expected exactly that many",
            layout.count
        ));
    }
    Ok(())
}

/// One ascii sample: a whole number within an integer type's range, or a number.
fn parse_ascii_value(word: &[u8], sample: SampleType) -> Result<f32, String> {
    let text = String::from_utf8_lossy(word);
    let not_a = || format!("'{}' is not a {} value", shortened(&text), sample.name());
    match sample.integer_range() {
        Some((min, max)) => {
            let v: i128 = text.parse().map_err(|_| not_a())?;
            if v < min || v > max {
                return Err(format!("{v} is outside the range {min} to {max} of {}", sample.name()));
            }
            Ok(v as f32)
        }
        None => text.parse::<f64>().map(|v| v as f32).map_err(|_| not_a()),
    }
}

/// Voxel (i, j, k) of the `index`-th sample (axis 0 fastest).
fn voxel_of(index: usize, dims: [u32; 3]) -> [u64; 3] {
    let (nx, ny) = (u64::from(dims[0]), u64::from(dims[1]));
    let n = index as u64;
    [n % nx, n / nx % ny, n / (nx * ny)]
}

/// The volume file of checked samples.
fn volume_file(values: Vec<f32>, header: Header, layout: Layout) -> DenseVolumeFile {
    let value_range = sample_range(&values);
    let datatype = header.required("type").map(shortened).unwrap_or_default();
    let details = details(&header, &layout);
    DenseVolumeFile {
        samples: FileSamples {
            dims: layout.dims,
            values,
        },
        metadata: VolumeMetadata {
            format: "NRRD",
            datatype,
            dims: layout.dims,
            frame: layout.frame,
            value_range,
            kind: VolumeKind::Intensity,
            details,
        },
    }
}

/// What the header says beside the samples: version, encoding, byte order,
/// space, data file, a few descriptive fields and key/value pairs.
fn details(header: &Header, layout: &Layout) -> Vec<(String, String)> {
    let mut details = vec![
        ("version".to_string(), header.version.clone()),
        ("encoding".to_string(), layout.encoding.name().to_string()),
    ];
    if let Some(endian) = header.field("endian") {
        details.push(("endian".into(), endian.to_ascii_lowercase()));
    }
    for name in ["space", "space dimension", "data file"] {
        if let Some(value) = header.field(name) {
            details.push((name.into(), shortened(value)));
        }
    }
    if let Some(axis) = layout.dropped_axis {
        details.push(("dropped axis".into(), format!("axis {axis} (size 1)")));
    }
    for &name in DETAIL_FIELDS {
        if let Some(value) = header.field(name) {
            details.push((name.into(), shortened(value)));
        }
    }
    for (key, value) in header.key_values.iter().take(MAX_KEY_VALUES) {
        details.push((shortened(key), shortened(value)));
    }
    details
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use proptest::prelude::*;

    use super::*;
    use crate::io::{place_samples, read_volume_npy_padded};

    const DIMS: [u32; 3] = [3, 4, 5];
    const COUNT: usize = 60;

    /// Different spacings per axis and an origin off zero, all exact in binary and decimal.
    fn test_frame() -> VoxelFrame {
        VoxelFrame {
            origin: DVec3::new(-10.5, 3.25, 7.0),
            axes: [DVec3::X * 0.5, DVec3::Y * 1.25, DVec3::new(0.0, 0.25, 2.0)],
        }
    }

    /// Every type name the round trips write, with a spelling of each.
    const TYPES: &[&str] = &[
        "uchar",
        "short",
        "ushort",
        "int",
        "float",
        "double",
        "signed char",
        "unsigned int",
        "int64_t",
        "ulonglong",
    ];

    /// The samples written as `type_name`, as f64: each type's range explored a little.
    fn test_values(type_name: &str) -> Vec<f64> {
        (0..COUNT)
            .map(|n| {
                let n = n as f64;
                match type_name {
                    "uchar" => (n * 7.0) % 251.0,
                    "signed char" => (n * 7.0) % 251.0 - 125.0,
                    "short" => n * 997.0 - 30000.0,
                    "ushort" => n * 1091.0,
                    "int" | "int64_t" => n * 12345.0 - 300000.0,
                    "unsigned int" | "ulonglong" => n * 54321.0,
                    _ => n * 0.375 - 5.5,
                }
            })
            .collect()
    }

    /// One sample in the type's bytes.
    fn encode(type_name: &str, v: f64, little: bool) -> Vec<u8> {
        macro_rules! bytes_of {
            ($t:ty) => {{
                let x = v as $t;
                if little {
                    x.to_le_bytes().to_vec()
                } else {
                    x.to_be_bytes().to_vec()
                }
            }};
        }
        match type_name {
            "uchar" => bytes_of!(u8),
            "signed char" => bytes_of!(i8),
            "short" => bytes_of!(i16),
            "ushort" => bytes_of!(u16),
            "int" => bytes_of!(i32),
            "unsigned int" => bytes_of!(u32),
            "int64_t" => bytes_of!(i64),
            "ulonglong" => bytes_of!(u64),
            "float" => bytes_of!(f32),
            _ => bytes_of!(f64),
        }
    }

    fn raw_data(type_name: &str, little: bool) -> Vec<u8> {
        test_values(type_name)
            .iter()
            .flat_map(|&v| encode(type_name, v, little))
            .collect()
    }

    fn gzip(data: &[u8]) -> Vec<u8> {
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        encoder.write_all(data).unwrap();
        encoder.finish().unwrap()
    }

    /// A header of the test volume; `extra` lines go before its end.
    fn header(type_name: &str, encoding: &str, endian: &str, extra: &str) -> String {
        format!(
            "NRRD0004\r\n# Complete NRRD file format specification at:\n# http://teem.sourceforge.net/nrrd/format.html\n\
             type: {type_name}\ndimension: 3\nspace: right-anterior-superior\nsizes: 3 4 5\n\
             space directions: (0.5,0,0) (0,1.25,0) (0,0.25,2)\nkinds: domain domain domain\n\
             endian: {endian}\nencoding: {encoding}\nspace origin: (-10.5,3.25,7)\nscanner:=test phantom\n{extra}"
        )
    }

    /// An attached file: the header, a blank line, the data.
    fn attached(header: &str, data: &[u8]) -> Vec<u8> {
        let mut file = format!("{header}\n").into_bytes();
        file.extend_from_slice(data);
        file
    }

    fn expected(type_name: &str) -> Vec<f32> {
        test_values(type_name).iter().map(|&v| v as f32).collect()
    }

    fn assert_reads_back(file: &DenseVolumeFile, type_name: &str, encoding: &str, what: &str) {
        assert_eq!(file.samples.dims, DIMS, "{what}");
        assert_eq!(file.samples.values, expected(type_name), "{what}");
        let m = &file.metadata;
        assert_eq!(m.format, "NRRD");
        assert_eq!(m.datatype, type_name, "{what}");
        assert_eq!(m.dims, DIMS);
        assert_eq!(m.frame, test_frame(), "{what}");
        assert_eq!(m.kind, VolumeKind::Intensity);
        let values = expected(type_name);
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(m.value_range, [f64::from(lo), f64::from(hi)], "{what}");
        let detail = |name: &str| m.details.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str());
        assert_eq!(detail("encoding"), Some(encoding), "{what}");
        assert_eq!(detail("space"), Some("right-anterior-superior"), "{what}");
        assert_eq!(detail("scanner"), Some("test phantom"), "{what}");
    }

    #[test]
    fn raw_gzip_and_ascii_of_every_type_and_byte_order_read_back() {
        let dir = tempfile::tempdir().unwrap();
        for &type_name in TYPES {
            for (endian, little) in [("little", true), ("big", false)] {
                let raw = raw_data(type_name, little);
                let cases = [
                    ("raw", attached(&header(type_name, "raw", endian, ""), &raw)),
                    ("gzip", attached(&header(type_name, "gzip", endian, ""), &gzip(&raw))),
                ];
                for (encoding, bytes) in cases {
                    let path = dir.path().join(format!("{encoding}-{endian}.nrrd"));
                    std::fs::write(&path, &bytes).unwrap();
                    let what = format!("{type_name} {encoding} {endian}");
                    let file = read_nrrd(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
                    assert_reads_back(&file, type_name, encoding, &what);
                    assert_eq!(read_nrrd_bytes(&bytes, &path).unwrap(), file, "{what}");
                }
            }
            let text: Vec<String> = expected(type_name).iter().map(|v| v.to_string()).collect();
            let ascii = attached(&header(type_name, "text", "little", ""), text.join(" \n").as_bytes());
            let file = read_nrrd_bytes(&ascii, Path::new("v.nrrd")).unwrap();
            assert_reads_back(&file, type_name, "ascii", &format!("{type_name} ascii"));
        }
    }

    #[test]
    fn a_detached_header_reads_its_data_file_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        for &type_name in TYPES {
            std::fs::write(dir.path().join("v.raw"), raw_data(type_name, false)).unwrap();
            let nhdr = dir.path().join("v.nhdr");
            std::fs::write(&nhdr, header(type_name, "raw", "big", "data file: v.raw\n")).unwrap();
            let file = read_nrrd(&nhdr).unwrap();
            assert_reads_back(&file, type_name, "raw", &format!("{type_name} detached"));
            let detail = file.metadata.details.iter().find(|(n, _)| n == "data file");
            assert_eq!(detail.map(|(_, v)| v.as_str()), Some("v.raw"));
        }
        // Gzip in a sub-folder, with the old spelling of the field.
        std::fs::create_dir(dir.path().join("data")).unwrap();
        std::fs::write(dir.path().join("data/v.raw.gz"), gzip(&raw_data("short", true))).unwrap();
        let nhdr = dir.path().join("v.nhdr");
        std::fs::write(&nhdr, header("short", "gz", "little", "datafile: data/v.raw.gz\n")).unwrap();
        assert_reads_back(&read_nrrd(&nhdr).unwrap(), "short", "gzip", "gzip detached");
    }

    #[test]
    fn line_skip_byte_skip_and_byte_skip_minus_one_find_the_data() {
        let raw = raw_data("ushort", true);
        let mut skipped = b"first line\nsecond\nXYZ".to_vec();
        skipped.extend_from_slice(&raw);
        let bytes = attached(
            &header("ushort", "raw", "little", "line skip: 2\nbyte skip: 3\n"),
            &skipped,
        );
        assert_reads_back(
            &read_nrrd_bytes(&bytes, Path::new("s.nrrd")).unwrap(),
            "ushort",
            "raw",
            "skips",
        );
        let mut padded = vec![7u8; 100];
        padded.extend_from_slice(&raw);
        let bytes = attached(&header("ushort", "raw", "little", "byte skip: -1\n"), &padded);
        assert_reads_back(
            &read_nrrd_bytes(&bytes, Path::new("e.nrrd")).unwrap(),
            "ushort",
            "raw",
            "-1",
        );
        let mut gz = b"junk line\n".to_vec();
        gz.extend_from_slice(&gzip(&[&[1u8, 2, 3, 4][..], &raw].concat()));
        let bytes = attached(&header("ushort", "gzip", "little", "lineskip: 1\nbyteskip: 4\n"), &gz);
        assert_reads_back(
            &read_nrrd_bytes(&bytes, Path::new("g.nrrd")).unwrap(),
            "ushort",
            "gzip",
            "gz skips",
        );
    }

    #[test]
    fn spacings_give_unit_axes_and_a_fourth_axis_of_size_one_is_dropped() {
        let data = raw_data("uchar", true);
        let spacings = "NRRD0001\ntype: uint8\ndimension: 3\nsizes: 3 4 5\nspacings: 2 0.5 -1\nencoding: raw\n";
        let file = read_nrrd_bytes(&attached(spacings, &data)[..], Path::new("s.nrrd")).unwrap();
        assert_eq!(file.metadata.frame.axes, [DVec3::X * 2.0, DVec3::Y * 0.5, DVec3::NEG_Z]);
        assert_eq!(file.metadata.frame.origin, DVec3::ZERO);
        assert_eq!(file.samples.values, expected("uchar"));
        let plain = "NRRD0005\ntype: unsigned char\ndimension: 3\nsizes: 3 4 5\nencoding: raw\n";
        let file = read_nrrd_bytes(&attached(plain, &data)[..], Path::new("p.nrrd")).unwrap();
        assert_eq!(file.metadata.frame, VoxelFrame::IDENTITY);
        let four = "NRRD0004\ntype: uchar\ndimension: 4\nspace: LPS\nsizes: 1 3 4 5\n\
                    space directions: none (0.5,0,0) (0,1.25,0) (0,0.25,2)\nspace origin: (-10.5,3.25,7)\n\
                    encoding: raw\n";
        let file = read_nrrd_bytes(&attached(four, &data)[..], Path::new("4.nrrd")).unwrap();
        assert_eq!(file.samples.dims, DIMS);
        assert_eq!(file.metadata.frame, test_frame());
        assert_eq!(file.samples.values, expected("uchar"));
        let four_spacings = "NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 4 5 1\nencoding: raw\n";
        let file = read_nrrd_bytes(&attached(four_spacings, &data)[..], Path::new("t.nrrd")).unwrap();
        assert_eq!(file.samples.dims, DIMS);
    }

    /// A version 1 `.npy` of f32 samples in C order, shape `dims`.
    fn npy_bytes(dims: [u32; 3], c_order: &[f32]) -> Vec<u8> {
        let dict = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
            dims[0], dims[1], dims[2]
        );
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend_from_slice(&(dict.len() as u16 + 1).to_le_bytes());
        bytes.extend_from_slice(dict.as_bytes());
        bytes.push(b'\n');
        bytes.extend(c_order.iter().flat_map(|v| v.to_le_bytes()));
        bytes
    }

    #[test]
    fn the_same_field_as_the_same_samples_read_from_npy() {
        let dir = tempfile::tempdir().unwrap();
        let raw = raw_data("float", false);
        let bytes = attached(&header("float", "raw", "big", ""), &raw);
        let file = read_nrrd_bytes(&bytes, Path::new("f.nrrd")).unwrap();
        let values = expected("float");
        let [nx, ny, nz] = DIMS.map(|d| d as usize);
        let c_order: Vec<f32> = (0..nx)
            .flat_map(|i| (0..ny).flat_map(move |j| (0..nz).map(move |k| (i, j, k))))
            .map(|(i, j, k)| values[i + nx * (j + ny * k)])
            .collect();
        let npy = dir.path().join("f.npy");
        std::fs::write(&npy, npy_bytes(DIMS, &c_order)).unwrap();
        let placed = place_samples(file.samples, &VoxelFrame::IDENTITY).unwrap();
        assert_eq!(placed.volume, read_volume_npy_padded(&npy).unwrap());
        assert_eq!(placed.volume.get(2, 1, 4), values[2 + 3 * (1 + 4 * 4)]);
    }

    #[test]
    fn the_shared_ball_phantom_reads_as_a_ball_of_short() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/volumes/BallBinary30x30x30.nrrd"
        ));
        if !path.exists() {
            eprintln!("skipped: {} is not here", path.display());
            return;
        }
        let file = read_nrrd(path).unwrap();
        let m = &file.metadata;
        assert_eq!((m.datatype.as_str(), m.dims), ("short", [30, 30, 30]));
        assert_eq!(m.frame, VoxelFrame::IDENTITY);
        // The phantom's inside is 257 (0x0101), its outside 0.
        assert_eq!(m.value_range, [0.0, 257.0]);
        let values = &file.samples.values;
        assert!(values.iter().all(|&v| v == 0.0 || v == 257.0));
        assert_eq!(values.iter().filter(|&&v| v == 257.0).count(), 14328);
        let at = |i: usize, j: usize, k: usize| values[i + 30 * (j + 30 * k)];
        assert_eq!((at(15, 15, 15), at(0, 0, 0), at(29, 29, 29)), (257.0, 0.0, 0.0));
        let detail = |name: &str| m.details.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str());
        assert_eq!(detail("space"), Some("left-posterior-superior"));
        assert_eq!((detail("encoding"), detail("endian")), (Some("raw"), Some("little")));
    }

    /// The reader's message for `bytes` saved as `name`, which must be an error.
    fn refusal(dir: &Path, name: &str, bytes: &[u8]) -> String {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let message = read_nrrd(&path).expect_err(name).to_string();
        assert_eq!(read_nrrd_bytes(bytes, &path).unwrap_err().to_string(), message);
        message
    }

    #[test]
    fn refuses_bad_files_naming_the_file_and_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let raw = raw_data("short", true);
        let good = header("short", "raw", "little", "");
        let replace = |from: &str, to: &str| attached(&good.replace(from, to), &raw);
        let mut garbled = gzip(&raw);
        garbled[14..40].fill(0xa5);
        let mut nan = raw_data("float", true);
        nan[4 * 37..4 * 38].copy_from_slice(&f32::NAN.to_le_bytes());
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("truncated.nrrd", attached(&good, &raw[..raw.len() - 3]), "truncated"),
            (
                "short-gzip.nrrd",
                attached(&header("short", "gzip", "little", ""), &gzip(&raw)[..40]),
                "truncated",
            ),
            (
                "garbled.nrrd",
                attached(&header("short", "gzip", "little", ""), &garbled),
                "gzip",
            ),
            (
                "type.nrrd",
                replace("type: short", "type: quaternion"),
                "type 'quaternion'",
            ),
            ("block.nrrd", replace("type: short", "type: block"), "block"),
            (
                "encoding.nrrd",
                replace("encoding: raw", "encoding: base64"),
                "encoding 'base64'",
            ),
            (
                "bzip2.nrrd",
                replace("encoding: raw", "encoding: bzip2"),
                "not supported",
            ),
            ("dimension.nrrd", replace("dimension: 3", "dimension: 2"), "dimension"),
            ("sizes.nrrd", replace("sizes: 3 4 5\n", ""), "sizes"),
            (
                "overflow.nrrd",
                replace("sizes: 3 4 5", "sizes: 4294967295 4294967295 4294967295"),
                "64 bits",
            ),
            (
                "huge.nrrd",
                replace("sizes: 3 4 5", "sizes: 100000 100000 100000"),
                "truncated",
            ),
            (
                "huge-gzip.nrrd",
                attached(
                    &header("short", "gzip", "little", "").replace("sizes: 3 4 5", "sizes: 100000 100000 100000"),
                    &gzip(&raw),
                ),
                "samples",
            ),
            (
                "nan.nrrd",
                attached(&header("float", "raw", "little", ""), &nan),
                "voxel [1, 0, 3] is NaN",
            ),
            ("endian.nrrd", replace("endian: little\n", ""), "endian"),
            ("magic.nrrd", b"P6\n3 4\n255\n".to_vec(), "not a NRRD"),
            ("version.nrrd", replace("NRRD0004", "NRRD0009"), "version"),
            ("none.nrrd", replace("(0,1.25,0)", "none"), "none"),
            ("zero.nrrd", replace("(0,1.25,0)", "(0,0,0)"), "length"),
            ("infinite.nrrd", replace("(-10.5,3.25,7)", "(-10.5,inf,7)"), "finite"),
            ("time.nrrd", replace("right-anterior-superior", "RAST"), "time"),
            (
                "twice.nrrd",
                replace("sizes: 3 4 5", "sizes: 3 4 5\nsizes: 3 4 5"),
                "twice",
            ),
            ("list.nrrd", replace("kinds", "data file: LIST\nkinds"), "LIST"),
            (
                "missing.nhdr",
                good.replace("kinds", "data file: missing.raw\nkinds").into_bytes(),
                "missing.raw",
            ),
            ("no-blank-line.nrrd", good.clone().into_bytes(), "blank line"),
            (
                "ascii-range.nrrd",
                attached(&header("uchar", "ascii", "little", ""), "300 ".repeat(60).as_bytes()),
                "range",
            ),
        ];
        for (name, bytes, expect) in cases {
            let message = refusal(dir.path(), name, &bytes);
            assert!(message.contains(name) && message.contains(expect), "{name}: {message}");
        }
    }

    /// A small valid file (gzip or raw) to mutate.
    fn valid_file(gzipped: bool) -> Vec<u8> {
        let raw = raw_data("short", true);
        match gzipped {
            true => attached(&header("short", "gzip", "little", ""), &gzip(&raw)),
            false => attached(&header("short", "raw", "little", ""), &raw),
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600), magic in any::<bool>()) {
            let bytes = if magic { [b"NRRD0004\n".as_slice(), &bytes].concat() } else { bytes };
            let _ = read_nrrd_bytes(&bytes, Path::new("/nonexistent-folder/random.nrrd"));
        }

        #[test]
        fn mutated_headers_never_panic(
            gzipped in any::<bool>(),
            edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0..3u8), 1..8),
        ) {
            let mut bytes = valid_file(gzipped);
            let header_len = bytes.windows(2).position(|w| w == b"\n\n").unwrap_or(bytes.len()) + 2;
            for (at, byte, kind) in edits {
                let i = at.index(header_len.min(bytes.len()));
                match kind {
                    0 => bytes[i] = byte,
                    1 => bytes.insert(i, byte),
                    _ => { bytes.remove(i); }
                }
            }
            let path = Path::new("/nonexistent-folder/mutated.nrrd");
            if let Ok(file) = read_nrrd_bytes(&bytes, path) {
                let count: u64 = file.samples.dims.iter().map(|&d| u64::from(d)).product();
                prop_assert_eq!(file.samples.values.len() as u64, count);
                prop_assert!(file.samples.values.iter().all(|v| v.is_finite()));
            }
        }
    }
}
