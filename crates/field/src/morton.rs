//! Morton (Z-order) keys of cell indices: 21 bits per axis.

/// Spreads the low 21 bits of `v` so that there are two zero bits between each.
fn spread(v: u32) -> u64 {
    let mut x = u64::from(v) & 0x1f_ffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// The inverse of [`spread`].
fn compact(v: u64) -> u32 {
    let mut x = v & 0x1249_2492_4924_9249;
    x = (x | (x >> 2)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x >> 4)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x >> 8)) & 0x001f_0000_ff00_00ff;
    x = (x | (x >> 16)) & 0x001f_0000_0000_ffff;
    x = (x | (x >> 32)) & 0x1f_ffff;
    x as u32
}

/// The Morton key of cell (i, j, k): bits interleaved as ...k1 j1 i1 k0 j0 i0.
/// Each index must be below 2^21.
pub fn morton_encode(cell: [u32; 3]) -> u64 {
    spread(cell[0]) | (spread(cell[1]) << 1) | (spread(cell[2]) << 2)
}

/// The cell (i, j, k) of a Morton key.
pub fn morton_decode(key: u64) -> [u32; 3] {
    [compact(key), compact(key >> 1), compact(key >> 2)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn round_trip(i in 0u32..(1 << 21), j in 0u32..(1 << 21), k in 0u32..(1 << 21)) {
            prop_assert_eq!(morton_decode(morton_encode([i, j, k])), [i, j, k]);
        }
    }

    #[test]
    fn interleaves_bits() {
        assert_eq!(morton_encode([1, 0, 0]), 1);
        assert_eq!(morton_encode([0, 1, 0]), 2);
        assert_eq!(morton_encode([0, 0, 1]), 4);
        assert_eq!(morton_encode([2, 0, 0]), 8);
        assert_eq!(morton_encode([7, 7, 7]), 511);
    }

    #[test]
    fn block_prefix_orders_blocks_before_cells() {
        // Cells of one aligned 8^3 block share the key's high bits.
        let a = morton_encode([8, 0, 0]) >> 9;
        let b = morton_encode([15, 7, 7]) >> 9;
        assert_eq!(a, b);
        assert_eq!(a, morton_encode([1, 0, 0]));
    }
}
