# Renders a glTF relight scene in Blender Cycles lit (1) by a probefield rig and (2) by one probe as
# world HDRI, in the same Blender run, with the data README's settings (CPU, 4 bounces, 1 px box
# filter, caustics off, no denoising, no clamping, adaptive sampling off, Standard view transform),
# and prints one JSON line with rel RMSE and mean ratio of each against a truth EXR.
# Used by python/tests/test_blender.py (few spp) and for docs/benchmarks.md (256 spp).
#   blender -b -noaudio --factory-startup -P bench/blender_rig_relight.py -- \
#     --gltf SCENE.gltf --camera camera.json --truth truth.exr --rig DIR [--hdri PROBE.exr] \
#     --spp N [--threads T] [--out DIR] [--ground-z Z_M] [--seed S]
# --ground-z replaces the scene's objects named *ground* by a 1 m x 1 m diffuse (albedo 0.5) ground
# square at height Z (metres): the case of a user's ground lying on the rig's reconstructed floor.
import argparse
import json
import math
import os
import runpy
import sys
import time

import bpy
import mathutils
import numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cycles_settings  # noqa: E402

# Debian's Blender 3.4 glTF importer still uses numpy.bool, which Debian's numpy 1.24 removed.
if not hasattr(numpy, "bool") or numpy.bool is not bool:
    numpy.bool = bool

ap = argparse.ArgumentParser()
ap.add_argument("--gltf", required=True)
ap.add_argument("--camera", required=True)
ap.add_argument("--truth")
ap.add_argument("--rig", required=True)
ap.add_argument("--hdri")
ap.add_argument("--spp", type=int, required=True)
ap.add_argument("--threads", type=int, default=0)
ap.add_argument("--out", default="")
ap.add_argument("--ground-z", type=float)
ap.add_argument("--seed", type=int, default=1234)
a = ap.parse_args(sys.argv[sys.argv.index("--") + 1:])

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=a.gltf)
scene = bpy.context.scene
cam_info = json.load(open(a.camera))
mm = {"mm": 0.001, "cm": 0.01, "m": 1.0}[cam_info.get("units", "mm")]


def set_camera():
    data = bpy.data.cameras.new("relight_camera")
    cam = bpy.data.objects.new("relight_camera", data)
    scene.collection.objects.link(cam)
    pos = mathutils.Vector(cam_info["position"]) * mm
    target = mathutils.Vector(cam_info["look_at"]) * mm
    cam.location = pos
    cam.rotation_euler = (target - pos).to_track_quat("-Z", "Y").to_euler()
    data.sensor_fit = "VERTICAL"
    data.angle_y = math.radians(cam_info["fov_y_deg"])
    data.clip_start = 0.001
    data.clip_end = 1000.0
    scene.camera = cam


def add_ground(z):
    for obj in [o for o in scene.objects if "ground" in o.name.lower()]:
        bpy.data.objects.remove(obj, do_unlink=True)
    bpy.ops.mesh.primitive_plane_add(size=1.0, location=(0, 0, z))
    ground = bpy.context.active_object
    mat = bpy.data.materials.new("test_ground")
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1)
    mat.node_tree.nodes["Principled BSDF"].inputs["Specular"].default_value = 0.0
    ground.data.materials.append(mat)


def settings():
    cycles_settings.apply(scene, a.spp, a.threads, a.seed)
    scene.render.resolution_x = cam_info["width"]
    scene.render.resolution_y = cam_info["height"]
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"


def pixels(path):
    img = bpy.data.images.load(path, check_existing=False)
    w, h = img.size
    p = numpy.array(img.pixels[:], dtype=numpy.float64).reshape(h, w, 4)[:, :, :3]
    bpy.data.images.remove(img)
    return p


def render(name):
    out = os.path.join(a.out or bpy.app.tempdir, name + ".exr")
    scene.render.filepath = out
    t0 = time.time()
    bpy.ops.render.render(write_still=True)
    row = {"seconds": round(time.time() - t0, 3), "image": out}
    p = pixels(out)
    row["mean"] = float(p.mean())
    row["luminance"] = out[:-4] + "_luminance.npy"  # mean of RGB per pixel, for tests without an EXR reader
    numpy.save(row["luminance"], p.mean(axis=2))
    if a.truth:
        t = pixels(a.truth)
        row["rel_rmse"] = float(math.sqrt(((p - t) ** 2).sum() / (t ** 2).sum()))
        row["mean_ratio"] = float(p.sum() / t.sum())
    return row


def hdri_world(probe):
    world = bpy.data.worlds.new("test_probe_world")
    world.use_nodes = True
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(probe)
    world.node_tree.links.new(env.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
    scene.world = world


set_camera()
if a.ground_z is not None:
    add_ground(a.ground_z)
settings()
result = {"blender": bpy.app.version_string, "spp": a.spp, "size": [cam_info["width"], cam_info["height"]]}
t0 = time.time()
runpy.run_path(os.path.join(a.rig, "probefield_rig.py"), run_name="__main__")
result["rig_seconds"] = round(time.time() - t0, 3)
result["rig"] = render("rig")
if a.hdri:
    bpy.data.collections["probefield"].hide_render = True
    hdri_world(a.hdri)
    result["hdri"] = render("hdri")
print("PROBEFIELD_RELIGHT " + json.dumps(result))
