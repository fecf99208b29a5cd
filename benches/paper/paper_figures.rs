//! The paper's own figures (Ren & Nakata 2024, Tables 1 and 2: RTX 3090,
//! 1440x1440, 10 bisections), quoted next to ours in the report.

/// FPS of (conventional, proposed) at one scene, grid and M; `None`: the paper's blank.
pub struct PaperFps {
    pub scene: &'static str,
    pub res: u32,
    pub steps: u32,
    pub conventional: Option<f64>,
    pub proposed: f64,
}

const fn fps(scene: &'static str, res: u32, steps: u32, conventional: Option<f64>, proposed: f64) -> PaperFps {
    PaperFps {
        scene,
        res,
        steps,
        conventional,
        proposed,
    }
}

/// Table 1.
pub const TABLE_1: [PaperFps; 27] = [
    fps("venus", 32, 50, Some(2200.0), 4100.0),
    fps("venus", 32, 500, Some(300.0), 2950.0),
    fps("venus", 32, 5000, Some(25.0), 745.0),
    fps("venus", 128, 50, Some(1800.0), 2050.0),
    fps("venus", 128, 500, Some(260.0), 2050.0),
    fps("venus", 128, 5000, Some(25.0), 1050.0),
    fps("venus", 512, 50, None, 390.0),
    fps("venus", 512, 500, None, 390.0),
    fps("venus", 512, 5000, None, 390.0),
    fps("armadillo", 32, 50, Some(1200.0), 4100.0),
    fps("armadillo", 32, 500, Some(150.0), 2700.0),
    fps("armadillo", 32, 5000, Some(15.0), 615.0),
    fps("armadillo", 128, 50, Some(1075.0), 2450.0),
    fps("armadillo", 128, 500, Some(140.0), 2350.0),
    fps("armadillo", 128, 5000, Some(15.0), 1125.0),
    fps("armadillo", 512, 50, None, 610.0),
    fps("armadillo", 512, 500, None, 620.0),
    fps("armadillo", 512, 5000, None, 615.0),
    fps("holey-sphere", 32, 50, Some(1100.0), 8000.0),
    fps("holey-sphere", 32, 500, Some(125.0), 8000.0),
    fps("holey-sphere", 32, 5000, Some(11.0), 2400.0),
    fps("holey-sphere", 128, 50, Some(900.0), 2100.0),
    fps("holey-sphere", 128, 500, Some(135.0), 1800.0),
    fps("holey-sphere", 128, 5000, Some(13.0), 785.0),
    fps("holey-sphere", 512, 50, None, 265.0),
    fps("holey-sphere", 512, 500, None, 290.0),
    fps("holey-sphere", 512, 5000, None, 275.0),
];

/// Table 2: active cells at 32^3, 128^3 and 512^3 (the ratio follows from the grid).
pub const TABLE_2: [(&str, [u64; 3]); 3] = [
    ("venus", [2971, 49_443, 794_593]),
    ("armadillo", [1765, 30_243, 496_067]),
    ("holey-sphere", [163, 34_343, 1_127_673]),
];

/// The paper's FPS for a case, where it has one.
pub fn table_1(scene: &str, res: u32, steps: u32) -> Option<&'static PaperFps> {
    TABLE_1
        .iter()
        .find(|f| f.scene == scene && f.res == res && f.steps == steps)
}

/// The paper's active cells for a case.
pub fn table_2(scene: &str, res: u32) -> Option<u64> {
    let column = [32, 128, 512].iter().position(|&r| r == res)?;
    TABLE_2.iter().find(|(s, _)| *s == scene).map(|(_, n)| n[column])
}
