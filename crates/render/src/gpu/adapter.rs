//! Which adapters the passes can run on: the target formats they render to,
//! storage buffers in the stages that read them, and the limits they bind.

use super::targets::{COLOR_FORMAT, DEPTH_FORMAT, DISPLAY_FORMAT, NORMAL_FORMAT, Z_FORMAT};
use crate::RenderError;

/// Storage buffers a pass binds in one stage at the least: `conventional`'s
/// four chunks, or the compact layout's cells with the counting pass's two.
pub const MIN_STORAGE_BUFFERS: u32 = 4;

/// An adapter [`crate::GpuContext::adapter_from_env`] took, and the ones it passed over with what they lack.
#[derive(Debug, Clone)]
pub struct AdapterChoice {
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// One line per adapter passed over: its name, backend and what it lacks.
    pub skipped: Vec<String>,
}

/// `adapter`'s name and backend, as notes and statistics show it.
pub fn adapter_label(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?})", info.name, info.backend)
}

/// What the passes need that `adapter` lacks, one phrase each; empty where it has everything.
pub fn missing_capabilities(adapter: &wgpu::Adapter) -> Vec<String> {
    let mut missing = Vec::new();
    let targets = [
        (COLOR_FORMAT, "the colour"),
        (Z_FORMAT, "the depth Z"),
        (NORMAL_FORMAT, "the normals"),
        (DEPTH_FORMAT, "the depth test"),
    ];
    for (format, what) in targets {
        let usages = adapter.get_texture_format_features(format).allowed_usages;
        if !usages.contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
            missing.push(format!("{format:?} is not renderable ({what})"));
        } else if !usages.contains(wgpu::TextureUsages::COPY_SRC) {
            missing.push(format!("{format:?} cannot be read back ({what})"));
        }
    }
    let flags = adapter.get_downlevel_capabilities().flags;
    let needed = [
        (
            wgpu::DownlevelFlags::VERTEX_STORAGE,
            "storage buffers in vertex shaders",
        ),
        (
            wgpu::DownlevelFlags::FRAGMENT_STORAGE,
            "storage buffers in fragment shaders",
        ),
        (
            wgpu::DownlevelFlags::FRAGMENT_WRITABLE_STORAGE,
            "writable storage buffers in fragment shaders",
        ),
        (wgpu::DownlevelFlags::FULL_DRAW_INDEX_UINT32, "32-bit instance indices"),
        (wgpu::DownlevelFlags::COMPUTE_SHADERS, "compute shaders (the traversal)"),
    ];
    missing.extend(
        needed
            .iter()
            .filter(|(flag, _)| !flags.contains(*flag))
            .map(|(_, what)| (*what).to_string()),
    );
    if !flags.contains(wgpu::DownlevelFlags::VIEW_FORMATS) {
        missing.push(format!("{COLOR_FORMAT:?} viewed as {DISPLAY_FORMAT:?}"));
    }
    let storage = adapter.limits().max_storage_buffers_per_shader_stage;
    if storage < MIN_STORAGE_BUFFERS {
        missing.push(format!(
            "{MIN_STORAGE_BUFFERS} storage buffers per shader stage (it has {storage})"
        ));
    }
    missing
}

/// The adapter to render on among `adapters`: of those that have what the
/// passes need ([`missing_capabilities`]), the one whose name contains
/// `WGPU_ADAPTER_NAME` where that is set, else the most capable kind
/// (discrete, integrated, virtual, CPU), Vulkan first.
pub fn choose_adapter(adapters: &[wgpu::Adapter]) -> Result<AdapterChoice, RenderError> {
    let named = named_adapters(adapters)?;
    let mut skipped = Vec::new();
    let usable: Vec<&wgpu::Adapter> = named
        .into_iter()
        .filter(|a| {
            let missing = missing_capabilities(a);
            if !missing.is_empty() {
                skipped.push(format!(
                    "adapter {} skipped: {}",
                    adapter_label(&a.get_info()),
                    missing.join(", ")
                ));
            }
            missing.is_empty()
        })
        .collect();
    match usable.into_iter().min_by_key(|a| rank(&a.get_info())) {
        Some(adapter) => Ok(AdapterChoice {
            adapter: adapter.clone(),
            skipped,
        }),
        None if skipped.is_empty() => {
            let backends = std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "all".into());
            Err(RenderError::NoAdapter(format!(
                "no adapter for WGPU_BACKEND={backends}"
            )))
        }
        None => Err(RenderError::NoAdapter(format!(
            "no adapter can run the passes: {}",
            skipped.join("; ")
        ))),
    }
}

/// The adapter a window's painting takes: [`crate::GpuContext::choose_adapter`]'s where one can
/// run the passes, else the most capable one of any kind (a host then draws
/// cellmarch's frames on the CPU).
pub fn choose_display_adapter(adapters: &[wgpu::Adapter]) -> Result<wgpu::Adapter, RenderError> {
    match choose_adapter(adapters) {
        Ok(choice) => Ok(choice.adapter),
        Err(e) => named_adapters(adapters)?
            .into_iter()
            .min_by_key(|a| rank(&a.get_info()))
            .cloned()
            .ok_or(e),
    }
}

/// `adapters` whose name contains `WGPU_ADAPTER_NAME` (case-insensitive), all where it is unset.
fn named_adapters(adapters: &[wgpu::Adapter]) -> Result<Vec<&wgpu::Adapter>, RenderError> {
    let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") else {
        return Ok(adapters.iter().collect());
    };
    let wanted = wanted.to_lowercase();
    let named: Vec<&wgpu::Adapter> = adapters
        .iter()
        .filter(|a| a.get_info().name.to_lowercase().contains(&wanted))
        .collect();
    if named.is_empty() {
        let listed: Vec<String> = adapters.iter().map(|a| adapter_label(&a.get_info())).collect();
        let listed = if listed.is_empty() {
            "none".into()
        } else {
            listed.join(", ")
        };
        return Err(RenderError::NoAdapter(format!(
            "WGPU_ADAPTER_NAME={wanted} matches none of the adapters: {listed}"
        )));
    }
    Ok(named)
}

/// Lower is preferred: the kind of device, then Vulkan before other backends.
fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    (kind, u8::from(info.backend != wgpu::Backend::Vulkan))
}

/// Whether `info` is a software rasterizer (lavapipe, llvmpipe, WARP, SwiftShader).
pub fn is_software(info: &wgpu::AdapterInfo) -> bool {
    info.device_type == wgpu::DeviceType::Cpu
}
