//! The range a colouring takes from a frame: the 2nd and 98th percentiles of
//! its values, selected exactly among integer keys that order as the floats.

use rayon::prelude::*;

/// The 2nd and 98th percentiles of the values (symmetric about 0 when
/// `symmetric`), widened where they coincide; (-1, 1) when there are none.
pub fn frame_range(values: &[Option<f64>], symmetric: bool) -> [f64; 2] {
    let keys: Vec<u64> = values.iter().flatten().map(|&v| float_key(v)).collect();
    range_of_keys(&keys, symmetric)
}

/// [`frame_range`] of the values `v` that are not NaN.
pub(crate) fn range_of_f32(v: &[f32], symmetric: bool) -> [f64; 2] {
    let keys: Vec<u64> = (v.par_iter().filter(|v| !v.is_nan()))
        .map(|&v| float_key(f64::from(v)))
        .collect();
    range_of_keys(&keys, symmetric)
}

/// [`frame_range`] of the values whose [`float_key`]s are `keys`.
pub(crate) fn range_of_keys(keys: &[u64], symmetric: bool) -> [f64; 2] {
    range_of_parts(&[keys], |&k| k, symmetric)
}

/// [`frame_range`] of the values of the items of `parts` whose [`float_key`]s
/// `key` gives.
pub(crate) fn range_of_parts<T>(parts: &[&[T]], key: impl Fn(&T) -> u64, symmetric: bool) -> [f64; 2] {
    let [lo, hi] = percentile_keys(parts, key).map(|k| k.map(float_of_key));
    finish_range(lo, hi, symmetric)
}

/// The ranks of the 2nd and 98th percentiles among `n` values.
fn percentile_ranks(n: usize) -> [usize; 2] {
    let rank = |q: f64| (n.saturating_sub(1) as f64 * q).round() as usize;
    [rank(0.02), rank(0.98)]
}

/// The keys of the 2nd and 98th percentiles of the items of `parts`, `None`
/// when there are none: each among the keys of its tail, which a sample
/// bounds ([`from_tails`]), else by selection among them all.
fn percentile_keys<T>(parts: &[&[T]], key: impl Fn(&T) -> u64) -> [Option<u64>; 2] {
    let n = parts.iter().map(|p| p.len()).sum();
    if n == 0 {
        return [None, None];
    }
    let ranks = percentile_ranks(n);
    let found = from_tails(parts, n, &key, ranks).unwrap_or_else(|| {
        let mut keys: Vec<u64> = parts.iter().flat_map(|p| p.iter().map(&key)).collect();
        selected(&mut keys, ranks)
    });
    found.map(Some)
}

/// The keys at ranks `lo <= hi` of `keys` (reordered), by selection.
fn selected(keys: &mut [u64], [lo, hi]: [usize; 2]) -> [u64; 2] {
    let (_, &mut lo_key, above) = keys.select_nth_unstable(lo);
    // The keys after rank `lo` are none below it: rank `hi` is among them.
    let hi_key = match hi.checked_sub(lo + 1) {
        Some(at) => *above.select_nth_unstable(at).1,
        None => lo_key,
    };
    [lo_key, hi_key]
}

/// Keys in the sorted sample of [`from_tails`].
const SAMPLE_KEYS: usize = 1024;

/// How far past a percentile's place in the sorted sample its tail's bound
/// lies, in sample keys: about 4.7 % of the keys, six times the spread of
/// the sample's quantile there (sqrt(q (1 - q) / 1024) for q near 0.07), so
/// that, for a sample as good as a random one, a tail misses its rank about
/// once in 10^9 frames.
const TAIL_MARGIN: usize = 48;

/// The keys at ranks `lo <= hi` of the `n` items of `parts`, each selected
/// among the keys of a tail (those up to a key of a sorted sample past rank
/// `lo`, and those from one before rank `hi`: Floyd and Rivest's idea),
/// in one pass over the parts where they are; `None` for fewer than eight
/// samples' keys, or where a tail misses its rank. Exact either way: a tail
/// holds every key beyond its bound.
fn from_tails<T>(parts: &[&[T]], n: usize, key: &impl Fn(&T) -> u64, [lo, hi]: [usize; 2]) -> Option<[u64; 2]> {
    if n < 8 * SAMPLE_KEYS {
        return None;
    }
    let mut sample = sample_keys(parts, n, key)?;
    sample.sort_unstable();
    let in_sample = |rank: usize| rank * SAMPLE_KEYS / n;
    let mut low = Tail::new(sample[(in_sample(lo) + TAIL_MARGIN).min(SAMPLE_KEYS - 1)], false, n);
    let mut high = Tail::new(sample[in_sample(hi).saturating_sub(TAIL_MARGIN)], true, n);
    for part in parts {
        for item in *part {
            let k = key(item);
            // Most keys are in neither tail: two branches seldom taken.
            if k <= low.bound {
                low.take(k);
            }
            if k >= high.bound {
                high.take(k);
            }
        }
    }
    let low_key = low.key_at(lo)?;
    // Rank `hi` from the top: the high tail's keys are the last of all.
    let in_high = high.keys().checked_sub(n - hi)?;
    let high_key = high.key_at(in_high)?;
    Some([low_key, high_key])
}

/// The keys on one side of a bound, it included (below it, or above where
/// `above`): those equal to it counted, the others kept, so that a field of a
/// few values many times (labels) keeps few.
struct Tail {
    bound: u64,
    above: bool,
    at_bound: usize,
    beyond: Vec<u64>,
}

impl Tail {
    fn new(bound: u64, above: bool, keys: usize) -> Self {
        Self {
            bound,
            above,
            at_bound: 0,
            // The tail's expected share: the percentile's 2 % and the margin.
            beyond: Vec::with_capacity(keys * (SAMPLE_KEYS / 50 + TAIL_MARGIN) / SAMPLE_KEYS),
        }
    }

    #[inline(always)]
    fn take(&mut self, key: u64) {
        match key == self.bound {
            true => self.at_bound += 1,
            false => self.beyond.push(key),
        }
    }

    /// Keys taken.
    fn keys(&self) -> usize {
        self.at_bound + self.beyond.len()
    }

    /// The key at `rank` (from the least) among those taken, where it is one.
    fn key_at(mut self, rank: usize) -> Option<u64> {
        // The keys beyond come before the bound's below it, after them above.
        let beyond_from = if self.above { self.at_bound } else { 0 };
        match rank.checked_sub(beyond_from) {
            Some(at) if at < self.beyond.len() => Some(*self.beyond.select_nth_unstable(at).1),
            _ if rank < self.keys() => Some(self.bound),
            _ => None,
        }
    }
}

/// The keys of the items of `parts` at [`sample_positions`] among all `n`
/// (`None` where the parts hold fewer).
fn sample_keys<T>(parts: &[&[T]], n: usize, key: impl Fn(&T) -> u64) -> Option<Vec<u64>> {
    let mut rest = parts.iter();
    let (mut part, mut start): (&[T], usize) = (&[], 0);
    let mut sample = Vec::with_capacity(SAMPLE_KEYS);
    for at in sample_positions(n) {
        // The positions ascend: the part that holds this one is this or a later one.
        while at >= start + part.len() {
            start += part.len();
            part = rest.next()?;
        }
        sample.push(key(&part[at - start]));
    }
    Some(sample)
}

/// The positions of [`from_tails`]'s sample among `n >= SAMPLE_KEYS` keys:
/// one in each run of `n / SAMPLE_KEYS`, picked by a hash of the run's number
/// (SplitMix64's finaliser), so that the sample does not stride in step with
/// some period of the frame's order.
fn sample_positions(n: usize) -> impl Iterator<Item = usize> {
    let run = n / SAMPLE_KEYS;
    (0..SAMPLE_KEYS).map(move |i| {
        let mut z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        i * run + ((z ^ (z >> 31)) % run as u64) as usize
    })
}

/// The range from the percentiles `lo` and `hi`: symmetric about 0 when
/// `symmetric`, widened where they coincide, (-1, 1) when there are none.
fn finish_range(lo: Option<f64>, hi: Option<f64>, symmetric: bool) -> [f64; 2] {
    let (Some(mut lo), Some(mut hi)) = (lo, hi) else {
        return [-1.0, 1.0];
    };
    if symmetric {
        let m = lo.abs().max(hi.abs());
        (lo, hi) = (-m, m);
    }
    if hi - lo <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let pad = 1e-3 * (1.0 + lo.abs());
        (lo, hi) = (lo - pad, hi + pad);
    }
    [lo, hi]
}

/// An integer ordered as `f64::total_cmp` orders the floats: integer
/// comparisons select faster than float ones.
pub(crate) fn float_key(v: f64) -> u64 {
    let bits = v.to_bits();
    // Negative floats order backwards: flip all their bits; positive ones
    // move above them.
    bits ^ (((bits as i64 >> 63) as u64) | 1 << 63)
}

/// The float of a [`float_key`].
fn float_of_key(k: u64) -> f64 {
    let bits = if k & 1 << 63 != 0 { k ^ 1 << 63 } else { !k };
    f64::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges_are_percentiles_symmetric_on_diverging_maps() {
        let v: Vec<Option<f64>> = (0..=100).map(|k| Some(f64::from(k))).chain([None]).collect();
        assert_eq!(frame_range(&v, false), [2.0, 98.0]);
        assert_eq!(frame_range(&v, true), [-98.0, 98.0]);
        let flat = [Some(2.0); 5];
        let [lo, hi] = frame_range(&flat, false);
        assert!(lo < 2.0 && hi > 2.0);
        assert_eq!(frame_range(&[None], false), [-1.0, 1.0]);
    }

    #[test]
    fn float_keys_order_as_the_floats_do() {
        let floats = [f64::NEG_INFINITY, -3.5, -1e-300, -0.0, 0.0, 1e-300, 2.0, f64::INFINITY];
        for pair in floats.windows(2) {
            assert!(float_key(pair[0]) < float_key(pair[1]), "{pair:?}");
        }
        for v in floats {
            assert_eq!(float_of_key(float_key(v)).to_bits(), v.to_bits());
        }
        let v: Vec<f32> = (0..=100).rev().map(|k| k as f32 - 50.0).chain([f32::NAN]).collect();
        assert_eq!(range_of_f32(&v, false), [-48.0, 48.0]);
        assert_eq!(range_of_f32(&[f32::NAN], true), [-1.0, 1.0]);
    }

    /// [`percentile_keys`] of one part.
    fn percentiles_of(keys: &[u64]) -> [Option<u64>; 2] {
        percentile_keys(&[keys], |&k| k)
    }

    /// [`from_tails`] of one part.
    fn from_tails_of(keys: &[u64], ranks: [usize; 2]) -> Option<[u64; 2]> {
        from_tails(&[keys], keys.len(), &|&k: &u64| k, ranks)
    }

    /// The keys of the 2nd and 98th percentiles by sorting.
    fn sorted_percentiles(keys: &[u64]) -> [Option<u64>; 2] {
        let mut sorted = keys.to_vec();
        sorted.sort_unstable();
        percentile_ranks(keys.len()).map(|rank| Some(sorted[rank]))
    }

    /// `n` keys: `k` at position k, or `sampled` at the positions of the
    /// sample (so that it misleads).
    fn keys_with_sample(n: usize, sampled: Option<u64>) -> Vec<u64> {
        let mut keys: Vec<u64> = (0..n as u64).collect();
        for at in sample_positions(n).filter(|_| sampled.is_some()) {
            keys[at] = sampled.unwrap_or_default();
        }
        keys
    }

    #[test]
    fn tails_find_the_percentiles_of_many_keys_in_any_order() {
        // Past the size where a sample bounds the tails: sorted, reversed,
        // a few values many times, and keys whose sample misleads (the
        // tail falls back to selecting them all).
        let n = 100 * SAMPLE_KEYS;
        let sorted = keys_with_sample(n, None);
        let reversed: Vec<u64> = sorted.iter().rev().copied().collect();
        let few: Vec<u64> = (0..n as u64).map(|k| k % 5).collect();
        let labels: Vec<u64> = (0..n as u64).map(|k| [7, 7, 7, 3, 9][k as usize * 7 % 5]).collect();
        for keys in [&few, &labels] {
            // Every percentile is a bound of its tail, counted, not kept.
            assert!(from_tails_of(keys, percentile_ranks(n)).is_some());
        }
        for keys in [
            sorted,
            reversed,
            few,
            labels,
            keys_with_sample(n, Some(0)),
            keys_with_sample(n, Some(u64::MAX)),
        ] {
            let expected = sorted_percentiles(&keys);
            assert_eq!(percentiles_of(&keys), expected);
        }
    }

    #[test]
    fn a_tail_that_misses_its_rank_says_so() {
        // Every sampled key is the least: the low tail holds only
        // those, fewer than its rank.
        let n = 100 * SAMPLE_KEYS;
        let ranks = percentile_ranks(n);
        assert!(ranks[0] > SAMPLE_KEYS, "{ranks:?}");
        assert_eq!(from_tails_of(&keys_with_sample(n, Some(0)), ranks), None);
        assert!(from_tails_of(&keys_with_sample(n, None), ranks).is_some());
    }

    proptest::proptest! {
        /// The percentiles are those of the sorted keys.
        #[test]
        fn the_percentile_keys_are_the_sorted_ones(
            values in proptest::collection::vec(proptest::prop_oneof![
                proptest::num::f32::NORMAL | proptest::num::f32::SUBNORMAL | proptest::num::f32::ZERO | proptest::num::f32::INFINITE,
                proptest::strategy::Just(-0.01f32),
            ], 1..500),
        ) {
            let keys: Vec<u64> = values.iter().map(|&v| float_key(f64::from(v))).collect();
            proptest::prop_assert_eq!(sorted_percentiles(&keys), percentiles_of(&keys));
        }

        /// As many keys as a frame's hits, from a few values to many: the
        /// selection from the tails gives the sorted percentiles.
        #[test]
        fn percentiles_from_tails_are_the_sorted_ones(
            seed in 0u64..u64::MAX,
            len in (8 * SAMPLE_KEYS)..(40 * SAMPLE_KEYS),
            distinct in 1u64..100_000,
        ) {
            let keys: Vec<u64> = (0..len as u64)
                .map(|k| (k.wrapping_add(seed).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 20) % distinct)
                .collect();
            let expected = sorted_percentiles(&keys);
            proptest::prop_assert_eq!(from_tails_of(&keys, percentile_ranks(len)).map(|k| k.map(Some)), Some(expected));
            proptest::prop_assert_eq!(percentiles_of(&keys), expected);
            // In parts of any lengths, some empty, as a frame's bands hold its hits.
            let mut parts: Vec<&[u64]> = Vec::new();
            let mut rest = &keys[..];
            for k in 0u64.. {
                let cut = ((seed ^ k).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 54) as usize % 1500;
                let (part, later) = rest.split_at(cut.min(rest.len()));
                parts.push(part);
                rest = later;
                if rest.is_empty() {
                    break;
                }
            }
            proptest::prop_assert_eq!(percentile_keys(&parts, |&k| k), expected);
        }
    }
}
