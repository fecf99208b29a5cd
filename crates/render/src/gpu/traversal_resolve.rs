//! The traversal's resolve pass (`shaders/traversal_resolve.wgsl`): one
//! triangle, scissored to the traced pixels, turns the compute pass's hits into
//! the frame's targets as the raster passes fill them (colour, view-axis depth,
//! normals, and the hit's depth in the depth buffer), so that every output
//! (images, readback, the viewer, outlines) works unchanged.

use super::pipeline::{Raster, bind_group_layout_entries, fragment_texture_entry, render_pipeline};
use super::shaders;
use crate::camera::PixelRect;

/// The pass.
pub struct TraversalResolve {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    bind_group: Option<wgpu::BindGroup>,
}

impl TraversalResolve {
    /// The pipeline; [`Self::bind`] gives it its buffers.
    pub fn new(device: &wgpu::Device) -> Self {
        let mut entries = bind_group_layout_entries(0);
        entries.extend([fragment_texture_entry(1), fragment_texture_entry(2)]);
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("traversal resolve"),
            entries: &entries,
        });
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: true,
            vertex_buffers: &[],
            vertex_entry: "vs_main",
            fragment_entry: "fs_main",
        };
        let pipeline = render_pipeline(
            device,
            "traversal resolve",
            &shaders::traversal_resolve(),
            &[&layout],
            raster,
        );
        Self {
            pipeline,
            layout,
            bind_group: None,
        }
    }

    /// Reads the frame `uniforms` and the hit textures `hits` from now on.
    pub fn bind(&mut self, device: &wgpu::Device, uniforms: &wgpu::Buffer, hits: &[wgpu::TextureView; 2]) {
        let entries = [
            wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&hits[0]),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: wgpu::BindingResource::TextureView(&hits[1]),
            },
        ];
        self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("traversal resolve"),
            layout: &self.layout,
            entries: &entries,
        }));
    }

    /// Records the resolve of the pixels of `rect`.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, rect: &PixelRect) {
        let Some(group) = &self.bind_group else { return };
        let (w, h) = (rect.x.len() as u32, rect.y.len() as u32);
        if w == 0 || h == 0 {
            return;
        }
        pass.set_scissor_rect(rect.x.start, rect.y.start, w, h);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}
