// `proposed`, compact layout (after `compact_cells.wgsl`).
// Along the fragment's segment the cell's polynomial is a polynomial of degree
// at most 6 in s: it is sampled at 7 points once, and the march then evaluates
// that univariate polynomial (Newton form) instead of the 27-term tensor.

// Newton coefficients of the segment's polynomial in y = 6 s / length (nodes y = 0..6).
var<private> newton_lo: vec4<f32>;
var<private> newton_hi: vec3<f32>;
var<private> to_y: f32;

fn setup_segment(length: f32) {
    let v0 = tensor_at(0.0);
    let v1 = tensor_at(length / 6.0);
    let v2 = tensor_at(length / 3.0);
    let v3 = tensor_at(length * 0.5);
    let v4 = tensor_at(length * (2.0 / 3.0));
    let v5 = tensor_at(length * (5.0 / 6.0));
    let v6 = tensor_at(length);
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
}

fn field_at(s: f32) -> f32 {
    let y = s * to_y;
    var r = newton_hi.y + (y - 5.0) * newton_hi.z;
    r = newton_hi.x + (y - 4.0) * r;
    r = newton_lo.w + (y - 3.0) * r;
    r = newton_lo.z + (y - 2.0) * r;
    r = newton_lo.y + (y - 1.0) * r;
    return newton_lo.x + y * r;
}

// The distance along the ray of the fragment's hit in its cell, or a discard.
fn fragment_hit(in: VsOut) -> f32 {
    let length = begin_fragment(in, vec3<f32>(0.0), vec3<f32>(1.0));
    if length < 0.0 {
        discard;
    }
    setup_segment(length);
    let s = march_cell(length, FACE_OVERLAP_CELLS * min(frame.h.x, min(frame.h.y, frame.h.z)));
    if s < 0.0 {
        discard;
    }
    return s;
}
