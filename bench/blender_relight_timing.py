# Blender Cycles timing of the two_lights relight scene lit by one probe as world HDRI, for the
# speed comparison of docs/benchmarks.md (not part of CI). Same settings as
# `probefield render ... --field single --no-caustics --max-depth 4`: CPU, max 4 bounces, adaptive
# sampling off, no denoising, caustics off.
#   blender -b -noaudio --factory-startup -P bench/blender_relight_timing.py -- \
#     SCENE.gltf PROBE.exr SPP WIDTH HEIGHT THREADS OUT.exr
import os
import sys
import time

import bpy
import numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cycles_settings  # noqa: E402

# Debian's Blender 3.4 glTF importer still uses numpy.bool, which Debian's numpy 1.24 removed.
if not hasattr(numpy, "bool") or numpy.bool is not bool:
    numpy.bool = bool

args = sys.argv[sys.argv.index("--") + 1:]
gltf, probe, spp, width, height, threads, out = args[0], args[1], int(args[2]), int(args[3]), int(args[4]), int(args[5]), args[6]

bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=gltf)
scene = bpy.context.scene
scene.camera = [o for o in scene.objects if o.type == "CAMERA"][0]

# World: the probe as an equirect environment. Blender's equirect maps u = 0.5 to +X and turns
# towards -Y to the right, like the probe convention, so no rotation is needed.
world = bpy.data.worlds.new("probe")
scene.world = world
world.use_nodes = True
nt = world.node_tree
env = nt.nodes.new("ShaderNodeTexEnvironment")
env.image = bpy.data.images.load(probe)
nt.links.new(env.outputs["Color"], nt.nodes["Background"].inputs["Color"])

cycles_settings.apply(scene, spp, threads)
scene.render.resolution_x = width
scene.render.resolution_y = height
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.filepath = out

t0 = time.time()
bpy.ops.render.render(write_still=True)
print("BLENDER_RENDER_SECONDS %.3f" % (time.time() - t0))
