#!/usr/bin/env python3
"""Latency of `probefield serve`: starts the server on a free loopback port, asks GET /probe for
256x128 PNG (and EXR) probes at positions spread over the stage and prints a table (wall time per
request as the client sees it: query parsing, prediction, encoding, HTTP; and the server's CPU time
per request, user + system over all its threads, from /proc, which a loaded shared machine does not
inflate), then stops the server.

  python3 bench/serve_latency.py build/probefield FIELD.pfield [--requests N]
"""
import argparse
import os
import random
import re
import signal
import statistics
import subprocess
import time
import urllib.request

ap = argparse.ArgumentParser()
ap.add_argument("cli")
ap.add_argument("field")
ap.add_argument("--requests", type=int, default=40)
ap.add_argument("--width", type=int, default=256)
a = ap.parse_args()

t0 = time.perf_counter()
proc = subprocess.Popen([a.cli, "-q", "serve", a.field, "--port", "0"], stdout=subprocess.PIPE, text=True)
try:
    url = re.search(r"http://127\.0\.0\.1:\d+", proc.stdout.readline()).group(0)
    print(f"server ready in {time.perf_counter() - t0:.2f} s at {url}")
    rng = random.Random(1)
    rows = []
    tick = os.sysconf("SC_CLK_TCK")

    def cpu_seconds():
        f = open(f"/proc/{proc.pid}/stat").read().rsplit(")", 1)[1].split()
        return (int(f[11]) + int(f[12])) / tick  # utime + stime

    for fmt in ("png", "exr"):
        times = []
        for i in range(a.requests + 3):
            if i == 3:
                c0 = cpu_seconds()
            x, y, z = rng.uniform(-250, 250), rng.uniform(-250, 250), rng.uniform(0, 200)
            t = time.perf_counter()
            with urllib.request.urlopen(f"{url}/probe?x={x}&y={y}&z={z}&w={a.width}&format={fmt}") as r:
                n = len(r.read())
            if i >= 3:  # the first requests warm the thread pools
                times.append(1e3 * (time.perf_counter() - t))
        cpu = 1e3 * (cpu_seconds() - c0) / len(times)
        times.sort()
        rows.append((fmt, len(times), statistics.median(times), times[int(0.9 * (len(times) - 1))], times[0], times[-1],
                     cpu, n))
    print(f"| {a.width}x{a.width // 2} | requests | median ms | p90 ms | min ms | max ms | server CPU ms/request | bytes (last) |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.1f} | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.1f} | {r[6]:.1f} | {r[7]} |")
finally:
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=30)
