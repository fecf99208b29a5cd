//! Drawing the active cells into a host's own render pass: the compact
//! layout's cells (`proposed` or `exact`, `shaders/proposed_compact.wgsl` and
//! `shaders/exact.wgsl` with their `fs_host` entry points) with one colour
//! target of the host's format and the host's depth buffer, so that the
//! surface and the host's meshes hide each other.

/// The attachments of the host's render pass that the cells are drawn into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HostTarget {
    /// The format of the pass's (one) colour attachment. The cells write
    /// linear colour: an sRGB format encodes it.
    pub color_format: wgpu::TextureFormat,
    /// The format of the pass's depth attachment.
    pub depth_format: wgpu::TextureFormat,
    /// The host's depth test (`Less` for depth 0 at the near plane,
    /// `Greater` for reversed Z).
    pub depth_compare: wgpu::CompareFunction,
}

impl HostTarget {
    /// A colour target of `color_format` and a `Depth32Float` depth buffer
    /// tested with `Less`.
    pub fn new(color_format: wgpu::TextureFormat) -> Self {
        Self {
            color_format,
            depth_format: wgpu::TextureFormat::Depth32Float,
            depth_compare: wgpu::CompareFunction::Less,
        }
    }
}

/// A pipeline that draws one [`crate::GpuRenderer`]'s cells into a host's
/// pass of one [`HostTarget`] ([`crate::GpuRenderer::host_drawing`]).
#[derive(Debug)]
pub struct HostDrawing {
    pub(super) pipeline: wgpu::RenderPipeline,
    pub(super) target: HostTarget,
}

impl HostDrawing {
    /// The attachments this pipeline draws into.
    pub fn target(&self) -> &HostTarget {
        &self.target
    }
}
