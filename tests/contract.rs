//! The conventions pinned by `../shared/contract`: axis order, cell-centred
//! samples, the basis, and the active-cell search.

use cellmarch::field::{ActiveSearch, NoProgress};
use cellmarch_testkit::{contract, read_npy_f64};
use glam::DVec3;

#[test]
fn spline_matches_the_reference_values_at_the_reference_points() {
    let Some(c) = contract() else { return };
    let (pshape, points) = read_npy_f64(&c.dir.join("points.npy"));
    let (_, values) = read_npy_f64(&c.dir.join("values.npy"));
    assert_eq!(pshape[1], 3);
    let range = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (n, want) in values.iter().enumerate() {
        let p = DVec3::new(points[3 * n], points[3 * n + 1], points[3 * n + 2]);
        let got = c.spline.eval(p).unwrap();
        assert!(
            (got - want).abs() < 1e-5 * range.max(1.0),
            "point {n} {p}: {got} vs {want}"
        );
    }
}

#[test]
fn exact_search_keeps_every_cell_that_must_be_active() {
    let Some(c) = contract() else { return };
    let (shape, cells) = read_npy_f64(&c.dir.join("must_be_active.npy"));
    let exact = c.spline.active_cells(ActiveSearch::Exact, &NoProgress);
    for n in 0..shape[0] as usize {
        let cell = [cells[3 * n] as u32, cells[3 * n + 1] as u32, cells[3 * n + 2] as u32];
        assert!(exact.find(cell).is_some(), "cell {cell:?} must be active");
    }
    assert!(shape[0] == 1244, "the contract lists 1244 cells, read {}", shape[0]);
}
