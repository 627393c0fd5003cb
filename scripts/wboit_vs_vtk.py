#!/usr/bin/env python3
"""oit's CPU WBOIT against VTK's weighted blended OIT on the same glTF file,
in one run: the two are timed in alternating rounds (VTK's `Render()` plus
read-back after a warm-up, as the peer times it; oit's printed time of
`--repeat N` warm frames in one process, as `scripts/oit-warm` gives it), so
that load on this shared machine falls on both alike. Prints a line per
round and the medians. Uses the peer's own code (`../shared/peers/vtk/peer.py`:
its glTF loader, VTK set-up and sphere grid), so run it with the peer's
venv, from the project root, after `cargo build --release`:

    /opt/vtkpeer-venv/bin/python scripts/wboit_vs_vtk.py [--size 512x512] [--rounds 5]
        [--file F.gltf] [--strategy wboit] [--oit target/release/oit]

Without --file it writes and uses the peer's timing scene, spheres64.gltf.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "shared", "peers", "vtk"))
import peer  # noqa: E402  (sets VTK_DEFAULT_OPENGL_WINDOW before importing vtk)


def oit_time(oit, path, w, h, strategy, repeat, out):
    cmd = [oit, "render", "--scene", path, "--backend", "cpu", "--strategy", strategy,
           "--size", f"{w}x{h}", "--out", out, "--repeat", str(repeat)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"oit failed: {(p.stderr or p.stdout).strip()[-300:]}")
    return float(re.search(r" in ([0-9.]+) ms", p.stdout + p.stderr).group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--file")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=5, help="frames per round, each side")
    ap.add_argument("--strategy", default="wboit", help="oit's strategy")
    ap.add_argument("--oit", default=os.path.join(HERE, "..", "target", "release", "oit"))
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    tmp = tempfile.mkdtemp(prefix="wboit-vs-vtk-")
    path = a.file or os.path.join(tmp, "spheres64.gltf")
    if not a.file:
        peer.sphere_grid(path)
    gl = peer.Gltf(path)
    vtk_ms, oit_ms = [], []
    for r in range(a.rounds):
        _, v = peer.vtk_mode(gl, w, h, "wboit", a.repeat, tmp, False)
        o = oit_time(a.oit, path, w, h, a.strategy, a.repeat, os.path.join(tmp, "oit.png"))
        vtk_ms.append(v["time_ms"])
        oit_ms.append(o)
        print(f"round {r + 1}: VTK weighted OIT {v['time_ms']:8.1f} ms, oit {a.strategy} {o:8.1f} ms, "
              f"ratio {v['time_ms'] / o:5.2f}x  (load {os.getloadavg()[0]:.2f})", flush=True)
    mv, mo = statistics.median(vtk_ms), statistics.median(oit_ms)
    print(f"{os.path.basename(path)} {w}x{h}: median VTK weighted OIT {mv:.1f} ms, oit {a.strategy} {mo:.1f} ms: "
          f"oit {mv / mo:.2f}x faster (median of {a.rounds} rounds, each the median of {a.repeat} frames)")


if __name__ == "__main__":
    main()
