// The debug overlay of the active cells' outlines (after `common.wgsl`): each
// cell's 12 edges as a line list, 24 vertices per instance, blended over the
// frame's colour where they are not hidden: a point of an edge shows where it
// lies less than one cell behind the frame's surface (its Z), so the cells at
// the visible surface are outlined and those behind it are not.

// Per active cell: its linear index (k * ny + j) * nx + i.
@group(0) @binding(1) var<storage, read> outline_cells: array<u32>;
// The frame's view-axis depth, +inf where nothing was hit.
@group(0) @binding(2) var frame_z: texture_2d<f32>;

struct OutlineVertex {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
};

// The cube's 12 edges as corner pairs (corner bits x = 1, y = 2, z = 4).
const EDGES: array<u32, 24> = array<u32, 24>(
    0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u,
    0u, 2u, 1u, 3u, 4u, 6u, 5u, 7u,
    0u, 4u, 1u, 5u, 2u, 6u, 3u, 7u,
);

const OUTLINE_COLOR: vec4<f32> = vec4<f32>(0.1, 0.9, 0.4, 0.35);

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32, @builtin(instance_index) instance: u32) -> OutlineVertex {
    let c = EDGES[vertex % 24u];
    let corner = vec3<f32>(f32(c & 1u), f32((c >> 1u) & 1u), f32((c >> 2u) & 1u));
    let cell = vec3<f32>(cell_of_index(outline_cells[instance]));
    var out: OutlineVertex;
    out.position = (cell + corner) * frame.h;
    out.clip = frame.view_proj * vec4<f32>(out.position, 1.0);
    return out;
}

// `common.wgsl` asks every pass for the field along the ray; the overlay has none.
fn field_at(s: f32) -> f32 {
    return 0.0;
}

@fragment
fn fs_main(in: OutlineVertex) -> @location(0) vec4<f32> {
    let depth = dot(frame.forward, in.position - frame.eye);
    let surface = textureLoad(frame_z, vec2<i32>(in.clip.xy), 0).r;
    let cell = max(frame.h.x, max(frame.h.y, frame.h.z));
    if !(depth <= surface + cell) {
        discard;
    }
    return OUTLINE_COLOR;
}
