//! The wgpu adapter and device, chosen as wgpu's examples choose them.

use std::sync::{Arc, Mutex};

use crate::RenderError;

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
    /// Why the device was lost, once it is.
    lost: Arc<Mutex<Option<String>>>,
}

impl GpuContext {
    /// An adapter from `WGPU_BACKEND` (backends) and `WGPU_ADAPTER_NAME` (a
    /// substring of the name, case-insensitive), else the default adapter, with
    /// Vulkan preferred where no backend is named; then a device with only the
    /// features used and the storage limits raised to what the adapter offers.
    pub fn from_env() -> Result<Self, RenderError> {
        pollster::block_on(Self::from_env_async())
    }

    async fn from_env_async() -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapters = instance.enumerate_adapters(wgpu::Backends::all()).await;
        let adapter = Self::choose_adapter(&adapters)?;
        let (device, queue) = adapter.request_device(&Self::device_descriptor(&adapter)).await?;
        Ok(Self::from_device(device, queue, adapter.get_info()))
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
            max_storage_buffers_per_shader_stage: offered.max_storage_buffers_per_shader_stage.min(8),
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

    /// The largest buffer, in bytes.
    pub fn max_buffer(&self) -> u64 {
        self.device.limits().max_buffer_size
    }
}

impl GpuContext {
    /// The adapter [`Self::from_env`] takes among `adapters`: the one whose
    /// name contains `WGPU_ADAPTER_NAME` where that is set, else the most
    /// capable kind (discrete, integrated, virtual, CPU), Vulkan first. A host
    /// that enumerates adapters itself (eframe's `native_adapter_selector`)
    /// calls this to render on the adapter the command line would.
    pub fn choose_adapter(adapters: &[wgpu::Adapter]) -> Result<wgpu::Adapter, RenderError> {
        let listed = || {
            let names: Vec<String> = adapters
                .iter()
                .map(|a| format!("{} ({:?})", a.get_info().name, a.get_info().backend))
                .collect();
            if names.is_empty() {
                "none".to_string()
            } else {
                names.join(", ")
            }
        };
        if let Ok(wanted) = std::env::var("WGPU_ADAPTER_NAME") {
            let wanted = wanted.to_lowercase();
            return adapters
                .iter()
                .find(|a| a.get_info().name.to_lowercase().contains(&wanted))
                .cloned()
                .ok_or_else(|| {
                    RenderError::NoAdapter(format!(
                        "WGPU_ADAPTER_NAME={wanted} matches none of the adapters: {}",
                        listed()
                    ))
                });
        }
        let rank = |a: &wgpu::Adapter| {
            let info = a.get_info();
            let kind = match info.device_type {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu => 2,
                wgpu::DeviceType::Cpu => 3,
                wgpu::DeviceType::Other => 4,
            };
            (kind, u8::from(info.backend != wgpu::Backend::Vulkan))
        };
        adapters.iter().min_by_key(|a| rank(a)).cloned().ok_or_else(|| {
            let backends = std::env::var("WGPU_BACKEND").unwrap_or_else(|_| "all".into());
            RenderError::NoAdapter(format!("no adapter for WGPU_BACKEND={backends}"))
        })
    }
}
