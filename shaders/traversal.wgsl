// The traversal (after `common.wgsl`, the store's chunks with `chunk_word`,
// `cell_poly.wgsl` and a solver that defines `segment_hit`): one invocation per
// pixel, in tiles of 8 x 8, walks the pixel's ray through the sparse grid of
// crates/render/src/gpu/traversal_store.rs, the algorithm of the CPU's
// `SparseCells::trace`: the ray clipped to the box of the active cells; a DDA
// over bricks of BRICK_EDGE^3 cells that leaves a cube of empty bricks in one
// jump; inside an occupied brick a DDA over its cells, an empty cell one bit
// test; in each active cell the solver on the cell's segment; the first hit
// ends the ray.
//
// Every position is in cells relative to the eye's cell (`frame.eye_cell`,
// `frame.eye_frac`), and every face's distance along the ray is computed from
// its integer plane by one expression (`plane_t`), so that the DDAs of bricks
// and cells, and two cells sharing a face, agree on where the face lies.

// Must be kept in sync with `WalkUniforms` in crates/render/src/gpu/traversal.rs
// (a unit test checks both against naga's layout).
struct Walk {
    // Bricks per axis.
    brick_dims: vec3<u32>,
    // Words per chunk are 2^chunk_shift.
    chunk_shift: u32,
    // The box of the active cells, in cells from the grid's min corner.
    bounds_lo: vec3<i32>,
    // Word address of the brick records.
    records_base: u32,
    bounds_hi: vec3<i32>,
    // Word address of the sub-bricks' coefficients.
    coef_base: u32,
    // The pixels traced: from rect_min, rect_size of them.
    rect_min: vec2<u32>,
    rect_size: vec2<u32>,
    // Words of one sub-brick's coefficients.
    sub_words: u32,
    // 1: the coefficients are f16 pairs, else f32.
    half_floats: u32,
    // Most bricks one ray visits (a bound on the loop).
    brick_budget: u32,
    // Active cells in the store.
    active_cells: u32,
    // 1: settle each ray's cap (`TraversalAsks::caps`).
    settle_caps: u32,
    // The curvature to find at the hits: 0 none, else `CURVATURE_*`.
    curvature: u32,
    // Word address of the second field's coefficients (SUB_COEFFICIENTS f32
    // per sub-brick, in the sub-bricks' order).
    values_base: u32,
    // 1: find the second field's value at the hits.
    field: u32,
};

@group(0) @binding(1) var<uniform> walk: Walk;
// Per traced pixel: the distance of its hit (or -1) with what the walk settled
// there (the curvature or second field's value, NO_QUANTITY, or CAP_MARK),
// and the gradient there with
// the work.
@group(0) @binding(2) var hit_distance: texture_storage_2d<rg32float, write>;
@group(0) @binding(3) var hit_gradient: texture_storage_2d<rgba32float, write>;

// Word `address` of the store.
fn store_word(address: u32) -> u32 {
    let mask = (1u << walk.chunk_shift) - 1u;
    return chunk_word(address >> walk.chunk_shift, address & mask);
}

// The f32 of the f16 bits `h` (finite: the store clamps to f16's range), in
// integer arithmetic, so that no f16 capability is needed.
fn half_to_f32(h: u32) -> f32 {
    let sign = select(1.0, -1.0, (h & 0x8000u) != 0u);
    let exponent = (h >> 10u) & 0x1fu;
    let mantissa = h & 0x3ffu;
    let normal = bitcast<f32>(((exponent + 112u) << 23u) | (mantissa << 13u));
    // Subnormal: mantissa 2^-24.
    return sign * select(normal, f32(mantissa) * 5.9604645e-8, exponent == 0u);
}

// `head_word(address)`, a word of the brick table or the records, is
// generated before this file (`shaders::traversal`): `chunk0`'s where they lie
// in the first chunk, so that their loads pick no chunk; else `store_word`.

// Coefficient `index` of the sub-brick whose coefficients start at word `base`.
fn coefficient(base: u32, index: u32) -> f32 {
    if walk.half_floats == 1u {
        let word = store_word(base + (index >> 1u));
        return half_to_f32((word >> (16u * (index & 1u))) & 0xffffu);
    }
    return bitcast<f32>(store_word(base + index));
}

// The Bernstein values of one quadratic piece from its B-spline coefficients
// (`bspline_to_bernstein`).
fn to_bernstein(c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>) -> array<vec3<f32>, 3> {
    return array<vec3<f32>, 3>((c0 + c1) * 0.5, c1, (c1 + c2) * 0.5);
}

fn bernstein_z(base: u32, index: u32) -> vec3<f32> {
    let c = vec3<f32>(coefficient(base, index), coefficient(base, index + 1u), coefficient(base, index + 2u));
    return vec3<f32>((c.x + c.y) * 0.5, c.y, (c.y + c.z) * 0.5);
}

// Loads into `coef` the cell at `at` (0..SUB_EDGE_CELLS per axis) of the
// sub-brick whose coefficients start at word `base`: its 27 B-spline
// coefficients, mapped to Bernstein values along z, y, then x.
fn load_cell(base: u32, at: vec3<u32>) {
    let e = SUB_EDGE_COEFFICIENTS;
    let row = (at.x * e + at.y) * e + at.z;
    // x = 0, 1, 2 rows of y = 0, 1, 2, each a z triple.
    let x0 = to_bernstein(bernstein_z(base, row), bernstein_z(base, row + e), bernstein_z(base, row + 2u * e));
    let x1 = to_bernstein(
        bernstein_z(base, row + e * e),
        bernstein_z(base, row + e * e + e),
        bernstein_z(base, row + e * e + 2u * e),
    );
    let x2 = to_bernstein(
        bernstein_z(base, row + 2u * e * e),
        bernstein_z(base, row + 2u * e * e + e),
        bernstein_z(base, row + 2u * e * e + 2u * e),
    );
    put_x_line(0u, x0[0], x1[0], x2[0]);
    put_x_line(1u, x0[1], x1[1], x2[1]);
    put_x_line(2u, x0[2], x1[2], x2[2]);
}

// The Bernstein values of row y along x, from its three B-spline triples in z.
fn put_x_line(y: u32, c0: vec3<f32>, c1: vec3<f32>, c2: vec3<f32>) {
    let b0 = (c0 + c1) * 0.5;
    let b2 = (c1 + c2) * 0.5;
    let r = 3u * y;
    coef[r] = b0.x;
    coef[r + 1u] = b0.y;
    coef[r + 2u] = b0.z;
    coef[r + 9u] = c1.x;
    coef[r + 10u] = c1.y;
    coef[r + 11u] = c1.z;
    coef[r + 18u] = b2.x;
    coef[r + 19u] = b2.y;
    coef[r + 20u] = b2.z;
}

// The pixel's ray: unit direction, in cells per unit distance, its reciprocal.
var<private> inv_dir_cells: vec3<f32>;
// The hit's distance from the start of its cell's segment (for its gradient).
var<private> hit_s: f32;

// The distance along the ray to the integer planes `plane` (cells from the
// grid's min corner), per axis; FAR_T along an axis the ray is parallel to.
fn plane_t(plane: vec3<i32>) -> vec3<f32> {
    let t = (vec3<f32>(plane - frame.eye_cell) - frame.eye_frac) * inv_dir_cells;
    return select(t, vec3<f32>(FAR_T), ray_dir_cells == vec3<f32>(0.0));
}

// Where the ray enters (x) and leaves (y) the box lo..hi of integer planes.
fn box_span(lo: vec3<i32>, hi: vec3<i32>) -> vec2<f32> {
    let s = slabs(
        frame.eye_frac,
        ray_dir_cells,
        vec3<f32>(lo - frame.eye_cell),
        vec3<f32>(hi - frame.eye_cell),
    );
    return vec2<f32>(max(s.near.x, max(s.near.y, s.near.z)), min(s.far.x, min(s.far.y, s.far.z)));
}

// A 3D DDA (Amanatides & Woo) over voxels of edge `size` cells from the cell
// `origin`, `dims` voxels per axis, for distances t to t_end.
struct Dda {
    voxel: vec3<i32>,
    step: vec3<i32>,
    // Steps left per axis before the DDA leaves its grid.
    left: vec3<i32>,
    t_next: vec3<f32>,
    t: f32,
    t_end: f32,
    origin: vec3<i32>,
    size: i32,
    done: bool,
};

// One voxel of a DDA: its coordinates and its range of t.
struct Voxel {
    at: vec3<i32>,
    t0: f32,
    t1: f32,
};

fn dda_start(t_start: f32, t_end: f32, origin: vec3<i32>, size: i32, dims: vec3<i32>) -> Dda {
    var d: Dda;
    d.step = select(vec3<i32>(-1), vec3<i32>(1), ray_dir_cells > vec3<f32>(0.0));
    d.origin = origin;
    d.size = size;
    d.t = t_start;
    d.t_end = t_end;
    d.done = !(t_start <= t_end);
    // The voxel of the start point, then corrected by the faces' own distances
    // (the floor of a rounded position can be a voxel off near a face).
    let p = vec3<f32>(frame.eye_cell - origin) + frame.eye_frac + ray_dir_cells * t_start;
    var v = clamp(vec3<i32>(floor(p / f32(size))), vec3<i32>(0), dims - 1);
    let up = select(vec3<i32>(0), vec3<i32>(1), d.step > vec3<i32>(0));
    let ahead = plane_t(origin + (v + up) * size);
    let behind = plane_t(origin + (v + 1 - up) * size);
    let forward = (ahead <= vec3<f32>(t_start)) & (ray_dir_cells != vec3<f32>(0.0));
    let back = (behind > vec3<f32>(t_start)) & (ray_dir_cells != vec3<f32>(0.0)) & !forward;
    v = clamp(v + select(vec3<i32>(0), d.step, forward) - select(vec3<i32>(0), d.step, back), vec3<i32>(0), dims - 1);
    d.voxel = v;
    d.left = select(v, dims - 1 - v, d.step > vec3<i32>(0));
    d.t_next = plane_t(origin + (v + up) * size);
    return d;
}

// The current voxel of `d`; then steps `d` to the next (`done` after the last).
// Branch-free and without indexing a vector by a varying axis (which SIMD
// implementations such as llvmpipe turn into memory gathers): the axis of
// the nearest crossing is a mask.
fn dda_next(d: ptr<function, Dda>) -> Voxel {
    let n = (*d).t_next;
    let exit = min(n.x, min(n.y, n.z));
    let x_first = n.x <= n.y && n.x <= n.z;
    let y_first = !x_first && n.y <= n.z;
    let axis = vec3<bool>(x_first, y_first, !x_first && !y_first);
    let voxel = Voxel((*d).voxel, (*d).t, min(exit, (*d).t_end));
    let left = select(vec3<i32>(0), (*d).left, axis);
    if exit >= (*d).t_end || left.x + left.y + left.z == 0 {
        (*d).done = true;
    } else {
        (*d).t = max(exit, (*d).t);
        (*d).voxel += select(vec3<i32>(0), (*d).step, axis);
        (*d).left -= select(vec3<i32>(0), vec3<i32>(1), axis);
        let up = select(vec3<i32>(0), vec3<i32>(1), (*d).step > vec3<i32>(0));
        let planes = plane_t((*d).origin + ((*d).voxel + up) * (*d).size);
        (*d).t_next = select((*d).t_next, planes, axis);
    }
    return voxel;
}

// Where the walk is: the DDA over bricks, and inside an occupied brick the
// DDA over its cells.
struct Walker {
    bricks: Dda,
    cells: Dda,
    // Walking the cells of the brick whose record is at `record`.
    in_brick: bool,
    record: u32,
    // Its stored sub-bricks, and the distance where the walk leaves its box of active cells.
    occupied: u32,
    brick_end: f32,
};

// An active cell the walk reached: its brick's record, its cell within the
// brick, and its range of distances.
struct Found {
    record: u32,
    origin: vec3<i32>,
    at: vec3<u32>,
    t0: f32,
    t1: f32,
};

// Enters the occupied brick of record `record` at brick `brick` for [t0, t1]:
// false where the ray misses the box of its active cells.
fn enter_brick(w: ptr<function, Walker>, record: u32, brick: vec3<i32>, t0: f32, t1: f32) -> bool {
    let origin = brick * BRICK_EDGE;
    let lo_word = head_word(record + RECORD_LO);
    let hi_word = head_word(record + RECORD_HI);
    let lo = vec3<i32>(vec3<u32>(lo_word & 255u, (lo_word >> 8u) & 255u, (lo_word >> 16u) & 255u));
    let hi = vec3<i32>(vec3<u32>(hi_word & 255u, (hi_word >> 8u) & 255u, (hi_word >> 16u) & 255u));
    let span = box_span(origin + lo, origin + hi);
    let c0 = max(span.x, t0);
    let c1 = min(span.y, t1);
    if !(c0 <= c1) {
        return false;
    }
    (*w).cells = dda_start(c0, c1, origin, 1, vec3<i32>(BRICK_EDGE));
    (*w).in_brick = true;
    (*w).record = record;
    (*w).occupied = head_word(record + RECORD_OCCUPANCY);
    (*w).brick_end = c1;
    return true;
}

// One step of the walk among the bricks: an empty brick (left with the cube
// of empty bricks around it in one jump) or an occupied one (entered).
fn step_bricks(w: ptr<function, Walker>, t_end: f32) {
    var bricks = (*w).bricks;
    let b = dda_next(&bricks);
    (*w).bricks = bricks;
    let index = (u32(b.at.z) * walk.brick_dims.y + u32(b.at.y)) * walk.brick_dims.x + u32(b.at.x);
    let entry = head_word(index);
    if entry < EMPTY_BRICK {
        enter_brick(w, walk.records_base + entry * RECORD_WORDS, b.at, b.t0, b.t1);
        return;
    }
    let reach = i32(entry - EMPTY_BRICK - 1u) * BRICK_EDGE;
    if reach > 0 {
        let edge = vec3<i32>(BRICK_EDGE);
        let corner = b.at * edge;
        let exit = box_span(corner - reach, corner + edge + reach).y;
        if exit > b.t1 {
            (*w).bricks = dda_start(exit, t_end, vec3<i32>(0), BRICK_EDGE, vec3<i32>(walk.brick_dims));
        }
    }
}

// One step of the walk among the current brick's cells: a cell (returned
// where active) or the jump out of an empty sub-brick.
fn step_cells(w: ptr<function, Walker>, found: ptr<function, Found>) -> bool {
    var cells = (*w).cells;
    let c = dda_next(&cells);
    (*w).cells = cells;
    let origin = cells.origin;
    let at = vec3<u32>(c.at);
    let sub_at = at / SUB_EDGE_CELLS;
    if (((*w).occupied >> (sub_at.x + 2u * sub_at.y + 4u * sub_at.z)) & 1u) == 0u {
        // A sub-brick without an active cell is left in one jump.
        let sub_lo = origin + vec3<i32>(sub_at * SUB_EDGE_CELLS);
        let exit = box_span(sub_lo, sub_lo + i32(SUB_EDGE_CELLS)).y;
        if exit < (*w).brick_end {
            (*w).cells = dda_start(max(exit, c.t0), (*w).brick_end, origin, 1, vec3<i32>(BRICK_EDGE));
        } else {
            (*w).cells.done = true;
        }
        return false;
    }
    let bit = at.x + u32(BRICK_EDGE) * (at.y + u32(BRICK_EDGE) * at.z);
    let mask = head_word((*w).record + bit / 32u);
    if ((mask >> (bit % 32u)) & 1u) == 0u || !(c.t0 <= c.t1) {
        return false;
    }
    *found = Found((*w).record, origin, at, c.t0, c.t1);
    return true;
}

// Walks on to the next active cell along the ray, into `found`; false at the
// ray's end. One flat loop over both levels, so that the solver, outside it,
// runs once per active cell reached: with the solver inside the cell loop, a
// SIMD implementation (llvmpipe) paid for it at every cell step, the walk to
// the first active cell 216 ms instead of 52 ms (docs/benchmarks.md).
fn next_active_cell(w: ptr<function, Walker>, found: ptr<function, Found>, t_end: f32) -> bool {
    // A bound on the loop: at most `brick_budget` bricks, each with at most 25
    // cells and 8 sub-bricks.
    let most = walk.brick_budget * u32(3 * BRICK_EDGE + 10);
    for (var n = 0u; n < most; n++) {
        if (*w).in_brick {
            if (*w).cells.done {
                (*w).in_brick = false;
                continue;
            }
            if step_cells(w, found) {
                return true;
            }
            continue;
        }
        if (*w).bricks.done {
            return false;
        }
        step_bricks(w, t_end);
    }
    return false;
}

// The word of the loaded cell's first coefficient of the second field.
var<private> found_values: u32;

// Loads into `coef` the active cell `found`, and sets the ray's cell-local
// start (from the eye's cell in exact integer offsets).
fn load_found(found: Found) {
    let occupied = head_word(found.record + RECORD_OCCUPANCY);
    let sub_at = found.at / SUB_EDGE_CELLS;
    let sub = sub_at.x + 2u * sub_at.y + 4u * sub_at.z;
    // The sub-bricks stored before the cell's.
    let slot = head_word(found.record + RECORD_FIRST_SUB) + countOneBits(occupied & ((1u << sub) - 1u));
    load_cell(walk.coef_base + slot * walk.sub_words, found.at % SUB_EDGE_CELLS);
    found_values = walk.values_base + slot * SUB_COEFFICIENTS
        + dot(found.at % SUB_EDGE_CELLS, vec3<u32>(SUB_EDGE_COEFFICIENTS * SUB_EDGE_COEFFICIENTS, SUB_EDGE_COEFFICIENTS, 1u));
    let cell_rel = vec3<f32>(found.origin + vec3<i32>(found.at) - frame.eye_cell);
    seg_local = (frame.eye_frac + ray_dir_cells * found.t0) - cell_rel;
}

// Where the ray shows a cap (`trace`), its face's normal towards the eye.
var<private> capped: bool;
var<private> cap_normal: vec3<f32>;

// Whether the point at distance t along the ray lies in the grid's domain,
// within a thousandth of a cell or f32's rounding of its distance in cells,
// whichever is more: measured from the eye's cell, whose offset is exact.
fn in_domain(t: f32) -> bool {
    let p = frame.eye_frac + ray_dir_cells * t;
    let slack = max(1e-3, 1e-6 * max(abs(p.x), max(abs(p.y), abs(p.z))));
    let lo = -vec3<f32>(frame.eye_cell);
    let hi = lo + vec3<f32>(frame.dims);
    return all(p >= lo - slack) && all(p <= hi + slack);
}

// The first hit of the pixel's ray: its distance, or -1. Leaves the hit cell
// loaded. Where `walk.settle_caps` asks and the ray enters the clip's kept
// region through a face inside the domain, the side of f at the start of the
// first active cell it meets is the side at that entry (the cells before it
// hold no crossing): inside, the ray shows the cap (`capped`) at the entry.
fn trace() -> f32 {
    capped = false;
    if walk.active_cells == 0u {
        return -1.0;
    }
    let bounds = box_span(walk.bounds_lo, walk.bounds_hi);
    let keep = clip_span(ray_dir);
    let t0 = max(max(bounds.x, 0.0), keep.x);
    let t1 = min(bounds.y, keep.y);
    if !(t0 < t1) || t1 >= FAR_T {
        return -1.0;
    }
    cap_normal = clip_entry_normal(ray_dir);
    let may_cap = walk.settle_caps != 0u && keep.x > 0.0 && dot(cap_normal, cap_normal) > 0.0 && in_domain(keep.x);
    var w: Walker;
    w.bricks = dda_start(t0, t1, vec3<i32>(0), BRICK_EDGE, vec3<i32>(walk.brick_dims));
    w.in_brick = false;
    let overlap = FACE_OVERLAP_CELLS * min(frame.h.x, min(frame.h.y, frame.h.z));
    var found: Found;
    // Each active cell the ray reaches is solved once; a bound on the loop.
    let most = walk.brick_budget * u32(BRICK_EDGE * BRICK_EDGE);
    for (var n = 0u; n < most; n++) {
        if !next_active_cell(&w, &found, t1) {
            return -1.0;
        }
        load_found(found);
        work += 1.0;
        if may_cap && n == 0u && tensor_at(0.0) >= 0.0 {
            capped = true;
            return keep.x;
        }
        let s = segment_hit(found.t1 - found.t0, overlap);
        if s >= 0.0 {
            hit_s = s;
            return found.t0 + s;
        }
    }
    return -1.0;
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= walk.rect_size.x || id.y >= walk.rect_size.y {
        return;
    }
    let pixel = walk.rect_min + id.xy;
    ray_dir = pixel_ray(vec2<f32>(pixel) + 0.5);
    ray_dir_cells = ray_dir / frame.h;
    inv_dir_cells = 1.0 / ray_dir_cells;
    work = 0.0;
    let t = trace();
    var gradient = vec3<f32>(0.0);
    var settled = NO_QUANTITY;
    if capped {
        // The shading's normal is -gradient.
        gradient = -cap_normal;
        settled = CAP_MARK;
    } else if t >= 0.0 {
        gradient = gradient_at(hit_s);
        if walk.curvature != 0u {
            settled = curvature_at(gradient, hessian_at(hit_s), walk.curvature);
        } else if walk.field != 0u {
            settled = value_at(local_at(hit_s));
        }
    }
    textureStore(hit_distance, pixel, vec4<f32>(select(-1.0, t, t >= 0.0), settled, 0.0, 0.0));
    textureStore(hit_gradient, pixel, vec4<f32>(gradient, work));
}

// The curvature `kind` (`CURVATURE_*`) of the level set where f has gradient
// g and Hessian h (world units; f grows inwards, convex positive), or
// NO_QUANTITY where the gradient vanishes: the twin of `curvature_of`, with
// the gradient's direction taken first so that no power of it overflows f32.
fn curvature_at(g: vec3<f32>, h: mat3x3<f32>, kind: u32) -> f32 {
    // As the host gives up (|g|^2 <= 1e-24).
    let length = sqrt(dot(g, g));
    if !(length > 1e-12) || !(length < 1e30) {
        return NO_QUANTITY;
    }
    let n = g / length;
    let trace = h[0][0] + h[1][1] + h[2][2];
    let mean = -(trace - dot(n, h * n)) / (2.0 * length);
    // n^T adj(H) n: the rows of the adjugate are cross products of the columns.
    let adj_n = vec3<f32>(dot(cross(h[1], h[2]), n), dot(cross(h[2], h[0]), n), dot(cross(h[0], h[1]), n));
    let gaussian = dot(n, adj_n) / (length * length);
    var value = mean;
    if kind == CURVATURE_GAUSSIAN {
        value = gaussian;
    } else if kind == CURVATURE_MAX {
        value = abs(mean) + sqrt(max(mean * mean - gaussian, 0.0));
    }
    // Finite and clear of the marks.
    if !(abs(value) < 1e37) {
        return NO_QUANTITY;
    }
    return value;
}

// The quadratic B-spline's three weights at local u (`segment_weights`).
fn spline_weights(u: f32) -> vec3<f32> {
    let v = 1.0 - u;
    return vec3<f32>(0.5 * v * v, 0.5 + u * v, 0.5 * u * u);
}

// The second field at local point `u` of the loaded cell (`found_values`),
// from its 27 B-spline coefficients; NO_QUANTITY where the field stores one
// of them not (VALUE_MISSING, compared as bits) or the value is not finite:
// the twin of `Spline::local_value`.
fn value_at(u: vec3<f32>) -> f32 {
    let e = SUB_EDGE_COEFFICIENTS;
    let wx = spline_weights(u.x);
    let wy = spline_weights(u.y);
    let wz = spline_weights(u.z);
    var sum = 0.0;
    var missing = false;
    for (var i = 0u; i < 3u; i++) {
        for (var j = 0u; j < 3u; j++) {
            let row = found_values + (i * e + j) * e;
            var line = vec3<f32>(0.0);
            for (var k = 0u; k < 3u; k++) {
                let word = store_word(row + k);
                missing = missing || word == VALUE_MISSING;
                line[k] = bitcast<f32>(word);
            }
            sum += wx[i] * wy[j] * dot(line, wz);
        }
    }
    if missing || !(abs(sum) < 1e37) {
        return NO_QUANTITY;
    }
    return sum;
}
