//! What the paper bench runs: the profile, scenes, grids, image size, M values
//! and repeats, from `CELLMARCH_BENCH*` variables.

use std::path::PathBuf;

/// The two profiles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Profile {
    /// 256x256, few repeats, the M sweep on the first scene only: minutes on a CPU adapter.
    Quick,
    /// The paper's 1440x1440, more repeats, the sweep on every scene: for a real GPU.
    Full,
}

impl Profile {
    pub fn name(self) -> &'static str {
        match self {
            Profile::Quick => "quick",
            Profile::Full => "full",
        }
    }
}

/// A scene of the bench: a built-in one or a scan file.
#[derive(Debug, Clone, PartialEq)]
pub enum SceneSource {
    BuiltIn(cellmarch::field::Scene),
    Scan { name: String, path: PathBuf },
}

impl SceneSource {
    pub fn name(&self) -> &str {
        match self {
            SceneSource::BuiltIn(s) => s.name(),
            SceneSource::Scan { name, .. } => name,
        }
    }
}

/// Everything the run depends on besides the adapter.
#[derive(Debug, Clone)]
pub struct Config {
    pub profile: Profile,
    pub scenes: Vec<SceneSource>,
    /// Scenes whose every grid is swept over `sweep` (the others run `TABLE_STEPS`).
    pub sweep_scenes: usize,
    pub grids: Vec<u32>,
    pub size: u32,
    pub sweep: Vec<u32>,
    /// Frames measured per point after the renderer's warm-up frame...
    pub frames: u32,
    /// ...unless a point has spent this many seconds of frames (at least one frame).
    pub budget_s: f64,
    pub out: PathBuf,
    /// Notes for the report (scans that were not found, for example).
    pub notes: Vec<String>,
}

/// The paper's M values (Table 1).
pub const TABLE_STEPS: [u32; 3] = [50, 500, 5000];
/// The paper's bisection iterations.
pub const BISECTION: u32 = 10;
/// The scans of the paper, looked for in `../shared/data`.
const PAPER_SCANS: [(&str, &str); 2] = [("venus", "venus.ply"), ("armadillo", "armadillo.obj")];
const SWEEP: &str = "10,20,50,100,200,500,1000,2000,5000,10000,20000";

fn var(name: &str) -> Option<String> {
    std::env::var(name).ok().filter(|v| !v.trim().is_empty())
}

/// Exits with a message naming the variable, as the command line does for a flag.
fn bad(name: &str, value: &str, expected: &str) -> ! {
    eprintln!("bench paper: {name}={value:?}: expected {expected}");
    std::process::exit(2)
}

fn numbers(name: &str, default: &str) -> Vec<u32> {
    let text = var(name).unwrap_or_else(|| default.to_string());
    let values: Option<Vec<u32>> = text
        .split(',')
        .map(|v| v.trim().parse().ok().filter(|&n| n > 0))
        .collect();
    match values {
        Some(v) if !v.is_empty() => v,
        _ => bad(name, &text, "positive whole numbers separated by commas"),
    }
}

fn number(name: &str, default: f64) -> f64 {
    match var(name) {
        None => default,
        Some(text) => match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => v,
            _ => bad(name, &text, "a positive number"),
        },
    }
}

/// The shared data folder: `$CELLMARCH_SHARED/data`, by default `../shared/data`.
fn shared_data() -> PathBuf {
    std::env::var_os("CELLMARCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"))
        .join("data")
}

/// A scene named in `CELLMARCH_BENCH_SCENES`: a built-in scene, a scan of the
/// shared folder by its name, or the path of an `.obj` or `.ply` file.
fn scene(name: &str) -> Option<SceneSource> {
    if let Some(s) = cellmarch::field::Scene::from_name(name) {
        return Some(SceneSource::BuiltIn(s));
    }
    let path = match PAPER_SCANS.iter().find(|(n, _)| *n == name) {
        Some((_, file)) => shared_data().join(file),
        None => PathBuf::from(name),
    };
    let stem = path.file_stem()?.to_string_lossy().into_owned();
    path.is_file().then_some(SceneSource::Scan { name: stem, path })
}

/// The paper's three surfaces, the scans where the shared folder has them.
fn default_scenes(notes: &mut Vec<String>) -> Vec<SceneSource> {
    let mut scenes = vec![SceneSource::BuiltIn(cellmarch::field::Scene::HoleySphere)];
    for (name, file) in PAPER_SCANS {
        match scene(name) {
            Some(s) => scenes.push(s),
            None => notes.push(format!(
                "{name}: {} not found (set CELLMARCH_SHARED), left out",
                shared_data().join(file).display()
            )),
        }
    }
    scenes
}

impl Config {
    /// From the environment; `cpu_adapter` picks the default profile.
    pub fn from_env(cpu_adapter: bool) -> Self {
        let profile = match var("CELLMARCH_BENCH").as_deref() {
            None => {
                if cpu_adapter {
                    Profile::Quick
                } else {
                    Profile::Full
                }
            }
            Some("quick") => Profile::Quick,
            Some("full") => Profile::Full,
            Some(other) => bad("CELLMARCH_BENCH", other, "quick or full"),
        };
        let quick = profile == Profile::Quick;
        let mut notes = Vec::new();
        let scenes = match var("CELLMARCH_BENCH_SCENES") {
            None => default_scenes(&mut notes),
            Some(text) => text
                .split(',')
                .map(|n| {
                    scene(n.trim()).unwrap_or_else(|| {
                        bad(
                            "CELLMARCH_BENCH_SCENES",
                            &text,
                            "built-in scene names, venus, armadillo, or paths of .obj/.ply files, separated by commas",
                        )
                    })
                })
                .collect(),
        };
        let sweep_scenes = number("CELLMARCH_BENCH_SWEEP_SCENES", if quick { 1.0 } else { 99.0 }) as usize;
        Self {
            profile,
            sweep_scenes: sweep_scenes.min(scenes.len()),
            scenes,
            grids: numbers("CELLMARCH_BENCH_RES", "32,128,512"),
            size: numbers("CELLMARCH_BENCH_SIZE", if quick { "256" } else { "1440" })[0],
            sweep: numbers("CELLMARCH_BENCH_SWEEP", SWEEP),
            frames: number("CELLMARCH_BENCH_FRAMES", if quick { 3.0 } else { 10.0 }) as u32,
            budget_s: number("CELLMARCH_BENCH_BUDGET", if quick { 2.0 } else { 10.0 }),
            out: var("CELLMARCH_BENCH_OUT")
                .map(PathBuf::from)
                .unwrap_or_else(default_out),
            notes,
        }
    }

    /// The M values of scene number `n`.
    pub fn steps_of(&self, n: usize) -> Vec<u32> {
        if n < self.sweep_scenes {
            let mut all: Vec<u32> = self.sweep.iter().chain(&TABLE_STEPS).copied().collect();
            all.sort_unstable();
            all.dedup();
            all
        } else {
            TABLE_STEPS.to_vec()
        }
    }
}

/// `target/cellmarch-bench` of the workspace (`CARGO_TARGET_DIR` where set).
fn default_out() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target"))
        .join("cellmarch-bench")
}
