//! The WGSL of each pass: `shaders/common.wgsl` followed by the pass's own file
//! (and, for the compact layout's two fragment shaders, `compact_cells.wgsl` between).

/// `proposed`, compact layout.
pub const PROPOSED_COMPACT: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/compact_cells.wgsl"),
    include_str!("../../../../shaders/proposed_compact.wgsl")
);
/// `exact` (on the compact layout's cells).
pub const EXACT: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/compact_cells.wgsl"),
    include_str!("../../../../shaders/exact.wgsl")
);
/// `exact` with the fragment-counting entry point `fs_count`.
pub const EXACT_COUNT: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/compact_cells.wgsl"),
    include_str!("../../../../shaders/exact.wgsl"),
    include_str!("../../../../shaders/exact_count.wgsl")
);
/// `proposed`, the paper's layout.
pub const PROPOSED_PAPER: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/proposed_paper.wgsl")
);
/// `conventional`.
pub const CONVENTIONAL: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/conventional.wgsl")
);

/// The active cells' outlines.
pub const CELL_OUTLINES: &str = concat!(
    include_str!("../../../../shaders/common.wgsl"),
    include_str!("../../../../shaders/cell_outlines.wgsl")
);

/// Every shader, by name.
#[cfg(test)]
pub const ALL: [(&str, &str); 6] = [
    ("cell_outlines", CELL_OUTLINES),
    ("proposed_compact", PROPOSED_COMPACT),
    ("exact", EXACT),
    ("exact_count", EXACT_COUNT),
    ("proposed_paper", PROPOSED_PAPER),
    ("conventional", CONVENTIONAL),
];

/// A shader module from WGSL source.
pub fn module(device: &wgpu::Device, name: &str, source: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

#[cfg(test)]
pub mod tests {
    use super::*;

    /// Parses and validates WGSL with naga, as the device would.
    pub fn validated(name: &str, source: &str) -> naga::Module {
        let module =
            naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        module
    }

    #[test]
    fn every_shader_parses_and_validates() {
        for (name, source) in ALL {
            validated(name, source);
        }
    }
}
