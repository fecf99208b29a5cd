//! `proposed`, the paper's layout (Sect. 3.2): a storage buffer of 27 monomial
//! coefficients per cell and a vertex buffer of 36 vertices of 7 f32 per cell
//! (position, normal, array index).

use wgpu::util::DeviceExt;

use super::pipeline::{Raster, bind_group, bind_group_layout, render_pipeline};
use super::proposed_compact::nonempty;
use super::{BufferBytes, CUBE, check_binding, shaders};
use crate::{GpuContext, RenderError};
use cellmarch_field::ActiveCells;

/// One vertex of the paper's layout: `VsIn` of `shaders/proposed_paper.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct PaperVertex {
    /// Position relative to the grid's min corner.
    pub position: [f32; 3],
    /// The face's outward normal.
    pub normal: [f32; 3],
    /// The cell's index in the coefficient array, as the paper stores it (a float).
    pub index: f32,
}

/// How `VsIn` of `shaders/proposed_paper.wgsl` reads a [`PaperVertex`]
/// (checked against naga's view of `VsIn` in a unit test).
pub const PAPER_VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32];

/// The pass.
pub struct ProposedPaper {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    count: u32,
    bytes: Vec<BufferBytes>,
}

/// The largest cell index an f32 holds exactly.
const MAX_F32_INDEX: usize = 1 << 24;

impl ProposedPaper {
    /// Uploads the coefficients (in `active`'s order) and the cubes in draw order `order`.
    pub fn new(
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        active: &ActiveCells,
        order: &[u32],
    ) -> Result<Self, RenderError> {
        if active.len() > MAX_F32_INDEX {
            return Err(RenderError::TooLarge {
                what: format!("the paper layout's float index of {} cells", active.len()),
                needed: active.len() as u64,
                available: MAX_F32_INDEX as u64,
            });
        }
        let alpha: Vec<f32> = active.cells().iter().flat_map(|c| c.to_monomial().0).collect();
        let alpha_bytes = alpha.len() as u64 * 4;
        check_binding(ctx, "the paper layout's coefficients", alpha_bytes)?;
        let vertex_bytes = order.len() as u64 * 36 * size_of::<PaperVertex>() as u64;
        if vertex_bytes > ctx.max_buffer() {
            return Err(RenderError::TooLarge {
                what: "the paper layout's vertex buffer".into(),
                needed: vertex_bytes,
                available: ctx.max_buffer(),
            });
        }
        let vertices = cube_vertices(active, order);
        let usage = wgpu::BufferUsages::STORAGE;
        let alpha_buffer = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("paper coefficients"),
            contents: nonempty(bytemuck::cast_slice(&alpha)),
            usage,
        });
        let vertex_buffer = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("paper vertices"),
            contents: nonempty(bytemuck::cast_slice(&vertices)),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let layout = bind_group_layout(&ctx.device, "proposed paper", 1);
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: true,
            vertex_buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: size_of::<PaperVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &PAPER_VERTEX_ATTRIBUTES,
            })],
            vertex_entry: "vs_main",
            fragment_entry: "fs_main",
        };
        let pipeline = render_pipeline(
            &ctx.device,
            "proposed paper",
            &shaders::proposed_paper(),
            &[&layout],
            raster,
        );
        Ok(Self {
            bind_group: bind_group(&ctx.device, &layout, uniforms, &[&alpha_buffer]),
            pipeline,
            vertices: vertex_buffer,
            count: vertices.len() as u32,
            bytes: vec![
                BufferBytes {
                    name: "SSBO (27 f32 monomial per cell)",
                    bytes: alpha_bytes,
                },
                BufferBytes {
                    name: "VBO (36 vertices x 7 f32 per cell)",
                    bytes: vertex_bytes,
                },
            ],
        })
    }

    /// Records the draw.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.draw(0..self.count, 0..1);
    }

    /// Bytes on the device, per buffer.
    pub fn bytes(&self) -> &[BufferBytes] {
        &self.bytes
    }
}

/// 36 vertices per cell, cells in draw order.
fn cube_vertices(active: &ActiveCells, order: &[u32]) -> Vec<PaperVertex> {
    let h = active.grid().h.as_vec3();
    let mut out = Vec::with_capacity(order.len() * 36);
    for &n in order {
        let cell = glam::UVec3::from_array(active.cell_index(n as usize)).as_vec3();
        for (v, &corner) in CUBE.iter().enumerate() {
            let offset = glam::Vec3::new((corner & 1) as f32, (corner >> 1 & 1) as f32, (corner >> 2 & 1) as f32);
            let face = v / 6;
            let mut normal = [0.0f32; 3];
            normal[face / 2] = if face % 2 == 0 { -1.0 } else { 1.0 };
            out.push(PaperVertex {
                position: ((cell + offset) * h).to_array(),
                normal,
                index: n as f32,
            });
        }
    }
    out
}
