//! The quadratic B-spline basis of the paper and its per-cell pieces.

/// The quadratic basis b(t): (t+1)^2/2 on [-1,0), -t^2+t+1/2 on [0,1),
/// (t-2)^2/2 on [1,2), 0 elsewhere. Coefficient c_i multiplies b(t - i).
pub fn bspline_basis(t: f64) -> f64 {
    if (-1.0..0.0).contains(&t) {
        (t + 1.0) * (t + 1.0) * 0.5
    } else if (0.0..1.0).contains(&t) {
        -t * t + t + 0.5
    } else if (1.0..2.0).contains(&t) {
        (t - 2.0) * (t - 2.0) * 0.5
    } else {
        0.0
    }
}

/// The derivative b'(t) of [`bspline_basis`].
pub fn bspline_basis_derivative(t: f64) -> f64 {
    if (-1.0..0.0).contains(&t) {
        t + 1.0
    } else if (0.0..1.0).contains(&t) {
        1.0 - 2.0 * t
    } else if (1.0..2.0).contains(&t) {
        t - 2.0
    } else {
        0.0
    }
}

/// The weights of c_{i-1}, c_i, c_{i+1} at local coordinate u in [0, 1] of cell i.
pub fn segment_weights(u: f64) -> [f64; 3] {
    let v = 1.0 - u;
    [0.5 * v * v, 0.5 + u * v, 0.5 * u * u]
}

/// The derivatives with respect to u of [`segment_weights`].
pub fn segment_weight_derivatives(u: f64) -> [f64; 3] {
    [u - 1.0, 1.0 - 2.0 * u, u]
}

/// Bezier control points of one segment with B-spline coefficients c0, c1, c2.
pub fn bspline_to_bernstein(c: [f64; 3]) -> [f64; 3] {
    [(c[0] + c[1]) * 0.5, c[1], (c[1] + c[2]) * 0.5]
}

/// Monomial coefficients (1, u, u^2) of a quadratic with Bezier points b0, b1, b2.
pub fn bernstein_to_monomial(b: [f64; 3]) -> [f64; 3] {
    [b[0], 2.0 * (b[1] - b[0]), b[0] - 2.0 * b[1] + b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn partition_of_unity(t in -50.0f64..50.0) {
            let s: f64 = (-60..60).map(|i| bspline_basis(t - i as f64)).sum();
            prop_assert!((s - 1.0).abs() < 1e-12);
        }

        #[test]
        fn derivative_matches_finite_difference(t in -1.0f64..2.0) {
            let e = 1e-6;
            // Skip the knots, where b' jumps in value of the second derivative only.
            prop_assume!([-1.0, 0.0, 1.0, 2.0].iter().all(|k: &f64| (t - k).abs() > 2.0 * e));
            let fd = (bspline_basis(t + e) - bspline_basis(t - e)) / (2.0 * e);
            prop_assert!((fd - bspline_basis_derivative(t)).abs() < 1e-6);
        }

        #[test]
        fn segment_weights_are_the_basis(u in 0.0f64..1.0) {
            let w = segment_weights(u);
            // In cell i, c_{i-1} sees b(u + 1), c_i sees b(u), c_{i+1} sees b(u - 1).
            prop_assert!((w[0] - bspline_basis(u + 1.0)).abs() < 1e-12);
            prop_assert!((w[1] - bspline_basis(u)).abs() < 1e-12);
            prop_assert!((w[2] - bspline_basis(u - 1.0)).abs() < 1e-12);
        }

        #[test]
        fn bernstein_and_monomial_forms_agree(c0 in -5.0f64..5.0, c1 in -5.0f64..5.0, c2 in -5.0f64..5.0, u in 0.0f64..1.0) {
            let w = segment_weights(u);
            let direct = w[0] * c0 + w[1] * c1 + w[2] * c2;
            let b = bspline_to_bernstein([c0, c1, c2]);
            let v = 1.0 - u;
            let bern = b[0] * v * v + 2.0 * b[1] * u * v + b[2] * u * u;
            let m = bernstein_to_monomial(b);
            let mono = m[0] + m[1] * u + m[2] * u * u;
            prop_assert!((direct - bern).abs() < 1e-12);
            prop_assert!((direct - mono).abs() < 1e-12);
        }
    }

    #[test]
    fn basis_values_at_knots_and_centre() {
        assert_eq!(bspline_basis(-1.0), 0.0);
        assert_eq!(bspline_basis(0.0), 0.5);
        assert_eq!(bspline_basis(0.5), 0.75);
        assert_eq!(bspline_basis(1.0), 0.5);
        assert_eq!(bspline_basis(2.0), 0.0);
        // At a cell centre the spline is (c_{i-1} + 6 c_i + c_{i+1}) / 8.
        assert_eq!(segment_weights(0.5), [0.125, 0.75, 0.125]);
    }
}
