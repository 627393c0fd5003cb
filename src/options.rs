//! Render options: plain structs with public fields.

use crate::error::{Error, Result};
use crate::scene::ShadingMode;
use crate::shading::opacity::OpacityModel;

/// Which back end renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Our own rasterizer, parallel over tiles with rayon.
    Cpu,
    /// wgpu (Vulkan; lavapipe where there is no hardware GPU).
    Gpu,
    /// The GPU when an adapter exists, else the CPU.
    Auto,
}

impl Backend {
    /// Name as the CLI writes it.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::Gpu => "gpu",
            Backend::Auto => "auto",
        }
    }
}

impl std::str::FromStr for Backend {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "cpu" => Ok(Backend::Cpu),
            "gpu" => Ok(Backend::Gpu),
            "auto" => Ok(Backend::Auto),
            _ => Err(Error::UnknownName {
                kind: "back end",
                name: s.into(),
                known: "cpu, gpu, auto".into(),
            }),
        }
    }
}

pub use crate::strategy::Strategy;

/// Largest width or height accepted.
pub const MAX_DIMENSION: u32 = 16384;

/// Default budget for per-frame storage: 4 GiB.
pub const DEFAULT_MAX_MEMORY: u64 = 4 << 30;

/// Everything that controls a render besides the scene.
/// Construct with `..RenderOptions::default()`; new fields get defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Back end.
    pub backend: Backend,
    /// Compositing strategy.
    pub strategy: Strategy,
    /// Opacity model for translucent fragments.
    pub opacity: OpacityModel,
    /// Overrides every material's shading mode when set.
    pub shading: Option<ShadingMode>,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Premultiplied linear RGBA behind everything.
    pub background: [f32; 4],
    /// Lengthen the path through slabs at grazing angles (`1/|n.v|`, clamped).
    pub grazing: bool,
    /// Worker threads of the CPU back end (`None`: rayon's default).
    pub threads: Option<usize>,
    /// Budget for per-frame storage in bytes (fragment lists, targets).
    pub max_memory: u64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            backend: Backend::Cpu,
            strategy: Strategy::ABuffer,
            opacity: OpacityModel::Exact,
            shading: None,
            width: 512,
            height: 512,
            background: [0.0, 0.0, 0.0, 1.0],
            grazing: false,
            threads: None,
            max_memory: DEFAULT_MAX_MEMORY,
        }
    }
}

impl RenderOptions {
    /// Checks sizes and colours; the error names the option.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::option(
                "size",
                format!("{}x{} has a zero dimension", self.width, self.height),
            ));
        }
        if self.width > MAX_DIMENSION || self.height > MAX_DIMENSION {
            let bytes = self.width as u64 * self.height as u64 * 16;
            return Err(Error::option(
                "size",
                format!(
                    "{}x{} exceeds the largest dimension {MAX_DIMENSION} (the frame alone would need {bytes} bytes)",
                    self.width, self.height
                ),
            ));
        }
        let frame_bytes = self.width as u64 * self.height as u64 * 16;
        if frame_bytes > self.max_memory {
            return Err(Error::OutOfMemory {
                what: "the frame".into(),
                needed: frame_bytes,
                budget: self.max_memory,
            });
        }
        if self.background.iter().any(|c| !c.is_finite() || *c < 0.0) || self.background[3] > 1.0 {
            return Err(Error::option(
                "background",
                format!("{:?} is not premultiplied RGBA in [0, 1]", self.background),
            ));
        }
        if self.threads == Some(0) {
            return Err(Error::option("threads", "must be at least 1"));
        }
        Ok(())
    }
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let bad = || Error::option("size", format!("'{s}' is not WxH (e.g. 512x512)"));
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        w.trim().parse().map_err(|_| bad())?,
        h.trim().parse().map_err(|_| bad())?,
    ))
}

/// Parses a byte count: a plain number or one with a `K`, `M` or `G` suffix
/// (powers of 1024), e.g. `512M`.
pub fn parse_bytes(s: &str) -> Result<u64> {
    let bad = || {
        Error::option(
            "max-memory",
            format!("'{s}' is not a byte count (e.g. 4G, 512M, 1000000)"),
        )
    };
    let t = s.trim();
    let (num, mult) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('K') => (&t[..t.len() - 1], 1u64 << 10),
        Some('M') => (&t[..t.len() - 1], 1 << 20),
        Some('G') => (&t[..t.len() - 1], 1 << 30),
        _ => (t, 1),
    };
    let n: u64 = num.trim().parse().map_err(|_| bad())?;
    n.checked_mul(mult).ok_or_else(bad)
}
