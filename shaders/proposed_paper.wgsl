// `proposed`, the paper's layout (Sect. 3.2): 36 vertices per cell with
// position, normal and array index, and 27 monomial coefficients per cell.

@group(0) @binding(1) var<storage, read> alpha: array<f32>;

struct VsIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) index: f32,
};

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) @interpolate(flat) index: u32,
};

@vertex
fn vs_main(in: VsIn) -> VsOut {
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(in.position, 1.0);
    out.position = in.position;
    out.normal = in.normal;
    out.index = u32(in.index);
    return out;
}

var<private> a: array<f32, 27>;
var<private> cell_lo: vec3<f32>;

fn local_at(s: f32) -> vec3<f32> {
    return (ray_start - cell_lo + ray_dir * s) / frame.h;
}

// Horner along z of line (p, q): a[i] + w (a[i + 1] + w a[i + 2]).
fn line(i: u32, w: f32) -> f32 {
    return a[i] + w * (a[i + 1u] + w * a[i + 2u]);
}

fn line_d(i: u32, w: f32) -> f32 {
    return a[i + 1u] + 2.0 * w * a[i + 2u];
}

fn field_at(s: f32) -> f32 {
    let u = local_at(s);
    let q0 = line(0u, u.z) + u.y * (line(3u, u.z) + u.y * line(6u, u.z));
    let q1 = line(9u, u.z) + u.y * (line(12u, u.z) + u.y * line(15u, u.z));
    let q2 = line(18u, u.z) + u.y * (line(21u, u.z) + u.y * line(24u, u.z));
    return q0 + u.x * (q1 + u.x * q2);
}

fn gradient_at(s: f32) -> vec3<f32> {
    let u = local_at(s);
    var planes: vec3<f32>;
    var planes_dy: vec3<f32>;
    var planes_dz: vec3<f32>;
    for (var p = 0u; p < 3u; p++) {
        let i = p * 9u;
        planes[p] = line(i, u.z) + u.y * (line(i + 3u, u.z) + u.y * line(i + 6u, u.z));
        planes_dy[p] = line(i + 3u, u.z) + 2.0 * u.y * line(i + 6u, u.z);
        planes_dz[p] = line_d(i, u.z) + u.y * (line_d(i + 3u, u.z) + u.y * line_d(i + 6u, u.z));
    }
    let horner = vec3<f32>(1.0, u.x, u.x * u.x);
    let g = vec3<f32>(planes[1] + 2.0 * u.x * planes[2], dot(planes_dy, horner), dot(planes_dz, horner));
    return g / frame.h;
}

@fragment
fn fs_main(in: VsOut) -> Shaded {
    for (var n = 0u; n < CELL_WORDS; n++) {
        a[n] = alpha[in.index * CELL_WORDS + n];
    }
    // The cell is the one behind the face: step half a cell against its normal.
    let cell = floor(in.position / frame.h - 0.5 * in.normal);
    cell_lo = cell * frame.h;
    ray_dir = normalize(in.position - frame.eye);
    // The face's part of the ray that the clip keeps.
    let face = length(in.position - frame.eye);
    let keep = clip_span(ray_dir) - face;
    let start = max(keep.x, 0.0);
    let end = min(exit_distance(in.position, ray_dir, cell_lo, cell_lo + frame.h), keep.y);
    if !(start < end) {
        discard;
    }
    ray_start = in.position + ray_dir * start;
    let s = march(end - start);
    if s < 0.0 {
        discard;
    }
    return shaded_hit(s, gradient_at(s));
}
