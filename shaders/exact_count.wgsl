// Counting the fragments that run `exact`'s fragment shader (after `exact.wgsl`).
// The early depth test is done here in software, in draw order, against the
// cube-face depth of the nearest hit so far (`nearest`, f32 bits, 1.0 = far), as
// the real pass's early test does with its depth buffer: a fragment at or behind
// it is rejected before it runs; one that runs and whose ray meets its cell's
// box is counted, and a hit moves `nearest`.

// At bindings 1 and 2, before the cells' chunks (`exact_count.rs`):
// lavapipe (Mesa 22.3) lost the atomic adds to a writable buffer bound after
// eight read-only ones.
@group(0) @binding(1) var<storage, read_write> fragments: array<atomic<u32>>;
@group(0) @binding(2) var<storage, read_write> nearest: array<atomic<u32>>;

@fragment
fn fs_count(in: VsOut) -> Shaded {
    let pixel = u32(in.clip.y) * frame.image_width + u32(in.clip.x);
    let depth = bitcast<u32>(in.clip.z);
    let b = surface_box(in.cell);
    let span = pixel_span(in, b[0], b[1]);
    // Fragments of the boxes' dilation that the ray misses stop before any work.
    if depth < atomicLoad(&nearest[pixel]) && span.y > span.x {
        atomicAdd(&fragments[pixel], 1u);
        if exact_hit(in) >= 0.0 {
            atomicMin(&nearest[pixel], depth);
        }
    }
    discard;
}
