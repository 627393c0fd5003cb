// key_hardware.wgsl: key.wgsl's stand-in for devices without 64-bit
// shader arithmetic. The sort key's depth is the hardware's interpolated
// depth, which differs from the CPU's (`depth_at` in src/cpu/shade.rs) in
// the last bits, so coincident faces may be ordered otherwise than on the
// CPU; `fma_rn` is WGSL's `fma`, fused or not as the device does it.

fn fma_rn(a: f32, b: f32, c: f32) -> f32 {
    return fma(a, b, c);
}

fn key_depth(in: VsOut) -> f32 {
    return clamp(in.position.z, 0.0, 1.0);
}
