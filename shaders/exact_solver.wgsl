// `exact`'s segment solver, shared by its raster pass (`exact.wgsl`) and the
// traversal: the first crossing of the cell's polynomial (`cell_poly.wgsl`)
// along a segment, found without a step size: the twin of
// crates/render/src/exact.rs, whose docs derive it, and whose MAX_DEPTH,
// MAX_PIECES and MAX_REFINE the generated prelude declares. The tolerance, in
// cell units, is `frame.tolerance`.

// Bernstein coefficients of g(t) = f(start + t (exit - start)), t in [0, 1].
var<private> seg: array<f32, 7>;
var<private> seg_length: f32;
// The segment's start, as a distance along the ray (negative: before the entry face).
var<private> seg_start: f32;

// Row i: B_i^2(x(t)) as Bernstein coefficients in t, for x(t) = x0 + t (x1 - x0).
fn blossom(x0: f32, x1: f32) -> array<vec3<f32>, 3> {
    let a0 = 1.0 - x0;
    let a1 = 1.0 - x1;
    return array<vec3<f32>, 3>(
        vec3<f32>(a0 * a0, a0 * a1, a1 * a1),
        vec3<f32>(2.0 * x0 * a0, x0 * a1 + x1 * a0, 2.0 * x1 * a1),
        vec3<f32>(x0 * x0, x0 * x1, x1 * x1),
    );
}

// Straight-line code (loops with indexed private arrays cost llvmpipe dearly).
fn setup_bernstein_segment(start: f32, length: f32) {
    let p = local_at(start);
    let q = local_at(length);
    let bx = blossom(p.x, q.x);
    let by = blossom(p.y, q.y);
    let bz = blossom(p.z, q.z);
    // Contract z: tz_ij over c.
    let tz0 = coef[0u] * bz[0] + coef[1u] * bz[1] + coef[2u] * bz[2];
    let tz1 = coef[3u] * bz[0] + coef[4u] * bz[1] + coef[5u] * bz[2];
    let tz2 = coef[6u] * bz[0] + coef[7u] * bz[1] + coef[8u] * bz[2];
    let tz3 = coef[9u] * bz[0] + coef[10u] * bz[1] + coef[11u] * bz[2];
    let tz4 = coef[12u] * bz[0] + coef[13u] * bz[1] + coef[14u] * bz[2];
    let tz5 = coef[15u] * bz[0] + coef[16u] * bz[1] + coef[17u] * bz[2];
    let tz6 = coef[18u] * bz[0] + coef[19u] * bz[1] + coef[20u] * bz[2];
    let tz7 = coef[21u] * bz[0] + coef[22u] * bz[1] + coef[23u] * bz[2];
    let tz8 = coef[24u] * bz[0] + coef[25u] * bz[1] + coef[26u] * bz[2];
    // Contract y: ty_ib over c.
    let ty0 = tz0 * by[0][0] + tz1 * by[1][0] + tz2 * by[2][0];
    let ty1 = tz0 * by[0][1] + tz1 * by[1][1] + tz2 * by[2][1];
    let ty2 = tz0 * by[0][2] + tz1 * by[1][2] + tz2 * by[2][2];
    let ty3 = tz3 * by[0][0] + tz4 * by[1][0] + tz5 * by[2][0];
    let ty4 = tz3 * by[0][1] + tz4 * by[1][1] + tz5 * by[2][1];
    let ty5 = tz3 * by[0][2] + tz4 * by[1][2] + tz5 * by[2][2];
    let ty6 = tz6 * by[0][0] + tz7 * by[1][0] + tz8 * by[2][0];
    let ty7 = tz6 * by[0][1] + tz7 * by[1][1] + tz8 * by[2][1];
    let ty8 = tz6 * by[0][2] + tz7 * by[1][2] + tz8 * by[2][2];
    // Contract x: t_ab over c, weighted by C(2,a) C(2,b) C(2,c) into g_(a+b+c).
    var g = array<f32, 7>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let t00 = (ty0 * bx[0][0] + ty3 * bx[1][0] + ty6 * bx[2][0]) * 1.0;
    g[0u] += t00.x;
    g[1u] += 2.0 * t00.y;
    g[2u] += t00.z;
    let t01 = (ty1 * bx[0][0] + ty4 * bx[1][0] + ty7 * bx[2][0]) * 2.0;
    g[1u] += t01.x;
    g[2u] += 2.0 * t01.y;
    g[3u] += t01.z;
    let t02 = (ty2 * bx[0][0] + ty5 * bx[1][0] + ty8 * bx[2][0]) * 1.0;
    g[2u] += t02.x;
    g[3u] += 2.0 * t02.y;
    g[4u] += t02.z;
    let t10 = (ty0 * bx[0][1] + ty3 * bx[1][1] + ty6 * bx[2][1]) * 2.0;
    g[1u] += t10.x;
    g[2u] += 2.0 * t10.y;
    g[3u] += t10.z;
    let t11 = (ty1 * bx[0][1] + ty4 * bx[1][1] + ty7 * bx[2][1]) * 4.0;
    g[2u] += t11.x;
    g[3u] += 2.0 * t11.y;
    g[4u] += t11.z;
    let t12 = (ty2 * bx[0][1] + ty5 * bx[1][1] + ty8 * bx[2][1]) * 2.0;
    g[3u] += t12.x;
    g[4u] += 2.0 * t12.y;
    g[5u] += t12.z;
    let t20 = (ty0 * bx[0][2] + ty3 * bx[1][2] + ty6 * bx[2][2]) * 1.0;
    g[2u] += t20.x;
    g[3u] += 2.0 * t20.y;
    g[4u] += t20.z;
    let t21 = (ty1 * bx[0][2] + ty4 * bx[1][2] + ty7 * bx[2][2]) * 2.0;
    g[3u] += t21.x;
    g[4u] += 2.0 * t21.y;
    g[5u] += t21.z;
    let t22 = (ty2 * bx[0][2] + ty5 * bx[1][2] + ty8 * bx[2][2]) * 1.0;
    g[4u] += t22.x;
    g[5u] += 2.0 * t22.y;
    g[6u] += t22.z;
    seg[0u] = g[0u] * 1.0;
    seg[1u] = g[1u] * 0.16666666666666666;
    seg[2u] = g[2u] * 0.06666666666666667;
    seg[3u] = g[3u] * 0.05;
    seg[4u] = g[4u] * 0.06666666666666667;
    seg[5u] = g[5u] * 0.16666666666666666;
    seg[6u] = g[6u] * 1.0;
    seg_start = start;
    seg_length = max(length - start, 1e-30);
}

// The segment's g at t.
fn seg_eval(t: f32) -> f32 {
    return seg_eval_and_derivative(t).x;
}

// f at distance s along the ray (for the shared helpers).
fn field_at(s: f32) -> f32 {
    return seg_eval((s - seg_start) / seg_length);
}

fn variations(b: array<f32, 7>) -> u32 {
    return select(0u, 1u, (b[0] < 0.0) != (b[1] < 0.0)) + select(0u, 1u, (b[1] < 0.0) != (b[2] < 0.0))
        + select(0u, 1u, (b[2] < 0.0) != (b[3] < 0.0)) + select(0u, 1u, (b[3] < 0.0) != (b[4] < 0.0))
        + select(0u, 1u, (b[4] < 0.0) != (b[5] < 0.0)) + select(0u, 1u, (b[5] < 0.0) != (b[6] < 0.0));
}

// The segment's g and g' at t: de Casteljau down to degree 1, unrolled.
fn seg_eval_and_derivative(t: f32) -> vec2<f32> {
    let a0 = mix(seg[0u], seg[1u], t);
    let a1 = mix(seg[1u], seg[2u], t);
    let a2 = mix(seg[2u], seg[3u], t);
    let a3 = mix(seg[3u], seg[4u], t);
    let a4 = mix(seg[4u], seg[5u], t);
    let a5 = mix(seg[5u], seg[6u], t);
    let b0 = mix(a0, a1, t);
    let b1 = mix(a1, a2, t);
    let b2 = mix(a2, a3, t);
    let b3 = mix(a3, a4, t);
    let b4 = mix(a4, a5, t);
    let c0 = mix(b0, b1, t);
    let c1 = mix(b1, b2, t);
    let c2 = mix(b2, b3, t);
    let c3 = mix(b3, b4, t);
    let d0 = mix(c0, c1, t);
    let d1 = mix(c1, c2, t);
    let d2 = mix(c2, c3, t);
    let e0 = mix(d0, d1, t);
    let e1 = mix(d1, d2, t);
    return vec2<f32>(mix(e0, e1, t), 6.0 * (e1 - e0));
}

// The root of `seg` (the segment or, copied there, a piece of it) when
// seg[0] < 0 and its coefficients change sign once, in its own t: Newton's
// method kept inside the bracket, from the regula falsi point, bisecting where
// a Newton step would leave the bracket or fails to halve the last step (the
// `refine` of exact.rs, with the same stopping rules). Each evaluation of g
// (with g') adds one to `work`.
fn refine(tol: f32) -> f32 {
    var lo = 0.0;
    var hi = 1.0;
    let flo = seg[0];
    let fhi = seg[6];
    if fhi == 0.0 {
        // The root sits at the end; it is the only one, and g < 0 before it.
        return 1.0;
    }
    var t = clamp(lo - flo * (hi - lo) / (fhi - flo), 0.0, 1.0);
    var last_step = hi - lo;
    for (var i = 0u; i < MAX_REFINE; i++) {
        let f = seg_eval_and_derivative(t);
        work += 1.0;
        if f.x < 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t - f.x / f.y;
        // A step that rounds to nothing (t is the root to rounding) is taken, and
        // ends the refinement, though t is an end of the bracket.
        let inside = (newton > lo && newton < hi) || newton == t;
        var next = 0.5 * (lo + hi);
        if inside && abs(newton - t) < 0.5 * last_step {
            next = newton;
        }
        last_step = abs(next - t);
        t = next;
        if last_step <= 0.25 * tol || hi - lo <= tol {
            break;
        }
    }
    return clamp(t, lo, hi);
}

fn range7(b: array<f32, 7>) -> vec2<f32> {
    let lo = min(min(min(b[0], b[1]), min(b[2], b[3])), min(min(b[4], b[5]), b[6]));
    let hi = max(max(max(b[0], b[1]), max(b[2], b[3])), max(max(b[4], b[5]), b[6]));
    return vec2<f32>(lo, hi);
}

// The polynomial with coefficients c split at t: its coefficients on [0, t]
// and on [t, 1], each rescaled to [0, 1] (one de Casteljau triangle, unrolled).
struct Halves {
    left: array<f32, 7>,
    right: array<f32, 7>,
};

fn split_at(c: array<f32, 7>, t: f32) -> Halves {
    let l1_0 = mix(c[0], c[1], t);
    let l1_1 = mix(c[1], c[2], t);
    let l1_2 = mix(c[2], c[3], t);
    let l1_3 = mix(c[3], c[4], t);
    let l1_4 = mix(c[4], c[5], t);
    let l1_5 = mix(c[5], c[6], t);
    let l2_0 = mix(l1_0, l1_1, t);
    let l2_1 = mix(l1_1, l1_2, t);
    let l2_2 = mix(l1_2, l1_3, t);
    let l2_3 = mix(l1_3, l1_4, t);
    let l2_4 = mix(l1_4, l1_5, t);
    let l3_0 = mix(l2_0, l2_1, t);
    let l3_1 = mix(l2_1, l2_2, t);
    let l3_2 = mix(l2_2, l2_3, t);
    let l3_3 = mix(l2_3, l2_4, t);
    let l4_0 = mix(l3_0, l3_1, t);
    let l4_1 = mix(l3_1, l3_2, t);
    let l4_2 = mix(l3_2, l3_3, t);
    let l5_0 = mix(l4_0, l4_1, t);
    let l5_1 = mix(l4_1, l4_2, t);
    let l6_0 = mix(l5_0, l5_1, t);
    return Halves(
        array<f32, 7>(c[0], l1_0, l2_0, l3_0, l4_0, l5_0, l6_0),
        array<f32, 7>(l6_0, l5_1, l4_2, l3_3, l2_4, l1_5, c[6]),
    );
}

// The coefficients of the segment's g on [a, b], from the whole segment's.
fn piece_of(whole: array<f32, 7>, a: f32, b: f32) -> array<f32, 7> {
    let right = split_at(whole, a).right;
    return split_at(right, (b - a) / max(1.0 - a, 1e-30)).left;
}

// The first t in [0, 1] where the segment crosses from below zero, or -1: the
// pieces [k / 2^d, (k + 1) / 2^d] are visited depth first, nearest first,
// without a stack (the path is the integer k), so that no large private array
// is needed (llvmpipe zero-fills those for every fragment).
fn first_crossing(tol: f32) -> f32 {
    let whole = seg;
    var depth = 0u;
    var k = 0u;
    for (var pieces = 0u; pieces < MAX_PIECES; pieces++) {
        work += 1.0;
        let width = 1.0 / f32(1u << depth);
        let lo = f32(k) * width;
        let b = piece_of(whole, lo, lo + width);
        let r = range7(b);
        var descend = false;
        if !(r.y < 0.0 || r.x >= 0.0) {
            if variations(b) == 1u {
                if b[0] < 0.0 {
                    seg = b;
                    return lo + width * refine(tol / width);
                }
            } else if width <= tol || depth >= MAX_DEPTH {
                return lo + 0.5 * width;
            } else {
                descend = true;
            }
        }
        if descend {
            depth += 1u;
            k *= 2u;
        } else {
            // The next piece to the right: climb while this is a right child.
            while depth > 0u && (k & 1u) == 1u {
                depth -= 1u;
                k >>= 1u;
            }
            if depth == 0u {
                return -1.0;
            }
            k += 1u;
        }
    }
    return -1.0;
}

// The distance from the segment's start of the cell's first crossing on
// [0, length], extended by `overlap` at both ends (so that a crossing on a
// face is seen by one of its two cells whichever way each rounds), or -1.
fn segment_hit(length: f32, overlap: f32) -> f32 {
    let h = min(frame.h.x, min(frame.h.y, frame.h.z));
    setup_bernstein_segment(-overlap, length + overlap);
    // The common path: no root in the cell (all coefficients of one sign).
    work += 1.0;
    let r = range7(seg);
    if r.y < 0.0 || r.x >= 0.0 {
        return -1.0;
    }
    let tol = max(frame.tolerance * h / seg_length, 1e-7);
    var t = -1.0;
    // The next most common: one sign change, from below (exactly one root).
    if variations(seg) == 1u {
        if seg[0] >= 0.0 {
            return -1.0;
        }
        t = refine(tol);
    } else {
        t = first_crossing(tol);
    }
    if t < 0.0 {
        return -1.0;
    }
    return seg_start + t * seg_length;
}
