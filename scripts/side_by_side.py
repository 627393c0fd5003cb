#!/usr/bin/env python3
"""Times two oit binaries side by side: the same `oit render` cases, the
binaries alternating run by run (so that load on a shared machine hits both
alike), median of --repeat after a warm-up. Prints a line per case as it
finishes and a table at the end; --json writes every time.

    scripts/side_by_side.py OLD_OIT NEW_OIT [--repeat 5] \
        --case spheres@1024x1024@abuffer --case stack@1024x1024@mlab:4 ...

A case is SCENE@WxH@STRATEGY (SCENE: a preset spec or a glTF path; specs
and strategies have colons of their own). A case the old binary cannot
run (a strategy it does not have) is reported and skipped. Times are oit's own printed render time ("in X ms"),
plus the process's wall time and peak resident size (/usr/bin/time).
"""
import argparse, json, re, statistics, subprocess, sys, tempfile, os

def run(oit, scene, size, strategy, out):
    cmd = ["/usr/bin/time", "-f", "RSS_KB %M", oit, "render", "--scene", scene, "--backend", "cpu",
           "--strategy", strategy, "--size", size, "--out", out]
    p = subprocess.run(cmd, capture_output=True, text=True)
    text = p.stdout + p.stderr
    if p.returncode != 0:
        raise RuntimeError(text.strip().splitlines()[0][:200] if text.strip() else f"exit {p.returncode}")
    ms = float(re.search(r" in ([0-9.]+) ms", text).group(1))
    rss = int(re.search(r"RSS_KB (\d+)", text).group(1))
    return ms, rss

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old"); ap.add_argument("new")
    ap.add_argument("--case", action="append", required=True)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    rows = []
    tmp = tempfile.mkdtemp(prefix="sbs-")
    for case in a.case:
        scene, size, strategy = case.split("@")
        times = {"old": [], "new": []}
        rss = {"old": 0, "new": 0}
        try:
            for i in range(a.repeat + 1):
                for label, oit in (("old", a.old), ("new", a.new)):
                    ms, kb = run(oit, scene, size, strategy, os.path.join(tmp, f"{label}.exr"))
                    if i:
                        times[label].append(ms)
                    rss[label] = max(rss[label], kb)
        except RuntimeError as e:
            print(f"{case:45s} skipped: {e}", flush=True)
            continue
        o, n = statistics.median(times["old"]), statistics.median(times["new"])
        row = {"case": case, "old_ms": o, "new_ms": n, "speedup": o / n, "old_rss_mb": rss["old"] / 1024,
               "new_rss_mb": rss["new"] / 1024, "old_all": times["old"], "new_all": times["new"]}
        rows.append(row)
        print(f"{case:45s} old {o:9.1f} ms  new {n:9.1f} ms  x{o / n:5.2f}   rss {row['old_rss_mb']:7.0f} -> {row['new_rss_mb']:7.0f} MB", flush=True)
    print()
    print("| case | old ms | new ms | speed-up | old peak RSS MB | new peak RSS MB |")
    print("|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['case']} | {r['old_ms']:.1f} | {r['new_ms']:.1f} | {r['speedup']:.2f}x | {r['old_rss_mb']:.0f} | {r['new_rss_mb']:.0f} |")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)

main()
