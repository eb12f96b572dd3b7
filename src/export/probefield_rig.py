
# probefield rig for Blender Cycles, written by `probefield export FIELD.pfield --blender DIR`.
# Run it inside Blender: `blender -b SCENE.blend -P DIR/probefield_rig.py`, or open it in Blender's
# text editor and press Run Script. It adds (or replaces, when run again) the collection "probefield"
# in the open scene, in the capture's world frame (+Z up, as Blender) in Blender units, gives the
# scene a new black World, and changes nothing else:
#  - probefield_light_NN: each direct light cluster as a polygon emitting its fitted radiance toward
#    the capture (front faces; back faces transparent);
#  - probefield_room: the indirect part's bounding mesh emitting inward the field's HDR texture, looked
#    up along the direction from the mesh's centre as the field does; emission only, back faces
#    transparent, invisible to shadow rays (it never shadows the direct light);
#  - probefield_occluders: the field's occluder layers (opaque cells), seen by shadow rays only.
# Written for Blender 3.4 (Debian bookworm's, the version tested) and 3.x to 4.x: it branches on
# bpy.app.version where 3.5 replaced sample_as_light by emission_sampling and 3.0 replaced
# cycles_visibility by visible_*; no add-on is needed. Docs: docs/blender.md of probefield.
import json
import os

import bpy

COLLECTION = "probefield"
PREFIX = "probefield_"
VERSION = bpy.app.version


def rig_dir():
    candidates = []
    here = globals().get("__file__")
    if here:
        candidates.append(os.path.dirname(os.path.abspath(bpy.path.abspath(here))))
    candidates.append(RIG_DIR_AT_EXPORT)  # noqa: F821 (the export writes it above this text)
    for d in candidates:
        if os.path.isfile(os.path.join(d, "rig.json")):
            return d
    raise RuntimeError("probefield rig: rig.json not found beside the script nor in " + RIG_DIR_AT_EXPORT)  # noqa: F821


def remove_previous_rig():
    col = bpy.data.collections.get(COLLECTION)
    if col is not None:
        for obj in list(col.objects):
            data = obj.data
            bpy.data.objects.remove(obj, do_unlink=True)
            if data is not None and data.users == 0 and isinstance(data, bpy.types.Mesh):
                bpy.data.meshes.remove(data)
        bpy.data.collections.remove(col)
    for mat in list(bpy.data.materials):
        if mat.name.startswith(PREFIX) and mat.users == 0:
            bpy.data.materials.remove(mat)
    for img in list(bpy.data.images):
        if img.name.startswith(PREFIX) and img.users == 0:
            bpy.data.images.remove(img)


def set_visibility(obj, shadow):
    if VERSION >= (3, 0, 0):
        obj.visible_shadow = shadow
    else:
        obj.cycles_visibility.shadow = shadow


def light_sampling(mat, on):
    """The lights' polygons are sampled as lights (front faces only on 3.5+). The room is not: it is
    large and smooth, so BSDF sampling finds it well, and Blender 3.4 sampling its thousands of
    textured triangles as lights left a ground inside it dark with fireflies (rel RMSE 2.45 against
    0.39 without, two_lights at 16 spp)."""
    if VERSION >= (3, 5, 0):
        mat.cycles.emission_sampling = "FRONT" if on else "NONE"
    else:
        mat.cycles.sample_as_light = on


def one_sided_emission(name, colour_socket_from=None, colour=(1, 1, 1), strength=1.0, sampled=True):
    """A material that emits on its front faces and lets rays through its back faces."""
    mat = bpy.data.materials.new(PREFIX + name)
    mat.use_nodes = True
    nt = mat.node_tree
    for n in list(nt.nodes):
        nt.nodes.remove(n)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    mix = nt.nodes.new("ShaderNodeMixShader")
    emission = nt.nodes.new("ShaderNodeEmission")
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    geometry = nt.nodes.new("ShaderNodeNewGeometry")
    emission.inputs["Color"].default_value = (colour[0], colour[1], colour[2], 1.0)
    emission.inputs["Strength"].default_value = strength
    if colour_socket_from is not None:
        colour_socket_from(nt, emission.inputs["Color"], geometry)
    nt.links.new(geometry.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(emission.outputs["Emission"], mix.inputs[1])
    nt.links.new(clear.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    light_sampling(mat, sampled)
    return mat


def add_mesh(col, name, vertices, faces, mat):
    mesh = bpy.data.meshes.new(PREFIX + name)
    mesh.from_pydata([tuple(v) for v in vertices], [], [tuple(f) for f in faces])
    mesh.update()
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(PREFIX + name, mesh)
    col.objects.link(obj)
    return obj


def add_light(col, e):
    r, g, b = e["radiance"]
    peak = max(r, g, b)
    if peak <= 0:
        return None
    mat = one_sided_emission(e["name"], colour=(r / peak, g / peak, b / peak), strength=peak)
    n = len(e["polygon"])
    return add_mesh(col, e["name"], e["polygon"], [list(range(n))], mat)


def add_room(col, room, folder):
    image = bpy.data.images.load(os.path.join(folder, room["texture"]), check_existing=False)
    image.name = PREFIX + "room"
    centre = room["centre"]

    def texture_along_direction_from_centre(nt, colour_input, geometry):
        to_point = nt.nodes.new("ShaderNodeVectorMath")
        to_point.operation = "SUBTRACT"
        to_point.inputs[1].default_value = centre
        env = nt.nodes.new("ShaderNodeTexEnvironment")
        env.image = image
        env.interpolation = "Linear"
        env.projection = "EQUIRECTANGULAR"
        nt.links.new(geometry.outputs["Position"], to_point.inputs[0])
        nt.links.new(to_point.outputs["Vector"], env.inputs["Vector"])
        nt.links.new(env.outputs["Color"], colour_input)

    mat = one_sided_emission("room", texture_along_direction_from_centre, strength=room["strength"], sampled=False)
    obj = add_mesh(col, "room", room["vertices"], room["triangles"], mat)
    set_visibility(obj, shadow=False)
    return obj


def add_occluders(col, occ):
    """The field's occluder layers: opaque, seen by shadow rays only (no camera, no reflection)."""
    mat = bpy.data.materials.new(PREFIX + "occluders")
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0, 0, 0, 1)
    obj = add_mesh(col, "occluders", occ["vertices"], occ["triangles"], mat)
    if VERSION >= (3, 0, 0):
        obj.visible_camera = obj.visible_diffuse = obj.visible_glossy = False
        obj.visible_transmission = obj.visible_volume_scatter = False
        obj.visible_shadow = True
    else:
        v = obj.cycles_visibility
        v.camera = v.diffuse = v.glossy = v.transmission = v.scatter = False
        v.shadow = True
    return obj


def black_world(scene):
    world = bpy.data.worlds.new(PREFIX + "black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    scene.world = world


def build_rig():
    folder = rig_dir()
    with open(os.path.join(folder, "rig.json")) as f:
        rig = json.load(f)
    if rig.get("format") != "probefield-blender-rig" or rig.get("version") != 1:
        raise RuntimeError("probefield rig: " + folder + "/rig.json is not a version-1 probefield rig")
    remove_previous_rig()
    scene = bpy.context.scene
    col = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(col)
    lights = [add_light(col, e) for e in rig["emitters"]]
    if rig.get("room"):
        add_room(col, rig["room"], folder)
    if rig.get("occluders"):
        add_occluders(col, rig["occluders"])
    black_world(scene)
    print("probefield rig: %d lights%s from %s" % (sum(1 for o in lights if o), ", room mesh" if rig.get("room") else "", folder))


build_rig()
