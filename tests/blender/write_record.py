"""Writes the runtime record (mesh.extras.bulgekit, docs/runtime.md) into a bake that lacks it.

    python3 write_record.py BAKED.glb

For the Blender tests only, until `bulge bake` writes the record itself: computed from the
glTF exactly as the schema of issue 13 says (joint, driver = bulge_driver or the joint's
first child, driver_parent = nearest ancestor that is a joint of the skin, the inverse bind
matrices, axis = the driver's bone in bind space, factor, angle, scale 1). A file that
already holds the record is left alone, so the script does nothing once the bake writes it."""

import json
import math
import struct
import sys


def read_glb(path):
    data = open(path, "rb").read()
    magic, version, length = struct.unpack_from("<4sII", data, 0)
    assert magic == b"glTF" and version == 2, path
    chunks, offset = [], 12
    while offset < length:
        size, kind = struct.unpack_from("<II", data, offset)
        chunks.append((kind, data[offset + 8:offset + 8 + size]))
        offset += 8 + size
    document = json.loads(chunks[0][1])
    binary = chunks[1][1] if len(chunks) > 1 else b""
    return document, binary


def write_glb(path, document, binary):
    text = json.dumps(document, separators=(",", ":")).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    out = struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + (8 + len(binary) if binary else 0))
    out += struct.pack("<II", len(text), 0x4E4F534A) + text
    if binary:
        out += struct.pack("<II", len(binary), 0x004E4942) + binary
    open(path, "wb").write(out)


def matrices(document, binary, accessor_index):
    accessor = document["accessors"][accessor_index]
    view = document["bufferViews"][accessor["bufferView"]]
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    stride = view.get("byteStride", 64)
    return [list(struct.unpack_from("<16f", binary, start + i * stride))
            for i in range(accessor["count"])]


def invert_affine_translation(m):
    # The translation of inverse(M) for a column-major affine M: -L^-1 t.
    a = [[m[0], m[4], m[8]], [m[1], m[5], m[9]], [m[2], m[6], m[10]]]
    t = [m[12], m[13], m[14]]
    det = (a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
           - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
           + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]))
    inv = [[(a[(c + 1) % 3][(r + 1) % 3] * a[(c + 2) % 3][(r + 2) % 3]
             - a[(c + 1) % 3][(r + 2) % 3] * a[(c + 2) % 3][(r + 1) % 3]) / det
            for c in range(3)] for r in range(3)]
    return [-sum(inv[r][c] * t[c] for c in range(3)) for r in range(3)]


def main():
    path = sys.argv[1]
    document, binary = read_glb(path)
    parent = {}
    for i, node in enumerate(document["nodes"]):
        for child in node.get("children", []):
            parent[child] = i
    changed = False
    for node in document["nodes"]:
        if "mesh" not in node or "skin" not in node:
            continue
        mesh = document["meshes"][node["mesh"]]
        extras = mesh.setdefault("extras", {})
        if "bulgekit" in extras:
            continue
        skin_index = node["skin"]
        skin = document["skins"][skin_index]
        joints = skin["joints"]
        ibms = matrices(document, binary, skin["inverseBindMatrices"])
        ibm_of = {joints[k]: ibms[k] for k in range(len(joints))}

        def joint_parent(n):
            up = parent.get(n)
            while up is not None and up not in ibm_of:
                up = parent.get(up)
            return up

        # Children in depth-first order of the node tree, as the scene reader lists them.
        order, stack = [], [r for r in range(len(document["nodes"])) if r not in parent][::-1]
        while stack:
            n = stack.pop()
            order.append(n)
            stack.extend(reversed(document["nodes"][n].get("children", [])))
        children = {j: [] for j in joints}
        for n in order:
            if n in ibm_of and joint_parent(n) is not None:
                children[joint_parent(n)].append(n)
        names = extras.get("targetNames", [])
        targets = []
        for j in joints:
            bulge = document["nodes"][j].get("extras", {})
            if "bulge_code" not in bulge:
                continue
            code = int(bulge["bulge_code"])
            name = "bulge_%s_%d" % (document["nodes"][j].get("name", "node%d" % j), code)
            if name not in names:
                continue
            driver = children[j][0]
            if bulge.get("bulge_driver"):
                driver = next(n for n in joints
                              if document["nodes"][n].get("name") == bulge["bulge_driver"])
            driver_parent = joint_parent(driver)
            axis = None
            if children[driver]:
                a = invert_affine_translation(ibm_of[driver])
                b = invert_affine_translation(ibm_of[children[driver][0]])
                d = [b[k] - a[k] for k in range(3)]
                length = math.sqrt(sum(v * v for v in d))
                axis = [v / length for v in d]
            targets.append({
                "target": names.index(name), "name": name, "code": code,
                "definition": "", "joint": j, "driver": driver,
                "driver_parent": driver_parent, "skin": skin_index,
                "driver_inverse_bind": ibm_of[driver],
                "parent_inverse_bind": ibm_of[driver_parent] if driver_parent is not None else None,
                "axis": axis, "factor": float(bulge.get("bulge_factor", 1.0)),
                "angle": float(bulge.get("bulge_angle", 90.0)), "scale": 1.0})
        if targets:
            extras["bulgekit"] = {"version": 1, "targets": targets}
            changed = True
    if changed:
        write_glb(path, document, binary)


main()
