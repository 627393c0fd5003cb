//! GPU time from timestamp queries: every pass of a frame writes a
//! timestamp at its beginning and end; the frame's `gpu_ms` is the sum of
//! the passes' spans (so host round trips between submissions, e.g. the
//! peeling counters, are not counted). `None` where the adapter lacks
//! `TIMESTAMP_QUERY` or a frame has more passes than the query set holds.

use super::GpuRenderer;
use crate::error::Result;
use std::cell::Cell;
use wgpu::*;

/// Queries per frame (wgpu's largest query set).
const CAPACITY: u32 = 4096;

/// Timestamp bookkeeping of one frame.
pub struct Timer {
    set: Option<QuerySet>,
    next: Cell<u32>,
    overflow: Cell<bool>,
}

impl Timer {
    /// A timer, inert when `enabled` is false.
    pub fn new(device: &Device, enabled: bool) -> Timer {
        let set = enabled.then(|| {
            device.create_query_set(&QuerySetDescriptor {
                label: Some("oit timestamps"),
                ty: QueryType::Timestamp,
                count: CAPACITY,
            })
        });
        Timer {
            set,
            next: Cell::new(0),
            overflow: Cell::new(false),
        }
    }

    fn pair(&self) -> Option<(&QuerySet, u32)> {
        let set = self.set.as_ref()?;
        let i = self.next.get();
        if i + 2 > CAPACITY {
            self.overflow.set(true);
            return None;
        }
        self.next.set(i + 2);
        Some((set, i))
    }

    /// Timestamp writes for a render pass.
    pub fn render(&self) -> Option<RenderPassTimestampWrites<'_>> {
        self.pair().map(|(query_set, i)| RenderPassTimestampWrites {
            query_set,
            beginning_of_pass_write_index: Some(i),
            end_of_pass_write_index: Some(i + 1),
        })
    }

    /// Timestamp writes for a compute pass.
    pub fn compute(&self) -> Option<ComputePassTimestampWrites<'_>> {
        self.pair()
            .map(|(query_set, i)| ComputePassTimestampWrites {
                query_set,
                beginning_of_pass_write_index: Some(i),
                end_of_pass_write_index: Some(i + 1),
            })
    }

    /// Resolves the queries and returns the summed pass time in milliseconds.
    pub fn finish(&self, r: &GpuRenderer) -> Result<Option<f64>> {
        let Some(set) = &self.set else {
            return Ok(None);
        };
        let next = self.next.get();
        if self.overflow.get() || next == 0 {
            return Ok(None);
        }
        let size = next as u64 * 8;
        let resolve = r.device.create_buffer(&BufferDescriptor {
            label: Some("oit timestamps resolve"),
            size,
            usage: BufferUsages::QUERY_RESOLVE | BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let mut enc = r
            .device
            .create_command_encoder(&CommandEncoderDescriptor::default());
        enc.resolve_query_set(set, 0..next, &resolve, 0);
        r.queue.submit([enc.finish()]);
        let bytes = r.read_buffer(&resolve, size)?;
        let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&bytes);
        let period = r.queue.get_timestamp_period() as f64;
        let total: u64 = ticks
            .chunks_exact(2)
            .map(|p| p[1].saturating_sub(p[0]))
            .sum();
        Ok(Some(total as f64 * period * 1e-6))
    }
}
