//! The renderers of cellmarch: the paper's active-cell marcher and the
//! conventional marcher on wgpu, with a CPU reference. Filled by the render issue;
//! for now it only names the field crate it builds on.

pub use cellmarch_field as field;
