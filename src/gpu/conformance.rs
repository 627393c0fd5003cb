//! WGSL shading conformance: runs the shader functions (`shaders/*.wgsl`)
//! in a compute pass over a table of [`ConformanceCase`]s, so that tests can
//! compare them with the Rust functions in `shading/`; and the A-buffer's
//! per-pixel key sort over a hand-made key list ([`sort_keys`]), whose tie
//! order no render on lavapipe can show (fragments arrive there in
//! primitive order, already sorted on ties). Not used by renders; the
//! pipeline is built on each call.

use super::layout::ConformanceCase;
use super::pipelines::{module_source, DeviceShaders};
use super::variants::ShaderFeatures;
use super::GpuRenderer;
use crate::error::{Error, Result};
use wgpu::util::DeviceExt;

/// The operations a [`ConformanceCase`] can name (`op`), with the WGSL call.
pub mod op {
    /// `expm1(a.x)`.
    pub const EXPM1: u32 = 0;
    /// `exact_opacity(a.x)`.
    pub const EXACT_OPACITY: u32 = 1;
    /// `linear_opacity(a.x)`.
    pub const LINEAR_OPACITY: u32 = 2;
    /// `transmittance(a.x)`.
    pub const TRANSMITTANCE: u32 = 3;
    /// `exact_opacity(alpha_optical_depth(a.x))`.
    pub const ALPHA_ROUND_TRIP: u32 = 4;
    /// `brdf(model, params = a, spec_color = b; n = z, t = x, b = y, l = c, v = d)`:
    /// diffuse in `r0`, specular in `r1`.
    pub const BRDF: u32 = 5;
    /// `beckmann(a.x, a.y)`, `geometric_attenuation(a.x, a.z, a.w, b.x)`,
    /// `ashikhmin_exponent(b.y, b.z, b.w, c.x)` in `r0.xyz`;
    /// `fresnel_schlick(d.xyz, d.w)` in `r1`.
    pub const TERMS: u32 = 6;
    /// `orthonormal_tangent(a.xyz)` in `r0`; `phong_normal(b.xyz, x, y, c.xyz, z)` in `r1`.
    pub const FRAMES: u32 = 7;
    /// `log1p(a.x)`.
    pub const LOG1P: u32 = 8;
}

/// Runs entry point `entry` of the render module with
/// `shaders/conformance.wgsl` appended, in `workgroups` workgroups, with
/// `buffers` (binding, buffer, read-only) as bind group `group` (the
/// groups below it empty), and reads back `read` (`size` bytes).
fn dispatch(
    r: &GpuRenderer,
    entry: &str,
    group: u32,
    buffers: &[(u32, &wgpu::Buffer, bool)],
    workgroups: u32,
    read: (&wgpu::Buffer, u64),
) -> Result<Vec<u8>> {
    let d = &r.device;
    let scope = d.push_error_scope(wgpu::ErrorFilter::Validation);
    let src = module_source(
        DeviceShaders {
            dual_source: false,
            exact_key: r.exact_key,
        },
        &ShaderFeatures::ALL,
    )
    .map_err(Error::Gpu)?
        + include_str!("shaders/conformance.wgsl");
    let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("oit conformance"),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    let storage =
        |&(binding, _, read_only): &(u32, &wgpu::Buffer, bool)| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
    let empty = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: None,
        entries: &[],
    });
    let entries: Vec<_> = buffers.iter().map(storage).collect();
    let bgl = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: None,
        entries: &entries,
    });
    let mut layouts = vec![Some(&empty); group as usize];
    layouts.push(Some(&bgl));
    let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: None,
        bind_group_layouts: &layouts,
        immediate_size: 0,
    });
    let pipeline = d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&layout),
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let empty_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &empty,
        entries: &[],
    });
    let bound: Vec<_> = buffers
        .iter()
        .map(|&(binding, b, _)| wgpu::BindGroupEntry {
            binding,
            resource: b.as_entire_binding(),
        })
        .collect();
    let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &bgl,
        entries: &bound,
    });
    let mut enc = d.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        for g in 0..group {
            pass.set_bind_group(g, &empty_group, &[]);
        }
        pass.set_bind_group(group, &bind, &[]);
        pass.dispatch_workgroups(workgroups, 1, 1);
    }
    r.queue.submit([enc.finish()]);
    let bytes = r.read_buffer(read.0, read.1)?;
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(Error::Gpu(format!("{entry}: {e}")));
    }
    Ok(bytes)
}

/// Sorts `keys` (depth bits, primitive id) as the A-buffer sorts one
/// pixel's keys (`sort_keys` in `shaders/abuffer.wgsl`: insertion sort up
/// to 16 keys, heap sort beyond), in one invocation, and returns them.
pub fn sort_keys(r: &GpuRenderer, keys: &[[u32; 2]]) -> Result<Vec<[u32; 2]>> {
    if keys.is_empty() {
        return Ok(Vec::new());
    }
    let buffer = r
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("oit sort conformance keys"),
            contents: bytemuck::cast_slice(keys),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        });
    let size = std::mem::size_of_val(keys) as u64;
    // `frag_keys` is group 1, binding 5 (`shaders/layout.wgsl`).
    let bytes = dispatch(
        r,
        "cs_sort_conformance",
        1,
        &[(5, &buffer, false)],
        1,
        (&buffer, size),
    )?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}

/// Runs `cases`; returns `(r0, r1)` per case.
pub fn run(r: &GpuRenderer, cases: &[ConformanceCase]) -> Result<Vec<([f32; 4], [f32; 4])>> {
    if cases.is_empty() {
        return Ok(Vec::new());
    }
    let d = &r.device;
    let input = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("oit conformance cases"),
        contents: bytemuck::cast_slice(cases),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let out_size = cases.len() as u64 * 32;
    let output = d.create_buffer(&wgpu::BufferDescriptor {
        label: Some("oit conformance results"),
        size: out_size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let bytes = dispatch(
        r,
        "cs_conformance",
        2,
        &[(0, &input, true), (1, &output, false)],
        (cases.len() as u32).div_ceil(64),
        (&output, out_size),
    )?;
    let v: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&bytes);
    Ok(v.chunks_exact(2).map(|p| (p[0], p[1])).collect())
}
