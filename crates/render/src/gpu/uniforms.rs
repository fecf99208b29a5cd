//! The per-frame uniforms shared by every pass.

use glam::DVec3;

use crate::clip::{EyeClip, MAX_HALF_SPACES};
use crate::settings::{ColorBy, MAX_STEPS};
use crate::{Camera, RenderSettings};
use cellmarch_field::Grid;

/// Must be kept in sync with `Frame` in `shaders/common.wgsl` (the same fields,
/// in the same order, at the same offsets: `tests::frame_uniforms_match_the_wgsl_struct`
/// checks them against naga's layout). Each `vec3` of the WGSL is an `[_; 3]`
/// here followed by the scalar that fills its 16 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    /// View-projection of points relative to the grid's min corner.
    pub view_proj: [[f32; 4]; 4],
    /// The eye relative to the grid's min corner.
    pub eye: [f32; 3],
    /// Padding.
    pub eye_pad: f32,
    /// Unit view direction.
    pub forward: [f32; 3],
    /// The march's step dd = diagonal / M.
    pub step: f32,
    /// Unit direction towards the light.
    pub light: [f32; 3],
    /// The ambient share of the shading.
    pub ambient: f32,
    /// Surface colour, linear RGB.
    pub color: [f32; 3],
    /// 1 to shade the surface, 0 to colour by work ([`ColorBy`]).
    pub shade: u32,
    /// Cell edges.
    pub h: [f32; 3],
    /// The `exact` tolerance, in cell units.
    pub tolerance: f32,
    /// Cells per axis.
    pub dims: [u32; 3],
    /// Bisection iterations after a sign change.
    pub bisection: u32,
    /// Cells per storage chunk (conventional, compact).
    pub cells_per_chunk: u32,
    /// Most steps of one ray ([`MAX_STEPS`]).
    pub max_steps: u32,
    /// Bits per stored cell index (compact).
    pub index_bits: u32,
    /// The image width in pixels.
    pub image_width: u32,
    /// The ray through framebuffer position (x, y) is
    /// normalize(ray_base + x ray_x + y ray_y).
    pub ray_base: [f32; 3],
    /// Padding.
    pub ray_base_pad: f32,
    /// See `ray_base`.
    pub ray_x: [f32; 3],
    /// Padding.
    pub ray_x_pad: f32,
    /// See `ray_base`.
    pub ray_y: [f32; 3],
    /// Padding.
    pub ray_y_pad: f32,
    /// The eye's cell: floor of the eye in cells from the grid's min corner.
    pub eye_cell: [i32; 3],
    /// The image height in pixels.
    pub image_height: u32,
    /// The eye in cells from the min corner of its cell.
    pub eye_frac: [f32; 3],
    /// Padding.
    pub eye_frac_pad: f32,
    /// The clip's half-spaces ([`Clip::half_spaces`]) relative to the eye:
    /// (n, e) keeps the points eye + x with n . x <= e.
    pub clip: [[f32; 4]; MAX_HALF_SPACES],
    /// How many of `clip` are in use.
    pub clip_count: u32,
    /// The caps' colour, linear ([`crate::Clip::cap_color`]): red.
    pub cap_r: f32,
    /// Green.
    pub cap_g: f32,
    /// Blue.
    pub cap_b: f32,
}

/// The uniforms whose values depend on the pass, not on the frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PassParameters {
    /// Cells per storage chunk (conventional, compact).
    pub cells_per_chunk: u32,
    /// Bits per stored cell index (compact).
    pub index_bits: u32,
}

impl FrameUniforms {
    /// The uniforms of one frame.
    pub fn new(grid: &Grid, camera: &Camera, settings: &RenderSettings, pass: PassParameters) -> Self {
        let frame = camera.frame();
        let (near, far) = camera.depth_range(grid.min, grid.max());
        let vp = camera.view_projection(grid.min, near, far).as_mat4().to_cols_array_2d();
        let light = settings.light_direction(&frame);
        let rays = camera.pixel_rays().linear();
        let dd = grid.diagonal() / f64::from(settings.steps);
        let v3 = |v: DVec3| v.as_vec3().to_array();
        let (eye_cell, eye_frac) = eye_in_cells(grid, camera.eye);
        Self {
            view_proj: vp,
            eye: v3(camera.eye - grid.min),
            eye_pad: 0.0,
            forward: v3(frame.forward),
            step: dd as f32,
            light: v3(light),
            ambient: settings.shading.ambient as f32,
            color: settings.shading.color.map(|c| c as f32),
            shade: shade_word(settings.shading.color_by),
            h: v3(grid.h),
            tolerance: settings.tolerance as f32,
            dims: grid.dims,
            bisection: settings.bisection,
            cells_per_chunk: pass.cells_per_chunk.max(1),
            max_steps: MAX_STEPS,
            index_bits: pass.index_bits,
            image_width: camera.width,
            ray_base: v3(rays.base),
            ray_base_pad: 0.0,
            ray_x: v3(rays.x),
            ray_x_pad: 0.0,
            ray_y: v3(rays.y),
            ray_y_pad: 0.0,
            eye_cell,
            image_height: camera.height,
            eye_frac,
            eye_frac_pad: 0.0,
            clip: [[0.0; 4]; MAX_HALF_SPACES],
            clip_count: 0,
            cap_r: settings.clip.cap_color[0] as f32,
            cap_g: settings.clip.cap_color[1] as f32,
            cap_b: settings.clip.cap_color[2] as f32,
        }
        .with_clip(&settings.clip.seen_from(camera.eye))
    }

    /// The uniforms with the clip's half-spaces relative to the eye.
    fn with_clip(mut self, clip: &EyeClip) -> Self {
        for (slot, &(normal, room)) in self.clip.iter_mut().zip(clip.half_spaces()) {
            let n = normal.as_vec3();
            *slot = [n.x, n.y, n.z, room as f32];
            self.clip_count += 1;
        }
        self
    }
}

/// Eyes farther than this many cells from the grid are clamped to it, so that
/// every integer offset stays exact in f32 and i32.
const EYE_CELLS_LIMIT: f64 = (1 << 23) as f64;

/// The eye in cells from the grid's min corner, as its cell (floor) and the
/// rest in [0, 1].
pub fn eye_in_cells(grid: &Grid, eye: DVec3) -> ([i32; 3], [f32; 3]) {
    let cells = ((eye - grid.min) / grid.h).clamp(DVec3::splat(-EYE_CELLS_LIMIT), DVec3::splat(EYE_CELLS_LIMIT));
    let whole = cells.floor();
    let frac = (cells - whole).as_vec3().to_array();
    (whole.as_ivec3().to_array(), frac)
}

fn shade_word(by: ColorBy) -> u32 {
    match by {
        // A mapped colouring recolours the lit surface's hits on the host.
        ColorBy::Surface | ColorBy::Curvature(_) | ColorBy::Field => 1,
        ColorBy::Work => 0,
    }
}
