//! The command line of the `cellmarch` binary, as clap-derive types: the
//! subcommands, their flags and the flags' value parsers. It needs no GUI or
//! GPU crate, so that the fuzz targets parse exactly what the binary parses.

use std::path::PathBuf;

use cellmarch_field::{ActiveSearch, BernsteinCell, FitMethod, MonomialCell, PointsFitOptions};
use clap::builder::PossibleValuesParser;
use clap::{Args, Parser, Subcommand, ValueEnum};

/// Direct rendering of piecewise-polynomial implicit surfaces.
#[derive(Debug, Parser)]
#[command(name = "cellmarch", version, about)]
pub struct Cli {
    /// Worker threads for fitting and the CPU renderer (0: one per core).
    #[arg(long, global = true, default_value_t = 0, allow_negative_numbers = true)]
    pub threads: usize,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fit an input into the spline and save it as a `.cmf` file.
    Fit {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Where to write the fitted field.
        #[arg(short = 'o', long = "output", value_name = "FIELD.cmf")]
        output: PathBuf,
    },
    /// Print the grid, the active-cell counts of both searches, and bytes.
    Info {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Samples per cell axis for the sampled search.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=64), allow_negative_numbers = true)]
        samples: u32,
        /// Also report the active cells of these levels f = c of the field
        /// (comma-separated), selected from the isovalue index.
        #[arg(long, value_name = "C,C,...", value_delimiter = ',', allow_negative_numbers = true)]
        isovalues: Vec<f64>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Render an image (and depth, normals, statistics) of an input.
    Render(Box<RenderArgs>),
    /// Open the viewer: a live viewport and a panel of the render settings
    /// (the holey sphere when no INPUT is given).
    View(Box<ViewArgs>),
    /// Export the coefficients and the active cells as `.npy` arrays.
    Export {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Coefficients, f32 of shape (nx+2, ny+2, nz+2), NaN where none is stored.
        #[arg(long, value_name = "C.npy")]
        coefficients: Option<PathBuf>,
        /// Active cells, int32 of shape (n, 3).
        #[arg(long, value_name = "A.npy")]
        active_cells: Option<PathBuf>,
        /// Which search selects the active cells.
        #[arg(long, value_enum, default_value_t = SearchKind::Exact)]
        active: SearchKind,
        /// Samples per cell axis for the sampled search.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=64), allow_negative_numbers = true)]
        samples: u32,
    },
}

/// What `cellmarch view` takes: the settings of `render`, which the viewer
/// edits and copies back out as a `cellmarch render` command line.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The first view's settings (the image size is the viewport's).
    #[command(flatten)]
    pub render: RenderArgs,
    /// Save a screenshot of the whole window once the first frame is on screen, then quit.
    #[arg(long, value_name = "WINDOW.png")]
    pub screenshot: Option<PathBuf>,
    /// The window's inner size in points, WxH.
    #[arg(long, value_parser = parse_size, default_value = "1280x800", allow_hyphen_values = true)]
    pub window: (u32, u32),
}

/// What `cellmarch render` takes; the viewer's state is one of these.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct RenderArgs {
    /// The input.
    #[command(flatten)]
    pub input: InputArgs,
    /// The rendering method.
    #[arg(long, value_enum, default_value_t = MethodArg::Proposed)]
    pub method: MethodArg,
    /// The device layout of `proposed`.
    #[arg(long, value_enum, default_value_t = LayoutArg::Compact)]
    pub layout: LayoutArg,
    /// How the GPU finds each pixel's cells for `proposed` (compact layout) and
    /// `exact`: a compute pass walking the sparse cells along each ray
    /// (a frame costs its pixels), or rasterizing every active cell (a frame
    /// costs its cells).
    #[arg(long, value_enum, default_value_t = GpuPathArg::Traversal)]
    pub gpu_path: GpuPathArg,
    /// The traversal's stored coefficients: f32, or f16 (half the memory).
    #[arg(long, value_enum, default_value_t = PrecisionArg::F32)]
    pub precision: PrecisionArg,
    /// M: marching steps over the domain's diagonal (the step is diagonal / M).
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u32).range(1..=i64::from(cellmarch_render::MAX_STEPS)), allow_negative_numbers = true)]
    pub steps: u32,
    /// Bisection iterations after a sign change.
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u32).range(0..=i64::from(cellmarch_render::MAX_BISECTION)), allow_negative_numbers = true)]
    pub bisection: u32,
    /// `exact`: the root's tolerance in cell units (1e-7 to 0.5).
    #[arg(long, default_value_t = cellmarch_render::exact::DEFAULT_TOLERANCE, value_parser = tolerance, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Draw order of the active cells.
    #[arg(long, value_enum, default_value_t = OrderArg::FrontToBack)]
    pub order: OrderArg,
    /// The depth the cells write: the cell face's (the paper's) or the hit's
    /// (`frag_depth`; proposed with the compact layout, and exact).
    #[arg(long, value_enum, default_value_t = DepthArg::Face)]
    pub depth_mode: DepthArg,
    /// Which search selects the active cells.
    #[arg(long, value_enum, default_value_t = SearchKind::Exact)]
    pub active: SearchKind,
    /// Samples per cell axis for `--active sampled`.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=64), allow_negative_numbers = true)]
    pub samples: u32,
    /// Camera position (default: the documented framing of the domain).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<[f64; 3]>,
    /// The point looked at (default: the domain's centre).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<[f64; 3]>,
    /// Up direction.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, default_value = "0,1,0")]
    pub up: [f64; 3],
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 35.0, allow_negative_numbers = true)]
    pub fov: f64,
    /// Image size, WxH.
    #[arg(long, value_parser = parse_size, default_value = "512x512", allow_hyphen_values = true)]
    pub size: (u32, u32),
    /// Direction towards the light, world space (default: over the camera's right shoulder).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub light: Option<[f64; 3]>,
    /// Surface colour, linear RGB from 0 to 1.
    #[arg(long, value_parser = parse_rgb, default_value = "0.8,0.55,0.3")]
    pub color: [f64; 3],
    /// Background colour, linear RGB from 0 to 1.
    #[arg(long, value_parser = parse_rgb, default_value = "0.02,0.02,0.03")]
    pub background: [f64; 3],
    /// What the colour shows: `surface`; `work` (the cost of each pixel, GPU
    /// only); `curvature` or `curvature:mean|gaussian|max` (the surface's, in
    /// world units, on a diverging map); `field:FILE` (a second volume or
    /// `.cmf` field on the same grid, its value at the hit). Mapped colourings
    /// draw a legend into the PNG.
    #[arg(long, value_parser = parse_color_by, default_value = "surface", value_name = "WHAT")]
    pub color_by: ColorByArg,
    /// The colour map of `--color-by curvature` or `field:FILE` (default:
    /// red-blue for curvature, viridis for a field).
    #[arg(long, value_parser = parse_color_map, value_name = "MAP")]
    pub color_map: Option<cellmarch_render::ColorMap>,
    /// The values at the colour map's ends, LO,HI (default: the frame's 2nd
    /// and 98th percentiles, symmetric about 0 on a diverging map).
    #[arg(long, value_parser = parse_range, allow_hyphen_values = true, value_name = "LO,HI")]
    pub color_range: Option<[f64; 2]>,
    /// Anti-aliasing: N x N rays per pixel (at the centres of its N x N
    /// sub-squares), averaged in linear light; depth, normals and statistics keep the pixel
    /// centre's ray.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=i64::from(cellmarch_render::MAX_AA)), allow_negative_numbers = true, value_name = "N")]
    pub aa: u32,
    /// Clip: draw only where nx x + ny y + nz z <= d (world units); up to 6
    /// planes, each its own `--clip`. Where a ray enters the kept part inside
    /// the solid, the cut face is drawn flat in `--cap-color` (a cap).
    #[arg(long = "clip", value_parser = parse_clip_plane, allow_hyphen_values = true, value_name = "NX,NY,NZ,D")]
    pub clip: Vec<[f64; 4]>,
    /// Clip to a box: draw only inside xmin,ymin,zmin,xmax,ymax,zmax (world
    /// units), with caps as `--clip`.
    #[arg(long, value_parser = parse_bounds, allow_hyphen_values = true, value_name = "BOX")]
    pub clip_box: Option<[f64; 6]>,
    /// The caps' colour, linear RGB from 0 to 1.
    #[arg(long, value_parser = parse_rgb, default_value = "0.55,0.62,0.72")]
    pub cap_color: [f64; 3],
    /// The colours of the levels of `--iso c1,c2,...`, linear RGB, one per
    /// level, `/` between them: r,g,b/r,g,b (default: `--color` for the first,
    /// then the Tableau 10 palette).
    #[arg(long, value_parser = parse_colors, value_name = "R,G,B/...")]
    pub colors: Option<Colors>,
    /// The opacities of the levels, a1,a2,... from 0 to 1 (default: 1 each;
    /// an opaque level hides what lies behind it).
    #[arg(long, value_parser = parse_opacities, value_name = "A1,A2,...")]
    pub opacity: Option<Opacities>,
    /// Draw the active cells' outlines over the image (GPU only).
    #[arg(long)]
    pub outlines: bool,
    /// The shaded image (8-bit sRGB PNG).
    #[arg(short = 'o', long = "output", value_name = "IMAGE.png")]
    pub output: Option<PathBuf>,
    /// View-axis depth (EXR, channel Z, +inf where nothing is hit).
    #[arg(long, value_name = "DEPTH.exr")]
    pub depth: Option<PathBuf>,
    /// World-space unit outward normals (EXR, channels N.X, N.Y, N.Z).
    #[arg(long, value_name = "NORMALS.exr")]
    pub normals: Option<PathBuf>,
    /// Statistics (JSON): settings, active cells, device bytes, frame time.
    #[arg(long, value_name = "STATS.json")]
    pub stats: Option<PathBuf>,
    /// Frames to render; the frame time is their median.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10000), allow_negative_numbers = true)]
    pub frames: u32,
    /// Where frames are drawn: `auto` takes the GPU on a hardware adapter and
    /// the CPU where the only adapter is a software rasterizer (faster there),
    /// where none can run the passes, or where the device refuses the field;
    /// `gpu` insists and fails with a clear error where it cannot run.
    #[arg(long, value_enum, default_value_t = RendererArg::Auto)]
    pub renderer: RendererArg,
    /// The same as `--renderer cpu`.
    #[arg(long, conflicts_with = "renderer")]
    pub cpu: bool,
}

impl RenderArgs {
    /// The renderer asked for, `--cpu` read as `--renderer cpu`.
    pub fn renderer_kind(&self) -> cellmarch_render::RendererKind {
        if self.cpu {
            return cellmarch_render::RendererKind::Cpu;
        }
        match self.renderer {
            RendererArg::Auto => cellmarch_render::RendererKind::Auto,
            RendererArg::Gpu => cellmarch_render::RendererKind::Gpu,
            RendererArg::Cpu => cellmarch_render::RendererKind::Cpu,
        }
    }

    /// `--cpu` folded into `--renderer`, so that one field holds the choice.
    pub fn fold_cpu_flag(&mut self) {
        if self.cpu {
            self.renderer = RendererArg::Cpu;
            self.cpu = false;
        }
    }

    /// The clip of `--clip`, `--clip-box` and `--cap-color`; an error naming
    /// `--clip` where more than [`cellmarch_render::MAX_CLIP_PLANES`] are given.
    pub fn clip(&self) -> Result<cellmarch_render::Clip, cellmarch_render::RenderError> {
        use cellmarch_render::{Clip, ClipPlane};
        use glam::DVec3;
        let planes: Vec<ClipPlane> = self
            .clip
            .iter()
            .map(|&[x, y, z, d]| ClipPlane {
                normal: DVec3::new(x, y, z),
                offset: d,
            })
            .collect();
        let bounds = self
            .clip_box
            .map(|b| [DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])]);
        let mut clip = Clip::new(&planes, bounds)?;
        clip.cap_color = self.cap_color;
        Ok(clip)
    }

    /// A setting only the GPU draws, named as its flag.
    pub fn gpu_only_setting(&self) -> Option<&'static str> {
        if self.outlines {
            Some("--outlines")
        } else if matches!(self.color_by, ColorByArg::Work) {
            Some("--color-by work")
        } else {
            None
        }
    }
}

/// `--colors`: one linear RGB colour per level.
#[derive(Debug, Clone, PartialEq)]
pub struct Colors(pub Vec<[f64; 3]>);

/// `--opacity`: one opacity per level.
#[derive(Debug, Clone, PartialEq)]
pub struct Opacities(pub Vec<f64>);

fn parse_colors(s: &str) -> Result<Colors, String> {
    s.split('/').map(parse_rgb).collect::<Result<_, _>>().map(Colors)
}

fn parse_opacities(s: &str) -> Result<Opacities, String> {
    let v = parse_numbers(s)?;
    if v.iter().any(|a| !(0.0..=1.0).contains(a)) {
        return Err(format!("'{s}'; expected numbers from 0 to 1, one per level: a1,a2,..."));
    }
    Ok(Opacities(v))
}

/// The colour of level `k` without `--colors`: `first` (`--color`) for the
/// first, then the Tableau 10 palette's, in linear RGB.
pub fn default_level_color(k: usize, first: [f64; 3]) -> [f64; 3] {
    if k == 0 {
        return first;
    }
    let c = cellmarch_render::categorical_color(k - 1);
    c.map(cellmarch_render::from_srgb8)
}

impl RenderArgs {
    /// The levels of `--iso`, `--colors` and `--opacity` (`--iso`'s one
    /// level, or `default` without it); an error naming the flag whose count
    /// or values are wrong.
    pub fn levels(&self, default: f64) -> Result<Vec<cellmarch_render::Level>, cellmarch_render::RenderError> {
        use cellmarch_render::{Level, MAX_LEVELS, RenderError};
        let isos = match self.input.iso.is_empty() {
            true => vec![default],
            false => self.input.iso.clone(),
        };
        let count_error = |what: &'static str, given: usize| RenderError::BadSetting {
            what,
            message: format!(
                "{given} given for {} levels; expected one per level of --iso",
                isos.len()
            ),
        };
        if isos.len() > MAX_LEVELS {
            return Err(RenderError::BadSetting {
                what: "--iso",
                message: format!("{} levels; expected at most {MAX_LEVELS}", isos.len()),
            });
        }
        if let Some(Colors(c)) = &self.colors
            && c.len() != isos.len()
        {
            return Err(count_error("--colors", c.len()));
        }
        if let Some(Opacities(a)) = &self.opacity
            && a.len() != isos.len()
        {
            return Err(count_error("--opacity", a.len()));
        }
        let levels: Vec<Level> = isos
            .iter()
            .enumerate()
            .map(|(k, &iso)| {
                let (color, opacity) = self.level_look(k);
                Level { iso, color, opacity }
            })
            .collect();
        levels.iter().try_for_each(Level::validate)?;
        Ok(levels)
    }

    /// The colour and opacity of level `k`: `--colors` and `--opacity` where
    /// they give one for it, else `--color` for the first and the palette's
    /// after it ([`default_level_color`]), opaque.
    pub fn level_look(&self, k: usize) -> ([f64; 3], f64) {
        let color = match &self.colors {
            Some(Colors(c)) => c.get(k).copied(),
            None => None,
        };
        let opacity = self.opacity.as_ref().and_then(|Opacities(a)| a.get(k).copied());
        (
            color.unwrap_or_else(|| default_level_color(k, self.color)),
            opacity.unwrap_or(1.0),
        )
    }

    /// Whether the picture composites levels (several `--iso`, or colours or
    /// opacities given).
    pub fn composites_levels(&self) -> bool {
        self.input.iso.len() > 1 || self.colors.is_some() || self.opacity.is_some()
    }
}

/// `--renderer`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RendererArg {
    /// The GPU on a hardware adapter, else the CPU.
    Auto,
    /// The GPU, or an error.
    Gpu,
    /// The CPU renderers.
    Cpu,
}

/// `--color-by`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColorByArg {
    /// The lit surface.
    Surface,
    /// The work each pixel cost, log scale: dark blue (none) to white (2^16 steps).
    Work,
    /// The surface's curvature.
    Curvature(cellmarch_render::Curvature),
    /// A second field's value at the hit, read from this file.
    Field(PathBuf),
}

impl ColorByArg {
    /// The value as `--color-by` takes it.
    pub fn word(&self) -> String {
        use cellmarch_render::Curvature;
        match self {
            Self::Surface => "surface".into(),
            Self::Work => "work".into(),
            Self::Curvature(Curvature::Mean) => "curvature".into(),
            Self::Curvature(Curvature::Gaussian) => "curvature:gaussian".into(),
            Self::Curvature(Curvature::Max) => "curvature:max".into(),
            Self::Field(path) => format!("field:{}", path.display()),
        }
    }

    /// The library's colouring (the field's file is the caller's to load).
    pub fn color_by(&self) -> cellmarch_render::ColorBy {
        use cellmarch_render::ColorBy;
        match self {
            Self::Surface => ColorBy::Surface,
            Self::Work => ColorBy::Work,
            Self::Curvature(kind) => ColorBy::Curvature(*kind),
            Self::Field(_) => ColorBy::Field,
        }
    }
}

fn parse_color_by(s: &str) -> Result<ColorByArg, String> {
    use cellmarch_render::Curvature;
    let expected = "expected surface, work, curvature, curvature:mean, curvature:gaussian, curvature:max or field:FILE";
    Ok(match s {
        "surface" => ColorByArg::Surface,
        "work" => ColorByArg::Work,
        "curvature" | "curvature:mean" => ColorByArg::Curvature(Curvature::Mean),
        "curvature:gaussian" => ColorByArg::Curvature(Curvature::Gaussian),
        "curvature:max" => ColorByArg::Curvature(Curvature::Max),
        _ => match s.strip_prefix("field:") {
            Some("") => return Err(format!("'{s}': field: needs a file, field:FILE")),
            Some(path) => ColorByArg::Field(PathBuf::from(path)),
            None => return Err(format!("'{s}'; {expected}")),
        },
    })
}

fn parse_color_map(s: &str) -> Result<cellmarch_render::ColorMap, String> {
    cellmarch_render::ColorMap::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = cellmarch_render::ColorMap::ALL.iter().map(|m| m.name()).collect();
        format!("'{s}'; expected one of {}", names.join(", "))
    })
}

fn parse_clip_plane(s: &str) -> Result<[f64; 4], String> {
    let expected = "expected four finite numbers NX,NY,NZ,D with a non-zero normal (keeps NX x + NY y + NZ z <= D)";
    let v: [f64; 4] = parse_numbers(s)?
        .try_into()
        .map_err(|v: Vec<f64>| format!("{} numbers; {expected}", v.len()))?;
    if v.iter().any(|x| !x.is_finite()) || v[..3].iter().all(|&x| x == 0.0) {
        return Err(format!("'{s}'; {expected}"));
    }
    Ok(v)
}

fn parse_range(s: &str) -> Result<[f64; 2], String> {
    let v = parse_numbers(s)?;
    match v[..] {
        [lo, hi] if lo.is_finite() && hi.is_finite() && lo < hi => Ok([lo, hi]),
        _ => Err(format!("'{s}'; expected two finite numbers LO,HI with LO < HI")),
    }
}

/// The rendering methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// Ren & Nakata 2024: march inside the active cells only.
    Proposed,
    /// March every ray through the whole domain.
    Conventional,
    /// The active cells with each cell's first root found exactly (no --steps).
    Exact,
}

/// Bytes per active cell of `--layout paper` on the device: 27 f32 monomial
/// coefficients in a storage buffer, and 36 vertices of 7 f32 (position,
/// normal, cell index) in a vertex buffer.
pub const PAPER_CELL_BYTES: usize = size_of::<MonomialCell>() + 36 * 7 * size_of::<f32>();

/// Bytes per active cell of `--layout compact` on the device, on grids of up to
/// 2^24 cells: 27 f32 Bernstein values and the cell index in 24 bits (see
/// `cellmarch_render::Layout::Compact`).
pub const COMPACT_CELL_BYTES: usize = size_of::<BernsteinCell>() + 3;

/// The layouts of `proposed`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LayoutArg {
    /// The paper's SSBO + VBO ([`PAPER_CELL_BYTES`] bytes per active cell).
    #[value(help = format!("The paper's SSBO + VBO ({PAPER_CELL_BYTES} bytes per active cell)"))]
    Paper,
    /// Cubes from the vertex shader ([`COMPACT_CELL_BYTES`] bytes per active cell).
    #[value(help = format!("Cubes from the vertex shader ({COMPACT_CELL_BYTES} bytes per active cell)"))]
    Compact,
}

/// How the GPU finds the active cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GpuPathArg {
    /// Walk the sparse cells along each ray (a compute pass).
    Traversal,
    /// Rasterize each active cell.
    Raster,
}

/// The traversal's coefficient precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PrecisionArg {
    /// 32-bit floats.
    F32,
    /// 16-bit floats.
    F16,
}

/// Draw orders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OrderArg {
    /// Nearest cells first.
    FrontToBack,
    /// As the search found them (Morton order).
    Index,
}

/// The depth written to the depth buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DepthArg {
    /// The rasterized cell face's: early depth testing works.
    Face,
    /// The hit's: right against other geometry in the same depth buffer.
    Hit,
}

/// The active-cell searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SearchKind {
    /// Convex-hull test of the 27 Bernstein values: misses no cell.
    Exact,
    /// The paper's s^3 samples per cell.
    Sampled,
}

/// The library's active-cell search for `--active` and `--samples`.
pub fn search(kind: SearchKind, samples: u32) -> ActiveSearch {
    match kind {
        SearchKind::Exact => ActiveSearch::Exact,
        SearchKind::Sampled => ActiveSearch::Sampled { samples },
    }
}

/// Where the field comes from: a file or a built-in scene.
#[derive(Debug, Clone, PartialEq, Args)]
pub struct InputArgs {
    /// A volume: `.npy` (f32/f64, C order, shape (nx, ny, nz), cell-centred), NIfTI (`.nii`,
    /// `.nii.gz`), NRRD (`.nrrd`, `.nhdr`) or OpenVDB (`.vdb`); a `.cmf` field; or a scan: `.obj`
    /// or `.ply` mesh, or `.ply` point cloud with normals.
    #[arg(value_name = "INPUT", conflicts_with = "scene")]
    pub path: Option<PathBuf>,
    /// A built-in scene instead of a file.
    #[arg(long, value_parser = PossibleValuesParser::new(cellmarch_field::Scene::ALL.map(|s| s.name())))]
    pub scene: Option<String>,
    /// Cells along the longest side of the domain (scenes and scans).
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(1..=1048576), allow_negative_numbers = true)]
    pub res: u32,
    /// The domain: xmin,ymin,zmin,xmax,ymax,zmax (default: a scene's own, 0..n for a volume, or
    /// for a scan a cube around its bounding box with a margin of 4 cells).
    #[arg(long, value_parser = parse_bounds, allow_hyphen_values = true)]
    pub bounds: Option<[f64; 6]>,
    /// The volume is a signed distance, negative inside: negate it.
    #[arg(long)]
    pub inside_negative: bool,
    /// The isovalue c: the surface is f = c, inside where f > c (after --inside-negative).
    /// Default: 0, or for an intensity volume (NIfTI, NRRD, a VDB fog volume) Otsu's threshold
    /// of its samples, printed. `render` and `view` draw several at once, c1,c2,... (up to 8;
    /// with --colors and --opacity), composited front to back.
    #[arg(long, value_parser = finite, value_delimiter = ',', allow_hyphen_values = true, value_name = "C")]
    pub iso: Vec<f64>,
    /// The grid of an OpenVDB file to draw (default: the first level set, else the first
    /// float grid; `info` lists them).
    #[arg(long, value_name = "NAME")]
    pub grid: Option<String>,
    /// The volume of a 4D NIfTI file to draw, from 0.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub volume: u32,
    /// How a scan is fitted (default: distance for a mesh, points for a point cloud).
    #[arg(long, value_enum)]
    pub fit: Option<FitArg>,
    /// The points fit: weight of f = 0 at the points.
    #[arg(long, default_value_t = PointsFitOptions::default().point_weight, value_parser = positive, allow_negative_numbers = true)]
    pub point_weight: f64,
    /// The points fit: weight of the gradient matching the inward normals.
    #[arg(long, default_value_t = PointsFitOptions::default().normal_weight, value_parser = non_negative, allow_negative_numbers = true)]
    pub normal_weight: f64,
    /// The points fit: weight of the Hessian (smoothness) energy per cell.
    #[arg(long, default_value_t = PointsFitOptions::default().smoothness_weight, value_parser = non_negative, allow_negative_numbers = true)]
    pub smoothness: f64,
    /// The points fit: band half-width in cells around the points.
    #[arg(long, default_value_t = PointsFitOptions::default().band_cells, value_parser = clap::value_parser!(u32).range(1..=16), allow_negative_numbers = true)]
    pub band: u32,
    /// The points fit: conjugate-gradient iterations at most.
    #[arg(long, default_value_t = PointsFitOptions::default().max_iterations, value_parser = clap::value_parser!(u32).range(1..), allow_negative_numbers = true)]
    pub iterations: u32,
}

impl InputArgs {
    /// The one isovalue asked for (`--iso c`), `None` without `--iso`; an
    /// error naming `--iso` where several are given to a command that draws one.
    pub fn level(&self) -> Result<Option<f64>, String> {
        match self.iso[..] {
            [] => Ok(None),
            [c] => Ok(Some(c)),
            _ => Err(format!(
                "--iso: {} levels; only `render` and `view` draw several at once, give one here \
                 (`info --isovalues c1,c2,...` counts the active cells of several)",
                self.iso.len()
            )),
        }
    }

    /// The points fit's options from the flags.
    pub fn points_options(&self) -> PointsFitOptions {
        PointsFitOptions {
            point_weight: self.point_weight,
            normal_weight: self.normal_weight,
            smoothness_weight: self.smoothness,
            band_cells: self.band,
            max_iterations: self.iterations,
            ..PointsFitOptions::default()
        }
    }
}

/// `--fit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FitArg {
    /// Signed distance to the triangles, signed by the winding number.
    Distance,
    /// Least squares to the points and their normals, with a smoothness energy.
    Points,
}

impl From<FitArg> for FitMethod {
    fn from(f: FitArg) -> Self {
        match f {
            FitArg::Distance => FitMethod::Distance,
            FitArg::Points => FitMethod::Points,
        }
    }
}

/// `s` as a number that `ok` accepts, else a message saying what was `expected`.
fn number_in(s: &str, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && ok(v) => Ok(v),
        _ => Err(format!("'{s}': expected {expected}")),
    }
}

fn tolerance(s: &str) -> Result<f64, String> {
    number_in(
        s,
        |v| (1e-7..=0.5).contains(&v),
        "a number from 1e-7 to 0.5 (cell units)",
    )
}

fn finite(s: &str) -> Result<f64, String> {
    number_in(s, |_| true, "a finite number")
}

fn positive(s: &str) -> Result<f64, String> {
    number_in(s, |v| v > 0.0, "a positive number")
}

fn non_negative(s: &str) -> Result<f64, String> {
    number_in(s, |v| v >= 0.0, "a number of 0 or more")
}

fn parse_bounds(s: &str) -> Result<[f64; 6], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("'{p}' is not a number")))
        .collect::<Result<_, _>>()?;
    let b: [f64; 6] = v
        .try_into()
        .map_err(|v: Vec<f64>| format!("{} numbers; expected six: xmin,ymin,zmin,xmax,ymax,zmax", v.len()))?;
    if b.iter().any(|x| !x.is_finite()) || (0..3).any(|d| b[d] >= b[d + 3]) {
        return Err("expected finite numbers with each min below its max".into());
    }
    Ok(b)
}

/// Comma-separated numbers.
fn parse_numbers(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("'{p}' is not a number")))
        .collect()
}

fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v: [f64; 3] = parse_numbers(s)?
        .try_into()
        .map_err(|v: Vec<f64>| format!("{} numbers; expected three: x,y,z", v.len()))?;
    if v.iter().any(|x| !x.is_finite()) {
        return Err("expected finite numbers".into());
    }
    Ok(v)
}

fn parse_rgb(s: &str) -> Result<[f64; 3], String> {
    let v = parse_vec3(s)?;
    if v.iter().any(|c| !(0.0..=1.0).contains(c)) {
        return Err(format!("'{s}'; expected three numbers from 0 to 1: r,g,b"));
    }
    Ok(v)
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("'{s}'; expected WxH, e.g. 512x512"))?;
    let parse = |t: &str| t.trim().parse::<u32>().ok().filter(|&n| n > 0);
    match (parse(w), parse(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("'{s}'; expected two positive whole numbers, WxH")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_parse_and_refuse_bad_forms() {
        assert_eq!(
            parse_bounds("-1,-2,-3,1,2,3").unwrap(),
            [-1.0, -2.0, -3.0, 1.0, 2.0, 3.0]
        );
        assert!(parse_bounds("0,0,0,1,1").unwrap_err().contains("six"));
        assert!(parse_bounds("0,0,0,1,x,1").unwrap_err().contains("'x'"));
        assert!(parse_bounds("0,0,0,0,1,1").unwrap_err().contains("min below"));
    }

    #[test]
    fn vectors_and_sizes_parse_and_refuse_bad_forms() {
        assert_eq!(parse_vec3("1,-2,3.5").unwrap(), [1.0, -2.0, 3.5]);
        assert!(parse_vec3("1,2").unwrap_err().contains("three"));
        assert_eq!(parse_size("640x480").unwrap(), (640, 480));
        assert!(parse_size("0x480").is_err());
        assert!(parse_size("640").unwrap_err().contains("WxH"));
    }

    #[test]
    fn the_layouts_bytes_per_cell_are_the_readmes() {
        assert_eq!(PAPER_CELL_BYTES, 1116);
        assert_eq!(COMPACT_CELL_BYTES, 111);
        let help = |layout: LayoutArg| {
            layout
                .to_possible_value()
                .and_then(|v| v.get_help().map(|h| h.to_string()))
        };
        assert_eq!(
            help(LayoutArg::Compact).as_deref(),
            Some("Cubes from the vertex shader (111 bytes per active cell)")
        );
        assert!(help(LayoutArg::Paper).is_some_and(|h| h.contains("(1116 bytes per active cell)")));
    }

    #[test]
    fn command_line_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
