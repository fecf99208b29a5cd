// The compact layout's cells, shared by `proposed_compact.wgsl` and `exact.wgsl`:
// the cube of each active cell (or for `exact` its surface box) is made from the
// vertex and instance index, and the fragment loads its cell's 27 Bernstein values.

// Per active cell, in draw order: 27 Bernstein values, and the cell's linear
// index packed in 24 bits (4 cells per 3 words; grids of up to 2^24 cells) or,
// when `frame.limits.z` is 32, one word each.
@group(0) @binding(1) var<storage, read> bernstein: array<f32>;
@group(0) @binding(2) var<storage, read> cell_ids: array<u32>;

fn cell_id(n: u32) -> u32 {
    if frame.limits.z == 32u {
        return cell_ids[n];
    }
    let bit = n * 24u;
    let word = bit / 32u;
    let shift = bit % 32u;
    var v = cell_ids[word] >> shift;
    if shift > 8u {
        v = v | (cell_ids[word + 1u] << (32u - shift));
    }
    return v & 0xffffffu;
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
    @location(1) @interpolate(flat) cell: u32,
    @location(2) @interpolate(flat) id: u32,
};

// Corner `corner` (bits x = 1, y = 2, z = 4) of the box lo..hi (cell-local) of
// the cell of draw slot `instance`.
fn cell_vertex(instance: u32, corner: u32, lo: vec3<f32>, hi: vec3<f32>) -> VsOut {
    let id = cell_id(instance);
    let bits = vec3<f32>(f32(corner & 1u), f32((corner >> 1u) & 1u), f32((corner >> 2u) & 1u));
    let p = (vec3<f32>(cell_of_index(id)) + mix(lo, hi, bits)) * frame.h.xyz;
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(p, 1.0);
    out.position = p;
    out.cell = instance;
    out.id = id;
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

// The raster floor: the same draw with a shader that does nothing but discard.
@fragment
fn fs_discard(in: VsOut) -> Shaded {
    discard;
}

var<private> coef: array<f32, 27>;
var<private> cell_lo: vec3<f32>;

fn local_at(s: f32) -> vec3<f32> {
    return (ray_start - cell_lo + ray_dir * s) / frame.h.xyz;
}

fn bernstein_lines(bz: vec3<f32>, by: vec3<f32>, bx: vec3<f32>) -> f32 {
    let p0 = dot(vec3<f32>(
        dot(vec3<f32>(coef[0], coef[1], coef[2]), bz),
        dot(vec3<f32>(coef[3], coef[4], coef[5]), bz),
        dot(vec3<f32>(coef[6], coef[7], coef[8]), bz)), by);
    let p1 = dot(vec3<f32>(
        dot(vec3<f32>(coef[9], coef[10], coef[11]), bz),
        dot(vec3<f32>(coef[12], coef[13], coef[14]), bz),
        dot(vec3<f32>(coef[15], coef[16], coef[17]), bz)), by);
    let p2 = dot(vec3<f32>(
        dot(vec3<f32>(coef[18], coef[19], coef[20]), bz),
        dot(vec3<f32>(coef[21], coef[22], coef[23]), bz),
        dot(vec3<f32>(coef[24], coef[25], coef[26]), bz)), by);
    return dot(vec3<f32>(p0, p1, p2), bx);
}

fn tensor_at(s: f32) -> f32 {
    let u = local_at(s);
    return bernstein_lines(bern(u.z), bern(u.y), bern(u.x));
}

fn gradient_at(s: f32) -> vec3<f32> {
    let u = local_at(s);
    let g = vec3<f32>(
        bernstein_lines(bern(u.z), bern(u.y), bern_d(u.x)),
        bernstein_lines(bern(u.z), bern_d(u.y), bern(u.x)),
        bernstein_lines(bern_d(u.z), bern(u.y), bern(u.x)),
    );
    return g / frame.h.xyz;
}


// Loads the fragment's cell and sets up its ray; returns the distance to the
// exit of the cell-local box lo..hi of the cell along the ray.
fn begin_fragment(in: VsOut, lo: vec3<f32>, hi: vec3<f32>) -> f32 {
    for (var n = 0u; n < 27u; n++) {
        coef[n] = bernstein[in.cell * 27u + n];
    }
    cell_lo = vec3<f32>(cell_of_index(in.id)) * frame.h.xyz;
    ray_start = in.position;
    ray_dir = normalize(in.position - frame.eye.xyz);
    return exit_distance(ray_start, ray_dir, cell_lo + lo * frame.h.xyz, cell_lo + hi * frame.h.xyz);
}
