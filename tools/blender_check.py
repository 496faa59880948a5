"""Blender client of the interop suite: imports a morphmix output with Blender's glTF
importer (PyPI `bpy`, see tools/setup-blender.sh) and checks the new shape keys.

    tools/.venv-blender/bin/python tools/blender_check.py DIR/<asset>/expect.json

expect.json is written by tools/interop.mjs: the output file, the meshes with new
targets (glTF name, target count, target names), the new targets (mesh, index, name),
the new mask attributes, and sample vertices with their glTF base position, the delta
morphmix wrote and base + delta (read from the file by the driver, not by morphmix).

Checks, per mesh with new targets:
  - an imported mesh object has shape keys "Basis" + one per glTF target, the new ones
    by name at glTF index + 1;
  - for each sample, a Blender vertex at the converted base position (glTF Y-up
    (x, y, z) is Blender Z-up (x, -z, y); the importer merges and splits glTF vertices, so
    vertices are matched by position within a tolerance of 1e-5 of the mesh's diameter)
    whose key.data[i].co is base + delta, converted, within the same tolerance;
  - mask attributes (_MASK_*) imported as point attributes hold the file's weights at
    the sample vertices (reported, and checked when the importer brings them in).

Prints one line `interop: blender <asset> ok (...)` or `interop: blender <asset> FAIL: ...`
and exits 0 or 1.
"""

import json
import sys


def to_blender(v):
    x, y, z = v
    return (x, -z, y)


def main(expect_path):
    with open(expect_path, encoding="utf-8") as f:
        expect = json.load(f)
    label = expect["asset"]

    def fail(msg):
        print(f"interop: blender {label} FAIL: {msg}", flush=True)
        sys.exit(1)

    import bpy  # noqa: E402 (slow: imported after the arguments are read)
    from mathutils import Vector
    from mathutils.kdtree import KDTree

    bpy.ops.wm.read_factory_settings(use_empty=True)
    try:
        result = bpy.ops.import_scene.gltf(filepath=expect["file"])
    except Exception as err:  # the operator raises RuntimeError with the importer's message
        fail(f"import_scene.gltf raised: {str(err).strip().splitlines()[-1] if str(err).strip() else err!r}")
    if "FINISHED" not in result:
        fail(f"import_scene.gltf returned {result}")

    problems = []
    notes = []
    objects = [o for o in bpy.data.objects if o.type == "MESH"]
    for mesh_info in expect["meshes"]:
        m = mesh_info["index"]
        new = [t for t in expect["newTargets"] if t["mesh"] == m]
        # The importer names mesh datablocks after glTF meshes; match by the new keys.
        datas = []
        for o in objects:
            keys = o.data.shape_keys
            if keys and all(keys.key_blocks.get(t["name"]) is not None for t in new) and o.data not in datas:
                datas.append(o.data)
        if not datas:
            names = sorted({k.name for o in objects if o.data.shape_keys for k in o.data.shape_keys.key_blocks})
            problems.append(
                f"mesh {m} ({mesh_info['name']}): no imported mesh has shape keys {[t['name'] for t in new]}"
                f" (keys seen: {names[:12]}{'…' if len(names) > 12 else ''})"
            )
            continue
        tol = 1e-5 * max(mesh_info["diameter"], 1e-6)
        trees = []
        for data in datas:
            blocks = data.shape_keys.key_blocks
            if len(blocks) != mesh_info["targets"] + 1:
                problems.append(
                    f"mesh {data.name}: {len(blocks)} shape keys, expected Basis + {mesh_info['targets']}"
                )
            for t in new:
                at = blocks.find(t["name"])
                if at != t["index"] + 1:
                    problems.append(f"mesh {data.name}: shape key {t['name']} at {at}, expected {t['index'] + 1}")
            tree = KDTree(len(data.vertices))
            for i, v in enumerate(data.vertices):
                tree.insert(v.co, i)
            tree.balance()
            trees.append((data, tree))

        checked = 0
        for s in [s for s in expect["samples"] if s["mesh"] == m]:
            base = Vector(to_blender(s["base"]))
            want = Vector(to_blender(s["expected"]))
            best = None
            found_base = False
            for data, tree in trees:
                key = data.shape_keys.key_blocks.get(s["targetName"])
                for co, i, dist in tree.find_range(base, tol):
                    found_base = True
                    err = (key.data[i].co - want).length
                    if best is None or err < best[0]:
                        best = (err, data, i)
            where = f"{s['targetName']} glTF primitive {s['primitive']} vertex {s['vertex']}"
            if not found_base:
                near = min(((tree.find(base), data) for data, tree in trees), key=lambda r: r[0][2])
                problems.append(
                    f"{where}: no Blender vertex at base {tuple(round(c, 6) for c in base)}"
                    f" (nearest {tuple(round(c, 6) for c in near[0][0])} at {near[0][2]:.3g})"
                )
                continue
            err, data, i = best
            if err > tol:
                got = data.shape_keys.key_blocks[s["targetName"]].data[i].co
                problems.append(
                    f"{where}: key.data[{i}].co = {tuple(round(c, 6) for c in got)},"
                    f" expected base + delta = {tuple(round(c, 6) for c in want)} (off by {err:.3g})"
                )
                continue
            checked += 1
            for name, value in (s.get("masks") or {}).items():
                attr = data.attributes.get(name)
                if attr is None:
                    continue
                if attr.domain != "POINT" or attr.data_type != "FLOAT":
                    problems.append(f"mask {name} imported as {attr.domain}/{attr.data_type}")
                elif abs(attr.data[i].value - value) > 1e-6:
                    problems.append(f"{where}: {name} = {attr.data[i].value}, the file has {value}")
        masks = sorted({k["attribute"] for k in expect["masks"] if k["mesh"] == m})
        imported = [n for n in masks if any(d.attributes.get(n) is not None for d, _ in trees)]
        notes.append(
            f"mesh {datas[0].name}: {len(datas[0].shape_keys.key_blocks) - 1} shape keys, new: "
            + ", ".join(f"{t['name']}@{t['index']}" for t in new)
            + f"; {checked} sample vertices key.co = base + delta"
            + (f"; mask attributes {', '.join(imported)}" if imported else "")
            + (f"; not imported: {', '.join(n for n in masks if n not in imported)}" if len(imported) < len(masks) else "")
        )
    if problems:
        fail("; ".join(problems[:8]) + (f"; … {len(problems) - 8} more" if len(problems) > 8 else ""))
    print(f"interop: blender {label} ok ({'; '.join(notes)}; bpy {bpy.app.version_string})", flush=True)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: blender_check.py EXPECT.json", file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1])
