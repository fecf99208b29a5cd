//! Files: `.npy` volumes and exports, and the `.cmf` field format.

mod atomic;
mod cmf;
mod npy;

pub use atomic::write_atomically;
pub use cmf::{CMF_MAGIC, CMF_VERSION, load_cmf, save_cmf};
pub use npy::{read_volume_npy, write_active_cells_npy, write_coefficients_npy};
