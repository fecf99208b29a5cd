//! What every pass's pipeline has in common.

use super::shaders;
use super::targets::{DEPTH_FORMAT, color_targets};

/// A bind group layout: the frame uniforms at binding 0, then `storage`
/// read-only storage buffers at bindings 1, 2, ...
pub fn bind_group_layout(device: &wgpu::Device, name: &str, storage: u32) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(name),
        entries: &bind_group_layout_entries(storage),
    })
}

/// Entries of `count` storage buffers at bindings `first`, `first + 1`, ...,
/// read-only (vertex and fragment stages) or read-write (fragment stage).
pub fn storage_entries(first: u32, count: u32, read_only: bool) -> Vec<wgpu::BindGroupLayoutEntry> {
    let visibility = if read_only {
        wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT
    } else {
        wgpu::ShaderStages::FRAGMENT
    };
    (first..first + count)
        .map(|binding| buffer_entry(binding, visibility, wgpu::BufferBindingType::Storage { read_only }))
        .collect()
}

/// A buffer's entry at `binding`, seen by `visibility`.
pub fn buffer_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// An unfilterable 2D float texture's entry at `binding`, read by the fragment shader.
pub fn fragment_texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

/// The entries of the frame uniforms at binding 0, then `storage` read-only
/// storage buffers at bindings 1, 2, ...
pub fn bind_group_layout_entries(storage: u32) -> Vec<wgpu::BindGroupLayoutEntry> {
    let visibility = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    let mut entries = vec![buffer_entry(0, visibility, wgpu::BufferBindingType::Uniform)];
    entries.extend(storage_entries(1, storage, true));
    entries
}

/// A bind group of the uniforms and `storage` buffers, in binding order.
pub fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    storage: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = std::iter::once(uniforms)
        .chain(storage.iter().copied())
        .enumerate()
        .map(|(n, b)| wgpu::BindGroupEntry {
            binding: n as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &entries,
    })
}

/// How a pass rasterizes.
pub struct Raster<'a> {
    /// Which faces to drop.
    pub cull: wgpu::Face,
    /// The depth test.
    pub depth_compare: wgpu::CompareFunction,
    /// Whether fragments write the depth buffer.
    pub depth_write: bool,
    /// Vertex buffers, if any.
    pub vertex_buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    /// The vertex shader's entry point (`vs_main` but for other geometry).
    pub vertex_entry: &'a str,
    /// The fragment shader's entry point (`fs_main` but for counting passes).
    pub fragment_entry: &'a str,
}

/// The attachments a pipeline draws into.
pub struct Attachments<'a> {
    /// The colour targets, in location order.
    pub colors: &'a [Option<wgpu::ColorTargetState>],
    /// The depth buffer's format.
    pub depth_format: wgpu::TextureFormat,
}

/// The render pipeline of a pass whose WGSL is `source`, with bind groups of
/// `layouts` in group order, into the renderer's own targets (colour, Z, normals; [`DEPTH_FORMAT`]).
pub fn render_pipeline(
    device: &wgpu::Device,
    name: &str,
    source: &str,
    layouts: &[&wgpu::BindGroupLayout],
    raster: Raster<'_>,
) -> wgpu::RenderPipeline {
    let attachments = Attachments {
        colors: &color_targets(),
        depth_format: DEPTH_FORMAT,
    };
    render_pipeline_into(device, name, source, layouts, raster, &attachments)
}

/// The render pipeline of a pass whose WGSL is `source`, into `attachments`.
pub fn render_pipeline_into(
    device: &wgpu::Device,
    name: &str,
    source: &str,
    layouts: &[&wgpu::BindGroupLayout],
    raster: Raster<'_>,
    attachments: &Attachments<'_>,
) -> wgpu::RenderPipeline {
    let module = shaders::module(device, name, source);
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(name),
        bind_group_layouts: &layouts.iter().map(|l| Some(*l)).collect::<Vec<_>>(),
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(name),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some(raster.vertex_entry),
            compilation_options: Default::default(),
            buffers: raster.vertex_buffers,
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: Some(raster.cull),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: attachments.depth_format,
            depth_write_enabled: Some(raster.depth_write),
            depth_compare: Some(raster.depth_compare),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(raster.fragment_entry),
            compilation_options: Default::default(),
            targets: attachments.colors,
        }),
        multiview_mask: None,
        cache: None,
    })
}
