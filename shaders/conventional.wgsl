// `conventional` (Nakata et al. 2012): the domain's box is rasterized (its back
// faces, so that a camera inside works too) and every ray is marched through
// the whole domain. Every cell's 27 Bernstein values lie densely in up to four
// storage buffers ("chunks"), at linear index (k * ny + j) * nx + i.

@group(0) @binding(1) var<storage, read> chunk0: array<f32>;
@group(0) @binding(2) var<storage, read> chunk1: array<f32>;
@group(0) @binding(3) var<storage, read> chunk2: array<f32>;
@group(0) @binding(4) var<storage, read> chunk3: array<f32>;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> VsOut {
    let p = cube_corner(vertex) * vec3<f32>(frame.dims) * frame.h;
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(p, 1.0);
    out.position = p;
    return out;
}

fn coefficient(cell: u32, n: u32) -> f32 {
    let per = frame.cells_per_chunk;
    let chunk = cell / per;
    let i = (cell % per) * CELL_WORDS + n;
    if chunk == 0u {
        return chunk0[i];
    } else if chunk == 1u {
        return chunk1[i];
    } else if chunk == 2u {
        return chunk2[i];
    }
    return chunk3[i];
}

var<private> coef: array<f32, 27>;
var<private> loaded: u32 = 0xffffffffu;

// Loads the cell holding grid coordinates t and returns t's local coordinates in it.
fn enter_cell(t: vec3<f32>) -> vec3<f32> {
    let cell = vec3<u32>(clamp(floor(t), vec3<f32>(0.0), vec3<f32>(frame.dims) - 1.0));
    let index = (cell.z * frame.dims.y + cell.y) * frame.dims.x + cell.x;
    if index != loaded {
        for (var n = 0u; n < CELL_WORDS; n++) {
            coef[n] = coefficient(index, n);
        }
        loaded = index;
    }
    return t - vec3<f32>(cell);
}

fn bernstein_at(u: vec3<f32>, bx: vec3<f32>, by: vec3<f32>, bz: vec3<f32>) -> f32 {
    var planes: vec3<f32>;
    for (var p = 0u; p < 3u; p++) {
        let i = p * 9u;
        planes[p] = dot(vec3<f32>(
            dot(vec3<f32>(coef[i], coef[i + 1u], coef[i + 2u]), bz),
            dot(vec3<f32>(coef[i + 3u], coef[i + 4u], coef[i + 5u]), bz),
            dot(vec3<f32>(coef[i + 6u], coef[i + 7u], coef[i + 8u]), bz)), by);
    }
    return dot(planes, bx);
}

fn field_at(s: f32) -> f32 {
    let u = enter_cell((ray_start + ray_dir * s) / frame.h);
    return bernstein_at(u, bern(u.x), bern(u.y), bern(u.z));
}

fn gradient_at(s: f32) -> vec3<f32> {
    let u = enter_cell((ray_start + ray_dir * s) / frame.h);
    let g = vec3<f32>(
        bernstein_at(u, bern_d(u.x), bern(u.y), bern(u.z)),
        bernstein_at(u, bern(u.x), bern_d(u.y), bern(u.z)),
        bernstein_at(u, bern(u.x), bern(u.y), bern_d(u.z)),
    );
    return g / frame.h;
}

@fragment
fn fs_main(in: VsOut) -> Shaded {
    let eye = frame.eye;
    let d = normalize(in.position - eye);
    let size = vec3<f32>(frame.dims) * frame.h;
    let keep = clip_span(d);
    let t0 = max(entry_distance(eye, d, vec3<f32>(0.0), size), keep.x);
    ray_start = eye + d * t0;
    ray_dir = d;
    let length = min(exit_distance(eye, d, vec3<f32>(0.0), size), keep.y) - t0;
    var s = -1.0;
    if length > 0.0 {
        s = march(length);
    }
    if s < 0.0 {
        if frame.shade == 0u {
            return work_miss();
        }
        discard;
    }
    return shaded_hit(s, gradient_at(s));
}
