// `exact`'s raster pass (after `compact_cells.wgsl`, `cell_poly.wgsl` and
// `exact_solver.wgsl`): each fragment solves its cell's segment inside the
// cell's surface box.

// Per drawn cell, the box within it where its surface can lie (`SurfaceBox::pack`):
// low corner x, y, z and high x in the bytes of the first word, high y, z in the
// second; in each chunk two words per cell after the cell indices.

// The surface box of draw slot n, cell-local: low corner, high corner.
fn surface_box(n: u32) -> array<vec3<f32>, 2> {
    let at = chunk_of(n);
    let base = CELL_WORDS * frame.cells_per_chunk + id_words() + BOX_WORDS * at.y;
    let a = chunk_word(at.x, base);
    let b = chunk_word(at.x, base + 1u);
    let lo = vec3<f32>(f32(a & 255u), f32((a >> 8u) & 255u), f32((a >> 16u) & 255u));
    let hi = vec3<f32>(f32(a >> 24u), f32(b & 255u), f32((b >> 8u) & 255u));
    return array<vec3<f32>, 2>(lo / 255.0, hi / 255.0);
}

// The cell's surface box, drawn indexed as `vs_main` draws the cube.
@vertex
fn vs_box(@builtin(vertex_index) corner: u32, @builtin(instance_index) instance: u32) -> VsOut {
    let b = surface_box(instance);
    return cell_vertex(instance, corner, b[0], b[1]);
}


// The distance along the fragment's ray to its cell's first crossing, or -1.
// The segment reaches past the surface box by the face overlap and by the
// rounding of the box's inner faces, which lie at a fraction of a cell from the
// eye's cell's integer offset (the cube's faces are exact; see `pixel_span`).
fn exact_hit(in: VsOut) -> f32 {
    let b = surface_box(in.cell);
    let length = begin_fragment(in, b[0], b[1]);
    if length < 0.0 {
        return -1.0;
    }
    let h = min(frame.h.x, min(frame.h.y, frame.h.z));
    let far = abs(cell_rel) + 1.0;
    let box_rounding = 2.4e-7 * max(far.x, max(far.y, far.z));
    let s = segment_hit(length, (FACE_OVERLAP_CELLS + box_rounding) * h);
    return s;
}

// The distance along the ray of the fragment's first root in its cell, or a discard.
fn fragment_hit(in: VsOut) -> f32 {
    let s = exact_hit(in);
    if s < 0.0 {
        discard;
    }
    return s;
}
