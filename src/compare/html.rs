//! `report.html`: the comparison (or sweep) as one page a person opens.
//!
//! 1. **One file, offline.** Every image (PNG stills, GIF animations, the
//!    sweep's plot) is embedded as a `data:` URI, the style and the script
//!    are inline, and nothing is fetched: the page can be mailed or opened
//!    from any folder. Its size is about 4/3 of the images it embeds.
//! 2. **What it shows** (`oit compare --html`): the numbers of
//!    `report.json` in a table that sorts by any column (click a header;
//!    again to reverse), then the reference and every run side by side,
//!    each with its error map, its overflow map where the strategy has one,
//!    and along an orbit its animation and animated error map. Clicking a
//!    run's image shows it at full size, pixel for pixel; clicking it again
//!    (or pressing space) toggles between the run and the reference, the
//!    caption saying which is shown; Escape or the close button leaves.
//!    (`oit sweep --html`): the plot and the table of every run.
//! 3. **Self-check.** After the page has loaded, its script writes into
//!    the element `#selfcheck` a JSON object `{"images": N, "loaded": M,
//!    "rows": R}`: the images on the page, those that decoded, and the
//!    table's rows. Opened as `report.html#selfcheck` it also sorts by the
//!    first numeric column both ways and opens a run in the viewer and
//!    toggles it to the reference and back, and adds `"sorts"` and
//!    `"viewer"` (true when each behaved). A headless browser's dump of the
//!    DOM then tells a test whether the page works (`tests/compare.rs`).

use super::report::{notes, Report};
use super::suite::board::SuiteResult;
use super::suite::run::CaseStatus;
use super::sweep::Sweep;
use crate::error::{Error, Result};
use base64::Engine;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// File name of the page.
pub const PAGE: &str = "report.html";

/// File name of a suite's page.
pub const SUITE_PAGE: &str = "suite.html";

/// Writes `report.html` for `report` into `out_dir`, where its images are
/// (written by the comparison), and returns its path. Errors name a missing
/// image.
pub fn write_compare(report: &Report, out_dir: &Path) -> Result<PathBuf> {
    let mut body = String::new();
    let orbit = report
        .orbit
        .map(|o| {
            format!(
                ", along an orbit of {} degrees in {} frames (errors pooled over the frames, time per frame)",
                o.degrees, o.frames
            )
        })
        .unwrap_or_default();
    let _ = write!(
        body,
        "<h1>{}</h1><p>{}x{}, reference: {} {} {}{}. {} runs.</p>",
        esc(&report.scene),
        report.width,
        report.height,
        esc(&report.reference.backend),
        esc(&report.reference.strategy),
        esc(&report.reference.opacity),
        esc(&orbit),
        report.runs.len()
    );

    // The table.
    let mut columns = vec![
        Col::text("label"),
        Col::text("backend"),
        Col::num("time ms"),
        Col::num("rmse"),
        Col::num("max abs"),
        Col::num("psnr dB"),
        Col::num("bad px"),
        Col::num("fragments"),
        Col::num("flip"),
        Col::num("flip p99"),
        Col::num("bytes"),
    ];
    if report.orbit.is_some() {
        columns.push(Col::num("temporal"));
        columns.push(Col::num("pop px"));
    }
    columns.push(Col::text("notes"));
    let rows: Vec<Vec<Cell>> = report
        .runs
        .iter()
        .map(|r| {
            let m = &r.measures;
            let mut label = m.label.clone();
            if r.emulated.is_some() {
                label.push_str(" (emulated)");
            }
            let mut row = vec![
                Cell::text(label),
                Cell::text(m.backend.clone()),
                Cell::num(m.time_ms, format!("{:.2}", m.time_ms)),
                Cell::sci(m.rmse),
                Cell::sci(m.max_abs),
                m.psnr_db
                    .map_or(Cell::num(f64::INFINITY, "inf".into()), |p| {
                        Cell::num(p, format!("{p:.2}"))
                    }),
                Cell::int(m.bad_pixels),
                Cell::int(m.fragments),
                Cell::opt(m.flip),
                Cell::opt(m.flip_p99),
                Cell::int(m.peak_bytes),
            ];
            if report.orbit.is_some() {
                match &r.orbit {
                    Some(o) => {
                        row.push(Cell::sci(o.temporal));
                        row.push(Cell::int(o.pop_pixels));
                    }
                    None => row.extend([Cell::missing(), Cell::missing()]),
                }
            }
            row.push(Cell::text(notes(m)));
            row
        })
        .collect();
    table(&mut body, &columns, &rows);

    // The images: a card per run, its images side by side, each captioned.
    body.push_str("<div class=\"grid\">");
    let reference = image_uri(out_dir, "reference.png")?;
    let mut images = vec![pane("render", &img(&reference, "reference", None))];
    if report.orbit.is_some() {
        images.push(pane(
            "along the orbit",
            &img(
                &image_uri(out_dir, "reference.gif")?,
                "reference, animated",
                None,
            ),
        ));
    }
    card(
        &mut body,
        "<b>reference</b> (cpu abuffer exact)".into(),
        &images,
    );
    for r in &report.runs {
        let m = &r.measures;
        let title = format!(
            "<b>{}</b> on {}: rmse {}, max {}{}",
            esc(&m.label),
            esc(&m.backend),
            short(m.rmse),
            short(m.max_abs),
            r.orbit
                .as_ref()
                .map(|o| format!(", temporal {}, {} pop px", short(o.temporal), o.pop_pixels))
                .unwrap_or_default()
        );
        let mut images = vec![
            pane(
                "render (click: full size, toggles with the reference)",
                &img(&image_uri(out_dir, &r.image)?, &m.label, Some(&reference)),
            ),
            pane(
                "error (largest channel error per pixel)",
                &img(
                    &image_uri(out_dir, &r.error_image)?,
                    &format!("{} error", m.label),
                    None,
                ),
            ),
        ];
        if let Some(o) = &r.overflow_image {
            images.push(pane(
                "overflow (fragments merged, tailed or dropped per pixel)",
                &img(
                    &image_uri(out_dir, o)?,
                    &format!("{} overflow", m.label),
                    None,
                ),
            ));
        }
        if let Some(o) = &r.orbit {
            images.push(pane(
                "along the orbit",
                &img(
                    &image_uri(out_dir, &o.animation)?,
                    &format!("{} animated", m.label),
                    None,
                ),
            ));
            images.push(pane(
                "error along the orbit (one scale for every frame)",
                &img(
                    &image_uri(out_dir, &o.error_animation)?,
                    &format!("{} error animated", m.label),
                    None,
                ),
            ));
        }
        card(&mut body, title, &images);
    }
    body.push_str("</div>");
    write_page(out_dir, &format!("oit compare: {}", report.scene), &body)
}

/// Writes `report.html` for a sweep into `out_dir` (where its plot
/// `sweep.png` is, when built with the `plots` feature) and returns its
/// path.
pub fn write_sweep(sweep: &Sweep, out_dir: &Path) -> Result<PathBuf> {
    let mut body = String::new();
    let _ = write!(
        body,
        "<h1>sweep: {}</h1><p>{}x{}, depth complexity {}, median of {} renders; reference: {} {} {}. {} runs, {} skipped; * = on the error-against-time Pareto front.</p>",
        esc(&sweep.scene),
        sweep.width,
        sweep.height,
        sweep.depth_complexity,
        sweep.repeat,
        esc(&sweep.reference.backend),
        esc(&sweep.reference.strategy),
        esc(&sweep.reference.opacity),
        sweep.runs.len(),
        sweep.skipped.len()
    );
    if out_dir.join("sweep.png").exists() {
        let _ = write!(
            body,
            "<div class=\"plot\">{}</div>",
            img(
                &image_uri(out_dir, "sweep.png")?,
                "error against time",
                None
            )
        );
    }
    let columns = [
        Col::text("label"),
        Col::text("backend"),
        Col::num("median ms"),
        Col::num("min ms"),
        Col::num("max ms"),
        Col::num("rmse"),
        Col::num("max abs"),
        Col::num("flip"),
        Col::num("flip p99"),
        Col::num("bytes"),
        Col::text("pareto"),
        Col::text("notes"),
    ];
    let rows: Vec<Vec<Cell>> = sweep
        .runs
        .iter()
        .map(|r| {
            let m = &r.measures;
            vec![
                Cell::text(m.label.clone()),
                Cell::text(m.backend.clone()),
                Cell::num(m.time_ms, format!("{:.2}", m.time_ms)),
                Cell::num(r.time_ms_min, format!("{:.2}", r.time_ms_min)),
                Cell::num(r.time_ms_max, format!("{:.2}", r.time_ms_max)),
                Cell::sci(m.rmse),
                Cell::sci(m.max_abs),
                Cell::opt(m.flip),
                Cell::opt(m.flip_p99),
                Cell::int(m.peak_bytes),
                Cell::text(if r.pareto { "*" } else { "" }.into()),
                Cell::text(notes(m)),
            ]
        })
        .collect();
    table(&mut body, &columns, &rows);
    if !sweep.skipped.is_empty() {
        body.push_str("<h2>skipped</h2><ul>");
        for s in &sweep.skipped {
            let _ = write!(
                body,
                "<li>{} on {}: {}</li>",
                esc(&s.labels.join(", ")),
                esc(&s.backend),
                esc(&s.reason)
            );
        }
        body.push_str("</ul>");
    }
    write_page(out_dir, &format!("oit sweep: {}", sweep.scene), &body)
}

/// Writes `suite.html` for a suite's result into `out_dir`: what is
/// missing or failed first, the leaderboard (sortable), then every case
/// with a link to its own `report.html` where it has one. Returns its path.
pub fn write_suite(result: &SuiteResult, out_dir: &Path) -> Result<PathBuf> {
    let mut body = String::new();
    let done = result
        .cases
        .iter()
        .filter(|c| c.status == CaseStatus::Done)
        .count();
    let _ = write!(
        body,
        "<h1>suite: {}</h1><p>{} cases ({} done), {} shard{} merged of {}; plan {}; from {}. Reference of every case: cpu abuffer exact.</p>",
        esc(&result.suite),
        result.cases.len(),
        done,
        result.run.merged.len(),
        if result.run.merged.len() == 1 { "" } else { "s" },
        result.run.shards,
        esc(&result.digest),
        esc(&result.source)
    );
    if !result.problems.is_empty() || !result.run.missing_shards.is_empty() {
        body.push_str("<div class=\"problems\"><h2>incomplete</h2><ul>");
        for s in &result.run.missing_shards {
            let _ = write!(body, "<li>shard {s}/{} not merged</li>", result.run.shards);
        }
        for s in &result.run.incomplete_shards {
            let _ = write!(
                body,
                "<li>shard {s}/{} stopped before its end</li>",
                result.run.shards
            );
        }
        for p in &result.problems {
            let _ = write!(body, "<li>{}</li>", esc(p));
        }
        body.push_str("</ul></div>");
    }
    body.push_str("<h2>leaderboard</h2>");
    let columns = [
        Col::text("backend"),
        Col::text("strategy"),
        Col::text("opacity"),
        Col::num("cases"),
        Col::num("skipped"),
        Col::num("failed"),
        Col::num("geomean ms"),
        Col::num("rmse mean"),
        Col::num("rmse worst"),
        Col::text("worst case"),
        Col::num("flip mean"),
        Col::num("flip worst"),
        Col::num("bytes/px"),
        Col::num("exact"),
        Col::num("overflow"),
        Col::num("left out"),
        Col::num("saturated px"),
    ];
    let opt = |v: Option<f64>, shown: fn(f64) -> String| {
        v.map_or_else(Cell::missing, |x| Cell::num(x, shown(x)))
    };
    let rows: Vec<Vec<Cell>> = result
        .leaderboard
        .iter()
        .map(|r| {
            vec![
                Cell::text(r.backend.clone()),
                Cell::text(r.strategy.clone()),
                Cell::text(r.opacity.clone()),
                Cell::int(r.cases.into()),
                Cell::int(r.skipped.into()),
                Cell::int(r.failed.into()),
                opt(r.time_geomean_ms, |x| format!("{x:.2}")),
                opt(r.rmse_mean, short),
                opt(r.rmse_worst, short),
                Cell::text(r.rmse_worst_case.clone().unwrap_or_else(|| "-".into())),
                Cell::opt(r.flip_mean),
                Cell::opt(r.flip_worst),
                opt(r.bytes_per_pixel, |x| format!("{x:.1}")),
                Cell::int(r.exact.into()),
                Cell::int(r.overflow),
                Cell::int(r.left_out),
                Cell::int(r.saturated_pixels),
            ]
        })
        .collect();
    table(&mut body, &columns, &rows);
    body.push_str("<h2>cases</h2>");
    let case_columns = [
        Col::text("case"),
        Col::text("scene"),
        Col::text("size"),
        Col::num("view deg"),
        Col::num("fragments"),
        Col::num("depth max"),
        Col::num("runs"),
        Col::num("skipped"),
        Col::num("shard"),
        Col::num("seconds"),
        Col::text("status"),
    ];
    let case_rows: Vec<Vec<Cell>> = result
        .cases
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let report_page = format!("{}/{}/{PAGE}", super::suite::run::CASES_DIR, c.info.id);
            let linked = c.status == CaseStatus::Done
                && result.spec.html
                && out_dir.join(&report_page).is_file();
            vec![
                if linked {
                    Cell::link(c.info.id.clone(), report_page)
                } else {
                    Cell::text(c.info.id.clone())
                },
                Cell::text(c.info.scene.clone()),
                Cell::text(format!("{}x{}", c.info.width, c.info.height)),
                Cell::num(
                    f64::from(c.info.view_degrees),
                    c.info.view_degrees.to_string(),
                ),
                Cell::int(c.info.fragments),
                Cell::int(c.info.depth_max.into()),
                Cell::int(c.runs.len() as u64),
                Cell::int(c.skipped.iter().map(|s| s.labels.len() as u64).sum()),
                Cell::int(result.run.case_shard.get(i).copied().unwrap_or(0).into()),
                opt(result.run.case_elapsed_s.get(i).copied().flatten(), |x| {
                    format!("{x:.1}")
                }),
                Cell::text(match (&c.status, &c.error) {
                    (CaseStatus::Done, _) => "done".into(),
                    (s, e) => format!("{s:?}: {}", e.as_deref().unwrap_or("")).to_lowercase(),
                }),
            ]
        })
        .collect();
    table_with_id(&mut body, "cases", &case_columns, &case_rows);
    write_page_named(
        out_dir,
        SUITE_PAGE,
        &format!("oit suite: {}", result.suite),
        &body,
    )
}

/// A card: a title, then its image panes side by side.
fn card(out: &mut String, title: String, panes: &[String]) {
    let _ = write!(
        out,
        "<figure class=\"card\"><figcaption>{title}</figcaption><div class=\"panes\">{}</div></figure>",
        panes.concat()
    );
}

/// One captioned image of a card.
fn pane(caption: &str, image: &str) -> String {
    format!(
        "<div class=\"pane\"><div class=\"sub\">{}</div>{image}</div>",
        esc(caption)
    )
}

/// A number for a caption: `0` for zero, three significant digits otherwise.
fn short(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else {
        format!("{v:.3e}")
    }
}

/// A table column: its title and whether it sorts as numbers.
struct Col {
    title: &'static str,
    numeric: bool,
}

impl Col {
    fn text(title: &'static str) -> Col {
        Col {
            title,
            numeric: false,
        }
    }
    fn num(title: &'static str) -> Col {
        Col {
            title,
            numeric: true,
        }
    }
}

/// A table cell: what it shows and, for numbers, the value it sorts by.
struct Cell {
    shown: String,
    value: Option<f64>,
    href: Option<String>,
}

impl Cell {
    fn text(shown: String) -> Cell {
        Cell {
            shown,
            value: None,
            href: None,
        }
    }
    fn num(value: f64, shown: String) -> Cell {
        Cell {
            shown,
            value: Some(value),
            href: None,
        }
    }
    fn sci(v: f64) -> Cell {
        Cell::num(v, short(v))
    }
    fn int(v: u64) -> Cell {
        Cell::num(v as f64, v.to_string())
    }
    fn opt(v: Option<f64>) -> Cell {
        v.map_or_else(Cell::missing, |v| Cell::num(v, format!("{v:.4}")))
    }
    /// Text linking to `href` (a relative path).
    fn link(shown: String, href: String) -> Cell {
        Cell {
            shown,
            value: None,
            href: Some(href),
        }
    }
    /// Not measured: shown as `-`, sorted after every number.
    fn missing() -> Cell {
        Cell::text("-".into())
    }
}

fn table(out: &mut String, columns: &[Col], rows: &[Vec<Cell>]) {
    table_with_id(out, "runs", columns, rows)
}

/// A table; the script sorts the one with id `runs`.
fn table_with_id(out: &mut String, id: &str, columns: &[Col], rows: &[Vec<Cell>]) {
    let _ = write!(out, "<table id=\"{}\"><thead><tr>", esc(id));
    for (i, c) in columns.iter().enumerate() {
        let _ = write!(
            out,
            "<th data-col=\"{i}\" data-numeric=\"{}\" title=\"sort by {}\">{}</th>",
            c.numeric,
            esc(c.title),
            esc(c.title)
        );
    }
    out.push_str("</tr></thead><tbody>");
    for row in rows {
        out.push_str("<tr>");
        for cell in row {
            match cell.value {
                // JSON-style numbers; infinities as words JavaScript parses.
                Some(v) => {
                    let v = if v.is_finite() {
                        format!("{v:e}")
                    } else if v > 0.0 {
                        "Infinity".into()
                    } else {
                        "-Infinity".into()
                    };
                    let _ = write!(out, "<td data-v=\"{v}\">{}</td>", esc(&cell.shown));
                }
                None => match &cell.href {
                    Some(href) => {
                        let _ = write!(
                            out,
                            "<td><a href=\"{}\">{}</a></td>",
                            esc(href),
                            esc(&cell.shown)
                        );
                    }
                    None => {
                        let _ = write!(out, "<td>{}</td>", esc(&cell.shown));
                    }
                },
            }
        }
        out.push_str("</tr>");
    }
    out.push_str("</tbody></table>");
}

/// An image element; `toggle` (the reference's URI) makes it open in the
/// full-size viewer that toggles between it and the reference.
fn img(uri: &str, alt: &str, toggle: Option<&str>) -> String {
    match toggle {
        Some(reference) => format!(
            "<img src=\"{uri}\" alt=\"{a}\" title=\"click: full size, then click or space toggles with the reference\" class=\"zoom\" data-ref=\"{reference}\">",
            a = esc(alt)
        ),
        None => format!(
            "<img src=\"{uri}\" alt=\"{a}\" class=\"zoom\">",
            a = esc(alt)
        ),
    }
}

/// The `data:` URI of the image `name` in `dir`, by its extension.
fn image_uri(dir: &Path, name: &str) -> Result<String> {
    let path = dir.join(name);
    let bytes = std::fs::read(&path).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    let mime = match path.extension().and_then(|e| e.to_str()) {
        Some("png") => "image/png",
        Some("gif") => "image/gif",
        Some("svg") => "image/svg+xml",
        _ => {
            return Err(Error::Image {
                path,
                message: "not a PNG, GIF or SVG image".into(),
            })
        }
    };
    Ok(format!(
        "data:{mime};base64,{}",
        base64::engine::general_purpose::STANDARD.encode(bytes)
    ))
}

/// HTML-escapes text for element content and attribute values.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

fn write_page(out_dir: &Path, title: &str, body: &str) -> Result<PathBuf> {
    write_page_named(out_dir, PAGE, title, body)
}

fn write_page_named(out_dir: &Path, name: &str, title: &str, body: &str) -> Result<PathBuf> {
    let page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><style>{STYLE}</style></head><body>{body}\
<div id=\"viewer\" hidden><div class=\"bar\"><span id=\"which\"></span> <button id=\"close\">close</button></div><img id=\"big\" alt=\"full size\"></div>\
<pre id=\"selfcheck\"></pre><script>{SCRIPT}</script></body></html>\n",
        esc(title)
    );
    let path = out_dir.join(name);
    std::fs::write(&path, page).map_err(|source| Error::Io {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}

const STYLE: &str = "body{font:14px system-ui,sans-serif;margin:1.5em;background:#fafafa;color:#111}\
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}td{white-space:nowrap}\
td:first-child,th:first-child,td:last-child{text-align:left}th{cursor:pointer;background:#eee;user-select:none}\
th.asc::after{content:' \\25B2'}th.desc::after{content:' \\25BC'}\
.grid{display:flex;flex-wrap:wrap;gap:12px}.card{margin:0;padding:8px;background:#fff;border:1px solid #ddd}\
.panes{display:flex;gap:8px;align-items:flex-start}.pane{width:256px}\
.pane img{display:block;width:256px;height:auto;image-rendering:pixelated;cursor:zoom-in;margin-top:3px}\
.sub{color:#555;font-size:12px;margin-top:6px;min-height:2.6em}.plot img{max-width:100%}\
#viewer{position:fixed;inset:0;background:rgba(0,0,0,.85);overflow:auto;color:#fff;z-index:10}\
#viewer .bar{position:sticky;top:0;padding:6px 10px;background:#222}\
#big{image-rendering:pixelated;cursor:pointer;margin:10px}#selfcheck{color:#888;font-size:11px}.problems{color:#a00}";

/// Sorting, the full-size viewer and the self-check (module docs, 2 and 3).
const SCRIPT: &str = r#"
(function () {
  const table = document.getElementById('runs');
  if (table) {
    const body = table.tBodies[0];
    table.querySelectorAll('th').forEach(th => th.addEventListener('click', () => {
      const col = +th.dataset.col, numeric = th.dataset.numeric === 'true';
      const asc = !th.classList.contains('asc');
      table.querySelectorAll('th').forEach(h => h.classList.remove('asc', 'desc'));
      th.classList.add(asc ? 'asc' : 'desc');
      const key = tr => {
        const td = tr.cells[col];
        if (!numeric) return td.textContent;
        // Cells without a number ('-': not measured) sort last either way.
        return td.dataset.v === undefined ? null : parseFloat(td.dataset.v);
      };
      const rows = Array.from(body.rows);
      rows.sort((a, b) => {
        const x = key(a), y = key(b);
        if (x === null || y === null) return (x === null) - (y === null);
        const c = numeric ? x - y : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(r => body.appendChild(r));
    }));
  }
  const viewer = document.getElementById('viewer'), big = document.getElementById('big');
  const which = document.getElementById('which');
  let shown = null;
  function show(src, caption) { big.src = src; which.textContent = caption; }
  document.querySelectorAll('img.zoom').forEach(im => im.addEventListener('click', () => {
    shown = { run: im.src, ref: im.dataset.ref || null, alt: im.alt, onRef: false };
    show(im.src, im.alt + (shown.ref ? ' (click or space: the reference)' : ''));
    viewer.hidden = false;
  }));
  function toggle() {
    if (!shown || !shown.ref) return;
    shown.onRef = !shown.onRef;
    show(shown.onRef ? shown.ref : shown.run,
         shown.onRef ? 'reference (click or space: ' + shown.alt + ')' : shown.alt + ' (click or space: the reference)');
  }
  big.addEventListener('click', toggle);
  document.getElementById('close').addEventListener('click', () => { viewer.hidden = true; });
  document.addEventListener('keydown', e => {
    if (viewer.hidden) return;
    if (e.key === 'Escape') viewer.hidden = true;
    if (e.key === ' ') { e.preventDefault(); toggle(); }
  });
  window.addEventListener('load', () => {
    const imgs = Array.from(document.querySelectorAll('img')).filter(i => i.id !== 'big');
    const loaded = imgs.filter(i => i.complete && i.naturalWidth > 0).length;
    const rows = table ? table.tBodies[0].rows.length : 0;
    const check = { images: imgs.length, loaded: loaded, rows: rows };
    if (location.hash === '#selfcheck') {
      // Exercise the page as a person would: sort by a numeric column both
      // ways, open a run in the viewer and toggle to the reference.
      const th = table && Array.from(table.querySelectorAll('th')).find(h => h.dataset.numeric === 'true');
      if (th) {
        const col = +th.dataset.col;
        const values = () => Array.from(table.tBodies[0].rows)
          .map(r => r.cells[col].dataset.v).filter(v => v !== undefined).map(parseFloat);
        const ordered = (v, up) => v.every((x, i) => i === 0 || (up ? v[i - 1] <= x : v[i - 1] >= x));
        th.click();
        const up = ordered(values(), true);
        th.click();
        check.sorts = up && ordered(values(), false);
      }
      // A run whose render differs from the reference's, so that the
      // toggle shows a change.
      const run = Array.from(document.querySelectorAll('img.zoom[data-ref]'))
        .find(i => i.src !== i.dataset.ref);
      if (run) {
        run.click();
        const opened = !viewer.hidden && big.src === run.src;
        big.click();
        const toggled = big.src === run.dataset.ref;
        big.click();
        check.viewer = opened && toggled && big.src === run.src;
        viewer.hidden = true;
      }
    }
    document.getElementById('selfcheck').textContent = JSON.stringify(check);
  });
})();
"#;

#[cfg(test)]
mod tests {
    use super::esc;

    #[test]
    fn escapes_markup() {
        assert_eq!(esc("a<b>&\"c'"), "a&lt;b&gt;&amp;&quot;c&#39;");
    }
}
