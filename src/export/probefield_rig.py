
# probefield rig for Blender Cycles, written by `probefield export FIELD.pfield --blender DIR`.
# Run it inside Blender: `blender -b SCENE.blend -P DIR/probefield_rig.py`, or open it in Blender's
# text editor and press Run Script. It adds (or replaces, when run again) the collection "probefield"
# in the open scene, in the capture's world frame (+Z up, as Blender) in Blender units, gives the
# scene a new black World, and changes nothing else:
#  - probefield_light_NN: each direct light cluster as its polygon emitting toward the capture (front
#    faces; back faces transparent): a radiance per vertex (attribute probefield_radiance) times a
#    direction texture looked up where the ray from the light meets the capture plane, or (rigs
#    exported with --uniform-lights, and version-1 rigs) one uniform radiance;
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
RADIANCE_ATTRIBUTE = "probefield_radiance"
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


def add_light(col, e, folder):
    if "variation" in e:
        return add_varying_light(col, e, folder)
    r, g, b = e["radiance"]
    peak = max(r, g, b)
    if peak <= 0:
        return None
    mat = one_sided_emission(e["name"], colour=(r / peak, g / peak, b / peak), strength=peak)
    n = len(e["polygon"])
    return add_mesh(col, e["name"], e["polygon"], [list(range(n))], mat)


def add_varying_light(col, e, folder):
    """The light as its subdivided polygon: a radiance per vertex (a float colour attribute, linear over
    each triangle) times the direction factor, a grey texture over the capture plane looked up where
    the line from the shading point along Incoming meets that plane (probefield's
    export/emitter_variation.h)."""
    v = e["variation"]
    d = v["direction"]
    image = bpy.data.images.load(os.path.join(folder, d["texture"]), check_existing=False)
    image.name = PREFIX + e["name"] + "_direction"
    image.colorspace_settings.name = "Non-Color"

    def radiance_times_direction(nt, colour_input, geometry):
        attr = nt.nodes.new("ShaderNodeAttribute")
        attr.attribute_name = RADIANCE_ATTRIBUTE
        # s = P + I t with t = dot(o - P, n) / dot(I, n): I points from the light back along the ray.
        o_minus_p = vector_math(nt, "SUBTRACT", d["plane_origin"], geometry.outputs["Position"])
        num = vector_math(nt, "DOT_PRODUCT", o_minus_p.outputs["Vector"], d["plane_normal"])
        den = vector_math(nt, "DOT_PRODUCT", geometry.outputs["Incoming"], d["plane_normal"])
        t = nt.nodes.new("ShaderNodeMath")
        t.operation = "DIVIDE"
        nt.links.new(num.outputs["Value"], t.inputs[0])
        nt.links.new(den.outputs["Value"], t.inputs[1])
        along = nt.nodes.new("ShaderNodeVectorMath")
        along.operation = "SCALE"
        nt.links.new(geometry.outputs["Incoming"], along.inputs[0])
        nt.links.new(t.outputs["Value"], along.inputs["Scale"])
        s = vector_math(nt, "ADD", geometry.outputs["Position"], along.outputs["Vector"])
        uv = nt.nodes.new("ShaderNodeCombineXYZ")
        for k, key in enumerate(("u", "v")):
            dot = vector_math(nt, "DOT_PRODUCT", s.outputs["Vector"], d[key]["axis"])
            add = nt.nodes.new("ShaderNodeMath")
            add.operation = "ADD"
            nt.links.new(dot.outputs["Value"], add.inputs[0])
            add.inputs[1].default_value = d[key]["offset"]
            nt.links.new(add.outputs["Value"], uv.inputs[k])
        tex = nt.nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Linear"
        tex.extension = "EXTEND"
        nt.links.new(uv.outputs["Vector"], tex.inputs["Vector"])
        product = vector_math(nt, "MULTIPLY", attr.outputs["Color"], tex.outputs["Color"])
        nt.links.new(product.outputs["Vector"], colour_input)

    mat = one_sided_emission(e["name"], radiance_times_direction, strength=1.0)
    obj = add_mesh(col, e["name"], v["vertices"], v["triangles"], mat)
    attr = obj.data.attributes.new(RADIANCE_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    flat = []
    for r, g, b in v["radiance"]:
        flat += [r, g, b, 1.0]
    attr.data.foreach_set("color", flat)
    return obj


def vector_math(nt, operation, a, b):
    """A Vector Math node on two inputs, each a socket (linked) or a constant 3-vector."""
    node = nt.nodes.new("ShaderNodeVectorMath")
    node.operation = operation
    for k, x in enumerate((a, b)):
        if isinstance(x, bpy.types.NodeSocket):
            nt.links.new(x, node.inputs[k])
        else:
            node.inputs[k].default_value = x
    return node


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
    if rig.get("format") != "probefield-blender-rig" or rig.get("version") not in (1, 2):
        raise RuntimeError("probefield rig: " + folder + "/rig.json is not a version-1 or -2 probefield rig")
    remove_previous_rig()
    scene = bpy.context.scene
    col = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(col)
    lights = [add_light(col, e, folder) for e in rig["emitters"]]
    if rig.get("room"):
        add_room(col, rig["room"], folder)
    if rig.get("occluders"):
        add_occluders(col, rig["occluders"])
    black_world(scene)
    print("probefield rig: %d lights%s from %s" % (sum(1 for o in lights if o), ", room mesh" if rig.get("room") else "", folder))


build_rig()
