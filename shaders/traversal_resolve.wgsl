// The traversal's resolve pass (after `common.wgsl`): one triangle over the
// traced pixels (scissored to them) turns each pixel's hit, written by
// `traversal.wgsl`, into the frame's targets as the raster passes fill them:
// colour, view-axis depth, normal, and the hit's depth in the depth buffer.

// Per traced pixel: the distance of its hit (or -1) with what the walk settled
// there (the curvature, NO_QUANTITY, or CAP_MARK), and the gradient there with
// the work.
@group(0) @binding(1) var hit_distance: texture_2d<f32>;
@group(0) @binding(2) var hit_gradient: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((vertex << 1u) & 2u), f32(vertex & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> ShadedAtHit {
    let pixel = vec2<i32>(position.xy);
    let hit = textureLoad(hit_distance, pixel, 0);
    let t = hit.x;
    let gradient = textureLoad(hit_gradient, pixel, 0);
    work = gradient.w;
    if !(t >= 0.0) {
        discard;
    }
    ray_dir = pixel_ray(position.xy);
    ray_start = frame.eye;
    var shaded = shaded_hit(t, gradient.xyz);
    if hit.y == CAP_MARK {
        shaded.color = vec4<f32>(vec3<f32>(frame.cap_r, frame.cap_g, frame.cap_b) * lit(shaded.normal.xyz), 1.0);
    }
    // What the walk settled, read back beside the normal (`TraversalAsks::finish`).
    shaded.normal.w = hit.y;
    return at_hit(shaded, t);
}

// `common.wgsl` asks every pass for the field along the ray; the resolve has none.
fn field_at(s: f32) -> f32 {
    return 0.0;
}
