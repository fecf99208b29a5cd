//! The offscreen targets of a frame (colour, depth `Z`, normals, depth buffer)
//! and their readback into a [`RenderOutput`].

use crate::{RenderError, RenderOutput};

/// Colour: 8-bit sRGB, written linear by the shaders.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The colour's bytes seen without sRGB decoding, as UI toolkits (egui) sample them.
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// View-axis depth of the hit.
pub const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// World-space normal.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The depth buffer of the depth test.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The colour-target states of every pass, in location order.
pub fn color_targets() -> [Option<wgpu::ColorTargetState>; 3] {
    [COLOR_FORMAT, Z_FORMAT, NORMAL_FORMAT].map(|format| Some(format.into()))
}

/// Fails where an image of `width` x `height` exceeds the device's 2D texture limit.
pub fn check_image_size(device: &wgpu::Device, width: u32, height: u32) -> Result<(), RenderError> {
    let max = device.limits().max_texture_dimension_2d;
    if width > max || height > max {
        return Err(RenderError::BadSetting {
            what: "--size",
            message: format!("{width}x{height} exceeds the device's largest image side of {max} pixels"),
        });
    }
    Ok(())
}

/// Textures of one frame size.
pub struct Targets {
    width: u32,
    height: u32,
    color: wgpu::Texture,
    z: wgpu::Texture,
    normal: wgpu::Texture,
    depth: wgpu::Texture,
}

fn texture(device: &wgpu::Device, w: u32, h: u32, format: wgpu::TextureFormat, name: &str) -> wgpu::Texture {
    // The colour can also be sampled: a host shows it (as an egui image, say);
    // the outlines' pass reads Z.
    let sampled = if format == COLOR_FORMAT || format == Z_FORMAT {
        wgpu::TextureUsages::TEXTURE_BINDING
    } else {
        wgpu::TextureUsages::empty()
    };
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(name),
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | sampled,
        view_formats: if format == COLOR_FORMAT { &[DISPLAY_FORMAT] } else { &[] },
    })
}

impl Targets {
    /// Targets of `width` x `height`, which must not exceed the device's 2D texture limit.
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Result<Self, RenderError> {
        check_image_size(device, width, height)?;
        Ok(Self {
            width,
            height,
            color: texture(device, width, height, COLOR_FORMAT, "colour"),
            z: texture(device, width, height, Z_FORMAT, "Z"),
            normal: texture(device, width, height, NORMAL_FORMAT, "normals"),
            depth: texture(device, width, height, DEPTH_FORMAT, "depth buffer"),
        })
    }

    /// The colour texture.
    pub fn color(&self) -> &wgpu::Texture {
        &self.color
    }

    /// The view-axis depth texture.
    pub fn z(&self) -> &wgpu::Texture {
        &self.z
    }

    /// A view of the colour's sRGB-encoded bytes as [`DISPLAY_FORMAT`].
    pub fn display_view(&self) -> wgpu::TextureView {
        self.color.create_view(&wgpu::TextureViewDescriptor {
            format: Some(DISPLAY_FORMAT),
            ..Default::default()
        })
    }

    /// The size.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Begins the frame's pass: colour cleared to `background`, Z to +inf, normals to 0.
    pub fn begin<'e>(
        &self,
        encoder: &'e mut wgpu::CommandEncoder,
        background: [f64; 3],
        timestamps: Option<wgpu::RenderPassTimestampWrites<'e>>,
    ) -> wgpu::RenderPass<'e> {
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let (color, z, normal, depth) = (view(&self.color), view(&self.z), view(&self.normal), view(&self.depth));
        fn attachment(v: &wgpu::TextureView, clear: wgpu::Color) -> Option<wgpu::RenderPassColorAttachment<'_>> {
            Some(wgpu::RenderPassColorAttachment {
                view: v,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(clear),
                    store: wgpu::StoreOp::Store,
                },
            })
        }
        let bg = wgpu::Color {
            r: background[0],
            g: background[1],
            b: background[2],
            a: 1.0,
        };
        let inf = wgpu::Color {
            r: f64::INFINITY,
            g: 0.0,
            b: 0.0,
            a: 0.0,
        };
        encoder
            .begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cellmarch frame"),
                color_attachments: &[
                    attachment(&color, bg),
                    attachment(&z, inf),
                    attachment(&normal, wgpu::Color::TRANSPARENT),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: timestamps,
                occlusion_query_set: None,
                multiview_mask: None,
            })
            .forget_lifetime()
    }

    /// Copies the three outputs back to the host, with each pixel's fourth
    /// normal channel (what a pass wrote beside its normal).
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<(RenderOutput, Vec<f32>), RenderError> {
        let color = self.read_texture(device, queue, &self.color, 4)?;
        let z = self.read_texture(device, queue, &self.z, 4)?;
        let normal = self.read_texture(device, queue, &self.normal, 16)?;
        let n = (self.width * self.height) as usize;
        let mut out = RenderOutput::empty(self.width, self.height, [0; 4]);
        let mut extra = vec![0.0; n];
        for i in 0..n {
            out.color[i] = color[4 * i..4 * i + 4].try_into().expect("4 bytes");
            let depth = f32::from_le_bytes(z[4 * i..4 * i + 4].try_into().expect("4 bytes"));
            out.depth[i] = if depth.is_finite() { depth } else { f32::INFINITY };
            let v: [f32; 4] = bytemuck::pod_read_unaligned(&normal[16 * i..16 * i + 16]);
            out.normals[i] = if out.depth[i].is_finite() {
                [v[0], v[1], v[2]]
            } else {
                [0.0; 3]
            };
            extra[i] = v[3];
        }
        Ok((out, extra))
    }

    fn read_texture(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        texture: &wgpu::Texture,
        bytes_per_pixel: u32,
    ) -> Result<Vec<u8>, RenderError> {
        let row = self.width * bytes_per_pixel;
        let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded) * u64::from(self.height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        let data = map_read(device, &buffer)?;
        let mut out = Vec::with_capacity((row * self.height) as usize);
        for y in 0..self.height as usize {
            out.extend_from_slice(&data[y * padded as usize..y * padded as usize + row as usize]);
        }
        Ok(out)
    }
}

/// Maps a MAP_READ buffer and copies its contents out; a buffer that cannot
/// be mapped (its device lost, say) is an error, not wgpu's panic or a hang.
pub fn map_read(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>, RenderError> {
    let scope = super::ErrorScope::push(device);
    let slice = buffer.slice(..);
    let (send, receive) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = send.send(r);
    });
    let polled = device.poll(wgpu::PollType::wait_indefinitely());
    scope.pop()?;
    polled.map_err(|e| RenderError::Gpu(e.to_string()))?;
    // After the wait the callback has run, unless the map never started.
    receive
        .try_recv()
        .map_err(|_| RenderError::Gpu("the readback buffer was not mapped".into()))?
        .map_err(|e| RenderError::Gpu(e.to_string()))?;
    let data = slice
        .get_mapped_range()
        .map_err(|e| RenderError::Gpu(e.to_string()))?
        .to_vec();
    buffer.unmap();
    Ok(data)
}
