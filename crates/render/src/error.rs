//! The one error type of the render crate.

use std::path::PathBuf;

/// Everything that can go wrong while rendering or writing outputs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No wgpu adapter matched (the caller may render on the CPU instead).
    #[error("no GPU adapter found ({0})")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[cfg(feature = "gpu")]
    #[error("the adapter refused a device: {0}")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// The data does not fit the device.
    #[error("{what} needs {needed} bytes, but the device allows {available} bytes")]
    TooLarge {
        /// What was to be uploaded.
        what: String,
        /// Bytes needed.
        needed: u64,
        /// Bytes the device offers.
        available: u64,
    },
    /// The data does not fit the host's memory (the CPU renderer's cells, or
    /// what is built on the host before an upload): refused before anything
    /// is allocated.
    #[error(
        "{what} needs {} of host memory, but {} are available",
        cellmarch_field::human_bytes(*needed),
        cellmarch_field::human_bytes(*available)
    )]
    HostMemory {
        /// What was to be built.
        what: String,
        /// Bytes needed.
        needed: u64,
        /// Bytes available (`cellmarch_field::available_memory`).
        available: u64,
    },
    /// A camera parameter is wrong.
    #[error("{what}: {message}")]
    BadCamera {
        /// The flag or field.
        what: &'static str,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A setting is out of its range.
    #[error("{what}: {message}")]
    BadSetting {
        /// The flag or field.
        what: &'static str,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The device was lost (destroyed, reset by the driver, or its GPU
    /// removed); its renderers are gone: make a new device and renderer.
    #[cfg(feature = "gpu")]
    #[error("the GPU device was lost ({0}); make a new device and renderer")]
    DeviceLost(String),
    /// The GPU failed while rendering (a validation error, out of memory).
    #[error("the GPU failed: {0}")]
    Gpu(String),
    /// An output file could not be written.
    #[error("{path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}
