//! A headless browser for the HTML pages' tests: Debian's Chromium opens
//! a page as `PAGE#selfcheck`, and the page's script reports what it found
//! (images, decoded images, table rows, sorting, the viewer) into the DOM
//! that `--dump-dom` prints.

/// The browser: `OIT_CHROMIUM`, else `chromium` or `chromium-browser` on
/// the PATH.
pub fn chromium() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("OIT_CHROMIUM") {
        return Some(p.into());
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// The browser, or `None` after saying the test skipped; in CI (`CI` set)
/// a missing browser is a failure.
pub fn chromium_or_skip(test: &str) -> Option<std::path::PathBuf> {
    let found = chromium();
    if found.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI: no chromium for {test} (.ci/run installs Debian's chromium)"
        );
        eprintln!("skipped {test}: no chromium on the PATH (apt-get install chromium, or set OIT_CHROMIUM)");
    }
    found
}

/// Opens `page` in headless Chromium as `page#selfcheck` and returns the
/// self-check object its script wrote into the DOM.
pub fn selfcheck(
    browser: &std::path::Path,
    page: &std::path::Path,
    dir: &std::path::Path,
) -> serde_json::Value {
    let profile = dir.join("chromium-profile");
    let out = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--virtual-time-budget=10000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("file://{}#selfcheck", page.display()))
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", browser.display()));
    let dom = String::from_utf8_lossy(&out.stdout);
    let tag = "<pre id=\"selfcheck\">";
    let start = dom.find(tag).unwrap_or_else(|| {
        panic!(
            "no self-check in the dumped DOM of {}; stderr: {}",
            page.display(),
            String::from_utf8_lossy(&out.stderr)
        )
    }) + tag.len();
    let end = start + dom[start..].find("</pre>").unwrap();
    serde_json::from_str(&dom[start..end]).unwrap_or_else(|e| {
        panic!(
            "self-check '{}' of {}: {e} (the script did not run?)",
            &dom[start..end],
            page.display()
        )
    })
}
