// Shared by every cellmarch pass; each pass's WGSL is appended to this file.
// A pass defines `field_at(s)`: f at distance s along the fragment's ray from
// its start point, using the private state below.

// Must be kept in sync with `FrameUniforms` in crates/render/src/gpu/uniforms.rs
// (a unit test checks both against naga's layout: same names, same offsets).
struct Frame {
    view_proj: mat4x4<f32>,
    // The eye, relative to the grid's min corner.
    eye: vec3<f32>,
    eye_pad: f32,
    // Unit view direction.
    forward: vec3<f32>,
    // The march's step dd = diagonal / M.
    step: f32,
    // Unit direction towards the light.
    light: vec3<f32>,
    // The ambient share of the shading.
    ambient: f32,
    // Surface colour, linear RGB.
    color: vec3<f32>,
    // 1 to shade the surface, 0 to colour by work.
    shade: u32,
    // Cell edges.
    h: vec3<f32>,
    // The `exact` tolerance, in cell units.
    tolerance: f32,
    // Cells per axis.
    dims: vec3<u32>,
    // Bisection iterations after a sign change.
    bisection: u32,
    // Cells per storage chunk (conventional, compact).
    cells_per_chunk: u32,
    // Most steps of one ray.
    max_steps: u32,
    // Bits per stored cell index (compact).
    index_bits: u32,
    // The image width in pixels.
    image_width: u32,
    // The unit ray of the pixel at framebuffer position (x, y) (its centre at
    // px + 0.5) is normalize(ray_base + x ray_x + y ray_y), as `Camera::ray`.
    ray_base: vec3<f32>,
    ray_base_pad: f32,
    ray_x: vec3<f32>,
    ray_x_pad: f32,
    ray_y: vec3<f32>,
    ray_y_pad: f32,
    // The eye in cells from the grid's min corner: the integer part (its cell)
    // and the rest, so that positions relative to the eye's cell take a cell's
    // offset in exact integers (cell-local precision at any grid size).
    eye_cell: vec3<i32>,
    // The image height in pixels.
    image_height: u32,
    eye_frac: vec3<f32>,
    eye_frac_pad: f32,
    // The clip's half-spaces relative to the eye: (n, e) keeps eye + x with
    // n . x <= e (`Clip::half_spaces`); `clip_count` of them are in use.
    clip: array<vec4<f32>, MAX_HALF_SPACES>,
    clip_count: u32,
    // The caps' colour, linear (`Clip::cap_color`).
    cap_r: f32,
    cap_g: f32,
    cap_b: f32,
};

// The distances from the eye along the unit direction d where its ray enters
// (x) and leaves (y) the clip's kept region; empty where y < x. The twin of
// `Clip::span`.
fn clip_span(d: vec3<f32>) -> vec2<f32> {
    var span = vec2<f32>(0.0, FAR_T);
    for (var i = 0u; i < min(frame.clip_count, MAX_HALF_SPACES); i++) {
        let plane = frame.clip[i];
        let along = dot(plane.xyz, d);
        if along > 0.0 {
            span.y = min(span.y, plane.w / along);
        } else if along < 0.0 {
            span.x = max(span.x, plane.w / along);
        } else if plane.w < 0.0 {
            span.y = -FAR_T;
        }
    }
    return span;
}

// The unit normal of the clip face through which the ray along d enters the
// kept region, pointing back towards the eye (`ClipSpan::entered`); zero where
// it starts in the region.
fn clip_entry_normal(d: vec3<f32>) -> vec3<f32> {
    var near = 0.0;
    var normal = vec3<f32>(0.0);
    for (var i = 0u; i < min(frame.clip_count, MAX_HALF_SPACES); i++) {
        let plane = frame.clip[i];
        let along = dot(plane.xyz, d);
        if along < 0.0 && plane.w / along > near {
            near = plane.w / along;
            normal = plane.xyz;
        }
    }
    return normal;
}

// The direction of the ray through framebuffer position `pixel`: the same for
// every fragment of a pixel, whatever it was rasterized from.
fn pixel_ray(pixel: vec2<f32>) -> vec3<f32> {
    return normalize(frame.ray_base + pixel.x * frame.ray_x + pixel.y * frame.ray_y);
}

@group(0) @binding(0) var<uniform> frame: Frame;

// `CUBE` (12 triangles of a unit cube, counter-clockwise seen from outside;
// corner bits x = 1, y = 2, z = 4; faces in order -x, +x, -y, +y, -z, +z) and
// the other constants shared with Rust are generated before this file
// (`shaders::prelude`).

fn cube_corner(vertex: u32) -> vec3<f32> {
    let c = CUBE[vertex % 36u];
    return vec3<f32>(f32(c & 1u), f32((c >> 1u) & 1u), f32((c >> 2u) & 1u));
}

// Cell (i, j, k) of a linear index (k * ny + j) * nx + i.
fn cell_of_index(index: u32) -> vec3<u32> {
    let nx = frame.dims.x;
    let ny = frame.dims.y;
    return vec3<u32>(index % nx, (index / nx) % ny, index / (nx * ny));
}

// The work this fragment has done: field samples and bisection steps (march),
// evaluations of g while refining a root and subdivided pieces (exact). Shown
// by the work view.
var<private> work: f32 = 0.0;

// The fragment's ray: start point (relative to the grid's min corner) and unit direction.
var<private> ray_start: vec3<f32>;
var<private> ray_dir: vec3<f32>;

// Quadratic Bernstein basis and its derivative.
fn bern(u: f32) -> vec3<f32> {
    let v = 1.0 - u;
    return vec3<f32>(v * v, 2.0 * u * v, u * u);
}

fn bern_d(u: f32) -> vec3<f32> {
    return vec3<f32>(-2.0 * (1.0 - u), 2.0 - 4.0 * u, 2.0 * u);
}

// The ray's parameters at the faces lo and hi of each axis, the nearer first.
// A ray parallel to an axis's faces (where 0 * inf would be NaN) lies in that
// slab all along where it is between them, faces included, and nowhere else.
struct Slabs {
    near: vec3<f32>,
    far: vec3<f32>,
}

const FAR_T: f32 = 3.0e38;

fn slabs(p: vec3<f32>, d: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> Slabs {
    let inv = 1.0 / d;
    let a = (lo - p) * inv;
    let b = (hi - p) * inv;
    let parallel = d == vec3<f32>(0.0);
    let open = select(vec3<f32>(FAR_T), vec3<f32>(-FAR_T), (p >= lo) & (p <= hi));
    return Slabs(select(min(a, b), open, parallel), select(max(a, b), -open, parallel));
}

// The distance from p along d to where the ray enters the box lo..hi (0 where p is inside).
fn entry_distance(p: vec3<f32>, d: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> f32 {
    let near = slabs(p, d, lo, hi).near;
    return max(max(near.x, max(near.y, near.z)), 0.0);
}

// The distance from p along d to where the ray leaves the box lo..hi (0 where it has left).
fn exit_distance(p: vec3<f32>, d: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> f32 {
    let far = slabs(p, d, lo, hi).far;
    return max(min(far.x, min(far.y, far.z)), 0.0);
}

fn bisect(lo_start: f32, hi_start: f32) -> f32 {
    var lo = lo_start;
    var hi = hi_start;
    work += f32(frame.bisection);
    for (var i = 0u; i < frame.bisection; i++) {
        let mid = 0.5 * (lo + hi);
        if field_at(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return 0.5 * (lo + hi);
}

// Samples at 0, dd, 2 dd, ... and at `length`; the first f(a) < 0 <= f(b) is
// refined by bisection. Returns the hit distance, or -1 without a hit. Runs of
// eight samples are screened first (loop overhead dominates a cheap
// `field_at`); the run that may hold the crossing is marched one step at a time.
fn march(length: f32) -> f32 {
    let dd = frame.step;
    let steps = u32(clamp(ceil(length / dd), 1.0, f32(frame.max_steps)));
    var a = 0.0;
    var fa = field_at(0.0);
    var k = 1u;
    while k + 8u <= steps {
        let s0 = f32(k) * dd;
        let f1 = field_at(s0);
        let f2 = field_at(s0 + dd);
        let f3 = field_at(s0 + 2.0 * dd);
        let f4 = field_at(s0 + 3.0 * dd);
        let f5 = field_at(s0 + 4.0 * dd);
        let f6 = field_at(s0 + 5.0 * dd);
        let f7 = field_at(s0 + 6.0 * dd);
        let f8 = field_at(s0 + 7.0 * dd);
        let lo = min(min(min(fa, f1), min(f2, f3)), min(min(f4, f5), min(f6, f7)));
        let hi = max(max(max(f1, f2), max(f3, f4)), max(max(f5, f6), max(f7, f8)));
        // A crossing needs a negative sample followed by a non-negative one.
        if lo < 0.0 && hi >= 0.0 {
            break;
        }
        a = s0 + 7.0 * dd;
        fa = f8;
        k += 8u;
        work += 8.0;
    }
    for (; k <= steps; k++) {
        var b = f32(k) * dd;
        if k == steps {
            b = length;
        }
        let fb = field_at(b);
        work += 1.0;
        if fa < 0.0 && fb >= 0.0 {
            return bisect(a, b);
        }
        a = b;
        fa = fb;
    }
    return -1.0;
}

// `march` over one cell's segment with one more sample pair at each face, on
// the cell's own polynomial: (-overlap, 0) and (length, length + overlap), so
// that a crossing on a face is seen by one of its two cells whichever way each
// cell's f32 value there rounds (`march_cell` of march.rs). A crossing in the
// entry pair is put at 0.
fn march_cell(length: f32, overlap: f32) -> f32 {
    if field_at(-overlap) < 0.0 && field_at(0.0) >= 0.0 {
        return 0.0;
    }
    let s = march(length);
    if s >= 0.0 {
        return s;
    }
    if field_at(length) < 0.0 && field_at(length + overlap) >= 0.0 {
        return bisect(length, length + overlap);
    }
    return -1.0;
}

struct Shaded {
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
    @location(2) normal: vec4<f32>,
};

// The light on a surface of unit normal n: the ambient part and the diffuse.
fn lit(n: vec3<f32>) -> f32 {
    return frame.ambient + (1.0 - frame.ambient) * max(dot(n, frame.light), 0.0);
}

// Colour, view-axis depth and outward normal of a hit at distance s along the ray.
fn shaded_hit(s: f32, gradient: vec3<f32>) -> Shaded {
    var n = -gradient;
    if !(dot(n, n) > 0.0) {
        n = -ray_dir;
    }
    n = normalize(n);
    var out: Shaded;
    out.color = vec4<f32>(frame.color * lit(n), 1.0);
    if frame.shade == 0u {
        out.color = work_color();
    }
    out.depth = dot(frame.forward, ray_start + ray_dir * s - frame.eye);
    out.normal = vec4<f32>(n, 0.0);
    return out;
}

// The hit at distance s along the ray with its clip-space depth written as
// `frag_depth` (`DepthMode::Hit`): right against any geometry in the same
// depth buffer, at the cost of early depth testing.
struct ShadedAtHit {
    @location(0) color: vec4<f32>,
    @location(1) depth: f32,
    @location(2) normal: vec4<f32>,
    @builtin(frag_depth) frag_depth: f32,
};

// The clip-space depth of the hit at distance s along the ray.
fn hit_clip_depth(s: f32) -> f32 {
    let clip = frame.view_proj * vec4<f32>(ray_start + ray_dir * s, 1.0);
    return clamp(clip.z / clip.w, 0.0, 1.0);
}

fn at_hit(shaded: Shaded, s: f32) -> ShadedAtHit {
    return ShadedAtHit(shaded.color, shaded.depth, shaded.normal, hit_clip_depth(s));
}

// What a host's render pass gets: its one colour target (and the hit's depth).
struct HostShaded {
    @location(0) color: vec4<f32>,
};

struct HostShadedAtHit {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) frag_depth: f32,
};

fn for_host(shaded: Shaded) -> HostShaded {
    return HostShaded(shaded.color);
}

fn for_host_at_hit(shaded: Shaded, s: f32) -> HostShadedAtHit {
    return HostShadedAtHit(shaded.color, hit_clip_depth(s));
}

// The work view's colour: log2(1 + work) from 0 (dark blue) through green and
// yellow to 16 and more (white), 65536 samples.
fn work_color() -> vec4<f32> {
    let t = clamp(log2(1.0 + work) / 16.0, 0.0, 1.0);
    let c = clamp(vec3<f32>(4.0 * t - 1.5, 2.0 * t - 0.25, 1.0 - 2.0 * abs(t - 0.3)), vec3<f32>(0.0), vec3<f32>(1.0));
    let white = max(8.0 * t - 7.0, 0.0);
    return vec4<f32>(mix(c * c, vec3<f32>(1.0), white), 1.0);
}

// The work view of a ray that hit nothing (`conventional`, whose misses are
// the costly rays): the work colour, no depth, no normal.
fn work_miss() -> Shaded {
    var out: Shaded;
    out.color = work_color();
    out.depth = bitcast<f32>(0x7f800000u);
    out.normal = vec4<f32>(0.0);
    return out;
}
