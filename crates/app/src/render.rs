//! `cellmarch render`: one input, one camera, images and statistics out.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use cellmarch_field::human_bytes;
use cellmarch_field::{ActiveCells, BernsteinCell, Spline};
use cellmarch_render::{
    BufferBytes, Camera, ColorBy, CpuScene, DepthMode, DrawOrder, FragmentCount, FrameTiming, GpuContext, GpuPath,
    GpuRenderer, HitFields, Layout, Legend, LevelLayer, Method, Precision, RenderError, RenderOutput, RenderSettings,
    RendererChoice, RendererKind, Shading, SparseCells, TimingSource, adapter_label, check_dense_memory,
    choose_renderer, dense_cells_checked, render_antialiased, render_cpu, render_levels, render_sparse,
};
use glam::DVec3;
use serde::Serialize;

use crate::cli::{ColorByArg, DepthArg, GpuPathArg, LayoutArg, MethodArg, OrderArg, PrecisionArg, RenderArgs, search};
use crate::input;
use crate::progress::timed;

/// Runs `cellmarch render`.
pub fn run(args: &RenderArgs, progress: &dyn cellmarch_field::Progress) -> Result<()> {
    if args.output.is_none() && args.depth.is_none() && args.normals.is_none() && args.stats.is_none() {
        bail!(
            "render needs at least one of -o IMAGE.png, --depth DEPTH.exr, --normals NORMALS.exr, --stats STATS.json"
        );
    }
    args.clip()?;
    // The levels' counts and values, before the fit (the default level is the source's).
    args.levels(0.0)?;
    let settings = settings(args);
    settings.validate()?;
    let kind = args.renderer_kind();
    let gpu_only = args.gpu_only_setting();
    // Before the fit, which can take long: the image's size does not depend on it.
    check_frame_memory(args.size, &settings, args.input.iso.len())?;
    let choice = choose_renderer(kind, gpu_only).context("--renderer gpu")?;
    for line in &choice.skipped {
        eprintln!("note: {line}");
    }
    if choice.on_cpu() {
        if let Some(setting) = gpu_only {
            bail!(
                "{setting} is drawn on the GPU only, and the renderer is the CPU: {}",
                choice.reason
            );
        }
        if let (Method::Conventional, Some(grid)) = (settings.method, input::scene_grid(&args.input)) {
            check_dense_memory(&grid).with_context(|| format!("--res {}", args.input.res))?;
        }
    }
    let (spline, active, camera, mut frame) = match args.composites_levels() {
        true => render_levels_of(&choice, args, progress)?,
        false => {
            let spline = input::load(&args.input, progress)?;
            let camera = camera(args, &spline);
            camera.validate()?;
            let active = spline.active_cells(search(args.active, args.samples), progress);
            let values = color_field(args, &spline, progress)?;
            let frame = render_frame(&choice, args, &spline, values.as_ref(), &active, &camera)?;
            (spline, active, camera, frame)
        }
    };
    if let Some(legend) = &frame.legend
        && args.output.is_some()
        && !legend.draw(&mut frame.output)
    {
        eprintln!("note: the image is too small for the colour legend (under 96x48 pixels)");
    }
    timed("write outputs", || write_outputs(args, &frame.output))?;
    if let Some(peak) = cellmarch_field::peak_memory() {
        log::info!("peak memory: {}", human_bytes(peak));
    }
    if let Some(path) = &args.stats {
        let stats = Stats::new(args, &spline, &active, &camera, &frame);
        write_json(path, &stats)?;
    }
    if settings.aa > 1 {
        // Odd N has a sub-pixel sample on the pixel centre; even N draws the centre's frame besides.
        let frames = settings.aa * settings.aa + u32::from(settings.aa.is_multiple_of(2));
        say!(
            "anti-aliased: {} x {} rays per pixel, {:.2} ms for the picture ({frames} frames)",
            settings.aa,
            settings.aa,
            frame.picture_ms,
        )?;
    }
    if !frame.levels.is_empty() {
        let each: Vec<String> = (frame.levels.iter())
            .map(|l| format!("{} (opacity {}, {} pixels)", l.iso, l.opacity, l.hit_pixels))
            .collect();
        say!(
            "{} levels composited front to back: {}",
            frame.levels.len(),
            each.join(", ")
        )?;
    }
    if settings.clip.is_active() {
        let planes = settings.clip.planes().len();
        let region = match settings.clip.bounds() {
            Some(_) => format!("{planes} plane(s) and a box"),
            None => format!("{planes} plane(s)"),
        };
        say!("clipped by {region}: cut faces through the solid drawn as caps")?;
    }
    if let Some(legend) = &frame.legend {
        let [lo, hi] = legend.labels();
        say!("{} from {lo} to {hi} on {}", legend.title, legend.map.name())?;
    }
    say!(
        "{} {} on {}: {} of {} pixels hit, {:.2} ms per frame (median of {}, {})",
        method_name(settings.method),
        layout_name(&settings),
        frame.adapter,
        frame.output.hit_count(),
        frame.output.depth.len(),
        frame.timing.median_ms,
        frame.timing.frames_ms.len(),
        timing_name(frame.timing.source),
    )?;
    Ok(())
}

/// The levels of `--iso c1,c2,...` (with `--colors` and `--opacity`), each
/// drawn as its own frame of the field shifted to it, for every sub-pixel
/// sample, and composited front to back (`render_levels`): the first level's
/// field and active cells (for the statistics), the camera and the picture,
/// whose `levels` say what each level drew.
fn render_levels_of(
    choice: &RendererChoice,
    args: &RenderArgs,
    progress: &dyn cellmarch_field::Progress,
) -> Result<(Spline, ActiveCells, Camera, Rendered)> {
    let loaded = input::load_at_zero(&args.input, progress)?;
    let levels = args.levels(loaded.level(&args.input))?;
    let camera = camera(args, &loaded.spline);
    camera.validate()?;
    let splines: Vec<Spline> = levels.iter().map(|l| loaded.spline.level_set(l.iso)).collect();
    drop(loaded);
    let actives: Vec<ActiveCells> = (splines.iter())
        .map(|s| s.active_cells(search(args.active, args.samples), progress))
        .collect();
    let values = color_field(args, &splines[0], progress)?;
    let base = settings(args);
    let layers: Vec<LevelLayer> = (splines.iter().zip(&levels))
        .map(|(spline, level)| {
            let mut settings = base;
            settings.shading.color = level.color;
            let fields = HitFields {
                shape: spline,
                values: values.as_ref(),
            };
            LevelLayer {
                fields,
                settings,
                opacity: level.opacity,
            }
        })
        .collect();
    let (mut drawers, renderer, adapter, reason) =
        level_drawers(choice, args, &splines, &actives, values.as_ref(), &camera)?;
    let started = Instant::now();
    let mut centre_ms = vec![0.0; levels.len()];
    let mut hits = vec![0; levels.len()];
    let (output, legend) = render_levels(&camera, base.aa, base.shading.background, &layers, |k, cam| {
        let frame_started = Instant::now();
        let frame = drawers[k].draw(&splines[k], &layers[k].settings, cam)?;
        if cam.pixel_offset == [0.0; 2] {
            centre_ms[k] = frame_started.elapsed().as_secs_f64() * 1e3;
            hits[k] = frame.hit_count();
        }
        Ok::<_, anyhow::Error>(frame)
    })?;
    let picture_ms = started.elapsed().as_secs_f64() * 1e3;
    let reports = (0..levels.len())
        .map(|k| LevelStats {
            iso: levels[k].iso,
            color: levels[k].color,
            opacity: levels[k].opacity,
            active_cells: actives[k].len(),
            hit_pixels: hits[k],
            frame_ms_median: centre_ms[k],
        })
        .collect();
    let frame = Rendered {
        output,
        timing: FrameTiming::of(vec![centre_ms.iter().sum()], TimingSource::WallClock),
        picture_ms,
        legend,
        adapter,
        renderer,
        reason,
        buffers: drawers.iter().flat_map(LevelDrawer::bytes).collect(),
        fragments: None,
        levels: reports,
    };
    let (spline, active) = (splines.into_iter().next(), actives.into_iter().next());
    Ok((spline.context("a level")?, active.context("a level")?, camera, frame))
}

/// What draws one level's frames: its renderer on the device, or its cells on the CPU.
#[allow(clippy::large_enum_variant, reason = "at most eight, kept in place")]
enum LevelDrawer {
    Gpu(GpuRenderer),
    Cpu(CpuCells),
}

impl LevelDrawer {
    fn draw(&mut self, spline: &Spline, settings: &RenderSettings, camera: &Camera) -> Result<RenderOutput> {
        match self {
            Self::Gpu(r) => {
                r.set_settings(*settings)?;
                Ok(r.render(camera, 1)?.0)
            }
            Self::Cpu(cells) => Ok(cells.draw(spline, settings, camera)),
        }
    }

    fn bytes(&self) -> Vec<BufferBytes> {
        match self {
            Self::Gpu(r) => r.buffer_bytes(),
            Self::Cpu(cells) => vec![cells.bytes()],
        }
    }
}

/// Each level's drawer on `choice`'s renderer (under `auto`, the CPU's where
/// the device refuses a level; the CPU's hold `values`, the field to colour
/// by), with the renderer's name, adapter and reason.
fn level_drawers(
    choice: &RendererChoice,
    args: &RenderArgs,
    splines: &[Spline],
    actives: &[ActiveCells],
    values: Option<&Spline>,
    camera: &Camera,
) -> Result<(Vec<LevelDrawer>, &'static str, String, String)> {
    let on_cpu = |reason: String| -> Result<_> {
        eprintln!("note: renderer cpu: {reason}");
        let drawers = (splines.iter().zip(actives))
            .map(|(spline, active)| {
                let mut cells = CpuCells::new(settings(args).method, spline, active, Some(args.input.res))?;
                cells.settle_caps(spline, &settings(args))?;
                Ok(LevelDrawer::Cpu(cells.with_values(values)?))
            })
            .collect::<Result<_>>()?;
        let adapter = format!("CPU ({} threads)", rayon::current_num_threads());
        Ok((drawers, "cpu", adapter, reason))
    };
    let Some(ctx) = &choice.gpu else {
        return on_cpu(choice.reason.clone());
    };
    let fall_back = args.renderer_kind() == RendererKind::Auto && args.gpu_only_setting().is_none();
    let made: Result<Vec<LevelDrawer>> = (splines.iter().zip(actives))
        .map(|(spline, active)| {
            Ok(LevelDrawer::Gpu(gpu_renderer(
                ctx, spline, active, values, camera, args,
            )?))
        })
        .collect();
    match made {
        Ok(drawers) => {
            eprintln!("note: renderer gpu: {}", choice.reason);
            Ok((drawers, "gpu", adapter_label(&ctx.adapter), choice.reason.clone()))
        }
        Err(e) if fall_back && device_refusal(&e) => on_cpu(format!("the device refused the field: {e:#}")),
        Err(e) => Err(e),
    }
}

/// A field's cells for the CPU renderers: the sparse traversal's, or the
/// dense cells `conventional` marches (where they fit in memory). The
/// command line's and the viewer's worker's.
pub(crate) struct CpuCells {
    sparse: Option<SparseCells>,
    dense: Vec<BernsteinCell>,
}

impl CpuCells {
    /// The cells `method` draws from; a refusal of the dense cells names
    /// `--res` where `res` is given.
    pub(crate) fn new(method: Method, spline: &Spline, active: &ActiveCells, res: Option<u32>) -> Result<Self> {
        // `conventional` marches the dense cells, where they fit in memory; the
        // active-cell methods run on the fast sparse traversal (the same hits as
        // `render_cpu`'s per-cell oracle).
        Ok(match method {
            Method::Conventional => Self {
                sparse: None,
                dense: match (dense_cells_checked(spline), res) {
                    (Ok(cells), _) => cells,
                    (Err(e), Some(res)) => return Err(anyhow::Error::new(e).context(format!("--res {res}"))),
                    (Err(e), None) => return Err(e.into()),
                },
            },
            _ => Self {
                sparse: Some(timed("sparse cells", || SparseCells::new(active))?),
                dense: Vec::new(),
            },
        })
    }

    /// These cells holding the second field `values` of `--color-by field`
    /// where given, so that the sparse traversal finds its value at each hit.
    pub(crate) fn with_values(mut self, values: Option<&Spline>) -> Result<Self> {
        if let (Some(cells), Some(values)) = (&mut self.sparse, values) {
            match cells.keep_values(values) {
                // Only faster: the host's pass colours the hits instead.
                Err(e @ RenderError::HostMemory { .. }) => {
                    eprintln!("note: the second field is evaluated by the host's pass: {e}");
                }
                kept => kept?,
            }
        }
        Ok(self)
    }

    /// Keeps with the sparse traversal's cells the sides of `spline` (whose
    /// cells these are) outside them where `settings` clip, so that it
    /// settles each clipped ray's cap where the ray enters the kept region.
    pub(crate) fn settle_caps(&mut self, spline: &Spline, settings: &RenderSettings) -> Result<()> {
        if let Some(cells) = &mut self.sparse
            && settings.clip.is_active()
        {
            match cells.keep_sides(spline) {
                // Only faster: the host's pass settles the caps instead.
                Err(e @ RenderError::HostMemory { .. }) => {
                    eprintln!("note: the caps are settled by the host's pass: {e}");
                }
                kept => {
                    kept?;
                }
            }
        }
        Ok(())
    }

    /// Whether these are the dense cells of `conventional`.
    pub(crate) fn is_dense(&self) -> bool {
        self.sparse.is_none()
    }

    /// The frame of `spline` (whose cells these are) seen by `camera`.
    pub(crate) fn draw(&self, spline: &Spline, settings: &RenderSettings, camera: &Camera) -> RenderOutput {
        match &self.sparse {
            Some(cells) => render_sparse(cells, camera, settings),
            None => {
                let scene = CpuScene::Dense {
                    grid: *spline.grid(),
                    cells: &self.dense,
                };
                render_cpu(&scene, camera, settings)
            }
        }
    }

    /// Their host bytes.
    pub(crate) fn bytes(&self) -> BufferBytes {
        cpu_cell_bytes(self.sparse.as_ref(), &self.dense)
    }
}

/// The frame of `args` on `choice`'s renderer, with a note line on standard
/// error saying which renderer runs and why, and under `auto` the CPU's taking
/// over where the device refuses the field.
fn render_frame(
    choice: &RendererChoice,
    args: &RenderArgs,
    spline: &Spline,
    values: Option<&Spline>,
    active: &ActiveCells,
    camera: &Camera,
) -> Result<Rendered> {
    let settings = settings(args);
    let fields = HitFields { shape: spline, values };
    let Some(ctx) = &choice.gpu else {
        eprintln!("note: renderer cpu: {}", choice.reason);
        return render_on_cpu(fields, active, camera, &settings, args, choice.reason.clone());
    };
    eprintln!("note: renderer gpu: {}", choice.reason);
    let fall_back = args.renderer_kind() == RendererKind::Auto && args.gpu_only_setting().is_none();
    match render_on_gpu(ctx, fields, active, camera, args, choice.reason.clone()) {
        Err(e) if fall_back && device_refusal(&e) => {
            let reason = format!("the device refused the field: {e:#}");
            eprintln!("note: renderer cpu instead: {reason}");
            render_on_cpu(fields, active, camera, &settings, args, reason)
        }
        other => other,
    }
}

/// The second field of `--color-by field:FILE`, read as INPUT would be with
/// the same flags, on the rendered field's grid; `None` for other colourings.
fn color_field(args: &RenderArgs, spline: &Spline, progress: &dyn cellmarch_field::Progress) -> Result<Option<Spline>> {
    let ColorByArg::Field(path) = &args.color_by else {
        return Ok(None);
    };
    let what = || format!("--color-by field:{}", path.display());
    let mut input = args.input.clone();
    input.path = Some(path.clone());
    input.scene = None;
    let values = input::load_at_zero(&input, progress).with_context(what)?.spline;
    let (a, b) = (values.grid(), spline.grid());
    let close = |x: DVec3, y: DVec3| (x - y).abs().max_element() <= 1e-9 * (1.0 + y.abs().max_element());
    if a.dims != b.dims || !close(a.min, b.min) || !close(a.max(), b.max()) {
        bail!(
            "{}: its grid is {:?} cells over {} to {}; the rendered field's is {:?} over {} to {} (expected the same grid)",
            what(),
            a.dims,
            a.min,
            a.max(),
            b.dims,
            b.min,
            b.max()
        );
    }
    Ok(Some(values))
}

/// Whether `e` is the device refusing what the CPU can draw: a field or image
/// beyond its limits, or pixels wider than the cells' drawing allows.
fn device_refusal(e: &anyhow::Error) -> bool {
    matches!(
        e.downcast_ref::<RenderError>(),
        Some(RenderError::TooLarge { .. })
            | Some(RenderError::BadSetting { what: "--size", .. })
            | Some(RenderError::BadCamera { what: "--fov", .. })
            | Some(RenderError::BadSetting {
                what: "--layout compact",
                ..
            })
    )
}

/// Host bytes per pixel of a rendered frame: colour, depth and normals as read
/// back with the normals' fourth channel, the pixel's cap state, and the
/// encoded image's rows.
const FRAME_BYTES_PER_PIXEL: u64 = 4 + 4 + 12 + 4 + 1 + 4;
/// Host bytes per pixel that anti-aliasing adds: one sample's frame beside the
/// centre's, and the linear sum of the colours (4 f64).
const AA_BYTES_PER_PIXEL: u64 = FRAME_BYTES_PER_PIXEL + 32;
/// Host bytes per pixel of a mapped colouring's values: the renderer's or
/// the host's (an `f32` each), and the copy its range is taken from (an `f64`
/// per hit, at most every pixel).
const COLORING_BYTES_PER_PIXEL: u64 = 4 + 4 + 8;

/// Refuses an image whose frame would not fit in the host's available memory,
/// before anything is allocated for it.
/// `levels` frames are kept for a picture of several levels, and their composite.
fn check_frame_memory((width, height): (u32, u32), settings: &RenderSettings, levels: usize) -> Result<()> {
    let pixels = u64::from(width) * u64::from(height);
    let frames = if levels > 1 { levels as u64 + 1 } else { 1 };
    let per_pixel = FRAME_BYTES_PER_PIXEL
        + if settings.aa > 1 { AA_BYTES_PER_PIXEL } else { 0 }
        + if settings.shading.color_by.is_mapped() {
            COLORING_BYTES_PER_PIXEL
        } else {
            0
        };
    let needed = pixels.saturating_mul(per_pixel).saturating_mul(frames);
    let available = cellmarch_field::available_memory();
    if needed > available {
        let mut with = match settings.aa {
            1 => String::new(),
            n => format!(" with --aa {n}"),
        };
        if levels > 1 {
            with += &format!(" for {levels} levels");
        }
        bail!(
            "--size {width}x{height}: the frame needs about {}{with} of memory and {} are available",
            human_bytes(needed),
            human_bytes(available)
        );
    }
    Ok(())
}

/// One rendered frame and where it was made.
pub struct Rendered {
    output: RenderOutput,
    /// The pixel-centre frame's timing (`--frames` of it).
    timing: FrameTiming,
    /// Milliseconds of the whole picture: every sample's frame and the colouring.
    picture_ms: f64,
    /// A mapped colouring's legend.
    legend: Option<Legend>,
    adapter: String,
    renderer: &'static str,
    /// Why this renderer drew the frame.
    reason: String,
    buffers: Vec<BufferBytes>,
    fragments: Option<FragmentCount>,
    /// What each level of several drew (`--iso c1,c2,...`); empty for one.
    levels: Vec<LevelStats>,
}

/// One level of a picture of several, in the statistics.
#[derive(Debug, Clone, Serialize)]
struct LevelStats {
    iso: f64,
    color: [f64; 3],
    opacity: f64,
    active_cells: usize,
    /// The pixels where this level is hit (behind others or not).
    hit_pixels: usize,
    frame_ms_median: f64,
}

/// The settings of the command line, as the library takes them.
pub fn settings(args: &RenderArgs) -> RenderSettings {
    RenderSettings {
        method: match args.method {
            MethodArg::Proposed => Method::Proposed,
            MethodArg::Conventional => Method::Conventional,
            MethodArg::Exact => Method::Exact,
        },
        layout: match args.layout {
            LayoutArg::Paper => Layout::Paper,
            LayoutArg::Compact => Layout::Compact,
        },
        gpu_path: match args.gpu_path {
            GpuPathArg::Traversal => GpuPath::Traversal,
            GpuPathArg::Raster => GpuPath::Raster,
        },
        precision: match args.precision {
            PrecisionArg::F32 => Precision::F32,
            PrecisionArg::F16 => Precision::F16,
        },
        aa: args.aa,
        // `run` has checked the clip (`RenderArgs::clip`) before it gets here.
        clip: args.clip().unwrap_or_default(),
        steps: args.steps,
        bisection: args.bisection,
        tolerance: args.tolerance,
        order: match args.order {
            OrderArg::FrontToBack => DrawOrder::FrontToBack,
            OrderArg::Index => DrawOrder::Index,
        },
        shading: Shading {
            light: args.light.map(DVec3::from_array),
            color: args.color,
            background: args.background,
            color_by: args.color_by.color_by(),
            color_map: args.color_map,
            color_range: args.color_range,
            ..Shading::default()
        },
        depth: match args.depth_mode {
            DepthArg::Face => DepthMode::Face,
            DepthArg::Hit => DepthMode::Hit,
        },
    }
}

/// The camera of the command line: `--eye`, `--target`, `--up`, `--fov` and
/// `--size`, the documented framing of the domain where not given.
pub fn camera(args: &RenderArgs, spline: &Spline) -> Camera {
    let g = spline.grid();
    let mut c = Camera::framing(g.min, g.max(), args.size.0, args.size.1);
    if let Some(eye) = args.eye {
        c.eye = DVec3::from_array(eye);
    }
    if let Some(target) = args.target {
        c.target = DVec3::from_array(target);
    }
    c.up = DVec3::from_array(args.up);
    c.fov_degrees = args.fov;
    c
}

/// A renderer of `args` on `ctx`, uploaded for `camera`, with the outlines where asked
/// and the second field `values` to colour by where given.
pub fn gpu_renderer(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    values: Option<&Spline>,
    camera: &Camera,
    args: &RenderArgs,
) -> Result<GpuRenderer, cellmarch_render::RenderError> {
    let made = GpuRenderer::holding(ctx, spline, active, values, settings(args), camera);
    let mut renderer = match made {
        // Only faster: the host's pass colours the hits instead.
        Err(e @ (RenderError::TooLarge { .. } | RenderError::HostMemory { .. })) if values.is_some() => {
            eprintln!("note: the second field is evaluated by the host's pass: {e}");
            GpuRenderer::new(ctx, spline, active, settings(args), camera)?
        }
        made => made?,
    };
    if args.outlines {
        renderer.set_outlines(Some(active))?;
    }
    Ok(renderer)
}

fn render_on_gpu(
    ctx: &GpuContext,
    fields: HitFields<'_>,
    active: &ActiveCells,
    camera: &Camera,
    args: &RenderArgs,
    reason: String,
) -> Result<Rendered> {
    let mut renderer = gpu_renderer(ctx, fields.shape, active, fields.values, camera, args)?;
    let started = Instant::now();
    let mut timing = None;
    let (output, legend) = render_antialiased(camera, &settings(args), fields, |cam| {
        // `--frames` of the pixel-centre frame, for its timing; one of each sample.
        let (out, t) = renderer.render(cam, if timing.is_none() { args.frames } else { 1 })?;
        timing.get_or_insert(t);
        Ok::<_, anyhow::Error>(out)
    })?;
    let picture_ms = started.elapsed().as_secs_f64() * 1e3;
    let timing = timing.context("at least one frame")?;
    // One more pass, after the frame was read back (it overwrites the targets).
    let fragments = if args.stats.is_some() {
        renderer.count_fragments(camera)?
    } else {
        None
    };
    Ok(Rendered {
        output,
        timing,
        picture_ms,
        legend,
        adapter: adapter_label(&ctx.adapter),
        renderer: "gpu",
        reason,
        buffers: renderer.buffer_bytes(),
        fragments,
        levels: Vec::new(),
    })
}

fn render_on_cpu(
    fields: HitFields<'_>,
    active: &ActiveCells,
    camera: &Camera,
    settings: &RenderSettings,
    args: &RenderArgs,
    reason: String,
) -> Result<Rendered> {
    let mut cells =
        CpuCells::new(settings.method, fields.shape, active, Some(args.input.res))?.with_values(fields.values)?;
    cells.settle_caps(fields.shape, settings)?;
    let draw = |cam: &Camera| cells.draw(fields.shape, settings, cam);
    let started = Instant::now();
    let mut times = Vec::new();
    let (output, legend) = render_antialiased(camera, settings, fields, |cam| {
        // `--frames` of the pixel-centre frame, for its timing; one of each sample.
        let repeats = if times.is_empty() { args.frames } else { 1 };
        let mut out = None;
        for _ in 0..repeats {
            let frame_started = Instant::now();
            out = Some(draw(cam));
            if repeats > 1 || times.is_empty() {
                times.push(frame_started.elapsed().as_secs_f64() * 1e3);
            }
        }
        out.context("at least one frame")
    })?;
    let picture_ms = started.elapsed().as_secs_f64() * 1e3;
    let buffers = vec![cells.bytes()];
    Ok(Rendered {
        output,
        timing: FrameTiming::of(times, TimingSource::WallClock),
        picture_ms,
        legend,
        adapter: format!("CPU ({} threads)", rayon::current_num_threads()),
        renderer: "cpu",
        reason,
        buffers,
        fragments: None,
        levels: Vec::new(),
    })
}

/// The host bytes of the CPU renderer's cells: the sparse traversal's, else
/// the dense cells of `conventional`.
pub(crate) fn cpu_cell_bytes(sparse: Option<&SparseCells>, dense: &[BernsteinCell]) -> BufferBytes {
    match sparse {
        Some(cells) => BufferBytes {
            name: "sparse cells (brick table, bricks, cells with surface boxes)",
            bytes: cells.bytes(),
        },
        None => BufferBytes {
            name: "dense cells",
            bytes: size_of_val(dense) as u64,
        },
    }
}

fn write_outputs(args: &RenderArgs, out: &RenderOutput) -> Result<()> {
    if let Some(p) = &args.output {
        out.write_png(p)?;
    }
    if let Some(p) = &args.depth {
        out.write_depth_exr(p)?;
    }
    if let Some(p) = &args.normals {
        out.write_normals_exr(p)?;
    }
    Ok(())
}

fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    cellmarch_field::io::write_atomically(path, |w| w.write_all(text.as_bytes()))?;
    Ok(())
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Proposed => "proposed",
        Method::Conventional => "conventional",
        Method::Exact => "exact",
    }
}

fn layout_name(s: &RenderSettings) -> &'static str {
    match (s.method, s.layout) {
        (Method::Conventional, _) => "(dense)",
        (Method::Exact, _) => "(compact layout)",
        (_, Layout::Paper) => "(paper layout)",
        (_, Layout::Compact) => "(compact layout)",
    }
}

fn timing_name(t: TimingSource) -> &'static str {
    match t {
        TimingSource::GpuTimestamps => "GPU timestamps",
        TimingSource::WallClock => "wall clock",
    }
}

/// What `--stats` writes.
#[derive(Serialize)]
struct Stats<'a> {
    method: Method,
    layout: Option<Layout>,
    steps: u32,
    bisection: u32,
    order: DrawOrder,
    active_search: &'static str,
    dims: [u32; 3],
    active_cells: usize,
    size: [u32; 2],
    hit_pixels: usize,
    renderer: &'static str,
    /// Why that renderer drew the frame.
    renderer_reason: &'a str,
    adapter: &'a str,
    buffers: &'a [BufferBytes],
    device_bytes: u64,
    frames: usize,
    frame_ms_median: f64,
    frames_ms: &'a [f64],
    timing: TimingSource,
    /// `exact` on the GPU: fragments that ran the shader, per pixel hit.
    fragments_per_hit_pixel: Option<f64>,
    /// Anti-aliasing's rays per pixel (`--aa` squared): the colour averages
    /// them; depth, normals and `hit_pixels` are the pixel-centre ray's.
    samples_per_pixel: u32,
    /// Milliseconds of the whole picture: the centre frame's `frames` and
    /// each sub-pixel sample's frame, and the colouring.
    picture_ms: f64,
    /// What the colour shows.
    color_by: ColorBy,
    /// A mapped colouring's title, map and range.
    legend: Option<&'a Legend>,
    /// The clip planes nx, ny, nz, d as given (`--clip`): kept where n . x <= d.
    clip_planes: &'a [[f64; 4]],
    /// The clip box (`--clip-box`).
    clip_box: Option<[f64; 6]>,
    /// Each level of several (`--iso c1,c2,...`), composited front to back;
    /// the figures above are the first level's, `hit_pixels` the picture's.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    levels: &'a [LevelStats],
}

impl<'a> Stats<'a> {
    fn new(args: &'a RenderArgs, spline: &Spline, active: &ActiveCells, camera: &Camera, f: &'a Rendered) -> Self {
        let s = settings(args);
        Self {
            method: s.method,
            layout: (s.method == Method::Proposed).then_some(s.layout),
            steps: s.steps,
            bisection: s.bisection,
            order: s.order,
            active_search: search(args.active, args.samples).name(),
            dims: spline.grid().dims,
            active_cells: active.len(),
            size: [camera.width, camera.height],
            hit_pixels: f.output.hit_count(),
            renderer: f.renderer,
            renderer_reason: &f.reason,
            adapter: &f.adapter,
            buffers: &f.buffers,
            device_bytes: f.buffers.iter().map(|b| b.bytes).sum(),
            frames: f.timing.frames_ms.len(),
            frame_ms_median: f.timing.median_ms,
            fragments_per_hit_pixel: f.fragments.map(|c| c.per_hit_pixel()),
            frames_ms: &f.timing.frames_ms,
            timing: f.timing.source,
            samples_per_pixel: s.aa * s.aa,
            picture_ms: f.picture_ms,
            color_by: s.shading.color_by,
            legend: f.legend.as_ref(),
            clip_planes: &args.clip,
            clip_box: args.clip_box,
            levels: &f.levels,
        }
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command, RendererArg};

    fn render_args(words: &[&str]) -> RenderArgs {
        let words = ["cellmarch", "render"].iter().chain(words);
        match Cli::try_parse_from(words).expect("the flags parse").command {
            Command::Render(args) => *args,
            _ => unreachable!("a render command"),
        }
    }

    /// A device whose storage bindings hold 1 KiB: too small for any field but the tiniest.
    fn cramped_gpu() -> Option<GpuContext> {
        let choice = match GpuContext::adapter_from_env() {
            Ok(choice) => choice,
            Err(e) => {
                assert!(!cellmarch_testkit::gpu_required(), "CELLMARCH_REQUIRE_GPU is set: {e}");
                return None;
            }
        };
        Some(GpuContext::from_choice_with_binding_size(choice, 1024).expect("a device"))
    }

    #[test]
    fn anti_aliasing_and_colouring_count_in_the_frames_memory() {
        // A frame of 40 bytes a pixel would take all the memory: the plain
        // frame (24) fits, with anti-aliasing's sample and sum (80) it does not.
        let side = ((cellmarch_field::available_memory() / 40) as f64).sqrt() as u32;
        let plain = RenderSettings::default();
        assert!(check_frame_memory((side, side), &plain, 1).is_ok());
        let aa = RenderSettings { aa: 2, ..plain };
        let err = check_frame_memory((side, side), &aa, 1).unwrap_err().to_string();
        assert!(err.contains("--size") && err.contains("with --aa 2"), "{err}");
    }

    #[test]
    fn auto_draws_on_the_cpu_where_the_device_refuses_the_field_and_gpu_keeps_the_error() {
        let Some(ctx) = cramped_gpu() else { return };
        let mut args = render_args(&["--scene", "sphere", "--res", "12", "--size", "24x24", "-o", "never.png"]);
        let spline = input::load(&args.input, &cellmarch_field::NoProgress).unwrap();
        let camera = camera(&args, &spline);
        let active = spline.active_cells(search(args.active, args.samples), &cellmarch_field::NoProgress);
        let choice = |ctx: &GpuContext| RendererChoice {
            gpu: Some(ctx.clone()),
            reason: "a hardware adapter (the test's)".into(),
            skipped: Vec::new(),
        };
        let frame = render_frame(&choice(&ctx), &args, &spline, None, &active, &camera).expect("auto falls back");
        assert_eq!(frame.renderer, "cpu");
        assert!(
            frame.reason.contains("the device refused the field"),
            "{}",
            frame.reason
        );
        assert!(frame.output.hit_count() > 50);
        let fields = HitFields {
            shape: &spline,
            values: None,
        };
        let on_cpu = render_on_cpu(fields, &active, &camera, &settings(&args), &args, String::new()).unwrap();
        assert_eq!(frame.output.color, on_cpu.output.color, "the CPU's picture");
        args.renderer = RendererArg::Gpu;
        let err = render_frame(&choice(&ctx), &args, &spline, None, &active, &camera)
            .err()
            .expect("--renderer gpu keeps the error");
        assert!(
            matches!(err.downcast_ref::<RenderError>(), Some(RenderError::TooLarge { .. })),
            "{err:#}"
        );
    }
}
