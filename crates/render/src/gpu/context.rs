//! The wgpu adapter and device, chosen as wgpu's examples choose them.

use std::sync::{Arc, Mutex};

use super::adapter::AdapterChoice;
use crate::RenderError;

/// Storage buffers per shader stage asked of a device at most: the compact
/// layout splits large fields over as many bindings as the device allows.
pub const MAX_STORAGE_BUFFERS: u32 = 32;

/// A device and queue, and what the renderer needs to know of the adapter.
#[derive(Debug, Clone)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's name, driver and backend.
    pub adapter: wgpu::AdapterInfo,
    /// Whether render passes can write timestamps.
    pub timestamps: bool,
    /// The adapters passed over for this one, each with what it lacks (empty
    /// for a device the host made).
    pub skipped: Vec<String>,
    /// Why the device was lost, once it is.
    lost: Arc<Mutex<Option<String>>>,
}

impl GpuContext {
    /// An adapter from `WGPU_BACKEND` (backends) and `WGPU_ADAPTER_NAME` (a
    /// substring of the name, case-insensitive) among those that can run the
    /// passes, else the most capable kind, with Vulkan preferred; then a device
    /// with only the features used and the storage limits raised to what the
    /// adapter offers.
    pub fn from_env() -> Result<Self, RenderError> {
        Self::from_choice(Self::adapter_from_env()?)
    }

    /// The adapter [`Self::from_env`] would open, without opening it: the
    /// adapters of `WGPU_BACKEND` that can run the passes, by `WGPU_ADAPTER_NAME`
    /// or rank, with the ones passed over.
    pub fn adapter_from_env() -> Result<AdapterChoice, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        super::adapter::choose_adapter(&adapters)
    }

    /// A device on `choice`'s adapter (see [`Self::device_descriptor`]); its
    /// `skipped` lines become [`Self::skipped`].
    pub fn from_choice(choice: AdapterChoice) -> Result<Self, RenderError> {
        Self::open(choice, None)
    }

    /// As [`Self::from_choice`], with storage bindings of at most
    /// `binding_bytes` (below the adapter's): the paths of fields over one
    /// binding, tried on small fields.
    pub fn from_choice_with_binding_size(choice: AdapterChoice, binding_bytes: u64) -> Result<Self, RenderError> {
        Self::open(choice, Some(binding_bytes))
    }

    fn open(choice: AdapterChoice, binding_bytes: Option<u64>) -> Result<Self, RenderError> {
        let adapter = &choice.adapter;
        let mut descriptor = Self::device_descriptor(adapter);
        if let Some(bytes) = binding_bytes {
            descriptor.required_limits.max_storage_buffer_binding_size = bytes;
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&descriptor))?;
        let mut ctx = Self::from_device(device, queue, adapter.get_info());
        ctx.skipped = choice.skipped;
        Ok(ctx)
    }

    /// What cellmarch asks of a device on `adapter`: timestamp queries where
    /// offered, and the storage limits raised to what the adapter offers. A host
    /// that makes its own device (eframe's `device_descriptor`, for one) passes
    /// this, then wraps the device with [`Self::from_device`].
    pub fn device_descriptor(adapter: &wgpu::Adapter) -> wgpu::DeviceDescriptor<'static> {
        let offered = adapter.limits();
        let required_limits = wgpu::Limits {
            max_storage_buffer_binding_size: offered.max_storage_buffer_binding_size,
            max_buffer_size: offered.max_buffer_size,
            max_storage_buffers_per_shader_stage: offered.max_storage_buffers_per_shader_stage.min(MAX_STORAGE_BUFFERS),
            ..wgpu::Limits::downlevel_defaults().using_resolution(offered)
        };
        let required_features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        wgpu::DeviceDescriptor {
            label: Some("cellmarch"),
            required_features,
            required_limits,
            ..Default::default()
        }
    }

    /// Wraps a device that the host made (see [`Self::device_descriptor`]):
    /// cellmarch uses what it has, and refuses a field beyond its limits with
    /// [`RenderError::TooLarge`]. It sets the device's lost callback (replacing
    /// any other) to report a lost device as [`RenderError::DeviceLost`].
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, adapter: wgpu::AdapterInfo) -> Self {
        let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let lost = Arc::new(Mutex::new(None));
        let record = Arc::clone(&lost);
        device.set_device_lost_callback(move |reason, message| {
            *record.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{reason:?}: {message}"));
        });
        Self {
            device,
            queue,
            adapter,
            timestamps,
            skipped: Vec::new(),
            lost,
        }
    }

    /// Why the device was lost, if it was (its lost callback, which
    /// [`Self::from_device`] installs, has run).
    pub fn lost(&self) -> Option<String> {
        self.lost.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// [`RenderError::DeviceLost`] once the device is lost.
    pub(crate) fn check_alive(&self) -> Result<(), RenderError> {
        match self.lost() {
            Some(why) => Err(RenderError::DeviceLost(why)),
            None => Ok(()),
        }
    }

    /// `result`, with a failure on a lost device reported as [`RenderError::DeviceLost`].
    pub(crate) fn blame_loss<T>(&self, result: Result<T, RenderError>) -> Result<T, RenderError> {
        match (result, self.lost()) {
            (Err(_), Some(why)) => Err(RenderError::DeviceLost(why)),
            (result, _) => result,
        }
    }

    /// The largest storage binding, in bytes.
    pub fn max_binding(&self) -> u64 {
        self.device.limits().max_storage_buffer_binding_size
    }

    /// Storage buffers one shader stage may bind.
    pub fn max_storage_buffers(&self) -> u32 {
        self.device.limits().max_storage_buffers_per_shader_stage
    }

    /// The largest buffer, in bytes.
    pub fn max_buffer(&self) -> u64 {
        self.device.limits().max_buffer_size
    }
}

impl GpuContext {
    /// The adapter [`Self::from_env`] takes among `adapters`: of those with
    /// nothing [`crate::missing_capabilities`], the one `WGPU_ADAPTER_NAME`
    /// names, else the most capable kind, Vulkan first. A host that enumerates adapters itself (eframe's
    /// `native_adapter_selector`) calls this to render on the adapter the
    /// command line would.
    pub fn choose_adapter(adapters: &[wgpu::Adapter]) -> Result<wgpu::Adapter, RenderError> {
        super::adapter::choose_adapter(adapters).map(|c| c.adapter)
    }
}
