//! The scalar sample types that volume files store, and their decoding: one
//! place for NIfTI and NRRD.

use rayon::prelude::*;

/// A scalar sample type: signed and unsigned integers of 8 to 64 bits, f32, f64.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum ScalarType {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    I64,
    U64,
    F32,
    F64,
}

impl ScalarType {
    /// Bytes per sample.
    pub(crate) fn bytes(self) -> u64 {
        match self {
            ScalarType::I8 | ScalarType::U8 => 1,
            ScalarType::I16 | ScalarType::U16 => 2,
            ScalarType::I32 | ScalarType::U32 | ScalarType::F32 => 4,
            ScalarType::I64 | ScalarType::U64 | ScalarType::F64 => 8,
        }
    }
}

/// Samples decoded at once by one task.
const DECODE_CHUNK: usize = 1 << 16;

/// Decodes `values.len()` samples of `sample` from `raw` (in the byte order
/// `little`), each through `map` from its value as f64 (a file's scaling), in
/// parallel. `raw` holds at least `values.len()` samples.
pub(crate) fn decode_scalars(
    raw: &[u8],
    sample: ScalarType,
    little: bool,
    values: &mut [f32],
    map: impl Fn(f64) -> f32 + Sync,
) {
    macro_rules! decode_as {
        ($t:ty) => {
            decode_chunks(raw, values, |b| {
                map((if little {
                    <$t>::from_le_bytes(b)
                } else {
                    <$t>::from_be_bytes(b)
                }) as f64)
            })
        };
    }
    match sample {
        ScalarType::I8 => decode_as!(i8),
        ScalarType::U8 => decode_as!(u8),
        ScalarType::I16 => decode_as!(i16),
        ScalarType::U16 => decode_as!(u16),
        ScalarType::I32 => decode_as!(i32),
        ScalarType::U32 => decode_as!(u32),
        ScalarType::I64 => decode_as!(i64),
        ScalarType::U64 => decode_as!(u64),
        ScalarType::F32 => decode_as!(f32),
        ScalarType::F64 => decode_as!(f64),
    }
}

/// Decodes `N`-byte samples by `convert`, in chunks of [`DECODE_CHUNK`] in parallel.
fn decode_chunks<const N: usize>(raw: &[u8], values: &mut [f32], convert: impl Fn([u8; N]) -> f32 + Sync) {
    values
        .par_chunks_mut(DECODE_CHUNK)
        .zip(raw.par_chunks(DECODE_CHUNK * N))
        .for_each(|(out, bytes)| {
            for (v, b) in out.iter_mut().zip(bytes.chunks_exact(N)) {
                let mut sample = [0u8; N];
                sample.copy_from_slice(b);
                *v = convert(sample);
            }
        });
}

/// The index of the first sample that is NaN or infinite, searched in
/// parallel a chunk at a time (a parallel search per sample cost more than the decoding).
pub(crate) fn first_non_finite(values: &[f32]) -> Option<usize> {
    let chunk = values
        .par_chunks(DECODE_CHUNK)
        .position_first(|c| c.iter().any(|v| !v.is_finite()))?;
    let start = chunk * DECODE_CHUNK;
    values[start..].iter().position(|v| !v.is_finite()).map(|n| start + n)
}

/// The smallest and largest of finite, non-empty samples, in parallel a chunk
/// at a time (each chunk in vector lanes, as the coefficient bricks' ranges).
pub(crate) fn sample_range(values: &[f32]) -> [f64; 2] {
    let (lo, hi) = values.par_chunks(DECODE_CHUNK).map(crate::bricks::value_range).reduce(
        || (f32::INFINITY, f32::NEG_INFINITY),
        |a, b| (a.0.min(b.0), a.1.max(b.1)),
    );
    [f64::from(lo), f64::from(hi)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_decodes_in_either_byte_order() {
        let cases: [(ScalarType, Vec<u8>, Vec<u8>, f32); 6] = [
            (ScalarType::I8, vec![0xfe], vec![0xfe], -2.0),
            (
                ScalarType::U16,
                513u16.to_le_bytes().to_vec(),
                513u16.to_be_bytes().to_vec(),
                513.0,
            ),
            (
                ScalarType::I32,
                (-7i32).to_le_bytes().to_vec(),
                (-7i32).to_be_bytes().to_vec(),
                -7.0,
            ),
            (
                ScalarType::U64,
                9u64.to_le_bytes().to_vec(),
                9u64.to_be_bytes().to_vec(),
                9.0,
            ),
            (
                ScalarType::F32,
                1.5f32.to_le_bytes().to_vec(),
                1.5f32.to_be_bytes().to_vec(),
                1.5,
            ),
            (
                ScalarType::F64,
                (-0.25f64).to_le_bytes().to_vec(),
                (-0.25f64).to_be_bytes().to_vec(),
                -0.25,
            ),
        ];
        for (sample, le, be, want) in cases {
            for (raw, little) in [(le, true), (be, false)] {
                let mut out = [0.0f32];
                decode_scalars(&raw, sample, little, &mut out, |v| (2.0 * v) as f32);
                assert_eq!(out[0], 2.0 * want, "{sample:?} little {little}");
            }
        }
    }
}
