//! Fitting and the active-cell search off the UI thread: one job at a time, a
//! newer request cancels the older, and the viewport keeps the last scene until
//! the new one is ready.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};

use cellmarch_field::{ActiveCells, IsoIndex, Progress, Spline};

use crate::cli::search;
use crate::cli::{InputArgs, SearchKind};
use crate::progress::timed;

/// What decides a scene: the input and the active-cell search.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneRequest {
    /// The input, as the command line has it.
    pub input: InputArgs,
    /// The active-cell search.
    pub active: SearchKind,
    /// Samples per cell axis of the sampled search.
    pub samples: u32,
}

/// How the field's stored coefficients are spread: the isovalue slider's range
/// and the histogram drawn behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Histogram {
    /// The smallest and largest stored coefficient.
    pub range: (f64, f64),
    /// Coefficients per bin, bins of equal width over `range`.
    pub counts: Vec<u64>,
}

/// Bins of [`Histogram`].
pub const HISTOGRAM_BINS: usize = 64;

/// Values a [`Histogram`] counts at most. Its bars are drawn relative to the
/// tallest, and counting every coefficient of a 512^3 volume (137 million)
/// took longer than fitting it.
pub const HISTOGRAM_SAMPLES: usize = 1 << 22;

impl Histogram {
    /// The histogram of `spline`'s stored coefficients, whose smallest and
    /// largest are `range` (the isovalue index's [`IsoIndex::value_range`]),
    /// counted in parallel over at most [`HISTOGRAM_SAMPLES`] of them, evenly
    /// strided.
    pub fn of(spline: &Spline, range: (f32, f32)) -> Self {
        let (lo, hi) = range;
        let (lo, hi) = if lo <= hi {
            (f64::from(lo), f64::from(hi))
        } else {
            (0.0, 0.0)
        };
        let counts = cellmarch_field::io::bin_counts(
            spline.coefficients().par_sampled_values(HISTOGRAM_SAMPLES),
            [lo, hi],
            HISTOGRAM_BINS,
        );
        Self {
            range: (lo, hi),
            counts,
        }
    }
}

/// A fitted field and its active cells.
pub struct Scene {
    /// What it was made from.
    pub request: SceneRequest,
    /// The field at isovalue 0, as fitted or loaded.
    pub base: Arc<Spline>,
    /// The histogram of `base`'s coefficients.
    pub histogram: Arc<Histogram>,
    /// Counts fitted or loaded fields: scenes of one base differ only in the isovalue.
    pub base_id: u64,
    /// The level drawn without an isovalue asked: 0, or an intensity volume's Otsu threshold.
    pub default_level: f64,
    /// The isovalue drawn.
    pub level: f64,
    /// The field whose zero set is drawn: `base` minus the isovalue.
    pub spline: Arc<Spline>,
    /// Its active cells.
    pub active: Arc<ActiveCells>,
    /// The further levels of `--iso c1,c2,...`, composited with the first.
    pub more_levels: Vec<SceneLevel>,
    /// Counts scenes, so that the renderer knows when to upload again.
    pub id: u64,
}

/// One further level of a scene: its isovalue, shifted field and active cells.
#[derive(Clone)]
pub struct SceneLevel {
    /// The isovalue.
    pub level: f64,
    /// `base` minus the isovalue.
    pub spline: Arc<Spline>,
    /// Its active cells.
    pub active: Arc<ActiveCells>,
}

/// The progress of the job in flight, read by the panel.
pub struct JobProgress {
    phase: Mutex<String>,
    done: AtomicU64,
    total: AtomicU64,
    cancelled: AtomicBool,
    repaint: Box<dyn Fn() + Send + Sync>,
}

impl JobProgress {
    /// The phase's name and the share done, 0 to 1.
    pub fn state(&self) -> (String, f32) {
        let total = self.total.load(Ordering::Relaxed).max(1);
        let done = self.done.load(Ordering::Relaxed).min(total);
        let phase = self.phase.lock().unwrap_or_else(|e| e.into_inner()).clone();
        (phase, done as f32 / total as f32)
    }
}

impl Progress for JobProgress {
    fn start(&self, phase: &str, total: u64) {
        *self.phase.lock().unwrap_or_else(|e| e.into_inner()) = phase.to_string();
        self.done.store(0, Ordering::Relaxed);
        self.total.store(total, Ordering::Relaxed);
        (self.repaint)();
    }

    fn advance(&self, units: u64) {
        // No repaint: while a job runs the panel repaints itself a few times a
        // second (`LOADING_REPAINT`); a repaint per step kept the UI drawing
        // without pause, on the cores the job needs (lavapipe draws on the CPU).
        self.done.fetch_add(units, Ordering::Relaxed);
    }

    fn finish(&self) {}

    fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }
}

/// What a job makes.
struct Made {
    base: Fitted,
    level: f64,
    spline: Arc<Spline>,
    active: Arc<ActiveCells>,
    more_levels: Vec<SceneLevel>,
}

/// A fitted or loaded field and what is made of it once, for any isovalue.
#[derive(Clone)]
struct Fitted {
    spline: Arc<Spline>,
    histogram: Arc<Histogram>,
    id: u64,
    default_level: f64,
}

/// The isovalue index of the latest field that needed one, by the field's id;
/// shared by the jobs, so that a job cancelled while it builds the index still
/// leaves it to the next.
type IndexCache = Arc<Mutex<Option<(u64, Arc<IsoIndex>)>>>;

/// Forwards the progress but cannot be cancelled: the index outlives the job.
struct Uncancelled<'a>(&'a dyn Progress);

impl Progress for Uncancelled<'_> {
    fn start(&self, phase: &str, total: u64) {
        self.0.start(phase, total);
    }
    fn advance(&self, units: u64) {
        self.0.advance(units);
    }
    fn finish(&self) {
        self.0.finish();
    }
}

/// A job's outcome.
type Outcome = (u64, SceneRequest, Result<Made, String>);

/// Runs scene jobs on a worker thread each.
pub struct Loader {
    next_id: u64,
    in_flight: Option<(u64, SceneRequest, Arc<JobProgress>)>,
    send: Sender<Outcome>,
    receive: Receiver<Outcome>,
    repaint: Arc<dyn Fn() + Send + Sync>,
    indexes: IndexCache,
}

impl Loader {
    /// No job yet; `repaint` wakes the UI when a job advances or ends.
    pub fn new(repaint: impl Fn() + Send + Sync + 'static) -> Self {
        let (send, receive) = channel();
        Self {
            next_id: 0,
            in_flight: None,
            send,
            receive,
            repaint: Arc::new(repaint),
            indexes: IndexCache::default(),
        }
    }

    /// The request being worked on, if any.
    pub fn pending(&self) -> Option<&SceneRequest> {
        self.in_flight.as_ref().map(|(_, r, _)| r)
    }

    /// The progress of the job in flight.
    pub fn progress(&self) -> Option<Arc<JobProgress>> {
        self.in_flight.as_ref().map(|(_, _, p)| Arc::clone(p))
    }

    /// Starts making `request`, cancelling the job in flight. The field of
    /// `current` is reused when only the search or the isovalue changed.
    pub fn start(&mut self, request: SceneRequest, current: Option<&Scene>) {
        if let Some((_, _, progress)) = self.in_flight.take() {
            progress.cancelled.store(true, Ordering::Relaxed);
        }
        self.next_id += 1;
        let id = self.next_id;
        let repaint = Arc::clone(&self.repaint);
        let progress = Arc::new(JobProgress {
            phase: Mutex::new("starting".into()),
            done: AtomicU64::new(0),
            total: AtomicU64::new(1),
            cancelled: AtomicBool::new(false),
            repaint: Box::new(move || repaint()),
        });
        let reuse = current
            .filter(|s| at_zero(&s.request.input) == at_zero(&request.input))
            .map(|s| Fitted {
                spline: Arc::clone(&s.base),
                histogram: Arc::clone(&s.histogram),
                id: s.base_id,
                default_level: s.default_level,
            });
        self.in_flight = Some((id, request.clone(), Arc::clone(&progress)));
        let send = self.send.clone();
        let indexes = Arc::clone(&self.indexes);
        std::thread::spawn(move || {
            // A panic in a job is a bug, but it must not leave the viewer waiting.
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                make_scene(&request, id, reuse, &indexes, progress.as_ref())
            }))
            .unwrap_or_else(|panic| {
                Err(format!(
                    "loading failed (a bug, please report it): {}",
                    panic_text(&panic)
                ))
            });
            if !progress.cancelled() {
                let _ = send.send((id, request, result));
                (progress.repaint)();
            }
        });
    }

    /// The finished job's scene (or its error), once; outcomes of cancelled
    /// jobs are dropped.
    pub fn poll(&mut self) -> Option<(SceneRequest, Result<Scene, String>)> {
        while let Ok((id, request, result)) = self.receive.try_recv() {
            if self.in_flight.as_ref().is_some_and(|(current, _, _)| *current == id) {
                self.in_flight = None;
                let scene = result.map(|made| Scene {
                    request: request.clone(),
                    base: made.base.spline,
                    histogram: made.base.histogram,
                    base_id: made.base.id,
                    default_level: made.base.default_level,
                    level: made.level,
                    spline: made.spline,
                    active: made.active,
                    more_levels: made.more_levels,
                    id,
                });
                return Some((request, scene));
            }
        }
        None
    }
}

fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into())
}

/// The input at isovalue 0: what decides the fitted field.
fn at_zero(input: &InputArgs) -> InputArgs {
    InputArgs {
        iso: Vec::new(),
        ..input.clone()
    }
}

/// Fits or loads the field of `request` (unless `reuse` has it) and selects
/// its active cells through the field's isovalue index, made with the field
/// (one pass over the coefficients, which also gives the histogram's range),
/// so that moving the isovalue searches only the bricks that may hold it.
fn make_scene(
    request: &SceneRequest,
    id: u64,
    reuse: Option<Fitted>,
    indexes: &IndexCache,
    progress: &dyn Progress,
) -> Result<Made, String> {
    let (base, index) = match reuse {
        Some(fitted) => {
            let index = index_of(&fitted, indexes, progress);
            (fitted, index)
        }
        None => {
            let loaded = crate::input::load_at_zero(&request.input, progress).map_err(|e| format!("{e:#}"))?;
            let default_level = loaded.level(&at_zero(&request.input));
            let spline = loaded.spline;
            let index = Arc::new(timed("isovalue index", || {
                IsoIndex::new(&spline, &Uncancelled(progress))
            }));
            let histogram = timed("histogram", || Histogram::of(&spline, index.value_range()));
            let fitted = Fitted {
                histogram: Arc::new(histogram),
                spline: Arc::new(spline),
                id,
                default_level,
            };
            *indexes.lock().unwrap_or_else(|e| e.into_inner()) = Some((id, Arc::clone(&index)));
            (fitted, index)
        }
    };
    let iso = request.input.iso.first().copied().unwrap_or(base.default_level);
    let search = search(request.active, request.samples);
    let level_of = |iso: f64| -> Result<SceneLevel, String> {
        let active = timed("active cells", || {
            index.active_cells_with(&base.spline, iso, search, progress)
        })
        .map_err(|e| e.to_string())?;
        let spline = match iso {
            0.0 => Arc::clone(&base.spline),
            _ => Arc::new(base.spline.level_set(iso)),
        };
        Ok(SceneLevel {
            level: iso,
            spline,
            active: Arc::new(active),
        })
    };
    let first = level_of(iso)?;
    let more_levels = (request.input.iso.iter().skip(1))
        .map(|&c| level_of(c))
        .collect::<Result<_, _>>()?;
    Ok(Made {
        spline: first.spline,
        level: iso,
        active: first.active,
        base,
        more_levels,
    })
}

/// The isovalue index of `base`, from the cache or made again (a job that
/// finds another making it waits for it).
fn index_of(base: &Fitted, indexes: &IndexCache, progress: &dyn Progress) -> Arc<IsoIndex> {
    let mut cache = indexes.lock().unwrap_or_else(|e| e.into_inner());
    match &*cache {
        Some((of, index)) if *of == base.id => Arc::clone(index),
        _ => {
            let index = Arc::new(IsoIndex::new(&base.spline, &Uncancelled(progress)));
            *cache = Some((base.id, Arc::clone(&index)));
            index
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::command_line::default_render_args;
    use rayon::prelude::*;

    fn request(scene: &str, res: u32) -> SceneRequest {
        let mut input = default_render_args().input;
        input.scene = Some(scene.into());
        input.res = res;
        SceneRequest {
            input,
            active: SearchKind::Exact,
            samples: 4,
        }
    }

    fn wait(loader: &mut Loader) -> (SceneRequest, Result<Scene, String>) {
        for _ in 0..60_000 {
            if let Some(done) = loader.poll() {
                return done;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        panic!("no job ended");
    }

    #[test]
    fn the_histogram_spans_the_coefficients_and_counts_each_once() {
        let spline = cellmarch_field::fit_scene(cellmarch_field::Scene::Torus, 24, &cellmarch_field::NoProgress)
            .expect("the torus fits");
        let values: Vec<f32> = spline.coefficients().par_stored_values().collect();
        let lo = values.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = values.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let index = IsoIndex::new(&spline, &cellmarch_field::NoProgress);
        let histogram = Histogram::of(&spline, index.value_range());
        assert_eq!(histogram.range, (f64::from(lo), f64::from(hi)));
        // Fewer values than HISTOGRAM_SAMPLES: every one is counted, in its bin.
        assert!(values.len() < HISTOGRAM_SAMPLES);
        assert_eq!(histogram.counts.iter().sum::<u64>(), values.len() as u64);
        let lowest = values
            .iter()
            .filter(|&&v| f64::from(v) < histogram.range.0 + 1e-9)
            .count() as u64;
        assert!(histogram.counts[0] >= lowest && histogram.counts[HISTOGRAM_BINS - 1] >= 1);
    }

    #[test]
    fn a_newer_request_cancels_the_older_and_only_its_scene_arrives() {
        let mut loader = Loader::new(|| {});
        loader.start(request("gyroid", 256), None);
        let first = loader.progress().expect("in flight");
        loader.start(request("torus", 16), None);
        assert!(first.cancelled(), "the superseded job is told to stop");
        let (req, scene) = wait(&mut loader);
        assert_eq!(req, request("torus", 16));
        let scene = scene.expect("the torus fits");
        assert_eq!(scene.spline.grid().dims, [16, 16, 16]);
        assert!(loader.pending().is_none() && loader.poll().is_none());
    }

    #[test]
    fn a_new_search_reuses_the_field_and_a_bad_input_is_an_error() {
        let mut loader = Loader::new(|| {});
        loader.start(request("sphere", 16), None);
        let (_, first) = wait(&mut loader);
        let first = first.unwrap();
        let mut sampled = request("sphere", 16);
        sampled.active = SearchKind::Sampled;
        loader.start(sampled, Some(&first));
        let (_, second) = wait(&mut loader);
        let second = second.unwrap();
        assert!(
            Arc::ptr_eq(&first.spline, &second.spline),
            "the field is not fitted again"
        );
        assert!(second.active.len() <= first.active.len());
        let mut missing = request("sphere", 16);
        missing.input.scene = None;
        missing.input.path = Some("/nonexistent/field.cmf".into());
        loader.start(missing, Some(&second));
        let (_, error) = wait(&mut loader);
        assert!(error.err().expect("an error").contains("/nonexistent/field.cmf"));
    }
}
