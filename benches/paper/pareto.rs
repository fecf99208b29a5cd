//! The Pareto front of time against error: the settings that no other setting
//! beats on both.

/// Indices of the points (time, error) that no other point is at least as good
/// as on both and better on one, ordered by time.
pub fn front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    let mut out = Vec::new();
    for n in order {
        if points[n].1 < best {
            best = points[n].1;
            out.push(n);
        }
    }
    out
}
