"""`probefield export --blender`: the rig's files, its emitters against the Blender truth, and the rig
run inside Blender (Debian's blender 3.4) on two_lights/relight. The Blender tests skip with a visible
message when `blender` is absent, and fail under CI (.ci/run installs it)."""
import json
import math
import pathlib
import shutil
import subprocess

import pytest

from conftest import SOURCE_DIR, skip_or_fail

RELIGHT_SCRIPT = SOURCE_DIR / "bench" / "blender_rig_relight.py"


@pytest.fixture(scope="module")
def field(tmp_path_factory, run_cli, request):
    from conftest import require_data
    data = require_data("two_lights")
    out = tmp_path_factory.mktemp("blender") / "two.pfield"
    run_cli("-q", "build", data / "manifest.json", "-o", out)
    return out


@pytest.fixture(scope="module")
def rig(field, run_cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("rig") / "rig"
    run_cli("-q", "export", field, "--blender", d)
    return d


def blender():
    exe = shutil.which("blender")
    if not exe:
        skip_or_fail("blender is not installed (apt-get install blender): skipping the Blender rig tests")
    return exe


def relight(rig_dir, out_dir, spp, hdri=None, ground_z=None, truth=True):
    from conftest import require_data
    rl = require_data("two_lights") / "relight"
    args = [blender(), "-b", "-noaudio", "--factory-startup", "-P", str(RELIGHT_SCRIPT), "--",
            "--gltf", str(rl / "scene.gltf"), "--camera", str(rl / "camera.json"), "--rig", str(rig_dir),
            "--spp", str(spp), "--out", str(out_dir)]
    if truth:
        args += ["--truth", str(rl / "truth.exr")]
    if hdri:
        args += ["--hdri", str(hdri)]
    if ground_z is not None:
        args += ["--ground-z", str(ground_z)]
    r = subprocess.run(args, capture_output=True, text=True, timeout=600)
    lines = [l for l in r.stdout.splitlines() if l.startswith("PROBEFIELD_RELIGHT ")]
    assert r.returncode == 0 and lines, f"blender failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return json.loads(lines[-1].split(" ", 1)[1])


def test_export_writes_the_rig_files_script_last(rig, field, run_cli):
    doc = json.loads(rig.joinpath("rig.json").read_text())
    names = sorted(p.name for p in rig.iterdir())
    textures = [e["name"] + "_direction.exr" for e in doc["emitters"]]
    assert names == sorted(["probefield_rig.py", "rig.json", "room.exr"] + textures)
    script = rig.joinpath("probefield_rig.py").stat().st_mtime_ns
    assert all(script >= rig.joinpath(n).stat().st_mtime_ns for n in names)
    for e in doc["emitters"]:
        v = e["variation"]
        assert len(v["radiance"]) == len(v["vertices"]) and len(v["triangles"]) >= 100
        assert max(max(t) for t in v["triangles"]) < len(v["vertices"])
    lights = json.loads(run_cli("lights", field, "--json").stdout)["lights"]
    assert len(doc["emitters"]) == len(lights)
    assert doc["scale"] == pytest.approx(0.001)
    room = doc["room"]
    assert len(room["triangles"]) > 100 and all(len(t) == 3 for t in room["triangles"])
    assert max(max(t) for t in room["triangles"]) < len(room["vertices"])


def test_export_refuses_bad_input_with_one_line(run_cli, tmp_path, field):
    r = run_cli("export", tmp_path / "missing.pfield", "--blender", tmp_path / "out", check=False)
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "missing.pfield" in r.stderr
    assert not (tmp_path / "out").exists()
    r = run_cli("export", field, check=False)
    assert r.returncode == 1 and "--blender" in r.stderr
    r = run_cli("export", field, "--blender", tmp_path / "o2", "--scale", "-1", check=False)
    assert r.returncode == 1 and "--scale" in r.stderr


def emitter_intensity(e):
    """Radiant intensity toward its normal (radiance x area), in capture units (mm^2)."""
    area_mm2 = e["area"] / 0.001 ** 2
    return [c * area_mm2 for c in e["radiance"]]


def test_emitters_carry_each_truth_lights_intensity(rig):
    """Each fitted emitter's radiance x area against the truth light's radiance x projected area seen
    from below (a 50 mm square facing down: its area; the r 5 mm sphere: pi r^2), within 15%, and it
    sits within 2% of the light's distance from the stage centre."""
    from conftest import require_data
    truth = json.loads((require_data("two_lights") / "truth.json").read_text())
    emitters = json.loads(rig.joinpath("rig.json").read_text())["emitters"]
    assert len(emitters) == len(truth["lights"])
    for light in truth["lights"]:
        c = light["center"]
        proj = light["size"][0] * light["size"][1] if light["type"] == "rect" else math.pi * light["radius"] ** 2
        best = min(emitters, key=lambda e: math.dist([sum(p[i] for p in e["polygon"]) / len(e["polygon"]) / 0.001 for i in range(3)], c))
        centre = [sum(p[i] for p in best["polygon"]) / len(best["polygon"]) / 0.001 for i in range(3)]
        assert math.dist(centre, c) < 0.02 * math.hypot(*c), (light["name"], centre)
        for got, want in zip(emitter_intensity(best), light["radiance"]):
            assert got == pytest.approx(want * proj, rel=0.15), light["name"]
        assert best["normal"][2] < -0.9  # emits downward, toward the stage


def test_rig_in_blender_beats_the_centre_probe_as_world(rig, tmp_path):
    """Cycles at 16 spp, 320x240: the rig's rel RMSE at most 0.6x the centre probe's as world HDRI in
    the same run (the issue's 0.4x is at 256 spp, docs/benchmarks.md), mean within 10% of the truth."""
    from conftest import require_data
    probes = json.loads((require_data("two_lights") / "manifest.json").read_text())
    centre = min(probes["probes"], key=lambda p: math.hypot(*p["position"]))
    hdri = require_data("two_lights") / centre["image"]
    r = relight(rig, tmp_path, spp=16, hdri=hdri)
    assert r["blender"].startswith(("3.", "4."))
    assert r["rig"]["rel_rmse"] <= 0.6 * r["hdri"]["rel_rmse"], r
    assert r["rig"]["mean_ratio"] == pytest.approx(1.0, abs=0.10), r


def floor_height(rig_dir):
    """Median height (m) of the reconstructed floor's vertices, as rig.json records it before the push."""
    room = json.loads(rig_dir.joinpath("rig.json").read_text())["room"]
    fl = room["floor_below_centre"]
    # The median is often the swept filler plane's height, which may also be the lowest (two_lights
    # with 36 featured probes: no stereo point lies below the floor's plane).
    assert fl["lowest"] <= fl["median"] < fl["highest"]
    return room["centre"][2] + fl["median"]


def block_means(lum, k=8):
    h, w = lum.shape
    return lum[:h // k * k, :w // k * k].reshape(h // k, k, w // k, k).mean(axis=(1, 3))


def test_ground_on_the_reconstructed_floor_neither_flickers_nor_darkens(rig, field, run_cli, tmp_path):
    """A user's ground square at the reconstructed floor's median height (part of the bumpy floor lies
    above it) renders like the same ground with the room pushed 25% outward (its floor far below the
    ground; what the room shows from its centre is unchanged): mean within 3%, and 99% of the 16x16
    pixel blocks within 35%. Measured: p99 0.21 (render noise at 8 spp and the far room's parallax);
    the unpushed mesh, which hides most of the ground and half the mirror sphere behind its floor,
    gives p99 0.56 (its mean, the floor's emission being as bright as the ground, only 0.4% off)."""
    import numpy
    far = tmp_path / "far_rig"
    run_cli("-q", "export", field, "--blender", far, "--mesh-margin", "0.25")
    z = floor_height(rig)
    on = relight(rig, tmp_path / "on", spp=8, ground_z=z, truth=False)
    ref = relight(far, tmp_path / "far", spp=8, ground_z=z, truth=False)
    assert on["rig"]["mean"] == pytest.approx(ref["rig"]["mean"], rel=0.03), (on, ref)
    a, b = (block_means(numpy.load(r["rig"]["luminance"]), 16) for r in (on, ref))
    rel = numpy.abs(a - b) / numpy.maximum(numpy.maximum(a, b), 1e-3)
    assert numpy.percentile(rel, 99) < 0.35, numpy.percentile(rel, 99)


def test_running_the_rig_twice_replaces_it_and_changes_nothing_else(rig, tmp_path):
    """Run twice in one Blender session: one "probefield" collection with the same objects, every
    object outside it untouched, the scene's World the rig's black one; every light with its
    radiance attribute and direction texture."""
    check = tmp_path / "check.py"
    check.write_text(
        "import bpy, runpy, json\n"
        "bpy.ops.wm.read_factory_settings(use_empty=False)\n"
        "before = sorted(o.name for o in bpy.data.objects)\n"
        f"runpy.run_path({str(rig / 'probefield_rig.py')!r}, run_name='__main__')\n"
        "first = sorted(o.name for o in bpy.data.collections['probefield'].objects)\n"
        f"runpy.run_path({str(rig / 'probefield_rig.py')!r}, run_name='__main__')\n"
        "second = sorted(o.name for o in bpy.data.collections['probefield'].objects)\n"
        "others = sorted(o.name for o in bpy.data.objects if o.name not in second)\n"
        "w = bpy.context.scene.world\n"
        "print('CHECK ' + json.dumps({'before': before, 'first': first, 'second': second, 'others': others,"
        " 'collections': [c.name for c in bpy.data.collections],"
        " 'varying': sorted(o.name for o in bpy.data.collections['probefield'].objects"
        " if 'probefield_radiance' in o.data.attributes and any(n.bl_idname == 'ShaderNodeTexImage'"
        " for n in o.active_material.node_tree.nodes)),"
        " 'world': [w.name, list(w.node_tree.nodes['Background'].inputs['Strength'].default_value for _ in [0])]}))\n")
    r = subprocess.run([blender(), "-b", "-noaudio", "--factory-startup", "-P", str(check)],
                       capture_output=True, text=True, timeout=300)
    line = [l for l in r.stdout.splitlines() if l.startswith("CHECK ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    c = json.loads(line[-1][6:])
    assert c["first"] == c["second"] and len(c["first"]) >= 2
    assert c["others"] == c["before"]
    assert c["collections"].count("probefield") == 1
    # Every light carries its radiance per vertex and its direction texture.
    lights = json.loads(rig.joinpath("rig.json").read_text())["emitters"]
    assert c["varying"] == sorted("probefield_" + e["name"] for e in lights)
    assert c["world"][0].startswith("probefield_black") and c["world"][1] == [0.0]


def test_gltf_preview_carries_the_rigs_lights_and_the_room(field, rig, run_cli, tmp_path):
    """export --gltf: one emissive mesh per light whose strength x colour is the rig's radiance, the
    room unlit with a PNG texture and per-corner UVs; Blender's glTF importer reads it back."""
    out = tmp_path / "preview.gltf"
    run_cli("-q", "export", field, "--gltf", out)
    g = json.loads(out.read_text())
    assert {"KHR_materials_emissive_strength", "KHR_materials_unlit"} <= set(g["extensionsUsed"])
    emitters = json.loads(rig.joinpath("rig.json").read_text())["emitters"]
    lights = [m for m in g["materials"] if m["name"].startswith("light_")]
    assert len(lights) == len(emitters)
    for m, e in zip(lights, emitters):
        s = m["extensions"]["KHR_materials_emissive_strength"]["emissiveStrength"]
        assert [s * c for c in m["emissiveFactor"]] == pytest.approx(e["radiance"], rel=1e-5)
    room = next(m for m in g["meshes"] if m["name"] == "room")["primitives"][0]
    assert "TEXCOORD_0" in room["attributes"] and g["images"][0]["mimeType"] == "image/png"
    uv = g["accessors"][room["attributes"]["TEXCOORD_0"]]
    assert uv["count"] == g["accessors"][room["attributes"]["POSITION"]]["count"]
    assert run_cli("export", field, "--gltf", tmp_path / "x.obj", check=False).returncode == 1
    script = tmp_path / "imp.py"
    script.write_text("import bpy, numpy\n"
                      "numpy.bool = bool\n"
                      "bpy.ops.wm.read_factory_settings(use_empty=True)\n"
                      f"bpy.ops.import_scene.gltf(filepath={str(out)!r})\n"
                      "print('MESHES', sorted(o.name for o in bpy.data.objects if o.type == 'MESH'))\n")
    r = subprocess.run([blender(), "-b", "-noaudio", "--factory-startup", "-P", str(script)],
                       capture_output=True, text=True, timeout=300)
    line = [l for l in r.stdout.splitlines() if l.startswith("MESHES ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    assert len(eval(line[-1][7:])) == len(emitters) + 1
