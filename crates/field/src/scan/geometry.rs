//! A scan as read from a file: vertices, optional triangles, optional normals.

use std::collections::HashMap;

use glam::DVec3;

use crate::{FieldError, Grid};

/// Cells of margin between a scan's bounding box and the domain's faces.
pub const SCAN_MARGIN_CELLS: u32 = 4;

/// A triangle mesh or a point cloud, in the file's own units.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    positions: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    normals: Option<Vec<DVec3>>,
}

impl Scan {
    /// A scan from its vertices, triangles (indices into `positions`, counter-clockwise
    /// seen from outside) and optional per-vertex normals (pointing outside).
    pub fn new(
        positions: Vec<DVec3>,
        triangles: Vec<[u32; 3]>,
        normals: Option<Vec<DVec3>>,
    ) -> Result<Self, FieldError> {
        if positions.is_empty() {
            return Err(FieldError::bad_parameter("scan", "no vertices; expected at least one"));
        }
        if let Some(n) = positions.iter().position(|p| !p.is_finite()) {
            return Err(FieldError::bad_parameter(
                "scan",
                format!("vertex {n} is {}; expected finite coordinates", positions[n]),
            ));
        }
        let count = positions.len();
        if let Some((t, tri)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= count))
        {
            return Err(FieldError::bad_parameter(
                "scan",
                format!("face {t} refers to vertex {tri:?} but there are only {count} vertices"),
            ));
        }
        if let Some(n) = normals.as_ref().filter(|n| n.len() != count) {
            return Err(FieldError::bad_parameter(
                "scan",
                format!("{} normals for {count} vertices; expected one per vertex", n.len()),
            ));
        }
        Ok(Self {
            positions,
            triangles,
            normals,
        })
    }

    /// The vertices.
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }

    /// The triangles (empty for a point cloud).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The file's per-vertex normals, if it has them.
    pub fn file_normals(&self) -> Option<&[DVec3]> {
        self.normals.as_deref()
    }

    /// The smallest box holding every vertex.
    pub fn bounding_box(&self) -> (DVec3, DVec3) {
        let init = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        self.positions.iter().fold(init, |(lo, hi), &p| (lo.min(p), hi.max(p)))
    }

    /// The default domain: a cube of `res` cells around the bounding box, with
    /// [`SCAN_MARGIN_CELLS`] cells between the box and each face.
    pub fn domain(&self, res: u32) -> Result<Grid, FieldError> {
        let inner = res.saturating_sub(2 * SCAN_MARGIN_CELLS);
        if inner < 2 {
            return Err(FieldError::bad_parameter(
                "res",
                format!(
                    "{res} cells; a scan needs at least {} (a margin of {SCAN_MARGIN_CELLS} on each side)",
                    2 * SCAN_MARGIN_CELLS + 2
                ),
            ));
        }
        let (lo, hi) = self.bounding_box();
        // A single point or a flat scan still gets a box of positive size.
        let side = (hi - lo)
            .max_element()
            .max(f64::EPSILON * lo.abs().max(hi.abs()).max_element().max(1.0));
        let h = side / f64::from(inner);
        let half = DVec3::splat(h * f64::from(res) * 0.5);
        let centre = (lo + hi) * 0.5;
        Grid::new([res; 3], centre - half, centre + half)
    }

    /// Unit normals per vertex, pointing outside: the file's where it has them,
    /// else area-weighted sums of the faces' normals. A vertex that no face uses
    /// and that has no normal of its own gets a zero vector.
    pub fn vertex_normals(&self) -> Result<Vec<DVec3>, FieldError> {
        if let Some(n) = &self.normals {
            return Ok(n.iter().map(|v| v.normalize_or_zero()).collect());
        }
        if self.triangles.is_empty() {
            return Err(FieldError::bad_parameter(
                "scan",
                "a point cloud without normals: the points fit needs per-vertex normals \
                 (nx, ny, nz in a .ply, vn in an .obj), or faces to compute them from",
            ));
        }
        let mut sum = vec![DVec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            // |cross| is twice the area, so this is the area-weighted normal.
            let n = (b - a).cross(c - a);
            for &i in t {
                sum[i as usize] += n;
            }
        }
        Ok(sum.into_iter().map(DVec3::normalize_or_zero).collect())
    }

    /// The edges that only one triangle uses, with vertices welded by equal
    /// position (so that vertices split by an `.obj`'s texture seams do not count).
    pub fn boundary_edges(&self) -> Vec<[DVec3; 2]> {
        let mut weld: HashMap<[u64; 3], u32> = HashMap::new();
        let id: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let next = weld.len() as u32;
                *weld.entry(p.to_array().map(f64::to_bits)).or_insert(next)
            })
            .collect();
        let mut uses: HashMap<(u32, u32), (u32, [u32; 2])> = HashMap::new();
        for t in &self.triangles {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let (ia, ib) = (id[a as usize], id[b as usize]);
                if ia == ib {
                    continue;
                }
                let entry = uses.entry((ia.min(ib), ia.max(ib))).or_insert((0, [a, b]));
                entry.0 += 1;
            }
        }
        let mut edges: Vec<[DVec3; 2]> = uses
            .into_values()
            .filter(|&(n, _)| n == 1)
            .map(|(_, [a, b])| [self.positions[a as usize], self.positions[b as usize]])
            .collect();
        edges.sort_by(|x, y| {
            x[0].to_array()
                .partial_cmp(&y[0].to_array())
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        edges
    }
}

/// A hole of a mesh: one connected loop (or web) of boundary edges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hole {
    /// Boundary edges around it.
    pub edges: usize,
    /// The corner of its bounding box with the smallest coordinates.
    pub min: DVec3,
    /// The opposite corner.
    pub max: DVec3,
    /// The mean of its edges' midpoints, weighted by length.
    pub centre: DVec3,
    /// The unit normal of its best-fitting plane (Newell's method), oriented along
    /// the loop's edge directions.
    pub normal: DVec3,
}

impl Scan {
    /// The holes: boundary edges grouped into connected loops, largest first.
    pub fn holes(&self) -> Vec<Hole> {
        let edges = self.boundary_edges();
        let mut id: HashMap<[u64; 3], usize> = HashMap::new();
        let mut parent: Vec<usize> = Vec::new();
        let mut vertex = |p: DVec3, parent: &mut Vec<usize>| {
            *id.entry(p.to_array().map(f64::to_bits)).or_insert_with(|| {
                parent.push(parent.len());
                parent.len() - 1
            })
        };
        let ends: Vec<usize> = edges
            .iter()
            .map(|e| {
                let a = vertex(e[0], &mut parent);
                let b = vertex(e[1], &mut parent);
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                parent[ra] = rb;
                a
            })
            .collect();
        let mut holes: HashMap<usize, (Hole, f64, DVec3)> = HashMap::new();
        for (e, &a) in edges.iter().zip(&ends) {
            let r = root(&mut parent, a);
            let (hole, length, newell) = holes.entry(r).or_insert((
                Hole {
                    edges: 0,
                    min: e[0],
                    max: e[0],
                    centre: DVec3::ZERO,
                    normal: DVec3::ZERO,
                },
                0.0,
                DVec3::ZERO,
            ));
            let l = e[0].distance(e[1]);
            hole.edges += 1;
            hole.min = hole.min.min(e[0]).min(e[1]);
            hole.max = hole.max.max(e[0]).max(e[1]);
            hole.centre += l * (e[0] + e[1]) * 0.5;
            *length += l;
            *newell += e[0].cross(e[1]);
        }
        let mut out: Vec<Hole> = holes
            .into_values()
            .map(|(mut h, length, newell)| {
                h.centre /= length.max(f64::MIN_POSITIVE);
                h.normal = newell.normalize_or_zero();
                h
            })
            .collect();
        out.sort_by(|a, b| b.edges.cmp(&a.edges).then(a.centre.x.total_cmp(&b.centre.x)));
        out
    }
}

/// Synthetic scans with known surfaces, for tests and demonstrations.
impl Scan {
    /// A closed, outward-facing UV sphere of radius `r` about the origin (poles on y).
    pub fn uv_sphere(r: f64, rings: u32, segments: u32) -> Scan {
        let (rings, segments) = (rings.max(2), segments.max(3));
        let mut p = vec![DVec3::new(0.0, r, 0.0)];
        for i in 1..rings {
            let theta = std::f64::consts::PI * f64::from(i) / f64::from(rings);
            for j in 0..segments {
                let phi = std::f64::consts::TAU * f64::from(j) / f64::from(segments);
                p.push(r * DVec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin()));
            }
        }
        p.push(DVec3::new(0.0, -r, 0.0));
        let bottom = p.len() as u32 - 1;
        let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
        let mut t = Vec::new();
        for j in 0..segments {
            t.push([0, ring(1, j + 1), ring(1, j)]);
            t.push([bottom, ring(rings - 1, j), ring(rings - 1, j + 1)]);
            for i in 1..rings - 1 {
                t.push([ring(i, j), ring(i, j + 1), ring(i + 1, j)]);
                t.push([ring(i + 1, j), ring(i, j + 1), ring(i + 1, j + 1)]);
            }
        }
        let normals = p.iter().map(|v| v.normalize()).collect();
        Scan {
            positions: p,
            triangles: t,
            normals: Some(normals),
        }
    }

    /// A closed, outward-facing torus about the y axis: ring radius `major`, tube radius `minor`.
    pub fn torus(major: f64, minor: f64, around: u32, tube: u32) -> Scan {
        let (around, tube) = (around.max(3), tube.max(3));
        let mut p = Vec::new();
        let mut n = Vec::new();
        for i in 0..around {
            let phi = std::f64::consts::TAU * f64::from(i) / f64::from(around);
            let radial = DVec3::new(phi.cos(), 0.0, phi.sin());
            for j in 0..tube {
                let theta = std::f64::consts::TAU * f64::from(j) / f64::from(tube);
                let normal = radial * theta.cos() + DVec3::Y * theta.sin();
                p.push(radial * major + normal * minor);
                n.push(normal);
            }
        }
        let at = |i: u32, j: u32| (i % around) * tube + j % tube;
        let mut t = Vec::new();
        for i in 0..around {
            for j in 0..tube {
                t.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
                t.push([at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]);
            }
        }
        Scan {
            positions: p,
            triangles: t,
            normals: Some(n),
        }
    }

    /// The same scan without its faces (a point cloud with the normals it has).
    pub fn without_faces(&self) -> Scan {
        Scan {
            positions: self.positions.clone(),
            triangles: Vec::new(),
            normals: self.normals.clone(),
        }
    }
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> Scan {
        let p = vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z];
        // Counter-clockwise seen from outside.
        let t = vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        Scan::new(p, t, None).unwrap()
    }

    #[test]
    fn face_normals_point_outside() {
        let s = tetrahedron();
        let n = s.vertex_normals().unwrap();
        let centroid = DVec3::splat(0.25);
        for (p, n) in s.positions().iter().zip(&n) {
            assert!((*p - centroid).dot(*n) > 0.0, "{p}: {n}");
            assert!((n.length() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_closed_mesh_has_no_boundary_and_an_open_one_does() {
        let s = tetrahedron();
        assert!(s.boundary_edges().is_empty());
        let open = Scan::new(s.positions().to_vec(), s.triangles()[..3].to_vec(), None).unwrap();
        assert_eq!(open.boundary_edges().len(), 3);
        let holes = open.holes();
        assert_eq!(holes.len(), 1);
        assert_eq!(holes[0].edges, 3);
        // The missing face is (1, 2, 3): its loop lies in the plane x + y + z = 1.
        assert!((holes[0].normal.abs() - DVec3::splat(3f64.sqrt().recip())).length() < 1e-12);
        assert!((holes[0].centre - DVec3::splat(1.0 / 3.0)).length() < 1e-12);
    }

    #[test]
    fn bad_scans_are_refused_with_the_reason() {
        let e = Scan::new(vec![DVec3::ZERO], vec![[0, 0, 1]], None).unwrap_err();
        assert!(e.to_string().contains("face 0"), "{e}");
        let e = Scan::new(vec![DVec3::NAN], vec![], None).unwrap_err();
        assert!(e.to_string().contains("vertex 0"), "{e}");
        let cloud = Scan::new(vec![DVec3::ZERO, DVec3::X], vec![], None).unwrap();
        assert!(cloud.vertex_normals().unwrap_err().to_string().contains("normals"));
    }

    #[test]
    fn synthetic_shapes_are_closed_and_face_outside() {
        for s in [Scan::uv_sphere(0.7, 12, 16), Scan::torus(0.6, 0.25, 24, 12)] {
            assert!(s.boundary_edges().is_empty());
            let faces = Scan::new(s.positions().to_vec(), s.triangles().to_vec(), None).unwrap();
            let computed = faces.vertex_normals().unwrap();
            for (a, b) in computed.iter().zip(s.file_normals().unwrap()) {
                assert!(a.dot(*b) > 0.9, "{a} vs {b}");
            }
        }
    }

    #[test]
    fn domain_is_a_cube_with_a_margin() {
        let s = tetrahedron();
        let g = s.domain(64).unwrap();
        assert_eq!(g.dims, [64; 3]);
        let h = g.h.x;
        assert!((h - 1.0 / 56.0).abs() < 1e-12);
        assert!((g.min.x + 4.0 * h).abs() < 1e-12);
        assert!(s.domain(9).is_err());
    }
}
