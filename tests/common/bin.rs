//! Running the `oit` binary from a test (the test binaries that have it:
//! those that require the `cli` feature).

/// Runs `oit` with `args`: whether it succeeded, and its stdout then stderr.
pub fn oit(args: &[&str]) -> (bool, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_oit"))
        .args(args)
        .output()
        .expect("the binary runs");
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    (out.status.success(), text)
}
