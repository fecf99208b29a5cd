//! Files: `.npy` volumes and exports, `.obj` and `.ply` scans, and the `.cmf` field format.

mod atomic;
mod cmf;
mod npy;
mod scan;

pub use atomic::write_atomically;
pub use cmf::{CMF_MAGIC, CMF_VERSION, load_cmf, load_cmf_bytes, save_cmf};
pub use npy::{
    read_volume_npy, read_volume_npy_bytes, read_volume_npy_padded, write_active_cells_npy, write_coefficients_npy,
};
pub use scan::{read_obj, read_obj_bytes, read_ply, read_ply_bytes, read_scan};
