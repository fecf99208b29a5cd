//! `cellmarch render`: one input, one camera, images and statistics out.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use cellmarch_field::{ActiveCells, BernsteinCell, Spline};
use cellmarch_render::{
    BufferBytes, Camera, ColorBy, CpuScene, DepthMode, DrawOrder, FragmentCount, FrameTiming, GpuContext, GpuRenderer,
    Layout, Method, RenderOutput, RenderSettings, Shading, SparseCells, TimingSource, dense_cells, render_cpu,
    render_sparse,
};
use glam::DVec3;
use serde::Serialize;

use crate::cli::{ColorByArg, DepthArg, LayoutArg, MethodArg, OrderArg, RenderArgs};
use crate::commands::search;
use crate::input;

/// Runs `cellmarch render`.
pub fn run(args: &RenderArgs, progress: &dyn cellmarch_field::Progress) -> Result<()> {
    if args.output.is_none() && args.depth.is_none() && args.normals.is_none() && args.stats.is_none() {
        bail!(
            "render needs at least one of -o IMAGE.png, --depth DEPTH.exr, --normals NORMALS.exr, --stats STATS.json"
        );
    }
    let settings = settings(args);
    settings.validate()?;
    if args.cpu && (args.outlines || args.color_by == ColorByArg::Work) {
        bail!("--outlines and --color-by work are drawn on the GPU only, not with --cpu");
    }
    // Before the fit, which can take long: the image's size does not depend on it.
    check_frame_memory(args.size)?;
    let spline = input::load(&args.input, progress)?;
    let camera = camera(args, &spline);
    camera.validate()?;
    let active = spline.active_cells(search(args.active, args.samples), progress);
    let frame = if args.cpu {
        render_on_cpu(&spline, &active, &camera, &settings, args.frames)?
    } else {
        match GpuContext::from_env() {
            Ok(ctx) => render_on_gpu(&ctx, &spline, &active, &camera, args)?,
            Err(e) => {
                eprintln!("note: {e}; rendering on the CPU");
                render_on_cpu(&spline, &active, &camera, &settings, args.frames)?
            }
        }
    };
    write_outputs(args, &frame.output)?;
    if let Some(path) = &args.stats {
        let stats = Stats::new(args, &spline, &active, &camera, &frame);
        write_json(path, &stats)?;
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

/// Host bytes per pixel of a rendered frame: colour, depth and normals as read
/// back, and the encoded image's rows.
const FRAME_BYTES_PER_PIXEL: u64 = 4 + 4 + 12 + 4;

/// Refuses an image whose frame would not fit in the host's available memory,
/// before anything is allocated for it.
fn check_frame_memory((width, height): (u32, u32)) -> Result<()> {
    let pixels = u64::from(width) * u64::from(height);
    let needed = pixels.saturating_mul(FRAME_BYTES_PER_PIXEL);
    let available = cellmarch_field::available_memory();
    if needed > available {
        bail!(
            "--size {width}x{height}: the frame needs about {:.1} GB of memory and {:.1} GB are available",
            needed as f64 / 1e9,
            available as f64 / 1e9
        );
    }
    Ok(())
}

/// One rendered frame and where it was made.
pub struct Rendered {
    output: RenderOutput,
    timing: FrameTiming,
    adapter: String,
    renderer: &'static str,
    buffers: Vec<BufferBytes>,
    fragments: Option<FragmentCount>,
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
            color_by: match args.color_by {
                ColorByArg::Surface => ColorBy::Surface,
                ColorByArg::Work => ColorBy::Work,
            },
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

/// A renderer of `args` on `ctx`, uploaded for `camera`, with the outlines where asked.
pub fn gpu_renderer(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    camera: &Camera,
    args: &RenderArgs,
) -> Result<GpuRenderer, cellmarch_render::RenderError> {
    let mut renderer = GpuRenderer::new(ctx, spline, active, settings(args), camera)?;
    if args.outlines {
        renderer.set_outlines(Some(active))?;
    }
    Ok(renderer)
}

fn render_on_gpu(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    camera: &Camera,
    args: &RenderArgs,
) -> Result<Rendered> {
    let mut renderer = gpu_renderer(ctx, spline, active, camera, args)?;
    let (output, timing) = renderer.render(camera, args.frames)?;
    // One more pass, after the frame was read back (it overwrites the targets).
    let fragments = if args.stats.is_some() {
        renderer.count_fragments(camera)?
    } else {
        None
    };
    Ok(Rendered {
        output,
        timing,
        adapter: format!("{} ({:?})", ctx.adapter.name, ctx.adapter.backend),
        renderer: "gpu",
        buffers: renderer.buffer_bytes(),
        fragments,
    })
}

fn render_on_cpu(
    spline: &Spline,
    active: &ActiveCells,
    camera: &Camera,
    settings: &RenderSettings,
    frames: u32,
) -> Result<Rendered> {
    // `conventional` marches the dense cells; the active-cell methods run on
    // the fast sparse traversal (the same hits as `render_cpu`'s per-cell oracle).
    let dense = match settings.method {
        Method::Conventional => dense_cells(spline),
        _ => Vec::new(),
    };
    let sparse = match settings.method {
        Method::Conventional => None,
        _ => Some(SparseCells::new(active)),
    };
    let scene = CpuScene::Dense {
        grid: *spline.grid(),
        cells: &dense,
    };
    let mut times = Vec::new();
    let mut output = None;
    for _ in 0..frames {
        let started = Instant::now();
        output = Some(match &sparse {
            Some(cells) => render_sparse(cells, camera, settings),
            None => render_cpu(&scene, camera, settings),
        });
        times.push(started.elapsed().as_secs_f64() * 1e3);
    }
    let buffers = vec![cpu_cell_bytes(sparse.as_ref(), &dense)];
    Ok(Rendered {
        output: output.context("at least one frame")?,
        timing: FrameTiming::of(times, TimingSource::WallClock),
        adapter: format!("CPU ({} threads)", rayon::current_num_threads()),
        renderer: "cpu",
        buffers,
        fragments: None,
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
    adapter: &'a str,
    buffers: &'a [BufferBytes],
    device_bytes: u64,
    frames: usize,
    frame_ms_median: f64,
    frames_ms: &'a [f64],
    timing: TimingSource,
    /// `exact` on the GPU: fragments that ran the shader, per pixel hit.
    fragments_per_hit_pixel: Option<f64>,
}

impl<'a> Stats<'a> {
    fn new(args: &RenderArgs, spline: &Spline, active: &ActiveCells, camera: &Camera, f: &'a Rendered) -> Self {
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
            adapter: &f.adapter,
            buffers: &f.buffers,
            device_bytes: f.buffers.iter().map(|b| b.bytes).sum(),
            frames: f.timing.frames_ms.len(),
            frame_ms_median: f.timing.median_ms,
            fragments_per_hit_pixel: f.fragments.map(|c| c.per_hit_pixel()),
            frames_ms: &f.timing.frames_ms,
            timing: f.timing.source,
        }
    }
}
