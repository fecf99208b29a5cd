// `proposed`, compact layout: the cube of each active cell is made here from
// the vertex and instance index.
// Along the fragment's segment the cell's polynomial is a polynomial of degree
// at most 6 in s: it is sampled at 7 points once, and the march then evaluates
// that univariate polynomial (Newton form) instead of the 27-term tensor.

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

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> VsOut {
    let id = cell_id(instance);
    let p = (vec3<f32>(cell_of_index(id)) + cube_corner(vertex)) * frame.h.xyz;
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(p, 1.0);
    out.position = p;
    out.cell = instance;
    out.id = id;
    return out;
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

fn gradient_at(s: f32) -> vec3<f32> {
    let u = local_at(s);
    let g = vec3<f32>(
        bernstein_lines(bern(u.z), bern(u.y), bern_d(u.x)),
        bernstein_lines(bern(u.z), bern_d(u.y), bern(u.x)),
        bernstein_lines(bern_d(u.z), bern(u.y), bern(u.x)),
    );
    return g / frame.h.xyz;
}

@fragment
fn fs_main(in: VsOut) -> Shaded {
    for (var n = 0u; n < 27u; n++) {
        coef[n] = bernstein[in.cell * 27u + n];
    }
    cell_lo = vec3<f32>(cell_of_index(in.id)) * frame.h.xyz;
    ray_start = in.position;
    ray_dir = normalize(in.position - frame.eye.xyz);
    let length = exit_distance(ray_start, ray_dir, cell_lo, cell_lo + frame.h.xyz);
    setup_segment(length);
    let s = march(length);
    if s < 0.0 {
        discard;
    }
    return shaded_hit(s, gradient_at(s));
}
