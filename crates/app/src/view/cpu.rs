//! The CPU renderer off the UI thread: one worker keeps the scene's cells and
//! draws the newest frame asked for (older requests are dropped); the viewport
//! shows the last frame until the new one arrives.

use std::sync::Arc;
#[cfg(test)]
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

use cellmarch_field::{ActiveCells, Spline};
use cellmarch_render::{
    BufferBytes, Camera, HitFields, Legend, LevelLayer, RenderError, RenderOutput, RenderSettings, render_antialiased,
    render_levels,
};

use crate::cli::MethodArg;

/// A frame to draw on the CPU: the scene's field and cells, and the view.
pub struct CpuJob {
    /// The scene's id: the worker makes its cells again when it changes.
    pub scene: u64,
    /// The field whose zero set is drawn.
    pub spline: Arc<Spline>,
    /// Its active cells.
    pub active: Arc<ActiveCells>,
    /// The method (`conventional` marches every cell).
    pub method: MethodArg,
    /// The camera, at the frame's size.
    pub camera: Camera,
    /// The renderer's settings (the first level's colour).
    pub settings: RenderSettings,
    /// The first level's opacity where there are several.
    pub opacity: f64,
    /// The further levels of several, composited with the first.
    pub more_levels: Vec<CpuLevel>,
}

/// A further level of a [`CpuJob`].
pub struct CpuLevel {
    /// Its field (shifted to its isovalue).
    pub spline: Arc<Spline>,
    /// Its active cells.
    pub active: Arc<ActiveCells>,
    /// Its colour, linear RGB.
    pub color: [f64; 3],
    /// Its opacity.
    pub opacity: f64,
}

/// A frame drawn on the CPU.
pub struct CpuFrame {
    /// The frame.
    pub frame: RenderOutput,
    /// Milliseconds the pixel-centre frame took to draw (wall clock).
    pub ms: f64,
    /// Milliseconds of the whole picture, anti-aliasing's samples and colouring included.
    pub picture_ms: f64,
    /// Rays per pixel (anti-aliasing's N x N).
    pub samples: u32,
    /// A mapped colouring's legend.
    pub legend: Option<Legend>,
    /// The host bytes of the cells it was drawn from.
    pub bytes: BufferBytes,
}

type Request = (u64, CpuJob);
type Delivery = (u64, Result<CpuFrame, String>);

/// The worker thread and the newest request the viewer waits for.
pub struct CpuWorker {
    next_id: u64,
    pending: Option<u64>,
    send: Sender<Request>,
    receive: Receiver<Delivery>,
    #[cfg(test)]
    hold: Arc<Mutex<Hold>>,
}

impl CpuWorker {
    /// A worker waiting for its first request; `repaint` wakes the UI when a
    /// frame is done. The thread ends with the worker.
    pub fn new(repaint: impl Fn() + Send + 'static) -> Self {
        let (send, jobs) = channel::<Request>();
        let (results, receive) = channel::<Delivery>();
        #[cfg(test)]
        let hold = Arc::new(Mutex::new(Hold::default()));
        #[cfg(test)]
        let worker_hold = Arc::clone(&hold);
        std::thread::spawn(move || {
            let mut cells = Vec::new();
            while let Some((id, job)) = newest(&jobs) {
                #[cfg(test)]
                Hold::started(&worker_hold);
                let result = draw(&mut cells, &job);
                #[cfg(test)]
                Hold::wait(&worker_hold);
                if results.send((id, result)).is_err() {
                    break;
                }
                repaint();
            }
        });
        Self {
            next_id: 0,
            pending: None,
            send,
            receive,
            #[cfg(test)]
            hold,
        }
    }

    /// Asks for `job`'s frame; the frames asked for before it are no longer wanted.
    pub fn request(&mut self, job: CpuJob) {
        self.next_id += 1;
        self.pending = Some(self.next_id);
        // The worker lives as long as `self`: the send fails only after a panic there.
        let _ = self.send.send((self.next_id, job));
    }

    /// No frame is wanted any more (the GPU draws): one still being drawn is dropped.
    pub fn cancel(&mut self) {
        self.pending = None;
    }

    /// Whether a frame asked for has not arrived yet.
    pub fn is_pending(&self) -> bool {
        self.pending.is_some()
    }

    /// The newest request's frame (or why it could not be drawn), once it is done.
    pub fn poll(&mut self) -> Option<Result<CpuFrame, String>> {
        while let Ok((id, result)) = self.receive.try_recv() {
            if self.pending == Some(id) {
                self.pending = None;
                return Some(result);
            }
        }
        None
    }

    /// Holds the worker (tests): it reports each request it takes on the first
    /// receiver, and delivers that frame only after a message on the sender
    /// (or once the sender is dropped).
    #[cfg(test)]
    pub fn hold(&self) -> (Receiver<()>, Sender<()>) {
        let (started, on_start) = channel();
        let (release, released) = channel();
        *self.hold.lock().unwrap_or_else(|e| e.into_inner()) = Hold {
            started: Some(started),
            release: Some(released),
        };
        (on_start, release)
    }
}

/// The newest request waiting, blocking until there is one; `None` once the
/// viewer is gone.
fn newest(jobs: &Receiver<Request>) -> Option<Request> {
    let mut job = jobs.recv().ok()?;
    while let Ok(newer) = jobs.try_recv() {
        job = newer;
    }
    Some(job)
}

impl CpuJob {
    /// The job's levels: the first one's settings as given, the others' in their colours.
    fn layers(&self) -> Vec<(LevelLayer<'_>, &Arc<ActiveCells>)> {
        fn layer(spline: &Spline, settings: RenderSettings, opacity: f64) -> LevelLayer<'_> {
            LevelLayer {
                fields: HitFields {
                    shape: spline,
                    values: None,
                },
                settings,
                opacity,
            }
        }
        let first = (layer(&self.spline, self.settings, self.opacity), &self.active);
        let more = self.more_levels.iter().map(|l| {
            let mut settings = self.settings;
            settings.shading.color = l.color;
            (layer(&l.spline, settings, l.opacity), &l.active)
        });
        std::iter::once(first).chain(more).collect()
    }
}

/// Draws `job`, making the cells it needs where `cells` (one per level) are
/// not those; several levels are composited front to back (`render_levels`).
fn draw(cells: &mut Vec<CpuCells>, job: &CpuJob) -> Result<CpuFrame, String> {
    let levels = job.layers();
    if cells.len() != levels.len() || !cells.iter().all(|c| c.serve(job)) {
        // The old cells go first: a dense grid can be large.
        cells.clear();
        for (layer, active) in &levels {
            cells.push(CpuCells::new(job, layer.fields.shape, active)?);
        }
    }
    for (c, (layer, _)) in cells.iter_mut().zip(&levels) {
        c.cells
            .settle_caps(layer.fields.shape, &layer.settings)
            .map_err(|e| format!("{e:#}"))?;
    }
    let started = Instant::now();
    let mut centre_ms = 0.0;
    let layers: Vec<LevelLayer> = levels.iter().map(|(layer, _)| *layer).collect();
    let background = job.settings.shading.background;
    // A panic in the renderer is a bug, but it must not leave the viewer waiting.
    let picture = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut draw_level = |k: usize, camera: &Camera| {
            let frame_started = Instant::now();
            let frame = cells[k].render(layers[k].fields.shape, &layers[k].settings, camera);
            if camera.pixel_offset == [0.0; 2] {
                centre_ms += frame_started.elapsed().as_secs_f64() * 1e3;
            }
            Ok::<_, RenderError>(frame)
        };
        match layers.len() {
            1 => render_antialiased(&job.camera, &job.settings, layers[0].fields, |c| draw_level(0, c)),
            _ => render_levels(&job.camera, job.settings.aa, background, &layers, draw_level),
        }
    }))
    .map_err(|_| "the CPU renderer failed (a bug, please report it)".to_string())?;
    let (frame, legend) = picture.map_err(|e| e.to_string())?;
    Ok(CpuFrame {
        frame,
        ms: centre_ms,
        picture_ms: started.elapsed().as_secs_f64() * 1e3,
        samples: job.settings.aa * job.settings.aa,
        legend,
        bytes: (cells.iter().map(CpuCells::bytes))
            .reduce(|a, b| BufferBytes {
                bytes: a.bytes + b.bytes,
                ..a
            })
            .expect("at least one level"),
    })
}

/// A scene's cells for the CPU renderer ([`crate::render::CpuCells`]), and
/// the scene they are of.
struct CpuCells {
    scene: u64,
    cells: crate::render::CpuCells,
}

impl CpuCells {
    /// The cells `job` needs; the dense cells of `conventional` only where
    /// they fit in the host's available memory.
    fn new(job: &CpuJob, spline: &Spline, active: &ActiveCells) -> Result<Self, String> {
        let cells =
            crate::render::CpuCells::new(job.settings.method, spline, active, None).map_err(|e| format!("{e:#}"))?;
        Ok(Self {
            scene: job.scene,
            cells,
        })
    }

    /// Whether these are the cells `job` needs.
    fn serve(&self, job: &CpuJob) -> bool {
        self.scene == job.scene && self.cells.is_dense() == (job.method == MethodArg::Conventional)
    }

    fn render(&self, spline: &Spline, settings: &RenderSettings, camera: &Camera) -> RenderOutput {
        self.cells.draw(spline, settings, camera)
    }

    fn bytes(&self) -> BufferBytes {
        self.cells.bytes()
    }
}

/// Where a test holds the worker (see [`CpuWorker::hold`]).
#[cfg(test)]
#[derive(Default)]
struct Hold {
    started: Option<Sender<()>>,
    release: Option<Receiver<()>>,
}

#[cfg(test)]
impl Hold {
    fn started(hold: &Mutex<Self>) {
        if let Some(started) = &hold.lock().unwrap_or_else(|e| e.into_inner()).started {
            let _ = started.send(());
        }
    }

    fn wait(hold: &Mutex<Self>) {
        let release = hold.lock().unwrap_or_else(|e| e.into_inner()).release.take();
        if let Some(release) = release {
            let _ = release.recv();
            hold.lock().unwrap_or_else(|e| e.into_inner()).release = Some(release);
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use cellmarch_field::{ActiveSearch, NoProgress, Scene};

    use super::*;
    use crate::command_line::default_render_args;

    fn job(scene: u64, spline: &Arc<Spline>, active: &Arc<ActiveCells>, width: u32) -> CpuJob {
        let g = spline.grid();
        CpuJob {
            scene,
            spline: Arc::clone(spline),
            active: Arc::clone(active),
            method: MethodArg::Proposed,
            camera: Camera::framing(g.min, g.max(), width, 24),
            settings: crate::render::settings(&default_render_args()),
            opacity: 1.0,
            more_levels: Vec::new(),
        }
    }

    fn wait(worker: &mut CpuWorker) -> Result<CpuFrame, String> {
        for _ in 0..60_000 {
            if let Some(done) = worker.poll() {
                return done;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        panic!("no frame arrived");
    }

    #[test]
    fn only_the_newest_request_is_drawn_and_delivered() {
        let spline = Arc::new(cellmarch_field::fit_scene(Scene::Sphere, 16, &NoProgress).unwrap());
        let active = Arc::new(spline.active_cells(ActiveSearch::Exact, &NoProgress));
        let mut worker = CpuWorker::new(|| {});
        let (started, release) = worker.hold();
        worker.request(job(1, &spline, &active, 16));
        started
            .recv_timeout(Duration::from_secs(60))
            .expect("the first is taken");
        // While the worker holds the first, two more are asked for: only the last matters.
        worker.request(job(1, &spline, &active, 20));
        worker.request(job(1, &spline, &active, 32));
        assert!(worker.poll().is_none() && worker.is_pending());
        drop(release);
        let frame = wait(&mut worker).expect("a frame");
        assert_eq!(frame.frame.width, 32, "the newest request's frame");
        assert!(!worker.is_pending());
        // The first was drawn, then the newest: the middle one was dropped unseen.
        let taken = 1 + started.try_iter().count();
        assert_eq!(taken, 2, "{taken} requests drawn");
        worker.request(job(1, &spline, &active, 16));
        worker.cancel();
        assert!(!worker.is_pending());
        assert!(worker.poll().is_none(), "a cancelled frame is dropped");
    }
}
