//! Why every per-cell polynomial is kept in cell-local coordinates: the global
//! monomial form x^p y^q z^r loses everything in f32, the local forms do not.
//! Measured here (voxel-box domain, random O(1) B-spline coefficients, errors
//! relative to the coefficient range): global median 0.45 at 32^3 and 8e6 at
//! 512^3; local forms at most 2e-7 at both.

use cellmarch_field::{BernsteinCell, Grid};
use glam::DVec3;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// O(1) coefficients: a hash of the cell index, uniform in [-1, 1].
fn coefficient(cell: [i64; 3]) -> f64 {
    let mut h = (cell[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (cell[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (cell[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

fn binomial(n: usize, k: usize) -> f64 {
    [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 2.0, 1.0]][n][k]
}

/// Global monomial coefficients of x^k y^l z^m from local ones, in f64, stored as f32.
fn global_form(local: &[f64; 27], x0: DVec3, h: DVec3) -> [f32; 27] {
    let mut out = [0.0f64; 27];
    for p in 0..3 {
        for q in 0..3 {
            for r in 0..3 {
                let a = local[p * 9 + q * 3 + r];
                for k in 0..=p {
                    for l in 0..=q {
                        for m in 0..=r {
                            let cx = binomial(p, k) * (-x0.x).powi((p - k) as i32) / h.x.powi(p as i32);
                            let cy = binomial(q, l) * (-x0.y).powi((q - l) as i32) / h.y.powi(q as i32);
                            let cz = binomial(r, m) * (-x0.z).powi((r - m) as i32) / h.z.powi(r as i32);
                            out[k * 9 + l * 3 + m] += a * cx * cy * cz;
                        }
                    }
                }
            }
        }
    }
    out.map(|v| v as f32)
}

fn eval_power_f32(c: &[f32; 27], p: [f32; 3]) -> f32 {
    let mut sum = 0.0f32;
    for a in 0..3 {
        for b in 0..3 {
            for d in 0..3 {
                sum += c[a * 9 + b * 3 + d] * p[0].powi(a as i32) * p[1].powi(b as i32) * p[2].powi(d as i32);
            }
        }
    }
    sum
}

/// (median error of the global form, max error of the local forms), relative to the coefficient range.
fn errors(res: u32) -> (f64, f64) {
    // The voxel box 0..res, the default domain of a `.npy` volume (cells of edge 1).
    let grid = Grid::new([res; 3], DVec3::ZERO, DVec3::splat(res as f64)).unwrap();
    let mut rng = Lcg(res as u64);
    let range = 2.0;
    let mut global_errors = Vec::new();
    let mut local_max: f64 = 0.0;
    for _ in 0..1500 {
        let cell = [0, 1, 2].map(|_| (rng.next() * res as f64) as i64);
        let bspline: [f64; 27] = std::array::from_fn(|n| {
            coefficient([
                cell[0] - 1 + (n / 9) as i64,
                cell[1] - 1 + (n / 3 % 3) as i64,
                cell[2] - 1 + (n % 3) as i64,
            ])
        });
        let bern = BernsteinCell::from_bspline(&bspline);
        let mono = bern.to_monomial();
        let local_f64: [f64; 27] = mono.0.map(f64::from);
        let x0 = grid.min + DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64) * grid.h;
        let global = global_form(&local_f64, x0, grid.h);
        for _ in 0..4 {
            let u = DVec3::new(rng.next(), rng.next(), rng.next());
            let x = x0 + u * grid.h;
            // The reference: the spline by its definition, in f64.
            let want = cellmarch_field_direct(&bspline, u);
            let uf = u.as_vec3().to_array();
            local_max = local_max.max((f64::from(bern.eval_f32(uf)) - want).abs() / range);
            local_max = local_max.max((f64::from(mono.eval_f32(uf)) - want).abs() / range);
            let g = eval_power_f32(&global, x.as_vec3().to_array());
            global_errors.push((f64::from(g) - want).abs() / range);
        }
    }
    global_errors.sort_by(f64::total_cmp);
    (global_errors[global_errors.len() / 2], local_max)
}

fn cellmarch_field_direct(c: &[f64; 27], u: DVec3) -> f64 {
    let w = |t: f64| [0.5 * (1.0 - t) * (1.0 - t), 0.5 + t * (1.0 - t), 0.5 * t * t];
    let (wx, wy, wz) = (w(u.x), w(u.y), w(u.z));
    (0..27).map(|n| wx[n / 9] * wy[n / 3 % 3] * wz[n % 3] * c[n]).sum()
}

#[test]
fn global_monomials_fail_in_f32_and_local_forms_agree() {
    let (global_32, local_32) = errors(32);
    let (global_512, local_512) = errors(512);
    println!("32^3: global median {global_32:.3e}, local max {local_32:.3e}");
    println!("512^3: global median {global_512:.3e}, local max {local_512:.3e}");
    assert!(global_32 > 0.1, "global form at 32^3: median error {global_32}");
    assert!(global_512 > 1e5, "global form at 512^3: median error {global_512}");
    assert!(local_512 < 1e-6, "local forms at 512^3: max error {local_512}");
    assert!(local_32 < 1e-6, "local forms at 32^3: max error {local_32}");
}
