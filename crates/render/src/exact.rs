//! The `exact` method's root isolation, on the CPU: the twin of `shaders/exact.wgsl`.
//!
//! Along a ray's segment through one cell, from local point `p` (t = 0) to `q`
//! (t = 1), the cell's tri-quadratic is g(t), a polynomial of degree at most 6.
//! Its 7 Bernstein coefficients come from the 27 Bernstein control values by
//! blossoming: per axis the quadratic Bernstein basis of the linear x(t) is a
//! quadratic in t with Bernstein coefficients `beta[i][a]` (the blossom of B_i at
//! (x(0), x(0)), (x(0), x(1)), (x(1), x(1))); contracting the 27 values with
//! beta per axis gives `T[a][b][c]`, and the product rule
//! B_a^2 B_b^2 B_c^2 = C(2,a) C(2,b) C(2,c) / C(6,a+b+c) B_{a+b+c}^6 sums them
//! into the 7 coefficients ([`segment_bernstein`] says how, and what it costs).
//!
//! The first crossing from g < 0 to g >= 0 is isolated by the signs of the
//! coefficients: all of one strict sign, no root; one sign variation, exactly
//! one root, refined by Newton's method kept inside the bracket (started from
//! the regula falsi point, bisecting where a Newton step would leave the
//! bracket or fails to halve the last step, at most [`MAX_REFINE`]
//! evaluations); more, a de Casteljau split at 1/2 searching the nearer half
//! first, at most [`MAX_DEPTH`] levels deep and [`MAX_PIECES`] pieces. A piece
//! narrower than the tolerance whose coefficients still change sign is taken as
//! a hit (a tangential double root counts as a hit within the tolerance).
//!
//! The constants below are also the WGSL's: the GPU renderers' shader assembly
//! writes them into every shader, so that each is defined once.

/// Subdivision levels at most (a piece of 2^-12 of the segment is then narrower
/// than any tolerance above 3e-4 of a cell).
pub const MAX_DEPTH: u32 = 12;

/// Pieces examined at most per segment (a bound on the work of pathological
/// polynomials; beyond it the segment counts as no hit).
pub const MAX_PIECES: u32 = 64;

/// Refinement iterations at most for a piece holding one root.
pub const MAX_REFINE: u32 = 40;

/// Each segment starts this many cells before the cell's entry face and ends
/// this many after its exit face (the cell's polynomial extends past its faces),
/// so that a root on or within rounding of a face is found by one of the two
/// cells whichever way the rounding of the face point and of the coefficients
/// goes (a cell whose coefficients all round to one sign is not even drawn):
/// no cracks between neighbouring cells.
pub const FACE_OVERLAP_CELLS: f64 = 1e-4;

/// The default tolerance, in cell units.
pub const DEFAULT_TOLERANCE: f64 = 1e-5;

/// The quadratic Bernstein basis of x(t) = x0 + t (x1 - x0), as Bernstein
/// coefficients in t, each column a scaled by C(2, a) (1, 2, 1): row i is
/// B_i^2(x(t)) = sum_a beta[i][a] B_a^2(t) / C(2, a).
#[inline]
fn blossom_basis(x0: f64, x1: f64) -> [[f64; 3]; 3] {
    // B_0 = (1-x)^2, B_1 = 2 x (1-x), B_2 = x^2; blossoms at (x0,x0), (x0,x1), (x1,x1).
    let b0 = |a: f64, b: f64| (1.0 - a) * (1.0 - b);
    let b1 = |a: f64, b: f64| a * (1.0 - b) + b * (1.0 - a);
    let b2 = |a: f64, b: f64| a * b;
    [
        [b0(x0, x0), 2.0 * b0(x0, x1), b0(x1, x1)],
        [b1(x0, x0), 2.0 * b1(x0, x1), b1(x1, x1)],
        [b2(x0, x0), 2.0 * b2(x0, x1), b2(x1, x1)],
    ]
}

/// The 7 Bernstein coefficients of g(t) = f(p + t (q - p)), t in [0, 1], for the
/// cell with Bernstein control values `c` (index i * 9 + j * 3 + k for x, y, z)
/// and local points `p`, `q`.
///
/// The binomial weights C(2,a) C(2,b) C(2,c) of the product rule are folded
/// into the three bases (exact: they are powers of two), and the y and z
/// degrees are summed before x is contracted, in fixed-size loops: 207
/// multiplies in the contractions (81 for z, 81 for y, 45 for x), after 15 per
/// basis and before 7 divisions by C(6, m).
#[inline]
pub fn segment_bernstein(c: &[f64; 27], p: [f64; 3], q: [f64; 3]) -> [f64; 7] {
    let bx = blossom_basis(p[0], q[0]);
    let by = blossom_basis(p[1], q[1]);
    let bz = blossom_basis(p[2], q[2]);
    // Contract z: tz[i][j][c].
    let mut tz = [[[0.0; 3]; 3]; 3];
    for (i, tz_i) in tz.iter_mut().enumerate() {
        for (j, tz_ij) in tz_i.iter_mut().enumerate() {
            let row = &c[i * 9 + j * 3..i * 9 + j * 3 + 3];
            for (cc, t) in tz_ij.iter_mut().enumerate() {
                *t = row[0] * bz[0][cc] + row[1] * bz[1][cc] + row[2] * bz[2][cc];
            }
        }
    }
    // Contract y and sum the y and z degrees: u[i][b + c].
    let mut u = [[0.0; 5]; 3];
    for (tz_i, u_i) in tz.iter().zip(&mut u) {
        for b in 0..3 {
            for cc in 0..3 {
                u_i[b + cc] += tz_i[0][cc] * by[0][b] + tz_i[1][cc] * by[1][b] + tz_i[2][cc] * by[2][b];
            }
        }
    }
    // Contract x into the degree-6 coefficients, then divide by C(6, m).
    const C6: [f64; 7] = [1.0, 6.0, 15.0, 20.0, 15.0, 6.0, 1.0];
    let mut g = [0.0; 7];
    for a in 0..3 {
        for n in 0..5 {
            g[a + n] += u[0][n] * bx[0][a] + u[1][n] * bx[1][a] + u[2][n] * bx[2][a];
        }
    }
    for (m, v) in g.iter_mut().enumerate() {
        *v /= C6[m];
    }
    g
}

/// g(t) from its Bernstein coefficients (de Casteljau).
pub fn bernstein_eval(g: &[f64; 7], t: f64) -> f64 {
    let mut b = *g;
    for r in 1..7 {
        for k in 0..7 - r {
            b[k] = b[k] + t * (b[k + 1] - b[k]);
        }
    }
    b[0]
}

/// The coefficients of g on [0, 1/2] and [1/2, 1].
fn split_half(g: &[f64; 7]) -> ([f64; 7], [f64; 7]) {
    let mut b = *g;
    let mut left = [0.0; 7];
    let mut right = [0.0; 7];
    left[0] = b[0];
    right[6] = b[6];
    for r in 1..7 {
        for k in 0..7 - r {
            b[k] = 0.5 * (b[k] + b[k + 1]);
        }
        left[r] = b[0];
        right[6 - r] = b[6 - r];
    }
    (left, right)
}

/// Changes between negative and non-negative along the coefficients (zero
/// counts with the positive side, as in the hit condition g(a) < 0 <= g(b)).
fn sign_variations(g: &[f64; 7]) -> u32 {
    g.windows(2).filter(|w| (w[0] < 0.0) != (w[1] < 0.0)).count() as u32
}

/// The first t in [0, 1] where g crosses from negative to non-negative, to within
/// `tol` (in t), or `None`.
pub fn first_crossing(g: &[f64; 7], tol: f64) -> Option<f64> {
    let tol = tol.max(f64::EPSILON);
    // The common cases first, without the stack: no sign change, or exactly one.
    let (min, max) = g
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &x| (a.min(x), c.max(x)));
    if max < 0.0 || min >= 0.0 {
        return None;
    }
    if sign_variations(g) == 1 {
        return (g[0] < 0.0).then(|| refine(g, tol));
    }
    // Pieces to search, nearest on top: (coefficients, start, width, depth).
    let mut stack: Vec<([f64; 7], f64, f64, u32)> = vec![(*g, 0.0, 1.0, 0)];
    let mut pieces = 0;
    while let Some((b, lo, width, depth)) = stack.pop() {
        pieces += 1;
        if pieces > MAX_PIECES {
            return None;
        }
        let (min, max) = b
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, c), &x| (a.min(x), c.max(x)));
        // By the convex hull property: g < 0 all along, or g >= 0 all along
        // (a crossing at the piece's start belongs to the piece before it).
        if max < 0.0 || min >= 0.0 {
            continue;
        }
        let v = sign_variations(&b);
        if v == 1 {
            if b[0] < 0.0 {
                // Exactly one crossing, from below.
                return Some(lo + width * refine(&b, tol / width));
            }
            // Exactly one crossing, from above: none from below.
            continue;
        }
        if width <= tol || depth >= MAX_DEPTH {
            // Too narrow to tell apart: a dip below zero and back (or a touching,
            // double root) counts as a hit within the tolerance.
            return Some(lo + 0.5 * width);
        }
        let (left, right) = split_half(&b);
        let half = 0.5 * width;
        stack.push((right, lo + half, half, depth + 1));
        stack.push((left, lo, half, depth + 1));
    }
    None
}

/// The root in [0, 1] of g with g(0) < 0 and one sign variation (so g(1) >= 0):
/// Newton's method kept inside the bracket, from the regula falsi point.
fn refine(g: &[f64; 7], tol: f64) -> f64 {
    refine_counting(g, tol).0
}

/// [`refine`]'s root and the evaluations of g (with g') it took: the count
/// that `shaders/exact.wgsl`'s `refine` adds to the work view.
pub(crate) fn refine_counting(g: &[f64; 7], tol: f64) -> (f64, u32) {
    let (mut lo, mut hi) = (0.0, 1.0);
    let (flo, fhi) = (g[0], g[6]);
    if fhi == 0.0 {
        // The root sits at the end; it is the only one, and g < 0 before it.
        return (1.0, 0);
    }
    // Newton's method kept inside the bracket (bisecting where a Newton step
    // would leave it or fails to halve the last step), from the regula falsi point.
    let mut t = (lo - flo * (hi - lo) / (fhi - flo)).clamp(0.0, 1.0);
    let mut last_step = hi - lo;
    let mut evaluations = 0;
    for _ in 0..MAX_REFINE {
        let (f, df) = bernstein_eval_and_derivative(g, t);
        evaluations += 1;
        if f < 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - f / df;
        // A step that rounds to nothing (t is the root to rounding) is taken, and
        // ends the refinement, though t is an end of the bracket.
        let inside = (newton > lo && newton < hi) || newton == t;
        let next = if inside && (newton - t).abs() < 0.5 * last_step {
            newton
        } else {
            0.5 * (lo + hi)
        };
        last_step = (next - t).abs();
        t = next;
        if last_step <= 0.25 * tol || hi - lo <= tol {
            break;
        }
    }
    (t.clamp(lo, hi), evaluations)
}

/// g(t) and g'(t) from the Bernstein coefficients (de Casteljau to degree 1).
fn bernstein_eval_and_derivative(g: &[f64; 7], t: f64) -> (f64, f64) {
    let mut b = *g;
    for r in 1..6 {
        for k in 0..7 - r {
            b[k] += t * (b[k + 1] - b[k]);
        }
    }
    (b[0] + t * (b[1] - b[0]), 6.0 * (b[1] - b[0]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The tri-quadratic Bernstein form at a local point, in f64.
    fn tensor(c: &[f64; 27], u: [f64; 3]) -> f64 {
        let b = |x: f64| [(1.0 - x) * (1.0 - x), 2.0 * x * (1.0 - x), x * x];
        let (bx, by, bz) = (b(u[0]), b(u[1]), b(u[2]));
        (0..27).map(|n| c[n] * bx[n / 9] * by[n / 3 % 3] * bz[n % 3]).sum()
    }

    /// The oracle: g sampled densely, then bisected, all in f64.
    fn oracle(f: impl Fn(f64) -> f64, samples: u32) -> Option<f64> {
        let mut a = 0.0;
        let mut fa = f(0.0);
        for k in 1..=samples {
            let b = f64::from(k) / f64::from(samples);
            let fb = f(b);
            if fa < 0.0 && fb >= 0.0 {
                let (mut lo, mut hi) = (a, b);
                for _ in 0..60 {
                    let m = 0.5 * (lo + hi);
                    if f(m) < 0.0 { lo = m } else { hi = m }
                }
                return Some(0.5 * (lo + hi));
            }
            a = b;
            fa = fb;
        }
        None
    }

    proptest! {
        #[test]
        fn segment_coefficients_reproduce_the_cell_polynomial(
            c in proptest::array::uniform27(-1.0..1.0f64),
            p in proptest::array::uniform3(0.0..1.0f64),
            q in proptest::array::uniform3(0.0..1.0f64),
            t in 0.0..1.0f64,
        ) {
            let g = segment_bernstein(&c, p, q);
            let x = [0, 1, 2].map(|d| p[d] + t * (q[d] - p[d]));
            prop_assert!((bernstein_eval(&g, t) - tensor(&c, x)).abs() < 1e-12);
        }

        #[test]
        fn first_crossing_matches_the_oracle(
            c in proptest::array::uniform27(-1.0..1.0f64),
            p in proptest::array::uniform3(0.0..1.0f64),
            q in proptest::array::uniform3(0.0..1.0f64),
        ) {
            let g = segment_bernstein(&c, p, q);
            let f = |t: f64| bernstein_eval(&g, t);
            let want = oracle(f, 20000);
            let got = first_crossing(&g, 1e-7);
            match (want, got) {
                (Some(w), Some(h)) => prop_assert!((w - h).abs() < 1e-4, "{w} vs {h}"),
                (None, None) => {}
                // A root pair closer than the oracle's sampling: the exact method
                // may find what sampling misses, never the other way round.
                (None, Some(h)) => {
                    let dip = (0..=1000).map(|k| f(h + (f64::from(k) - 500.0) * 1e-7)).fold(f64::INFINITY, f64::min);
                    prop_assert!(dip < 0.0 && f(h).abs() < 1e-6, "extra root at {h}");
                }
                (Some(w), None) => prop_assert!(false, "missed the root at {w}"),
            }
        }
    }

    #[test]
    fn two_close_roots_are_both_seen() {
        // g(t) = (t - 0.5)^2 - 1e-6 is negative only on (0.499, 0.501), and -g is
        // non-negative only there: a thin sheet that a march of 100 steps per
        // segment jumps over.
        let e = 1e-6f64;
        let g = monomial_to_bernstein(&[0.25 - e, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let sheet = g.map(|v| -v);
        // -g < 0 at the entry and crosses up at 0.499.
        let t = first_crossing(&sheet, 1e-9).unwrap();
        assert!((t - (0.5 - e.sqrt())).abs() < 1e-8, "{t}");
        assert!(bernstein_eval(&sheet, t).abs() < 1e-8);
        // g >= 0 at the entry, dips below and crosses up again at 0.501.
        let t = first_crossing(&g, 1e-9).unwrap();
        assert!((t - (0.5 + e.sqrt())).abs() < 1e-8, "{t}");
    }

    #[test]
    fn roots_at_the_ends_and_constant_pieces() {
        assert_eq!(
            first_crossing(&[-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.0], 1e-6),
            Some(1.0)
        );
        assert_eq!(first_crossing(&[0.0; 7], 1e-6), None);
        assert_eq!(first_crossing(&[1.0; 7], 1e-6), None);
        assert_eq!(first_crossing(&[-1.0; 7], 1e-6), None);
        // Entering on the surface and going inside: the crossing was in the cell before.
        assert_eq!(first_crossing(&[0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0], 1e-6), None);
    }

    fn monomial_to_bernstein(m: &[f64; 7]) -> [f64; 7] {
        // b_k = sum_{j <= k} C(k, j) / C(6, j) m_j.
        let binom = |n: u32, k: u32| -> f64 { (0..k).map(|i| f64::from(n - i) / f64::from(i + 1)).product() };
        std::array::from_fn(|k| {
            (0..=k)
                .map(|j| binom(k as u32, j as u32) / binom(6, j as u32) * m[j])
                .sum()
        })
    }
}
