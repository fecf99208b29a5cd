//! Files: `.npy` volumes and exports, NIfTI, NRRD and OpenVDB volumes, `.obj`
//! and `.ply` scans, and the `.cmf` field format.

mod atomic;
mod cmf;
mod nifti;
mod npy;
mod nrrd;
mod scalar;
mod scan;
mod vdb;
mod volume_file;

pub use atomic::write_atomically;
pub use cmf::{CMF_MAGIC, CMF_VERSION, load_cmf, load_cmf_bytes, save_cmf};
pub use nifti::{read_nifti, read_nifti_bytes};
pub use npy::{
    read_volume_npy, read_volume_npy_bytes, read_volume_npy_padded, write_active_cells_npy, write_coefficients_npy,
};
pub use nrrd::{read_nrrd, read_nrrd_bytes};
pub use scan::{read_obj, read_obj_bytes, read_ply, read_ply_bytes, read_scan};
pub use vdb::{VdbGridSummary, VdbVolume, read_vdb, read_vdb_bytes, read_vdb_grids};
pub use volume_file::{
    DenseVolumeFile, FileSamples, LEVEL_HISTOGRAM_BINS, PlacedVolume, VolumeKind, VolumeMetadata, VoxelFrame,
    bin_counts, default_level, place_samples,
};
