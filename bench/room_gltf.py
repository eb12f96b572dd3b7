#!/usr/bin/env python3
"""Writes a glTF room (quads; world mm, +Z up -> glTF metres, Y-up) for the direct-light checks of issue [7]
until the built-in scene registry has them, and NAME.truth.json with each emitter's centre and normal.

usage: room_gltf.py window_room|slanted|five_squares OUT.gltf

window_room: 3x3 m room, floor z=-100, ceiling 2000, two 400 mm one-sided ceiling panels facing down at
z=1400 (radiance 35-38), an 800x600 mm one-sided window on the +Y wall (centre (0,1495,600), facing -Y,
radiance (15,17,20)). slanted: a 300 mm panel at 45 degrees and a 50 mm square. five_squares: five 60 mm
squares facing down, three at 450 mm and two at 700 mm, two outside the stage."""
import json, struct, sys, base64
name, out = sys.argv[1], sys.argv[2]
quads = []  # (center, u, v, material index); facing = u x v
mats = []
def mat(rgb, emit=None, two=False):
    m = {"pbrMetallicRoughness": {"baseColorFactor": list(rgb) + [1], "metallicFactor": 0, "roughnessFactor": 1}, "doubleSided": two}
    if emit:
        s = max(emit); m["emissiveFactor"] = [e / s for e in emit]
        m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": s}}
        m["pbrMetallicRoughness"]["baseColorFactor"] = [0, 0, 0, 1]
    mats.append(m); return len(mats) - 1
def quad(c, u, v, m, nm): quads.append((c, u, v, m, nm))
def room(lo, hi):
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    cx, cy, cz = (x0+x1)/2, (y0+y1)/2, (z0+z1)/2
    W, D, H = x1-x0, y1-y0, z1-z0
    quad((cx, cy, z0), (W, 0, 0), (0, D, 0), mat((0.5, 0.5, 0.5)), "floor")      # faces +Z
    quad((cx, cy, z1), (0, D, 0), (W, 0, 0), mat((0.6, 0.6, 0.6)), "ceiling")    # faces -Z
    quad((x0, cy, cz), (0, D, 0), (0, 0, H), mat((0.7, 0.7, 0.7)), "wall_mx")     # faces +X
    quad((x1, cy, cz), (0, 0, H), (0, D, 0), mat((0.75, 0.3, 0.25)), "wall_px")   # faces -X
    quad((cx, y0, cz), (0, 0, H), (W, 0, 0), mat((0.25, 0.35, 0.7)), "wall_my")   # faces +Y
    quad((cx, y1, cz), (W, 0, 0), (0, 0, H), mat((0.8, 0.8, 0.5)), "wall_py")     # faces -Y
if name == "window_room":
    room((-1500, -1500, -100), (1500, 1500, 2000))
    for x, y, L in ((-400, -300, 38), (400, 200, 35)):
        quad((x, y, 1400), (0, 400, 0), (400, 0, 0), mat((0,0,0), (L, L*0.97, L*0.93)), "panel")
    quad((0, 1495, 600), (800, 0, 0), (0, 0, 600), mat((0,0,0), (15, 17, 20)), "window")  # faces -Y
elif name == "slanted":
    room((-1500, -1500, -100), (1500, 1500, 2000))
    import math
    s = math.sqrt(0.5)
    # 300 mm panel at (300, 200, 700), normal (-s, 0, -s) (facing down and toward -X)
    quad((300, 200, 700), (0, 300, 0), (300*s, 0, -300*s), mat((0,0,0), (40, 40, 40)), "slanted")
    quad((-200, -100, 500), (0, 50, 0), (50, 0, 0), mat((0,0,0), (500, 480, 450)), "small")
elif name == "five_squares":
    room((-1500, -1500, -100), (1500, 1500, 2000))
    for (x, y, z) in ((-150, 100, 450), (180, -150, 450), (-450, -400, 450), (120, 380, 700), (520, 250, 700)):
        quad((x, y, z), (0, 60, 0), (60, 0, 0), mat((0,0,0), (400, 390, 380)), "sq")
buf = b""; accessors = []; views = []; meshes = []; nodes = []
for (c, u, v, m, nm) in quads:
    P = []
    for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        p = [c[i] + 0.5*a*u[i] + 0.5*b*v[i] for i in range(3)]
        P.append((p[0]/1000, p[2]/1000, -p[1]/1000))
    pos = b"".join(struct.pack("<3f", *p) for p in P)
    idx = struct.pack("<6H", 0, 1, 2, 0, 2, 3)
    for data, tgt in ((pos, 34962), (idx, 34963)):
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(data), "target": tgt})
        buf += data + b"\0" * ((4 - len(data) % 4) % 4)
    lo = [min(p[i] for p in P) for i in range(3)]; hi = [max(p[i] for p in P) for i in range(3)]
    accessors.append({"bufferView": len(views)-2, "componentType": 5126, "count": 4, "type": "VEC3", "min": lo, "max": hi})
    accessors.append({"bufferView": len(views)-1, "componentType": 5123, "count": 6, "type": "SCALAR"})
    meshes.append({"name": nm, "primitives": [{"attributes": {"POSITION": len(accessors)-2}, "indices": len(accessors)-1, "material": m}]})
    nodes.append({"name": nm + str(len(nodes)), "mesh": len(meshes)-1})
doc = {"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_materials_emissive_strength"], "scene": 0,
       "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes, "meshes": meshes, "materials": mats,
       "accessors": accessors, "bufferViews": views,
       "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}]}
json.dump(doc, open(out, "w"))
def crossv(a, b): return [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]]
tl = []
for (c, u, v, m, nm) in quads:
    if "emissiveFactor" in mats[m]:
        n = crossv(u, v); l = sum(x*x for x in n) ** 0.5
        tl.append({"name": nm + str(len(tl)), "center": list(c), "normal": [x / l for x in n]})
json.dump({"stage": [-250, 250, -250, 250], "capture_plane_z": 0, "lights": tl}, open(out.replace(".gltf", ".truth.json"), "w"), indent=1)
