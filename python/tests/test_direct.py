"""build / lights / the non-uniform field from Python against the CLI."""
import json

import numpy as np
import pytest

import probefield
from conftest import read_exr


def test_lights_equal_cli_json(two_lights_pfield, run_cli):
    cli = json.loads(run_cli("lights", two_lights_pfield, "--json").stdout)
    py = probefield.lights(two_lights_pfield)
    assert py == cli["lights"] and len(py) > 0
    # two_lights' lights are compact: a plane and an extent, no emitter normal
    assert set(py[0]) == {"position", "hull_area", "power", "rays", "points", "plane", "extent"}
    f = probefield.load(two_lights_pfield)
    assert f.kind == "nonuniform" and f.lights() == py


def test_build_from_python_equals_cli_build(two_lights, two_lights_pfield, run_cli, tmp_path):
    out = tmp_path / "py.pfield"
    f = probefield.build(two_lights / "manifest.json", out)
    assert f.kind == "nonuniform" and out.exists()
    cli = json.loads(run_cli("lights", two_lights_pfield, "--json").stdout)
    assert f.lights() == cli["lights"]
    # Both files hold the same field: it answers alike.
    g = probefield.load(two_lights_pfield)
    rng = np.random.default_rng(11)
    w = rng.normal(size=(5000, 3))
    w /= np.linalg.norm(w, axis=1, keepdims=True)
    w[:, 2] = np.abs(w[:, 2])  # towards the ceiling and the lights
    x = np.column_stack([rng.uniform(-200, 200, 5000), rng.uniform(-200, 200, 5000), np.zeros(5000)])
    assert np.array_equal(f.Li(x, w), g.Li(x, w))


def test_build_options_equal_cli_options(two_lights, run_cli, tmp_path):
    # The paper's point samples and no bounding mesh, from Python and from the CLI: the same file.
    py_out, cli_out = tmp_path / "py.pfield", tmp_path / "cli.pfield"
    probefield.build(two_lights / "manifest.json", py_out, point_samples=True, no_indirect=True)
    run_cli("build", two_lights / "manifest.json", "-o", cli_out, "--point-samples", "--no-indirect")
    assert py_out.read_bytes() == cli_out.read_bytes()
    # And the options matter: the default build keeps every probe's power with other samples.
    default_out = tmp_path / "default.pfield"
    probefield.build(two_lights / "manifest.json", default_out, no_indirect=True)
    assert default_out.read_bytes() != py_out.read_bytes()


def test_nonuniform_li_equals_cli_probe(two_lights_pfield, run_cli, tmp_path):
    at = (-40.0, 65.5, 5.0)
    out = tmp_path / "nu.exr"
    run_cli("probe", two_lights_pfield, "--at", ",".join(map(str, at)), "--spp", 1, "--size", "128x64", "-o", out)
    cli_img = read_exr(out)
    f = probefield.load(two_lights_pfield)
    li = f.Li(np.array(at), probefield.pixel_directions(128, 64))
    assert np.array_equal(li, cli_img), f"max diff {np.abs(li - cli_img).max()}"
    assert li.max() > 100  # the lights are there
    # The field's default (16 stratified samples) through probe(), as the CLI's default.
    run_cli("probe", two_lights_pfield, "--at", ",".join(map(str, at)), "--size", "64x32", "-o", out)
    assert np.array_equal(f.probe(at=at, size=(64, 32)), read_exr(out))


def test_nonuniform_eval_equals_cli(two_lights, two_lights_pfield, run_cli):
    held = two_lights / "heldout.json"
    cli = json.loads(run_cli("eval", two_lights_pfield, "--heldout", held, "--json").stdout)
    assert probefield.eval(two_lights_pfield, held) == cli


def test_direct_errors_carry_the_cli_message(two_lights, run_cli, tmp_path):
    with pytest.raises(probefield.Error, match="not a .pfield"):
        probefield.load(two_lights / "manifest.json").lights()
    bad = tmp_path / "field.bin"
    with pytest.raises(probefield.Error) as e:
        probefield.build(two_lights / "manifest.json", bad)
    r = run_cli("build", two_lights / "manifest.json", "-o", bad, check=False)
    assert r.returncode == 1 and r.stderr.strip().splitlines()[-1] == "error: " + str(e.value)
    corrupt = tmp_path / "corrupt.pfield"
    corrupt.write_bytes(b"PFLD" + b"\x01\x00\x00\x00" + b"garbage")
    with pytest.raises(probefield.Error) as e:
        probefield.lights(corrupt)
    r = run_cli("lights", corrupt, check=False)
    assert r.returncode == 1 and r.stderr.strip().splitlines()[-1] == "error: " + str(e.value)
    assert not list(tmp_path.glob("field.bin*"))
