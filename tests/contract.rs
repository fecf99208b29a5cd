//! The conventions pinned by `../shared/contract`: axis order, cell-centred
//! samples, the basis, and the active-cell search.

mod common;

use cellmarch::field::{ActiveSearch, Grid, NoProgress, Spline, fit_volume, io};
use glam::DVec3;

struct Contract {
    dir: std::path::PathBuf,
    spline: Spline,
}

fn contract() -> Option<Contract> {
    let dir = common::shared_dir()?.join("contract");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("contract.json")).unwrap()).unwrap();
    let b: Vec<f64> = json["bounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let volume = io::read_volume_npy(&dir.join("ellipsoid.npy")).unwrap();
    let shape: Vec<u32> = json["shape"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as u32)
        .collect();
    assert_eq!(volume.dims.to_vec(), shape);
    let grid = Grid::new(volume.dims, DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])).unwrap();
    let spline = fit_volume(&volume, grid).unwrap();
    Some(Contract { dir, spline })
}

#[test]
fn spline_matches_the_reference_values_at_the_reference_points() {
    let Some(c) = contract() else { return };
    let (pshape, points) = common::read_npy_f64(&c.dir.join("points.npy"));
    let (_, values) = common::read_npy_f64(&c.dir.join("values.npy"));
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
    let (shape, cells) = common::read_npy_f64(&c.dir.join("must_be_active.npy"));
    let exact = c.spline.active_cells(ActiveSearch::Exact, &NoProgress);
    for n in 0..shape[0] as usize {
        let cell = [cells[3 * n] as u32, cells[3 * n + 1] as u32, cells[3 * n + 2] as u32];
        assert!(exact.find(cell).is_some(), "cell {cell:?} must be active");
    }
    assert!(shape[0] == 1244, "the contract lists 1244 cells, read {}", shape[0]);
}
