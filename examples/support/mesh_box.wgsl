// A host's own mesh for the examples and the compositing test: a box lo..hi,
// transformed by `model`, its 36 vertices made from the vertex index, each face
// of one flat shade of `color`.

struct MeshBox {
    view_proj: mat4x4<f32>,
    model: mat4x4<f32>,
    lo: vec4<f32>,
    hi: vec4<f32>,
    color: vec4<f32>,
    // 1: shade the faces (0.55 to 1.0 of `color`); 0: `color` exactly.
    shade: vec4<f32>,
};

@group(0) @binding(0) var<uniform> mesh: MeshBox;

// Two triangles per face, corners as bits x = 1, y = 2, z = 4.
const CORNERS = array<u32, 36>(
    0u, 6u, 2u, 0u, 4u, 6u, 1u, 3u, 7u, 1u, 7u, 5u, 0u, 5u, 4u, 0u, 1u, 5u,
    2u, 6u, 7u, 2u, 7u, 3u, 0u, 3u, 1u, 0u, 2u, 3u, 4u, 5u, 7u, 4u, 7u, 6u,
);

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) face: u32,
};

@vertex
fn vs_main(@builtin(vertex_index) vertex: u32) -> VsOut {
    let c = CORNERS[vertex];
    let bits = vec3<f32>(f32(c & 1u), f32((c >> 1u) & 1u), f32((c >> 2u) & 1u));
    let p = mix(mesh.lo.xyz, mesh.hi.xyz, bits);
    var out: VsOut;
    out.clip = mesh.view_proj * mesh.model * vec4<f32>(p, 1.0);
    out.face = vertex / 6u;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let k = mix(1.0, 0.55 + 0.09 * f32(in.face), mesh.shade.x);
    return vec4<f32>(mesh.color.rgb * k, 1.0);
}
