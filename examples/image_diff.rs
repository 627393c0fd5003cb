//! The largest difference between two linear EXR images of one size, per
//! channel (alpha included), and how many pixels differ at all:
//! `cargo run --release --example image_diff -- a.exr b.exr`. Used by
//! `scripts/same-images` to say by how much two builds' images differ.
//! A NaN in one image and not at the same place in the other counts as an
//! infinite difference.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = args.as_slice() else {
        return Err("usage: image_diff A.exr B.exr".into());
    };
    let a = image::open(a)?.into_rgba32f();
    let b = image::open(b)?.into_rgba32f();
    if a.dimensions() != b.dimensions() {
        return Err(format!(
            "sizes differ: {:?} and {:?}",
            a.dimensions(),
            b.dimensions()
        )
        .into());
    }
    let mut worst = [0.0f64; 4];
    let mut differ = 0usize;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let mut any = false;
        for c in 0..4 {
            let (x, y) = (p[c], q[c]);
            let d = if x.is_nan() || y.is_nan() {
                if x.is_nan() && y.is_nan() {
                    0.0
                } else {
                    f64::INFINITY
                }
            } else {
                (x as f64 - y as f64).abs()
            };
            any |= d > 0.0 || x.to_bits() != y.to_bits();
            worst[c] = worst[c].max(d);
        }
        differ += any as usize;
    }
    println!(
        "max |diff| r {:.3e} g {:.3e} b {:.3e} a {:.3e}; {differ} of {} pixels differ",
        worst[0],
        worst[1],
        worst[2],
        worst[3],
        a.width() as usize * a.height() as usize
    );
    Ok(())
}
