//! Which renderer draws: the GPU on a hardware adapter, the CPU sparse
//! traversal where the only adapter is a software rasterizer (it is faster
//! there for every method), or what the caller insists on.

#[cfg(feature = "gpu")]
use crate::GpuContext;
use crate::RenderError;

/// Where frames are drawn, as asked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum RendererKind {
    /// The GPU on a hardware adapter (discrete, integrated, virtual); the CPU
    /// where the only usable adapter is a software rasterizer, where none can
    /// run the passes, and where the device refuses the field as too large.
    #[default]
    Auto,
    /// The GPU, or a clear error where it cannot run.
    Gpu,
    /// The CPU renderers.
    Cpu,
}

/// The renderer taken, and why.
#[derive(Debug)]
pub struct RendererChoice {
    /// The device to draw on; `None`: the CPU.
    #[cfg(feature = "gpu")]
    pub gpu: Option<GpuContext>,
    /// Why this renderer: one sentence, for a note line.
    pub reason: String,
    /// Adapters passed over, each with what it lacks.
    pub skipped: Vec<String>,
}

impl RendererChoice {
    /// The CPU, for `reason`.
    pub fn cpu(reason: impl Into<String>, skipped: Vec<String>) -> Self {
        Self {
            #[cfg(feature = "gpu")]
            gpu: None,
            reason: reason.into(),
            skipped,
        }
    }

    /// Whether the CPU draws.
    pub fn on_cpu(&self) -> bool {
        #[cfg(feature = "gpu")]
        return self.gpu.is_none();
        #[cfg(not(feature = "gpu"))]
        true
    }
}

/// The renderer for `kind` on this machine (`WGPU_BACKEND` and
/// `WGPU_ADAPTER_NAME` narrow the adapters). `gpu_only` names a setting that
/// only the GPU draws: `Auto` then takes a software adapter too.
/// [`RendererKind::Gpu`] fails where no adapter can run the passes.
pub fn choose_renderer(kind: RendererKind, gpu_only: Option<&str>) -> Result<RendererChoice, RenderError> {
    match kind {
        RendererKind::Cpu => Ok(RendererChoice::cpu("the CPU was asked for", Vec::new())),
        #[cfg(feature = "gpu")]
        RendererKind::Gpu => {
            let ctx = GpuContext::from_env()?;
            let reason = format!("the GPU was asked for: {}", crate::gpu::adapter_label(&ctx.adapter));
            let skipped = ctx.skipped.clone();
            Ok(RendererChoice {
                gpu: Some(ctx),
                reason,
                skipped,
            })
        }
        #[cfg(not(feature = "gpu"))]
        RendererKind::Gpu => Err(RenderError::NoAdapter(
            "this build has no GPU renderer (the `gpu` feature is off)".into(),
        )),
        RendererKind::Auto => Ok(choose_auto(gpu_only)),
    }
}

#[cfg(not(feature = "gpu"))]
fn choose_auto(_gpu_only: Option<&str>) -> RendererChoice {
    RendererChoice::cpu("this build has no GPU renderer", Vec::new())
}

#[cfg(feature = "gpu")]
fn choose_auto(gpu_only: Option<&str>) -> RendererChoice {
    use crate::gpu::{adapter_label, is_software};
    let choice = match GpuContext::adapter_from_env() {
        Ok(choice) => choice,
        Err(e) => return RendererChoice::cpu(format!("{e}"), Vec::new()),
    };
    let info = choice.adapter.get_info();
    let label = adapter_label(&info);
    let reason = match (is_software(&info), gpu_only) {
        (true, None) => {
            return RendererChoice::cpu(
                format!(
                    "the best usable adapter, {label}, is a software rasterizer, on which the CPU renderer is faster"
                ),
                choice.skipped,
            );
        }
        (true, Some(setting)) => format!("{setting} is drawn on the GPU only: {label}, a software rasterizer"),
        (false, _) => format!("{label} is a {:?} adapter", info.device_type),
    };
    let skipped = choice.skipped.clone();
    match GpuContext::from_choice(choice) {
        Ok(ctx) => RendererChoice {
            gpu: Some(ctx),
            reason,
            skipped,
        },
        Err(e) => RendererChoice::cpu(format!("{label} gave no device ({e})"), skipped),
    }
}
