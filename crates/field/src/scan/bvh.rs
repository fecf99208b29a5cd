//! A bounding-volume hierarchy over triangles for the two queries the distance
//! fit needs: the distance to the closest triangle, and the generalized winding
//! number (Jacobson et al. 2013) with the far-field dipole approximation of
//! Barill et al. 2018 ("Fast winding numbers for soups and clouds").

use std::f64::consts::PI;

use glam::DVec3;

/// Triangles per leaf.
const LEAF_SIZE: usize = 4;

/// A node is replaced by its far-field expansion when the query is farther than this many
/// node radii from the node's area-weighted centre (Barill et al.'s beta).
const DIPOLE_BETA: f64 = 2.5;

#[derive(Debug, Clone, Copy)]
struct Node {
    min: DVec3,
    max: DVec3,
    /// Area-weighted centroid of the node's triangles.
    centre: DVec3,
    /// Sum of the triangles' area vectors (half the cross products).
    area_normal: DVec3,
    /// Largest distance from `centre` to a vertex of the node.
    radius: f64,
    /// Leaves: first triangle; inner nodes: index of the second child (the first follows the node).
    start: u32,
    /// Triangles in a leaf; 0 for an inner node.
    count: u32,
}

/// The hierarchy, owning a reordered copy of the triangles.
#[derive(Debug, Clone)]
pub struct TriangleBvh {
    nodes: Vec<Node>,
    triangles: Vec<[DVec3; 3]>,
}

impl TriangleBvh {
    /// Builds the hierarchy over `triangles` (indices into `positions`).
    pub fn new(positions: &[DVec3], triangles: &[[u32; 3]]) -> Self {
        let mut tris: Vec<[DVec3; 3]> = triangles
            .iter()
            .map(|t| t.map(|i| positions[i as usize]))
            .filter(|t| t[0].is_finite() && t[1].is_finite() && t[2].is_finite())
            .collect();
        let mut nodes = Vec::with_capacity(2 * tris.len() / LEAF_SIZE + 1);
        if !tris.is_empty() {
            let n = tris.len();
            build(&mut nodes, &mut tris, 0, n);
        }
        Self { nodes, triangles: tris }
    }

    /// Whether there is no triangle.
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The distance from `p` to the closest triangle (infinite with none).
    pub fn distance(&self, p: DVec3) -> f64 {
        self.distance_squared_below(p, f64::INFINITY).sqrt()
    }

    /// The squared distance to the closest triangle, or `bound` if none is closer.
    pub fn distance_squared_below(&self, p: DVec3, bound: f64) -> f64 {
        let mut best = bound;
        if self.nodes.is_empty() {
            return best;
        }
        let mut stack = [0u32; 64];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let node = &self.nodes[stack[top] as usize];
            if box_distance_squared(p, node.min, node.max) >= best {
                continue;
            }
            if node.count > 0 {
                let range = node.start as usize..(node.start + node.count) as usize;
                for t in &self.triangles[range] {
                    best = best.min(point_triangle_distance_squared(p, t));
                }
                continue;
            }
            let (a, b) = (stack[top] + 1, node.start);
            let da = self.box_distance(a, p);
            let db = self.box_distance(b, p);
            // Push the farther child first so the nearer one is visited next.
            let (near, far) = if da <= db { (a, b) } else { (b, a) };
            if top + 2 <= stack.len() {
                stack[top] = far;
                stack[top + 1] = near;
                top += 2;
            }
        }
        best
    }

    fn box_distance(&self, node: u32, p: DVec3) -> f64 {
        let n = &self.nodes[node as usize];
        box_distance_squared(p, n.min, n.max)
    }

    /// The generalized winding number at `p`: 1 inside a closed, outward-facing
    /// mesh, 0 outside, and in between near holes (1/2 on a hole's spanning surface).
    pub fn winding_number(&self, p: DVec3) -> f64 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        self.solid_angle(0, p) / (4.0 * PI)
    }

    fn solid_angle(&self, index: u32, p: DVec3) -> f64 {
        let node = &self.nodes[index as usize];
        let d = node.centre - p;
        let dist2 = d.length_squared();
        if dist2 > (DIPOLE_BETA * node.radius).powi(2) {
            // The dipole (first-order) term of the far-field expansion; its error,
            // about 1 % at this beta, is far below what the 1/2 threshold needs.
            return d.dot(node.area_normal) / (dist2 * dist2.sqrt());
        }
        if node.count > 0 {
            let range = node.start as usize..(node.start + node.count) as usize;
            return self.triangles[range].iter().map(|t| triangle_solid_angle(p, t)).sum();
        }
        self.solid_angle(index + 1, p) + self.solid_angle(node.start, p)
    }
}

/// Builds the subtree of `tris[lo..hi]` and returns its node index.
fn build(nodes: &mut Vec<Node>, tris: &mut [[DVec3; 3]], lo: usize, hi: usize) -> u32 {
    let index = nodes.len() as u32;
    nodes.push(summarize(&tris[lo..hi]));
    if hi - lo <= LEAF_SIZE {
        nodes[index as usize].start = lo as u32;
        nodes[index as usize].count = (hi - lo) as u32;
        return index;
    }
    let centroid = |t: &[DVec3; 3]| (t[0] + t[1] + t[2]) / 3.0;
    let (cmin, cmax) = tris[lo..hi].iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(a, b), t| (a.min(centroid(t)), b.max(centroid(t))),
    );
    let axis = (cmax - cmin).max_position();
    let mid = (lo + hi) / 2;
    tris[lo..hi].select_nth_unstable_by(mid - lo, |a, b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
    build(nodes, tris, lo, mid);
    let second = build(nodes, tris, mid, hi);
    nodes[index as usize].start = second;
    index
}

/// A node's bounds and dipole, without its links.
fn summarize(tris: &[[DVec3; 3]]) -> Node {
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    let mut area_normal = DVec3::ZERO;
    let mut weighted = DVec3::ZERO;
    let mut area = 0.0;
    for t in tris {
        for v in t {
            min = min.min(*v);
            max = max.max(*v);
        }
        let n = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]);
        let a = n.length();
        area_normal += n;
        weighted += a * (t[0] + t[1] + t[2]) / 3.0;
        area += a;
    }
    let centre = if area > 0.0 { weighted / area } else { (min + max) * 0.5 };
    let radius = tris
        .iter()
        .flat_map(|t| t.iter())
        .map(|v| v.distance(centre))
        .fold(0.0, f64::max);
    Node {
        min,
        max,
        centre,
        area_normal,
        radius,
        start: 0,
        count: 0,
    }
}

fn box_distance_squared(p: DVec3, min: DVec3, max: DVec3) -> f64 {
    let d = (min - p).max(p - max).max(DVec3::ZERO);
    d.length_squared()
}

/// The signed solid angle of triangle `t` seen from `p` (Van Oosterom & Strackee 1983):
/// positive when `p` is behind the triangle (on the side its normal points away from).
pub(crate) fn triangle_solid_angle(p: DVec3, t: &[DVec3; 3]) -> f64 {
    let (a, b, c) = (t[0] - p, t[1] - p, t[2] - p);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let det = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    2.0 * det.atan2(den)
}

/// The squared distance from `p` to triangle `t` (Ericson, Real-Time Collision Detection, 5.1.5).
pub(crate) fn point_triangle_distance_squared(p: DVec3, t: &[DVec3; 3]) -> f64 {
    let [a, b, c] = *t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return ap.length_squared();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return bp.length_squared();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + v * ab)).length_squared();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return cp.length_squared();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + w * ac)).length_squared();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + w * (c - b))).length_squared();
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        // A degenerate triangle: its closest point lies on one of its edges.
        return [(a, b), (b, c), (c, a)]
            .iter()
            .map(|&(s, e)| segment_distance_squared(p, s, e))
            .fold(f64::INFINITY, f64::min);
    }
    let v = vb / denom;
    let w = vc / denom;
    (p - (a + ab * v + ac * w)).length_squared()
}

fn segment_distance_squared(p: DVec3, s: DVec3, e: DVec3) -> f64 {
    let d = e - s;
    let len2 = d.length_squared();
    let t = if len2 > 0.0 {
        ((p - s).dot(d) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (s + t * d)).length_squared()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn uv_sphere(r: f64, rings: u32, segments: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let s = crate::Scan::uv_sphere(r, rings, segments);
        (s.positions().to_vec(), s.triangles().to_vec())
    }

    fn brute_distance(p: DVec3, pos: &[DVec3], tris: &[[u32; 3]]) -> f64 {
        tris.iter()
            .map(|t| point_triangle_distance_squared(p, &t.map(|i| pos[i as usize])))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    fn brute_winding(p: DVec3, pos: &[DVec3], tris: &[[u32; 3]]) -> f64 {
        tris.iter()
            .map(|t| triangle_solid_angle(p, &t.map(|i| pos[i as usize])))
            .sum::<f64>()
            / (4.0 * PI)
    }

    proptest! {
        #[test]
        fn closest_distance_equals_brute_force(x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
            let (pos, tris) = uv_sphere(0.8, 12, 16);
            let bvh = TriangleBvh::new(&pos, &tris);
            let p = DVec3::new(x, y, z);
            prop_assert!((bvh.distance(p) - brute_distance(p, &pos, &tris)).abs() < 1e-12);
        }

        #[test]
        fn winding_number_is_close_to_the_exact_sum(x in -1.5..1.5f64, y in -1.5..1.5f64, z in -1.5..1.5f64) {
            let (pos, tris) = uv_sphere(0.8, 24, 32);
            let bvh = TriangleBvh::new(&pos, &tris);
            let p = DVec3::new(x, y, z);
            let exact = brute_winding(p, &pos, &tris);
            prop_assert!((bvh.winding_number(p) - exact).abs() < 0.03, "{} vs {}", bvh.winding_number(p), exact);
        }

        #[test]
        fn point_triangle_distance_is_the_minimum_over_the_triangle(
            px in -2.0..2.0f64, py in -2.0..2.0f64, pz in -2.0..2.0f64,
            t in proptest::array::uniform9(-1.0..1.0f64),
        ) {
            let p = DVec3::new(px, py, pz);
            let tri = [DVec3::new(t[0], t[1], t[2]), DVec3::new(t[3], t[4], t[5]), DVec3::new(t[6], t[7], t[8])];
            let d = point_triangle_distance_squared(p, &tri);
            let mut sampled = f64::INFINITY;
            for i in 0..=40 {
                for j in 0..=40 - i {
                    let (u, v) = (f64::from(i) / 40.0, f64::from(j) / 40.0);
                    let q = tri[0] + u * (tri[1] - tri[0]) + v * (tri[2] - tri[0]);
                    sampled = sampled.min(p.distance_squared(q));
                }
            }
            prop_assert!(d <= sampled + 1e-12);
            let span = (tri[1] - tri[0]).length() + (tri[2] - tri[0]).length();
            prop_assert!(d.sqrt() >= sampled.sqrt() - span / 40.0 - 1e-9);
        }
    }

    #[test]
    fn winding_number_is_one_inside_and_zero_outside() {
        let (pos, tris) = uv_sphere(0.8, 24, 32);
        let bvh = TriangleBvh::new(&pos, &tris);
        let w0 = bvh.winding_number(DVec3::ZERO);
        assert!((w0 - 1.0).abs() < 0.03, "{w0}");
        assert!((bvh.winding_number(DVec3::new(0.5, 0.3, -0.2)) - 1.0).abs() < 0.03);
        assert!(bvh.winding_number(DVec3::new(1.2, 0.0, 0.0)).abs() < 0.01);
        assert!(bvh.winding_number(DVec3::splat(5.0)).abs() < 1e-3);
    }

    #[test]
    fn an_open_hemisphere_is_half_on_its_rim_plane() {
        let (pos, tris) = uv_sphere(1.0, 24, 32);
        // Keep the upper half (y > 0): its mouth is the disc y = 0.
        let upper: Vec<[u32; 3]> = tris
            .into_iter()
            .filter(|t| t.iter().all(|&i| pos[i as usize].y >= -1e-9))
            .collect();
        let bvh = TriangleBvh::new(&pos, &upper);
        let w = bvh.winding_number(DVec3::new(0.1, 0.0, 0.2));
        assert!((w - 0.5).abs() < 0.03, "{w}");
        assert!(bvh.winding_number(DVec3::new(0.0, 0.3, 0.0)) > 0.55);
        assert!(bvh.winding_number(DVec3::new(0.0, -0.3, 0.0)) < 0.45);
    }
}
