// `proposed`'s segment solver, shared by its raster pass (`proposed_compact.wgsl`)
// and the traversal. Along a cell's segment the cell's polynomial is a polynomial of degree
// at most 6 in s: it is sampled at 7 points once, and the march then evaluates
// that univariate polynomial (Newton form) instead of the 27-term tensor.

// Newton coefficients of the segment's polynomial in y = 6 (s - newton_start) /
// length (nodes y = 0..6).
var<private> newton_lo: vec4<f32>;
var<private> newton_hi: vec3<f32>;
var<private> to_y: f32;
var<private> newton_start: f32;

// The nodes span [start, start + length]: every sample the march takes lies
// among them (an interpolant of degree 6 extrapolated far past its nodes, as
// to a face's overlap from a sliver of a cell, is no longer the polynomial).
fn setup_segment(start: f32, length: f32) {
    let v0 = tensor_at(start);
    let v1 = tensor_at(start + length / 6.0);
    let v2 = tensor_at(start + length / 3.0);
    let v3 = tensor_at(start + length * 0.5);
    let v4 = tensor_at(start + length * (2.0 / 3.0));
    let v5 = tensor_at(start + length * (5.0 / 6.0));
    let v6 = tensor_at(start + length);
    // Forward differences at node 0, divided by k!.
    let d1 = array<f32, 6>(v1 - v0, v2 - v1, v3 - v2, v4 - v3, v5 - v4, v6 - v5);
    let d2 = array<f32, 5>(d1[1] - d1[0], d1[2] - d1[1], d1[3] - d1[2], d1[4] - d1[3], d1[5] - d1[4]);
    let d3 = array<f32, 4>(d2[1] - d2[0], d2[2] - d2[1], d2[3] - d2[2], d2[4] - d2[3]);
    let d4 = array<f32, 3>(d3[1] - d3[0], d3[2] - d3[1], d3[3] - d3[2]);
    let d5 = array<f32, 2>(d4[1] - d4[0], d4[2] - d4[1]);
    let d6 = d5[1] - d5[0];
    newton_lo = vec4<f32>(v0, d1[0], d2[0] / 2.0, d3[0] / 6.0);
    newton_hi = vec3<f32>(d4[0] / 24.0, d5[0] / 120.0, d6 / 720.0);
    to_y = 6.0 / max(length, 1e-30);
    newton_start = start;
    // Whether the polynomial can change sign on the nodes' span: its Bernstein
    // coefficients bound it, up to their rounding (the map's rows sum to less
    // than 90 in magnitude: 90 ulps, well within 1e-5 of the values).
    let range = sampled_range(v0, v1, v2, v3, v4, v5, v6);
    let slack = 1e-5 * max(max(max(abs(v0), abs(v1)), max(abs(v2), abs(v3))), max(max(abs(v4), abs(v5)), abs(v6)));
    may_cross = range.x <= slack && range.y >= -slack;
}

// Whether the segment's polynomial may change sign (set by `setup_segment`):
// where it cannot, no sample of the march can cross from below zero.
var<private> may_cross: bool;

fn field_at(s: f32) -> f32 {
    let y = (s - newton_start) * to_y;
    var r = newton_hi.y + (y - 5.0) * newton_hi.z;
    r = newton_hi.x + (y - 4.0) * r;
    r = newton_lo.w + (y - 3.0) * r;
    r = newton_lo.z + (y - 2.0) * r;
    r = newton_lo.y + (y - 1.0) * r;
    return newton_lo.x + y * r;
}

// The distance from the segment's start of the march's hit on [0, length],
// with one more sample pair `overlap` past each end (`march_cell`), or -1.
fn segment_hit(length: f32, overlap: f32) -> f32 {
    setup_segment(-overlap, length + 2.0 * overlap);
    if !may_cross {
        work += 7.0;
        return -1.0;
    }
    return march_cell(length, overlap);
}
