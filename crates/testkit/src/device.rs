//! The device of the GPU tests (with the `gpu` feature).

use cellmarch_render::GpuContext;

/// The GPU (lavapipe in CI). Without one the test fails when
/// [`gpu_required`](crate::gpu_required) (as `.ci/run` sets), and is otherwise
/// reported and skipped: `None`.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::from_env() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            no_adapter(&e);
            None
        }
    }
}

/// A device on the adapter of [`gpu`] whose storage bindings hold at most
/// `binding_bytes` (lowered below the adapter's), so that large-field paths
/// run on small fields; `None` as [`gpu`] says.
pub fn gpu_with_binding_size(binding_bytes: u64) -> Option<GpuContext> {
    let choice = match GpuContext::adapter_from_env() {
        Ok(choice) => choice,
        Err(e) => {
            no_adapter(&e);
            return None;
        }
    };
    Some(GpuContext::from_choice_with_binding_size(choice, binding_bytes).expect("a device with lower limits"))
}

/// Fails the test where the GPU is required, else says why it is skipped.
fn no_adapter(e: &dyn std::fmt::Display) {
    assert!(!crate::gpu_required(), "CELLMARCH_REQUIRE_GPU is set: {e}");
    eprintln!("note: no GPU adapter ({e}); install mesa-vulkan-drivers to run this test");
}
