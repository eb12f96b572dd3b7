"""The probefield Python module against the CLI: same pixels, same scores, same error lines."""
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import probefield
from conftest import read_exr, skip_or_fail


@pytest.fixture
def manifest(two_lights):
    return two_lights / "manifest.json"


def test_load_describes_the_capture(manifest):
    f = probefield.load(manifest)
    assert f.kind == "uniform"  # a manifest's default field
    assert f.units == "mm"
    assert f.probe_size == (256, 128)
    probes = f.probes
    assert len(probes) == 49
    assert probes[0]["id"] == "p000"
    assert probes[0]["position"] == pytest.approx([-250.0, -250.0, 0.0])
    assert probefield.load(manifest, field="single").kind == "single"


def test_pixel_directions_follow_the_convention():
    W, H = 16, 8
    d = probefield.pixel_directions(W, H)
    r, c = np.meshgrid(np.arange(H), np.arange(W), indexing="ij")
    t = math.pi * (r + 0.5) / H
    p = math.pi * (1 - 2 * (c + 0.5) / W)
    expect = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)
    np.testing.assert_allclose(d, expect, atol=1e-12)
    a = probefield.pixel_directions(8, 8, "angular")
    assert np.isnan(a[0, 0]).all() and np.isfinite(a[4, 4]).all()


@pytest.mark.parametrize("field", ["single", "nearest", "uniform"])
def test_li_equals_cli_probe_pixel_for_pixel(manifest, run_cli, tmp_path, field):
    at = (31.5, -47.25, 12.0)
    out = tmp_path / f"{field}.exr"
    run_cli("probe", manifest, "--field", field, "--at", ",".join(map(str, at)), "--spp", 1, "-o", out)
    cli_img = read_exr(out)
    f = probefield.load(manifest, field=field)
    H, W = cli_img.shape[:2]
    dirs = probefield.pixel_directions(W, H)
    li = f.Li(np.array(at), dirs)  # one point for every ray, shape kept
    assert li.dtype == np.float32 and li.shape == (H, W, 3)
    assert np.array_equal(li, cli_img), f"max diff {np.abs(li - cli_img).max()}"
    # The same through per-ray points, and through probe().
    pts = np.broadcast_to(np.array(at), dirs.shape)
    assert np.array_equal(f.Li(pts, dirs), cli_img)
    assert np.array_equal(f.probe(at=at, spp=1), cli_img)
    assert np.array_equal(probefield.probe(manifest, at, spp=1, field=field), cli_img)


def test_probe_with_size_and_spp_matches_cli(manifest, run_cli, tmp_path):
    out = tmp_path / "p.exr"
    run_cli("probe", manifest, "--field", "uniform", "--at", "10,20,30", "--size", "64x32", "--spp", 4,
            "--seed", 7, "-o", out)
    img = probefield.load(manifest).probe(at=(10, 20, 30), size=(64, 32), spp=4, seed=7)
    assert img.shape == (32, 64, 3)
    assert np.array_equal(img, read_exr(out))


def test_li_is_independent_of_batching(manifest):
    f = probefield.load(manifest)
    rng = np.random.default_rng(3)
    n = 20011  # several chunks and a ragged tail
    pts = np.column_stack([rng.uniform(-250, 250, n), rng.uniform(-250, 250, n), rng.uniform(0, 100, n)])
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    whole = f.Li(pts, d)
    parts = np.concatenate([f.Li(pts[i:i + 777], d[i:i + 777]) for i in range(0, n, 777)])
    assert np.array_equal(whole, parts)
    assert np.array_equal(whole[5], f.Li(pts[5], d[5]))
    assert np.array_equal(f.Li(pts, d), whole)  # repeatable
    # float32 input is accepted (converted), and radiance is non-negative and finite.
    assert np.isfinite(whole).all() and (whole >= 0).all() and whole.max() > 100  # sees the lights


def count_while(worker):
    """Counts in a bare Python loop on this thread while worker() runs on another; returns the loop's
    rate (counts per second) over exactly the span worker() itself measured as (t0, t1)."""
    counter = [0]
    span = {}
    stop = threading.Event()

    def run():
        span["c0"], span["t0"] = counter[0], time.perf_counter()
        worker()
        span["c1"], span["t1"] = counter[0], time.perf_counter()
        stop.set()

    t = threading.Thread(target=run)
    t.start()
    while not stop.is_set():
        counter[0] += 1
    t.join()
    return (span["c1"] - span["c0"]) / (span["t1"] - span["t0"]), span["t1"] - span["t0"]


def test_li_releases_the_gil(manifest):
    f = probefield.load(manifest)
    rng = np.random.default_rng(1)

    def directions(n):
        d = rng.normal(size=(n, 3))
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    # Enough directions for a call of about half a second on this machine (1M took 0.19-0.5 s,
    # depending on the machine and on the probes' memory).
    f.Li(np.zeros(3), directions(1000))  # the first call also starts the worker threads
    n = 500_000
    while n < 16_000_000:
        t0 = time.perf_counter()
        f.Li(np.zeros(3), directions(n))
        if time.perf_counter() - t0 > 0.3:
            break
        n *= 2
    d = directions(n)
    # The loop's free-running rate beside a thread that sleeps (sleep releases the GIL) ...
    free, _ = count_while(lambda: time.sleep(0.3))
    # ... and beside one long Li call. Held, the GIL would stop the loop for the whole call, apart from
    # at most one 5 ms switch interval before the call starts (well under 5% of a call this long).
    # Released, the loop only shares the cores with Li's worker threads (measured: 0.3-0.4 of its free
    # rate on two cores at load 17; held: 0).
    during, seconds = count_while(lambda: f.Li(np.zeros(3), d))
    assert seconds > 0.2, f"the Li call took {seconds:.3f} s: too short to tell"
    assert during > 0.1 * free, f"loop rate during Li {during:.0f}/s vs free-running {free:.0f}/s"


def test_eval_equals_cli_json(two_lights, run_cli):
    manifest, held = two_lights / "manifest.json", two_lights / "heldout.json"
    for field in ["single", "uniform"]:
        cli = json.loads(run_cli("eval", manifest, "--field", field, "--heldout", held, "--json").stdout)
        py = probefield.eval(manifest, held, field=field)
        assert py == cli
        assert set(py) == {"probes", "mean", "irradiance"} and len(py["probes"]) == 8
    # The baselines' order the foundation issue requires, seen from Python too.
    u = probefield.eval(manifest, held, field="uniform")
    s = probefield.eval(manifest, held, field="single")
    assert u["irradiance"]["mean"] < s["irradiance"]["mean"]


def cli_error(run_cli, *args):
    r = run_cli(*args, check=False)
    assert r.returncode == 1
    lines = [l for l in r.stderr.splitlines() if l.startswith("error: ")]
    assert len(lines) == 1, r.stderr
    return lines[0][len("error: "):]


def test_errors_carry_the_cli_message(tmp_path, run_cli, manifest):
    missing = tmp_path / "nope" / "manifest.json"
    with pytest.raises(probefield.Error) as e:
        probefield.load(missing)
    assert str(e.value) == cli_error(run_cli, "info", missing)
    assert isinstance(e.value, RuntimeError)

    bad = tmp_path / "bad.json"
    bad.write_text("{\"units\": \"mm\", \"probes\": [")
    with pytest.raises(probefield.Error) as e:
        probefield.load(bad)
    assert str(e.value) == cli_error(run_cli, "probe", bad, "--at", "0,0,0", "-o", tmp_path / "o.exr")
    assert "\n" not in str(e.value) and str(bad) in str(e.value)

    with pytest.raises(probefield.Error, match="unknown field"):
        probefield.load(manifest, field="magic")
    with pytest.raises(probefield.Error) as e:
        probefield.load(manifest, field="single", probe="zzz")
    assert str(e.value) == cli_error(run_cli, "probe", manifest, "--field", "single", "--probe", "zzz",
                                     "--at", "0,0,0", "-o", tmp_path / "o.exr")
    with pytest.raises(probefield.Error) as e:
        probefield.eval(manifest, tmp_path / "missing.json")
    assert str(e.value) == cli_error(run_cli, "eval", manifest, "--heldout", tmp_path / "missing.json")


def test_li_rejects_bad_arrays(manifest):
    f = probefield.load(manifest)
    d = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    with pytest.raises(probefield.Error, match="shape"):
        f.Li(np.zeros((2, 2)), d)
    with pytest.raises(probefield.Error, match="2 directions"):
        f.Li(np.zeros((3, 3)), d)
    with pytest.raises(probefield.Error, match="direction 1 is not a unit vector"):
        f.Li(np.zeros(3), np.array([[0.0, 0.0, 1.0], [2.0, 0.0, 0.0]]))
    with pytest.raises(probefield.Error, match="point 0 is not finite"):
        f.Li(np.array([[np.nan, 0, 0], [0, 0, 0]]), d)
    with pytest.raises(probefield.Error, match="unknown projection"):
        probefield.pixel_directions(8, 4, "cube")
    assert f.Li(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    with pytest.raises(probefield.Error, match="out must be"):
        f.Li(np.zeros(3), d, out=np.empty((2, 3)))  # float64: a converted copy would be lost
    with pytest.raises(probefield.Error, match="out must be"):
        f.Li(np.zeros(3), d, out=np.empty((3, 3), np.float32))


def test_li_fills_out_and_takes_float32(manifest):
    f = probefield.load(manifest)
    rng = np.random.default_rng(5)
    d = rng.normal(size=(1000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    x = rng.uniform(-200, 200, size=(1000, 3))
    buf = np.full((1000, 3), -1, np.float32)
    r = f.Li(x, d, out=buf)
    assert r is buf or np.shares_memory(r, buf)
    assert np.array_equal(buf, f.Li(x, d))
    # float32 inputs are widened to float64 (exactly), so they give the float64 result of the rounded
    # rays bit for bit; the rounding (1e-7 relative) moves the result about as little as the rays.
    x32, d32 = x.astype(np.float32), d.astype(np.float32)
    l32 = f.Li(x32, d32)
    assert l32.shape == (1000, 3) and l32.dtype == np.float32
    assert np.array_equal(l32, f.Li(x32.astype(np.float64), d32.astype(np.float64)))
    np.testing.assert_allclose(l32, f.Li(x, d), rtol=1e-3, atol=1e-6)  # measured: 2e-5 at most


def test_cmake_install_gives_an_importable_package(tmp_path, manifest):
    build = os.environ.get("PROBEFIELD_BUILD_DIR")
    if not build or not shutil.which("cmake"):
        skip_or_fail("PROBEFIELD_BUILD_DIR not set or cmake missing (run through ctest)")
    subprocess.run(["cmake", "--install", build, "--prefix", tmp_path], check=True, capture_output=True)
    pkgs = list(tmp_path.glob("lib/python3*/*-packages/probefield/__init__.py"))
    assert len(pkgs) == 1
    code = ("import probefield, sys; f = probefield.load(sys.argv[1]); "
            "print(probefield.__file__, f.Li([0, 0, 0], [0, 0, 1]).shape)")
    env = dict(os.environ, PYTHONPATH=str(pkgs[0].parents[1]))
    r = subprocess.run([sys.executable, "-c", code, str(manifest)], capture_output=True, text=True, env=env,
                       cwd=tmp_path, check=True)
    assert r.stdout.startswith(str(tmp_path)) and r.stdout.strip().endswith("(3,)")
