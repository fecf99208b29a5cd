//! What `cellmarch info` says about a volume file: the file's own metadata.

use cellmarch_field::io::VolumeKind;
use serde::Serialize;

use crate::input::VolumeSource;

/// A volume file's metadata as `info` reports it.
#[derive(Debug, Serialize)]
pub struct SourceReport {
    format: &'static str,
    datatype: String,
    dims: [u32; 3],
    voxel_size: [f64; 3],
    /// The centre of voxel (0, 0, 0) in the file's coordinates.
    origin: [f64; 3],
    /// The step along each index axis in the file's coordinates.
    axes: [[f64; 3]; 3],
    value_range: [f64; 2],
    kind: &'static str,
    /// The level drawn and where it came from.
    level: f64,
    level_from: &'static str,
    details: Vec<(String, String)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    note: Option<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    grids: Vec<GridReport>,
}

/// One grid of an OpenVDB file.
#[derive(Debug, Serialize)]
struct GridReport {
    name: String,
    class: String,
    value_type: String,
    active_voxels: Option<i64>,
}

impl SourceReport {
    /// The report of `source`, drawn at `level` (`asked`: given by `--iso`).
    pub fn of(source: &VolumeSource, level: f64, asked: bool) -> Self {
        let m = &source.metadata;
        let kind = match m.kind {
            VolumeKind::SignedDistance => "signed distance",
            VolumeKind::Intensity => "intensity",
        };
        let level_from = match (asked, m.kind) {
            (true, _) => "--iso",
            (false, VolumeKind::SignedDistance) => "the signed distance's zero",
            (false, VolumeKind::Intensity) => "Otsu's threshold of the samples",
        };
        Self {
            format: m.format,
            datatype: m.datatype.clone(),
            dims: m.dims,
            voxel_size: m.frame.spacing(),
            origin: m.frame.origin.to_array(),
            axes: m.frame.axes.map(|a| a.to_array()),
            value_range: m.value_range,
            kind,
            level,
            level_from,
            details: m.details.clone(),
            note: source.note.clone(),
            grids: source
                .grids
                .iter()
                .map(|g| GridReport {
                    name: g.name.clone(),
                    class: g.class.clone(),
                    value_type: g.value_type.clone(),
                    active_voxels: g.active_voxels,
                })
                .collect(),
        }
    }

    /// The report as lines of text.
    pub fn print(&self) -> std::io::Result<()> {
        let v = |a: [f64; 3]| format!("{}, {}, {}", a[0], a[1], a[2]);
        say!(
            "source        {} {} ({}), {} x {} x {} voxels",
            self.format,
            self.datatype,
            self.kind,
            self.dims[0],
            self.dims[1],
            self.dims[2]
        )?;
        say!("voxel size    {}", v(self.voxel_size))?;
        say!("voxel origin  {} (the centre of voxel 0, 0, 0)", v(self.origin))?;
        say!(
            "voxel axes    ({}) ({}) ({})",
            v(self.axes[0]),
            v(self.axes[1]),
            v(self.axes[2])
        )?;
        say!("values        {} .. {}", self.value_range[0], self.value_range[1])?;
        say!("level         {} ({})", self.level, self.level_from)?;
        for (name, value) in &self.details {
            say!("  {name}: {value}")?;
        }
        for g in &self.grids {
            let voxels = g.active_voxels.map_or("?".to_string(), |n| n.to_string());
            say!(
                "  grid '{}': {}, {}, {voxels} active voxels",
                g.name,
                g.class,
                g.value_type
            )?;
        }
        match &self.note {
            Some(note) => say!("note          {note}"),
            None => Ok(()),
        }
    }
}
