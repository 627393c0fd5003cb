//! The GPU back end (wgpu; Vulkan, lavapipe where there is no hardware GPU).
//!
//! Mirrors the CPU back end stage by stage: [`setup`] flattens the scene
//! (view, lights and tangents from `vertex/`), `shaders/vertex.wgsl` is the
//! vertex stage (`shaders/clip.wgsl` its clipping, mirroring
//! `vertex/clip.rs`), the hardware rasterizer replaces `cpu/raster.rs` (same 8
//! sub-pixel bits and top-left rule on lavapipe; the A-buffer's resolve,
//! which shades from stored keys, recomputes the CPU's clipping and
//! weights in `shaders/refragment.wgsl`), `shaders/shade.wgsl` is
//! the shared fragment stage, [`opaque`] is the opaque pass every strategy
//! shares, and [`abuffer`], [`peel`] and [`painter`] drive the strategies.
//!
//! Design rules:
//! 1. Same answer as the CPU: the fragment stage is a function-by-function
//!    port of `shading/`; fragments are keyed on (depth bits, primitive id)
//!    (the CPU's screen-triangle index orders the same way); the A-buffer
//!    and peeling composite with the same `under`.
//! 2. Nothing is dropped silently: the A-buffer counts before it stores and
//!    renders in screen tiles when one buffer cannot hold the frame.
//! 3. A strategy or feature the device lacks is `Err(Unsupported)`, never a
//!    CPU fallback (`Backend::Auto` chooses a back end before rendering; it
//!    does not fall back mid-frame).
//! 4. Pipelines are compiled once per [`GpuRenderer`]; a frame only creates
//!    buffers, textures and bind groups.

pub mod abuffer;
pub mod conformance;
pub mod dualpeel;
pub mod fixed;
pub mod hybrid;
pub mod layout;
pub mod mboit;
pub mod mlab;
pub mod opaque;
pub mod painter;
pub mod peel;
pub mod pipelines;
pub mod setup;
pub mod timer;
pub mod variants;
pub mod wboit;
pub mod zbuffer;

use crate::backend::{pass_cost, BackEnd, Drawn};
use crate::error::{Error, Result};
use crate::frame::RenderStats;
use crate::options::{Backend, RenderOptions, Strategy};
use crate::scene::Scene;
use crate::strategy::Demand;
use layout::{counter, TileRect};
use pipelines::{DeviceShaders, Pipelines};
use setup::SceneData;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use variants::ShaderFeatures;
use wgpu::util::DeviceExt;

/// The deepest view in which `auto` on the GPU peels rather than builds an
/// A-buffer: a pass is a cheap draw, but the A-buffer needs atomics and a
/// sorting resolve.
pub const PEEL_MAX_LAYERS: u32 = 4;

/// Largest A-buffer fragment buffer whatever the device says: 1 GiB. lavapipe
/// reports a larger storage-binding limit, but offsets past 2 GiB came back
/// wrong (a 4096-layer frame at 128x128, 2 GiB of fragments, resolved to
/// garbage); larger frames are tiled instead.
pub const MAX_FRAGMENT_BUFFER: u64 = 1 << 30;

/// A frame's pixels, counters, GPU time and overflow map.
type GpuDrawn = (Vec<[f32; 4]>, RenderStats, Option<f64>, Option<Vec<u32>>);

/// The GPU renderer: a wgpu device and the back end's compiled pipelines.
/// Keep one across frames: creating it compiles the shaders.
pub struct GpuRenderer {
    #[allow(dead_code)]
    instance: wgpu::Instance,
    adapter: wgpu::Adapter,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    dual_source: bool,
    /// 64-bit shader arithmetic: sort keys are the CPU's, bit for bit.
    exact_key: bool,
    /// Compiled shader variants, by the features they were built with.
    variants: Mutex<HashMap<ShaderFeatures, Arc<Pipelines>>>,
    /// Every compilation, in order (a variant compiles once per renderer).
    compiled: Mutex<Vec<ShaderFeatures>>,
    timestamps: bool,
    float32_blendable: bool,
    /// Largest fragment buffer the A-buffer allocates, bytes: the smaller of
    /// the device's storage-binding and buffer limits, unless lowered with
    /// [`GpuRenderer::set_fragment_buffer_limit`].
    fragment_buffer_limit: u64,
}

/// What the adapter is, for reports.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    /// Adapter name (e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`).
    pub name: String,
    /// Back end (Vulkan...).
    pub backend: String,
    /// Whether the device has dual-source blending (painters with coloured absorption).
    pub dual_source_blending: bool,
    /// Whether the device has timestamp queries (`Timing::gpu_ms`).
    pub timestamp_query: bool,
}

impl GpuRenderer {
    /// A renderer on the first adapter of the primary back ends (Vulkan in
    /// this build). `Err(GpuUnavailable("no adapter: ..."))` when none exists.
    pub fn new() -> Result<GpuRenderer> {
        Self::with_backends(wgpu::Backends::PRIMARY)
    }

    /// A renderer on the first adapter of `backends`. With
    /// `Backends::empty()` no adapter can exist: the no-GPU path, for tests.
    pub fn with_backends(backends: wgpu::Backends) -> Result<GpuRenderer> {
        let (instance, adapter) = find_adapter(backends)?;
        let features = adapter.features();
        let wanted = wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::DUAL_SOURCE_BLENDING
            | wgpu::Features::FLOAT32_BLENDABLE
            | DeviceShaders::EXACT_KEY_FEATURES;
        let required_features = features & wanted;
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("oit"),
            required_features,
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| Error::GpuUnavailable(format!("device request failed: {e}")))?;
        // Errors outside an error scope must not panic (the default handler does).
        device.on_uncaptured_error(Arc::new(|e| eprintln!("oit: uncaptured GPU error: {e}")));
        let dual = required_features.contains(wgpu::Features::DUAL_SOURCE_BLENDING);
        let fragment_buffer_limit = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        Ok(GpuRenderer {
            instance,
            adapter,
            device,
            queue,
            dual_source: dual,
            exact_key: required_features.contains(DeviceShaders::EXACT_KEY_FEATURES),
            variants: Mutex::new(HashMap::new()),
            compiled: Mutex::new(Vec::new()),
            timestamps: required_features.contains(wgpu::Features::TIMESTAMP_QUERY),
            float32_blendable: required_features.contains(wgpu::Features::FLOAT32_BLENDABLE),
            fragment_buffer_limit,
        })
    }

    /// The adapter in use.
    pub fn adapter(&self) -> AdapterSummary {
        let info = self.adapter.get_info();
        AdapterSummary {
            name: info.name,
            backend: format!("{:?}", info.backend),
            dual_source_blending: self.dual_source,
            timestamp_query: self.timestamps,
        }
    }

    /// Whether the device orders fragments by the CPU's sort key bit for
    /// bit (it has `SHADER_F64` and `SHADER_INT64`, see `shaders/key.wgsl`),
    /// so that coincident faces composite in the CPU's order; otherwise the
    /// key's depth is the hardware's.
    pub fn exact_sort_key(&self) -> bool {
        self.exact_key
    }

    /// The pipelines of the shader variant with `features`, compiled on
    /// first use and cached.
    pub(crate) fn pipelines_for(&self, features: &ShaderFeatures) -> Result<Arc<Pipelines>> {
        let mut cache = self
            .variants
            .lock()
            .map_err(|_| Error::Gpu("the shader variant cache was poisoned".into()))?;
        if let Some(p) = cache.get(features) {
            return Ok(p.clone());
        }
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shaders = DeviceShaders {
            dual_source: self.dual_source,
            exact_key: self.exact_key,
        };
        let built = Pipelines::new(&self.device, shaders, features);
        let err = pollster::block_on(scope.pop());
        let p = match (built, err) {
            (Ok(p), None) => Arc::new(p),
            (Err(e), _) => return Err(Error::Gpu(format!("shader variant {features}: {e}"))),
            (_, Some(e)) => {
                return Err(Error::Gpu(format!(
                    "building the pipelines of shader variant {features}: {e}"
                )))
            }
        };
        cache.insert(*features, p.clone());
        if let Ok(mut log) = self.compiled.lock() {
            log.push(*features);
        }
        Ok(p)
    }

    /// The shader variants this renderer has compiled, in order: one per
    /// distinct [`ShaderFeatures`] of the scenes it rendered (issue 7's
    /// "a second frame does not compile again").
    pub fn compiled_variants(&self) -> Vec<ShaderFeatures> {
        self.compiled.lock().map(|v| v.clone()).unwrap_or_default()
    }

    /// The pipeline families (`gpu::pipelines`: one per strategy, plus the
    /// opaque pass) compiled so far for the shader variant with `features`;
    /// empty when that variant was never compiled.
    pub fn compiled_families(&self, features: &ShaderFeatures) -> Vec<&'static str> {
        self.variants
            .lock()
            .ok()
            .and_then(|c| c.get(features).map(|p| p.built()))
            .unwrap_or_default()
    }

    /// The features the shaders need for `scene` with `opts`: the variant a
    /// render compiles (or finds cached).
    pub fn shader_features(scene: &Scene) -> ShaderFeatures {
        ShaderFeatures::of_scene(scene)
    }

    /// Lowers the largest A-buffer fragment buffer (bytes; at least one
    /// fragment), so that tests can force tiled rendering on small frames.
    pub fn set_fragment_buffer_limit(&mut self, bytes: u64) {
        let device_limit = {
            let l = self.device.limits();
            l.max_storage_buffer_binding_size.min(l.max_buffer_size)
        };
        self.fragment_buffer_limit = bytes.clamp(
            layout::BYTES_PER_FRAGMENT,
            device_limit.min(MAX_FRAGMENT_BUFFER),
        );
    }

    fn render_frame(&self, scene: &Scene, opts: &RenderOptions) -> Result<GpuDrawn> {
        let data = SceneData::new(scene, opts);
        if matches!(
            opts.strategy,
            Strategy::PainterObject | Strategy::PainterTriangle
        ) && data.coloured_opacity
            && !self.dual_source
        {
            return Err(Error::Unsupported {
                backend: "gpu",
                what: "painters with coloured absorption (per-channel opacity) without DUAL_SOURCE_BLENDING".into(),
            });
        }
        let p = self.pipelines_for(&data.features)?;
        let ctx = FrameCtx::new(self, p, &data, opts);
        let opaque = opaque::run(&ctx)?;
        let opaque_fragments = opaque::count(&ctx, &opaque)?;
        let mut overflow_map = None;
        let (pixels, mut stats) = match opts.strategy {
            Strategy::ABuffer => abuffer::run(&ctx, &opaque)?,
            Strategy::Mlab { k } => {
                let (pixels, stats, map) = mlab::run(&ctx, &opaque, k)?;
                overflow_map = Some(map);
                (pixels, stats)
            }
            Strategy::Fixed { l, overflow } => {
                let (pixels, stats, map) = fixed::run(&ctx, &opaque, l, overflow)?;
                overflow_map = Some(map);
                (pixels, stats)
            }
            Strategy::Peel { max_layers } => peel::run(&ctx, &opaque, max_layers)?,
            Strategy::PainterObject | Strategy::PainterTriangle => painter::run(&ctx, &opaque)?,
            // Counts the translucent fragments in view, so that the driver
            // refuses the frame rather than drop them.
            Strategy::ZBuffer => zbuffer::run(&ctx, &opaque)?,
            Strategy::DualPeel => dualpeel::run(&ctx, &opaque)?,
            Strategy::Hybrid { k } => {
                let (pixels, stats, map) = hybrid::run(&ctx, &opaque, k)?;
                overflow_map = Some(map);
                (pixels, stats)
            }
            Strategy::Wboit { weight, fp16 } => {
                wboit::run(&ctx, &opaque, scene.camera_or_framing(), weight, fp16)?
            }
            Strategy::Mboit { moments } => {
                mboit::run(&ctx, &opaque, moments, &scene.camera_or_framing())?
            }
            Strategy::Auto => {
                return Err(Error::option(
                    "strategy",
                    "auto reached the GPU's draw unresolved (the driver plans it first)",
                ))
            }
        };
        stats.opaque_fragments = opaque_fragments;
        let gpu_ms = ctx.timer.finish(self)?;
        Ok((pixels, stats, gpu_ms, overflow_map))
    }

    /// Copies `size` bytes of `src` (which needs `COPY_SRC`) to the host.
    pub(crate) fn read_buffer(&self, src: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("oit readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
        self.queue.submit([enc.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the device: {e}")))?;
        rx.recv()
            .map_err(|_| Error::Gpu("mapping callback never ran".into()))?
            .map_err(|e| Error::Gpu(format!("mapping a readback buffer: {e}")))?;
        let bytes = staging
            .slice(..)
            .get_mapped_range()
            .map_err(|e| Error::Gpu(format!("reading a mapped buffer: {e}")))?
            .to_vec();
        staging.unmap();
        Ok(bytes)
    }

    /// Reads back a buffer of `u32`.
    pub(crate) fn read_u32(&self, src: &wgpu::Buffer, count: usize) -> Result<Vec<u32>> {
        let bytes = self.read_buffer(src, count as u64 * 4)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }

    /// Reads back a buffer of RGBA pixels.
    pub(crate) fn read_pixels(&self, src: &wgpu::Buffer, count: usize) -> Result<Vec<[f32; 4]>> {
        let bytes = self.read_buffer(src, count as u64 * 16)?;
        Ok(bytemuck::pod_collect_to_vec(&bytes))
    }
}

impl BackEnd for GpuRenderer {
    fn kind(&self) -> Backend {
        Backend::Gpu
    }

    fn check(&self, _scene: &Scene, opts: &RenderOptions) -> Result<()> {
        let max_dim = self.device.limits().max_texture_dimension_2d;
        if opts.width > max_dim || opts.height > max_dim {
            return Err(Error::Unsupported {
                backend: "gpu",
                what: format!(
                    "{}x{} (the device's largest texture is {max_dim})",
                    opts.width, opts.height
                ),
            });
        }
        if matches!(
            opts.strategy,
            Strategy::PainterObject | Strategy::PainterTriangle
        ) && !self.float32_blendable
        {
            return Err(Error::Unsupported {
                backend: "gpu",
                what: "painters without FLOAT32_BLENDABLE (f32 blending)".into(),
            });
        }
        if matches!(opts.strategy, Strategy::Hybrid { .. }) && !self.float32_blendable {
            return Err(Error::Unsupported {
                backend: "gpu",
                what: "hybrid's tail without FLOAT32_BLENDABLE (f32 additive blending)".into(),
            });
        }
        Ok(())
    }

    /// The scene's shader variant and the pipelines `strategy` draws with,
    /// compiled on first use: a one-time cost, outside the frame's wall time.
    fn prepare(&self, scene: &Scene, strategy: &Strategy) -> Result<()> {
        self.pipelines_for(&ShaderFeatures::of_scene(scene))?
            .prepare(strategy)
    }

    /// A peel pass is a cheap draw, but the A-buffer needs atomics and a
    /// sorting resolve ([`PEEL_MAX_LAYERS`]).
    fn cost(&self, strategy: &Strategy, demand: &Demand) -> f64 {
        match strategy {
            // Measured on lavapipe (`oit compare --backend gpu`, spheres
            // 128x128, one run, loaded 2-core machine): dualpeel 41.1 s for
            // 9 dual passes, peel 55.0 s for 18 layers: 1.5 peel passes a
            // dual pass, as on the CPU.
            Strategy::DualPeel => 1.5 * f64::from(strategy.passes(demand)),
            _ => pass_cost(strategy, demand, PEEL_MAX_LAYERS),
        }
    }

    fn draw(&self, scene: &Scene, opts: &RenderOptions) -> Result<Drawn> {
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let result = self.render_frame(scene, opts);
        let oom_err = pollster::block_on(oom.pop());
        let val_err = pollster::block_on(validation.pop());
        if let Some(e) = val_err.or(oom_err) {
            return Err(Error::Gpu(e.to_string()));
        }
        let (pixels, stats, gpu_ms, overflow_map) = result?;
        Ok(Drawn {
            pixels,
            stats,
            gpu_ms,
            overflow_map,
            stages: None,
        })
    }
}

fn find_adapter(backends: wgpu::Backends) -> Result<(wgpu::Instance, wgpu::Adapter)> {
    if backends.is_empty() {
        return Err(Error::GpuUnavailable(
            "no adapter: no graphics back end enabled".into(),
        ));
    }
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|e| Error::GpuUnavailable(format!("no adapter: {e}")))?;
    Ok((instance, adapter))
}

/// Whether a GPU adapter exists (what `Backend::Auto` asks). Cheap compared
/// with [`GpuRenderer::new`]: it compiles nothing.
pub fn adapter_available() -> bool {
    find_adapter(wgpu::Backends::PRIMARY).is_ok()
}

/// Per-frame state the strategies share: the renderer, the scene's buffers
/// and bind group, the timer.
pub struct FrameCtx<'a> {
    /// The renderer.
    pub r: &'a GpuRenderer,
    /// The pipelines of the scene's shader variant.
    pub p: Arc<Pipelines>,
    /// The flattened scene.
    pub data: &'a SceneData,
    /// Group 0.
    pub scene_group: wgpu::BindGroup,
    /// Timestamps.
    pub timer: timer::Timer,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Premultiplied background.
    pub background: [f32; 4],
    /// Budget for per-frame storage, bytes (`RenderOptions::max_memory`).
    pub max_memory: u64,
}

/// At least 256 bytes: every binding needs one element, and empty scenes have none.
fn storage_init(device: &wgpu::Device, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let mut v = bytes.to_vec();
    if v.len() < 256 {
        v.resize(256, 0);
    }
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: &v,
        usage: wgpu::BufferUsages::STORAGE,
    })
}

impl<'a> FrameCtx<'a> {
    fn new(
        r: &'a GpuRenderer,
        p: Arc<Pipelines>,
        data: &'a SceneData,
        opts: &RenderOptions,
    ) -> FrameCtx<'a> {
        let d = &r.device;
        let globals = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("oit globals"),
            contents: bytemuck::bytes_of(&data.globals),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bufs = [
            storage_init(d, "oit vertices", bytemuck::cast_slice(&data.vertices)),
            storage_init(d, "oit triangles", bytemuck::cast_slice(&data.triangles)),
            storage_init(d, "oit materials", bytemuck::cast_slice(&data.materials)),
            storage_init(d, "oit lights", bytemuck::cast_slice(&data.lights)),
            storage_init(d, "oit textures", bytemuck::cast_slice(&data.textures)),
            storage_init(d, "oit texels", bytemuck::cast_slice(&data.texels)),
            storage_init(d, "oit draw order", bytemuck::cast_slice(&data.order)),
        ];
        let mut entries = vec![wgpu::BindGroupEntry {
            binding: 0,
            resource: globals.as_entire_binding(),
        }];
        entries.extend(bufs.iter().enumerate().map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32 + 1,
            resource: b.as_entire_binding(),
        }));
        let scene_group = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("oit scene"),
            layout: &p.group0,
            entries: &entries,
        });
        FrameCtx {
            r,
            p,
            data,
            scene_group,
            timer: timer::Timer::new(d, r.timestamps),
            width: opts.width,
            height: opts.height,
            background: opts.background,
            max_memory: opts.max_memory,
        }
    }

    /// Pixels in the frame.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// A zeroed storage buffer of `size` bytes (at least 256) that can be
    /// copied from and cleared.
    pub fn storage(&self, label: &str, size: u64) -> wgpu::Buffer {
        self.r.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(256).next_multiple_of(4),
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// A buffer initialised with `bytes`, bound read-only or as a uniform.
    pub fn init(&self, label: &str, bytes: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let mut v = bytes.to_vec();
        if v.len() < 256 {
            v.resize(256, 0);
        }
        self.r
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &v,
                usage,
            })
    }

    /// A tile-rect uniform.
    pub fn tile(&self, rect: TileRect) -> wgpu::Buffer {
        self.init(
            "oit tile",
            bytemuck::bytes_of(&rect),
            wgpu::BufferUsages::UNIFORM,
        )
    }

    /// The counter buffer ([`counter::COUNT`] u32).
    pub fn counters(&self) -> wgpu::Buffer {
        self.storage("oit counters", counter::COUNT as u64 * 4)
    }

    /// A dummy render target of the frame's size for storage-writing passes.
    pub fn dummy_target(&self) -> wgpu::TextureView {
        self.r
            .device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("oit dummy target"),
                size: wgpu::Extent3d {
                    width: self.width,
                    height: self.height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: pipelines::DUMMY_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default())
    }

    /// Submits `enc`.
    pub fn submit(&self, enc: wgpu::CommandEncoder) {
        self.r.queue.submit([enc.finish()]);
    }

    /// A new command encoder.
    pub fn encoder(&self) -> wgpu::CommandEncoder {
        self.r
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default())
    }

    /// Dispatch size covering `n` invocations in 64-wide groups, 2D when
    /// one dimension would exceed the device's limit (see `flat_index`).
    pub fn groups(&self, n: u32) -> (u32, u32) {
        let g = n.div_ceil(64).max(1);
        let max = self
            .r
            .device
            .limits()
            .max_compute_workgroups_per_dimension
            .max(1);
        if g <= max {
            (g, 1)
        } else {
            (max, g.div_ceil(max))
        }
    }
}

/// The group-1 resources of a pass; unset slots get small dummy buffers.
#[derive(Default)]
pub struct Group1<'b> {
    /// Binding 2.
    pub tile: Option<&'b wgpu::Buffer>,
    /// Binding 3.
    pub counts: Option<&'b wgpu::Buffer>,
    /// Binding 4.
    pub offsets: Option<&'b wgpu::Buffer>,
    /// Binding 5: the A-buffer's keys.
    pub fragments: Option<&'b wgpu::Buffer>,
    /// Binding 6.
    pub out_pixels: Option<&'b wgpu::Buffer>,
    /// Binding 7.
    pub counters: Option<&'b wgpu::Buffer>,
    /// Binding 8.
    pub peel_bound: Option<&'b wgpu::Buffer>,
    /// Binding 9.
    pub peel_nearest: Option<&'b wgpu::Buffer>,
    /// Binding 10: per-pixel accumulators (peeling; the A-buffer's chunked resolve).
    pub accums: Option<&'b wgpu::Buffer>,
}

impl Group1<'_> {
    /// Builds the bind group over the opaque pass's targets.
    pub fn build(&self, ctx: &FrameCtx, opaque: &opaque::OpaqueTargets) -> wgpu::BindGroup {
        let d = &ctx.r.device;
        let default_tile = ctx.tile(TileRect {
            x0: 0,
            y0: 0,
            width: ctx.width,
            height: ctx.height,
        });
        let slots = [
            self.counts,
            self.offsets,
            self.fragments,
            self.out_pixels,
            self.counters,
            self.peel_bound,
            self.peel_nearest,
            self.accums,
        ];
        let dummies: Vec<Option<wgpu::Buffer>> = slots
            .iter()
            .map(|s| {
                if s.is_none() {
                    Some(ctx.storage("oit unused", 256))
                } else {
                    None
                }
            })
            .collect();
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&opaque.color_view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::TextureView(&opaque.key_view),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: self.tile.unwrap_or(&default_tile).as_entire_binding(),
            },
        ];
        for (k, &(binding, _)) in pipelines::GROUP1_STORAGE.iter().enumerate() {
            let buf = slots[k]
                .or(dummies[k].as_ref())
                .expect("a slot or its dummy");
            entries.push(wgpu::BindGroupEntry {
                binding,
                resource: buf.as_entire_binding(),
            });
        }
        d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("oit compositing"),
            layout: &ctx.p.group1,
            entries: &entries,
        })
    }
}
