// One cell's polynomial, shared by the raster passes of the compact layout and
// the traversal: its 27 Bernstein values `coef` (index 9 x + 3 y + z), evaluated
// at a distance s along the ray from the segment's start.

var<private> coef: array<f32, 27>;
// The cell-local position (in cells) where s = 0, and the ray's direction in
// cells per unit of s: set by whoever loads the cell, from positions taken
// relative to the eye's cell in exact integer offsets (`frame.eye_cell`), so
// that two cells reached at the same s see the same point.
var<private> seg_local: vec3<f32>;
var<private> ray_dir_cells: vec3<f32>;

fn local_at(s: f32) -> vec3<f32> {
    return seg_local + ray_dir_cells * s;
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
    return g / frame.h;
}

// The Hessian (world units) at distance s: second derivatives of the
// Bernstein basis are (2, -4, 2) along each axis.
fn hessian_at(s: f32) -> mat3x3<f32> {
    let u = local_at(s);
    let b = mat3x3<f32>(bern(u.x), bern(u.y), bern(u.z));
    let d = mat3x3<f32>(bern_d(u.x), bern_d(u.y), bern_d(u.z));
    let dd = vec3<f32>(2.0, -4.0, 2.0);
    let h = frame.h;
    let xx = bernstein_lines(b[2], b[1], dd) / (h.x * h.x);
    let yy = bernstein_lines(b[2], dd, b[0]) / (h.y * h.y);
    let zz = bernstein_lines(dd, b[1], b[0]) / (h.z * h.z);
    let xy = bernstein_lines(b[2], d[1], d[0]) / (h.x * h.y);
    let xz = bernstein_lines(d[2], b[1], d[0]) / (h.x * h.z);
    let yz = bernstein_lines(d[2], d[1], b[0]) / (h.y * h.z);
    return mat3x3<f32>(vec3<f32>(xx, xy, xz), vec3<f32>(xy, yy, yz), vec3<f32>(xz, yz, zz));
}
