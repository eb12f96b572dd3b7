#!/usr/bin/env python3
"""Python and report targets (docs/benchmarks.md, "## Python and report").

1. Li from Python on 10^6 rays against the C++ benchmark of the same kernel (bench/python_li_bench.cpp:
   same field, same ray distribution, same parallel chunks): target Python >= 0.9 x C++.
2. `probefield report` of two_lights with --heldout and --whiteboard: target < 10 s wall.

Run from the repository root after building:
    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--build build] [--fields uniform,...]
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def rays(capture_lo, capture_hi, n, seed=1):
    rng = np.random.default_rng(seed)
    lo, hi = np.asarray(capture_lo), np.asarray(capture_hi)
    x = np.empty((n, 3))
    x[:, 0] = rng.uniform(lo[0], hi[0], n)
    x[:, 1] = rng.uniform(lo[1], hi[1], n)
    x[:, 2] = lo[2] + rng.uniform(0, 100, n)
    w = rng.normal(size=(n, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    return np.ascontiguousarray(x), np.ascontiguousarray(w)


def python_rate(field, x, w, repeats):
    """(rays per wall second, rays per CPU second of all threads), medians over `repeats` calls."""
    field.Li(x, w)  # warm-up (page faults, TBB thread start)
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        field.Li(x, w)
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return len(x) / statistics.median(wall), len(x) / statistics.median(cpu)


def cpp_rate(bench, data, field):
    """One run of the C++ benchmark of the same kernel: (rays per wall second, rays per CPU second)."""
    env = dict(os.environ, PROBEFIELD_DATA=str(data))
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "bench.json"
        subprocess.run([str(bench), f"--benchmark_filter=BM_ParallelLi/{field}/", "--benchmark_min_time=0.5",
                        f"--benchmark_out={out}", "--benchmark_out_format=json"],
                       capture_output=True, text=True, env=env, check=True)
        b = json.loads(out.read_text())["benchmarks"][0]
        assert b["time_unit"] == "ms"
        return b["items_per_second"], 1e6 / (b["cpu_time"] / 1e3) if b["cpu_time"] > 0 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build")
    ap.add_argument("--data", default=os.environ.get("PROBEFIELD_DATA", "../shared/data"))
    ap.add_argument("--fields", default="nonuniform,uniform,nearest,single")
    ap.add_argument("--rays", type=int, default=1_000_000)
    ap.add_argument("--repeats", type=int, default=3, help="Python calls per round (their median)")
    ap.add_argument("--rounds", type=int, default=6, help="interleaved C++/Python rounds (median)")
    a = ap.parse_args()
    build, data = pathlib.Path(a.build), pathlib.Path(a.data)
    sys.path.insert(0, str(build / "python"))
    import probefield

    d = data / "two_lights"
    tmpdir = tempfile.TemporaryDirectory()
    pfield = pathlib.Path(tmpdir.name) / "two_lights.pfield"
    probefield.build(d / "manifest.json", pfield)  # as `probefield build`, default options
    print(f"{'':<12}{'wall clock (median)':>38}{'per CPU second (median)':>38}")
    print(f"{'field':<12}{'C++ rays/s':>14}{'Python rays/s':>16}{'ratio':>8}{'C++ rays/s':>14}{'Python rays/s':>16}"
          f"{'ratio':>8}", flush=True)
    ok = True
    for name in a.fields.split(","):
        f = probefield.load(pfield if name == "nonuniform" else d / "manifest.json", field=name)
        pos = np.array([p["position"] for p in f.probes])
        x, w = rays(pos.min(axis=0), pos.max(axis=0), a.rays)
        # Interleaved rounds, so that load from other processes on the machine hits both sides alike.
        # The order alternates between rounds. Wall-clock rates (the target's measure) and rates per
        # CPU second of all threads (less disturbed by other load on a shared machine) are both reported.
        py, cc = [], []
        for r in range(a.rounds):
            if r % 2:
                py.append(python_rate(f, x, w, a.repeats))
            cc.append(cpp_rate(build / "probefield_bench", data, name))
            if not r % 2:
                py.append(python_rate(f, x, w, a.repeats))
        pw, pc = statistics.median(p[0] for p in py), statistics.median(p[1] for p in py)
        cw, ccpu = statistics.median(c[0] for c in cc), statistics.median(c[1] for c in cc)
        ok &= pw / cw >= 0.9
        print(f"{name:<12}{cw:>14.4g}{pw:>16.4g}{pw / cw:>8.3f}{ccpu:>14.4g}{pc:>16.4g}{pc / ccpu:>8.3f}", flush=True)

    cli = build / "probefield"
    with tempfile.TemporaryDirectory() as tmp:
        out = pathlib.Path(tmp) / "report.html"
        src = pfield
        times = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run([str(cli), "-q", "report", str(src), "--heldout", str(d / "heldout.json"),
                            "--whiteboard", str(d / "whiteboard.exr"), "-o", str(out)], check=True)
            times.append(time.perf_counter() - t)
        print(f"report of {src.name} (with --heldout, --whiteboard): median {statistics.median(times):.2f} s "
              f"over 3 runs, {out.stat().st_size / 1e6:.1f} MB")
        ok &= statistics.median(times) < 10
    print("targets met" if ok else "targets NOT met")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
