// The compact layout's cells, shared by `proposed_compact.wgsl` and `exact.wgsl`:
// the cube of each active cell (or for `exact` its surface box) is made from the
// vertex and instance index, and the fragment loads its cell's 27 Bernstein values.

// The active cells lie in draw order in one or more storage buffers ("chunks",
// `chunk0`, `chunk1`, ..., declared with `chunk_word` before this file by
// `shaders::compact_chunks`), `frame.cells_per_chunk` cells each. Chunk k holds the
// cells k * per .. (k + 1) * per, at their local slot m: the 27 Bernstein values
// at words 27 m .. 27 m + 26 (f32 bits), then from word 27 per the cells'
// indices (`frame.index_bits` bits each: linear indices packed in 24 bits, 4 cells
// per 3 words, on grids of up to 2^24 cells; one word each up to 2^32 cells;
// else (i, j, k) in two words); `exact.wgsl` reads the surface boxes after them.

// The chunk of draw slot n, and n's slot within it.
fn chunk_of(n: u32) -> vec2<u32> {
    let per = frame.cells_per_chunk;
    return vec2<u32>(n / per, n % per);
}

// Words of a chunk's cell indices: 24 bits each, one word each, or two words
// each (x | y << 16, then z) on grids of more than 2^32 cells.
fn id_words() -> u32 {
    let per = frame.cells_per_chunk;
    if frame.index_bits == INDEX_BITS_IJK {
        return 2u * per;
    }
    if frame.index_bits == INDEX_BITS_WORD {
        return per;
    }
    return (per * 3u + 3u) / 4u;
}

// The cell (i, j, k) of draw slot n.
fn cell_of_slot(n: u32) -> vec3<u32> {
    let at = chunk_of(n);
    let base = CELL_WORDS * frame.cells_per_chunk;
    if frame.index_bits == INDEX_BITS_IJK {
        let xy = chunk_word(at.x, base + 2u * at.y);
        return vec3<u32>(xy & 0xffffu, xy >> 16u, chunk_word(at.x, base + 2u * at.y + 1u));
    }
    if frame.index_bits == INDEX_BITS_WORD {
        return cell_of_index(chunk_word(at.x, base + at.y));
    }
    let bit = at.y * INDEX_BITS_PACKED;
    let word = base + bit / 32u;
    let shift = bit % 32u;
    var v = chunk_word(at.x, word) >> shift;
    if shift > 8u {
        v = v | (chunk_word(at.x, word + 1u) << (32u - shift));
    }
    return cell_of_index(v & ((1u << INDEX_BITS_PACKED) - 1u));
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
    @location(1) @interpolate(flat) cell: u32,
    @location(2) @interpolate(flat) cell_ijk: vec3<u32>,
};

// The box is drawn this many pixels larger on each side than it is, so that the
// rasterizer's snapping of vertices to its sub-pixel grid (at least 1/16 pixel)
// cannot drop a pixel whose ray passes just inside the box's silhouette; the
// fragment then clips its ray to the true box (`begin_fragment`).
const DILATION_PIXELS: f32 = 0.0625;

// The world length of `pixels` pixels at the view depth of the point p.
fn pixel_length(p: vec3<f32>, pixels: f32) -> f32 {
    let clip = frame.view_proj * vec4<f32>(p, 1.0);
    // Row 0 of view_proj is the projection's x scale times the view's unit right axis.
    let vp = frame.view_proj;
    let x_scale = length(vec3<f32>(vp[0].x, vp[1].x, vp[2].x));
    return pixels * 2.0 * max(clip.w, 0.0) / (x_scale * f32(frame.image_width));
}

// Corner `corner` (bits x = 1, y = 2, z = 4) of the box lo..hi (cell-local) of
// the cell of draw slot `instance`, moved out by `DILATION_PIXELS`.
fn cell_vertex(instance: u32, corner: u32, lo: vec3<f32>, hi: vec3<f32>) -> VsOut {
    let ijk = cell_of_slot(instance);
    let bits = vec3<f32>(f32(corner & 1u), f32((corner >> 1u) & 1u), f32((corner >> 2u) & 1u));
    let cell = vec3<f32>(ijk);
    let margin = pixel_length((cell + 0.5 * (lo + hi)) * frame.h, DILATION_PIXELS);
    let p = (cell + mix(lo, hi, bits)) * frame.h + (2.0 * bits - 1.0) * margin;
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(p, 1.0);
    out.position = p;
    out.cell = instance;
    out.cell_ijk = ijk;
    return out;
}

// The cell's cube, drawn indexed: the index is the corner (8 vertices shaded per cube).
@vertex
fn vs_main(@builtin(vertex_index) corner: u32, @builtin(instance_index) instance: u32) -> VsOut {
    return cell_vertex(instance, corner, vec3<f32>(0.0), vec3<f32>(1.0));
}

// The cell's cube as 36 vertices without an index buffer (the raster floor's comparison).
@vertex
fn vs_cube36(@builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> VsOut {
    return cell_vertex(instance, CUBE[vertex % 36u], vec3<f32>(0.0), vec3<f32>(1.0));
}

// The fragment shaders of the real draw, on `fragment_hit` (the distance of the
// fragment's hit along its ray, or a discard), which `proposed_compact.wgsl`
// and `exact.wgsl` each define: into cellmarch's targets with the face's depth
// or the hit's, and into a host's one colour target with either.
@fragment
fn fs_main(in: VsOut) -> Shaded {
    let s = fragment_hit(in);
    return shaded_hit(s, gradient_at(s));
}

@fragment
fn fs_hit_depth(in: VsOut) -> ShadedAtHit {
    let s = fragment_hit(in);
    return at_hit(shaded_hit(s, gradient_at(s)), s);
}

@fragment
fn fs_host(in: VsOut) -> HostShaded {
    let s = fragment_hit(in);
    return for_host(shaded_hit(s, gradient_at(s)));
}

@fragment
fn fs_host_hit_depth(in: VsOut) -> HostShadedAtHit {
    let s = fragment_hit(in);
    return for_host_at_hit(shaded_hit(s, gradient_at(s)), s);
}

// The raster floor: the same draw with a shader that does nothing but discard.
@fragment
fn fs_discard(in: VsOut) -> Shaded {
    discard;
}

// Where the pixel's ray of fragment `in` enters (x) and leaves (y) the cell-local
// box lo..hi of its cell, as distances from the eye; it misses where y <= x. The
// ray comes from the pixel and the eye, not from the interpolated position (whose
// rounding moves it by a thousandth of a cell far from the origin): every cell of
// a pixel then marches the same ray, so that no crack opens between two. Every
// position is taken in cells relative to the eye's cell, the cell's offset from
// it an exact integer: the face two cells share gives both the same distance,
// and the same point, at any grid size. Sets `cell_rel`, `ray_dir` and
// `ray_dir_cells`.
var<private> cell_rel: vec3<f32>;

fn pixel_span(in: VsOut, lo: vec3<f32>, hi: vec3<f32>) -> vec2<f32> {
    cell_rel = vec3<f32>(vec3<i32>(in.cell_ijk) - frame.eye_cell);
    ray_dir = pixel_ray(in.clip.xy);
    ray_dir_cells = ray_dir / frame.h;
    return vec2<f32>(
        entry_distance(frame.eye_frac, ray_dir_cells, cell_rel + lo, cell_rel + hi),
        exit_distance(frame.eye_frac, ray_dir_cells, cell_rel + lo, cell_rel + hi),
    );
}

// Sets up the fragment's ray from where it enters the cell-local box lo..hi of
// its cell (the drawn box is dilated) and loads the cell; returns the distance
// from there to the box's exit, or -1 where the ray misses the box; both
// within the part of the ray the clip keeps.
fn begin_fragment(in: VsOut, lo: vec3<f32>, hi: vec3<f32>) -> f32 {
    let box = pixel_span(in, lo, hi);
    let keep = clip_span(ray_dir);
    let span = vec2<f32>(max(box.x, keep.x), min(box.y, keep.y));
    if span.y <= span.x {
        return -1.0;
    }
    let at = chunk_of(in.cell);
    for (var n = 0u; n < CELL_WORDS; n++) {
        coef[n] = bitcast<f32>(chunk_word(at.x, at.y * CELL_WORDS + n));
    }
    ray_start = frame.eye + ray_dir * span.x;
    seg_local = (frame.eye_frac + ray_dir_cells * span.x) - cell_rel;
    return span.y - span.x;
}
