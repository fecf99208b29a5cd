//! Tests that the CPU and WGSL twins of `exact`'s root refinement stay one
//! algorithm: `refine` of `shaders/exact.wgsl`, run in a compute shader on the
//! same segments as `refine` of `crate::exact`, finds the same roots with the
//! same number of evaluations of g.

use wgpu::util::DeviceExt;

use super::targets::map_read;
use super::{GpuContext, shaders};
use crate::exact::refine_counting;

/// A compute entry point after the `exact` shader: case n's 7 coefficients
/// and tolerance in `cases[8 n ..]`, its root and `work` out.
const REFINE_CASES: &str = r#"
@group(0) @binding(10) var<storage, read> cases: array<f32>;
@group(0) @binding(11) var<storage, read_write> refined: array<vec2<f32>>;

@compute @workgroup_size(64)
fn refine_cases(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = id.x;
    if n >= arrayLength(&refined) {
        return;
    }
    for (var k = 0u; k < 7u; k++) {
        seg[k] = cases[8u * n + k];
    }
    work = 0.0;
    let t = refine(cases[8u * n + 7u]);
    refined[n] = vec2<f32>(t, work);
}
"#;

/// Segments with one sign change, from below: 7 coefficients and a tolerance each.
fn cases(count: usize) -> Vec<[f32; 8]> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    (0..count)
        .map(|n| {
            let negatives = 1 + n % 6;
            let mut case = [0.0; 8];
            for (k, c) in case[..7].iter_mut().enumerate() {
                let magnitude = 0.1 + 0.9 * next();
                *c = if k < negatives { -magnitude } else { magnitude };
            }
            case[7] = [1e-3, 1e-4, 1e-5][n % 3];
            case
        })
        .collect()
}

/// The WGSL `refine`'s root and `work` for each case.
fn refine_on_gpu(ctx: &GpuContext, cases: &[[f32; 8]]) -> Vec<[f32; 2]> {
    let device = &ctx.device;
    let source = shaders::compact(1, &[shaders::EXACT_PASS, REFINE_CASES]);
    let module = shaders::module(device, "refine cases", &source);
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("refine cases"),
        layout: None,
        module: &module,
        entry_point: Some("refine_cases"),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("cases"),
        contents: bytemuck::cast_slice(cases),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let bytes = (cases.len() * 8) as u64;
    let buffer = |label, usage| {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes,
            usage,
            mapped_at_creation: false,
        })
    };
    let output = buffer("refined", wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC);
    let readback = buffer(
        "refined readback",
        wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
    );
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("refine cases"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 10,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 11,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((cases.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, bytes);
    ctx.queue.submit([encoder.finish()]);
    bytemuck::pod_collect_to_vec(&map_read(device, &readback).expect("read back"))
}

#[test]
fn the_wgsl_refine_evaluates_g_as_often_as_the_cpu_refine() {
    let ctx = match GpuContext::from_env() {
        Ok(ctx) => ctx,
        Err(e) => {
            assert!(!cellmarch_testkit::gpu_required(), "CELLMARCH_REQUIRE_GPU is set: {e}");
            eprintln!("note: no GPU adapter ({e}); skipped");
            return;
        }
    };
    let cases = cases(600);
    let gpu = refine_on_gpu(&ctx, &cases);
    let mut apart = Vec::new();
    for (case, [t, work]) in cases.iter().zip(&gpu) {
        let g: [f64; 7] = std::array::from_fn(|k| f64::from(case[k]));
        let tol = f64::from(case[7]);
        let (root, evaluations) = refine_counting(&g, tol);
        // Both stop within the tolerance of the one root (f32 against f64).
        assert!(
            (f64::from(*t) - root).abs() <= tol + 1e-6,
            "{case:?}: {t} against {root}"
        );
        let work = *work as u32;
        if work != evaluations {
            apart.push((work, evaluations, *case));
        }
    }
    // f32 rounding may move a stopping test by one evaluation, rarely.
    let far: Vec<_> = apart.iter().filter(|(w, e, _)| w.abs_diff(*e) > 1).collect();
    assert!(
        far.is_empty() && apart.len() * 20 <= cases.len(),
        "of {} cases {} differ, {} by more than one (WGSL, CPU evaluations): {:?}",
        cases.len(),
        apart.len(),
        far.len(),
        &far[..far.len().min(5)]
    );
}
