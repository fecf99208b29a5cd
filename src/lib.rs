//! cellmarch: direct rendering of implicit surfaces f(x) = 0 where f is a
//! uniform tri-quadratic B-spline, after Ren & Nakata (CMES 2024).
//!
//! This root crate re-exports the library crates:
//! - [`field`]: fitting, per-cell polynomials, active-cell search, files;
//! - [`render`]: the renderers.

pub use cellmarch_field as field;
pub use cellmarch_render as render;
