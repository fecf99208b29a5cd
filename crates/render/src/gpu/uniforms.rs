//! The per-frame uniforms shared by every pass.

use glam::DVec3;

use crate::settings::{ColorBy, MAX_STEPS};
use crate::{Camera, RenderSettings};
use cellmarch_field::Grid;

/// Must be kept in sync with `Frame` in `shaders/common.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniforms {
    /// View-projection of points relative to the grid's min corner.
    pub view_proj: [[f32; 4]; 4],
    /// xyz: the eye relative to the grid's min corner.
    pub eye: [f32; 4],
    /// xyz: unit view direction; w: the step dd.
    pub forward: [f32; 4],
    /// xyz: unit direction towards the light; w: ambient share.
    pub light: [f32; 4],
    /// rgb: surface colour, linear; w: 1 to shade, 0 to colour by work.
    pub color: [f32; 4],
    /// xyz: cell edges; w: the `exact` tolerance in cell units.
    pub h: [f32; 4],
    /// xyz: cells per axis; w: bisection iterations.
    pub dims: [u32; 4],
    /// x: cells per storage chunk (conventional, compact); y: most steps of one ray;
    /// z: bits per stored cell index (compact); w: image width.
    pub limits: [u32; 4],
    /// The ray through framebuffer position (x, y) is
    /// normalize(ray_base + x ray_x + y ray_y) (xyz; w unused).
    pub ray_base: [f32; 4],
    /// See `ray_base`.
    pub ray_x: [f32; 4],
    /// See `ray_base`.
    pub ray_y: [f32; 4],
}

/// The words of the uniforms that belong to one pass.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PassWords {
    /// Cells per storage chunk (conventional, compact).
    pub cells_per_chunk: u32,
    /// Bits per stored cell index (compact).
    pub index_bits: u32,
}

impl FrameUniforms {
    /// The uniforms of one frame.
    pub fn new(grid: &Grid, camera: &Camera, settings: &RenderSettings, pass: PassWords) -> Self {
        let frame = camera.frame();
        let (near, far) = camera.depth_range(grid.min, grid.max());
        let vp = camera.view_projection(grid.min, near, far).as_mat4().to_cols_array_2d();
        let light = settings.light_direction(&frame);
        let rays = camera.pixel_rays().linear();
        let dd = grid.diagonal() / f64::from(settings.steps);
        let v4 = |v: DVec3, w: f64| [v.x as f32, v.y as f32, v.z as f32, w as f32];
        let c = settings.shading.color;
        Self {
            view_proj: vp,
            eye: v4(camera.eye - grid.min, 1.0),
            forward: v4(frame.forward, dd),
            light: v4(light, settings.shading.ambient),
            color: [
                c[0] as f32,
                c[1] as f32,
                c[2] as f32,
                shade_word(settings.shading.color_by),
            ],
            h: v4(grid.h, settings.tolerance),
            dims: [grid.dims[0], grid.dims[1], grid.dims[2], settings.bisection],
            limits: [pass.cells_per_chunk.max(1), MAX_STEPS, pass.index_bits, camera.width],
            ray_base: v4(rays.base, 0.0),
            ray_x: v4(rays.x, 0.0),
            ray_y: v4(rays.y, 0.0),
        }
    }
}

fn shade_word(by: ColorBy) -> f32 {
    match by {
        ColorBy::Surface => 1.0,
        ColorBy::Work => 0.0,
    }
}
