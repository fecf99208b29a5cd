// `proposed`, compact layout (after `compact_cells.wgsl`, `cell_poly.wgsl` and
// `proposed_solver.wgsl`): each fragment marches its cell's cube.

// The distance along the ray of the fragment's hit in its cell, or a discard.
fn fragment_hit(in: VsOut) -> f32 {
    let length = begin_fragment(in, vec3<f32>(0.0), vec3<f32>(1.0));
    if length < 0.0 {
        discard;
    }
    let s = segment_hit(length, FACE_OVERLAP_CELLS * min(frame.h.x, min(frame.h.y, frame.h.z)));
    if s < 0.0 {
        discard;
    }
    return s;
}
