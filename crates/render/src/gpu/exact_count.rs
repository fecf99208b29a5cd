//! Counting the fragments that run `exact`'s fragment shader, for
//! `fragments_per_hit_pixel`: the same cells in the same draw order, with
//! `shaders/exact_count.wgsl` doing the early depth test in software (see
//! there) and counting each fragment that passes it. An exact count of the
//! fragments the real pass runs where its early depth test rejects every
//! fragment at or behind the nearest hit so far, as llvmpipe's does.

use wgpu::util::DeviceExt;

use super::pipeline::{Raster, bind_group, bind_group_layout_entries, render_pipeline, storage_entries};
use super::proposed_compact::{CellGeometry, ProposedCompact};
use super::targets::{Targets, map_read};
use super::{ErrorScope, shaders};
use crate::{GpuContext, RenderError};

/// What the counting pass found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct FragmentCount {
    /// Fragments that ran the shader, over the whole image.
    pub fragments: u64,
    /// Pixels with a hit.
    pub hit_pixels: u64,
}

impl FragmentCount {
    /// Fragments per pixel with a hit (0 without hits): 1 is the ideal.
    pub fn per_hit_pixel(&self) -> f64 {
        if self.hit_pixels == 0 {
            0.0
        } else {
            self.fragments as f64 / self.hit_pixels as f64
        }
    }
}

/// Runs the counting pass over `targets` (whose contents it overwrites).
pub fn count_fragments(
    ctx: &GpuContext,
    uniforms: &wgpu::Buffer,
    cells: &ProposedCompact,
    targets: &Targets,
) -> Result<FragmentCount, RenderError> {
    let device = &ctx.device;
    let scope = ErrorScope::push(device);
    let (w, h) = targets.size();
    let pixels = w as usize * h as usize;
    let storage = |label: &str, words: Vec<u32>| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::cast_slice(&words),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        })
    };
    let fragments = storage("fragment counts", vec![0; pixels]);
    let nearest = storage("nearest hit depth", vec![1.0f32.to_bits(); pixels]);
    // The writable buffers first, then the cells' chunks (see `exact_count.wgsl`).
    let chunks = cells.buffers().len() as u32;
    let mut entries = bind_group_layout_entries(0);
    entries.extend(storage_entries(1, shaders::COUNT_BUFFERS, false));
    entries.extend(storage_entries(1 + shaders::COUNT_BUFFERS, chunks, true));
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("exact count"),
        entries: &entries,
    });
    let buffers: Vec<&wgpu::Buffer> = [&fragments, &nearest].into_iter().chain(cells.buffers()).collect();
    let bind_group = bind_group(device, &layout, uniforms, &buffers);
    let raster = Raster {
        cull: wgpu::Face::Back,
        depth_compare: wgpu::CompareFunction::Always,
        depth_write: false,
        vertex_buffers: &[],
        vertex_entry: "vs_box",
        fragment_entry: "fs_count",
    };
    let pipeline = render_pipeline(device, "exact count", &shaders::exact_count(chunks), &[&layout], raster);
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = targets.begin(&mut encoder, [0.0; 3], None);
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        cells.draw_with(&mut pass, CellGeometry::SurfaceBox);
    }
    let bytes = (pixels * 4) as u64;
    let readback = |label: &str| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    };
    let (counts_back, nearest_back) = (readback("counts readback"), readback("nearest readback"));
    encoder.copy_buffer_to_buffer(&fragments, 0, &counts_back, 0, bytes);
    encoder.copy_buffer_to_buffer(&nearest, 0, &nearest_back, 0, bytes);
    ctx.queue.submit([encoder.finish()]);
    let counts = map_read(device, &counts_back)?;
    let near = map_read(device, &nearest_back)?;
    scope.pop()?;
    let counts: &[u32] = bytemuck::cast_slice(&counts);
    let near: &[u32] = bytemuck::cast_slice(&near);
    Ok(FragmentCount {
        fragments: counts.iter().map(|&c| u64::from(c)).sum(),
        hit_pixels: near.iter().filter(|&&d| d < 1.0f32.to_bits()).count() as u64,
    })
}
