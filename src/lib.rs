//! cellmarch: direct rendering of implicit surfaces f(x) = 0 where f is a
//! uniform tri-quadratic B-spline, after Ren & Nakata (CMES 2024).
//!
//! This root crate re-exports the library crates:
//! - [`field`]: fitting, per-cell polynomials, active-cell search, files;
//! - [`render`]: the renderers.
//!
//! Features: `gpu` (default) builds the wgpu renderers; without it
//! (`default-features = false`) the crate has no wgpu and renders on the CPU.
//! No feature pulls in a GUI toolkit.
//!
//! # Tutorial
//!
//! A field, its active cells, and a frame with depth, on the CPU (no device
//! needed; the GPU path below is the same with a [`render::GpuRenderer`]):
//!
//! ```
//! use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
//! use cellmarch::render::{Camera, RenderSettings, SparseCells, render_sparse};
//!
//! // Fit a built-in scene (or fit_volume, fit_closure, fit_scan, io::load_cmf).
//! let spline = fit_scene(Scene::HoleySphere, 32, &NoProgress).unwrap();
//! let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
//! let g = spline.grid();
//! let camera = Camera::framing(g.min, g.max(), 64, 64);
//! let frame = render_sparse(&SparseCells::new(&active).unwrap(), &camera, &RenderSettings::default());
//! assert!(frame.hit_count() > 0);
//! // frame.write_png(path), frame.write_depth_exr(path); frame.depth is view-axis Z.
//! ```
//!
//! Headless on the GPU, on a device cellmarch makes (or the host's, wrapped
//! by [`render::GpuContext::from_device`]):
//!
//! ```no_run
//! # #[cfg(feature = "gpu")] {
//! # use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
//! use cellmarch::render::{Camera, GpuContext, GpuRenderer, RenderSettings};
//! # let spline = fit_scene(Scene::HoleySphere, 32, &NoProgress).unwrap();
//! # let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
//! # let g = spline.grid();
//! # let camera = Camera::framing(g.min, g.max(), 256, 256);
//! let gpu = GpuContext::from_env()?;
//! let mut renderer = GpuRenderer::new(&gpu, &spline, &active, RenderSettings::default(), &camera)?;
//! let (frame, timing) = renderer.render(&camera, 1)?;
//! # }
//! # Ok::<(), cellmarch::render::RenderError>(())
//! ```
//!
//! Into a host's own render pass, sharing its depth buffer with the host's
//! meshes: the camera comes from the host's matrices, and
//! [`render::DepthMode::Hit`] writes the depth of the surface itself, so that
//! the meshes and the surface hide each other correctly (the paper's
//! [`render::DepthMode::Face`] is faster but orders the cells only among
//! themselves; `docs/benchmarks.md` says what each costs):
//!
//! ```no_run
//! # #[cfg(feature = "gpu")] {
//! # use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
//! use cellmarch::render::{Camera, DepthMode, GpuContext, GpuRenderer, HostTarget, RenderSettings};
//! # let spline = fit_scene(Scene::HoleySphere, 32, &NoProgress).unwrap();
//! # let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
//! # let gpu = GpuContext::from_env()?;
//! # let (view, projection) = (glam::DMat4::IDENTITY, glam::DMat4::IDENTITY);
//! # let mut encoder = gpu.device.create_command_encoder(&Default::default());
//! # let (color_view, depth_view): (wgpu::TextureView, wgpu::TextureView) = todo!();
//! let camera = Camera::from_matrices(view, projection, 800, 600)?;
//! let settings = RenderSettings { depth: DepthMode::Hit, ..RenderSettings::default() };
//! let mut renderer = GpuRenderer::new(&gpu, &spline, &active, settings, &camera)?;
//! let drawing = renderer.host_drawing(HostTarget::new(wgpu::TextureFormat::Bgra8UnormSrgb))?;
//! // Each frame: the camera, then the draw inside the host's pass.
//! renderer.prepare(&camera)?;
//! let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
//!     // ... the host's colour attachment and its Depth32Float depth attachment ...
//! #   label: None, color_attachments: &[], depth_stencil_attachment: None,
//! #   timestamp_writes: None, occlusion_query_set: None, multiview_mask: None,
//! });
//! // host_meshes.draw(&mut pass);
//! renderer.draw_into(&drawing, &mut pass);
//! # }
//! # Ok::<(), cellmarch::render::RenderError>(())
//! ```
//!
//! `examples/headless.rs`, `examples/fit_scan.rs` and `examples/embed.rs` (a
//! winit window, `--features embed-example`) are these paths whole.

pub use cellmarch_field as field;
pub use cellmarch_render as render;
