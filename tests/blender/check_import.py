# SPDX-License-Identifier: Apache-2.0
"""Headless check of tools/spindrift_blender.py: what Blender sees of a Spindrift cache.

    blender -b --factory-startup --python tests/blender/check_import.py -- CACHE_DIR OUT.json [FRAME]

Loads the add-on from this repository (../../tools/spindrift_blender.py from this file; the
environment variable SPINDRIFT_BLENDER_ADDON overrides the path), registers it, calls
import_cache(CACHE_DIR) (scene frames = cache frames), sets the scene to FRAME (default: the
cache's first frame), evaluates the depsgraph and writes OUT.json. Everything is reported in
Spindrift's world coordinates (Y-up, metres): the add-on's axis conversion is undone. This
script only reports; the caller compares. Exit status 0 on success, 1 on any failure (then
OUT.json holds {"ok": false, "error": ..., "traceback": ...} when it could be written).

OUT.json:
  ok, blender_version, addon, cache_dir, scene_name, first_frame, last_frame, frame (scene),
  cache_frame, voxel_size, half_voxel_fix (the offset the add-on put on the surface's volume
  object, Spindrift axes, m), objects {role: object name}, messages [import_cache's messages],
  log [every add-on message of the run, the frame handler's too],
  surface / ocean: null or {object, grid, vertices, faces, triangles, quads, other_faces, edges,
    boundary_edges (edges of one face), nonmanifold_edges (edges of 3+ faces), loose_edges
    (edges of no face), open_edges (all edges not shared by exactly two faces),
    closed (open_edges == 0 and faces > 0), volume (signed, divergence theorem over the faces as
    Blender winds them, polygons fanned into triangles: positive when the normals face out),
    bbox_min, bbox_max}
  points: {group: {object, count, attributes [sorted names, internal '.x' layers left out],
    evaluated_count (points of the evaluated point cloud, null when there is none),
    evaluated_attributes, min_id: null or {id, position, pscale, v, age (when present),
    radius (the evaluated point cloud's radius of that point, when there is one)}}}
"""

import importlib.util
import json
import os
import sys
import traceback

import bpy
from mathutils import Vector


def _args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) < 2 or len(argv) > 3:
        raise ValueError("usage: blender -b --factory-startup --python check_import.py -- "
                         "CACHE_DIR OUT.json [FRAME]  (got %r)" % (argv,))
    frame = int(argv[2]) if len(argv) == 3 else None
    return argv[0], argv[1], frame


def _load_addon():
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.environ.get("SPINDRIFT_BLENDER_ADDON") or \
        os.path.join(here, os.pardir, os.pardir, "tools", "spindrift_blender.py")
    path = os.path.normpath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError("add-on not found: %s" % path)
    sys.dont_write_bytecode = True   # leave no __pycache__ in the repository
    spec = importlib.util.spec_from_file_location("spindrift_blender", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["spindrift_blender"] = module
    spec.loader.exec_module(module)
    return module, path


def _vec(v):
    return [float(x) for x in v]


def _to_spindrift(sb, root, obj):
    """Object space of @a obj -> Spindrift world: undo the root's transform and the axes map."""
    m = sb.spindrift_to_blender().inverted() @ root.matrix_world.inverted() @ obj.matrix_world
    return m


def _transform_flat(m, flat):
    """[x0, y0, z0, x1, ...] -> list of Spindrift (x, y, z) tuples through 4x4 @a m."""
    (a, b, c, d), (e, f, g, h), (i, j, k, l) = m[0], m[1], m[2]
    out = []
    for n in range(0, len(flat), 3):
        x, y, z = flat[n], flat[n + 1], flat[n + 2]
        out.append((a * x + b * y + c * z + d, e * x + f * y + g * z + h,
                    i * x + j * y + k * z + l))
    return out


def _surface_report(sb, root, obj, grid, depsgraph):
    import array
    ev = obj.evaluated_get(depsgraph)
    me = ev.to_mesh()
    try:
        nv, nf, ne, nl = len(me.vertices), len(me.polygons), len(me.edges), len(me.loops)
        co = array.array("f", bytes(4 * 3 * nv))
        me.vertices.foreach_get("co", co)
        pts = _transform_flat(_to_spindrift(sb, root, ev), co)
        loop_start = array.array("i", bytes(4 * nf))
        loop_total = array.array("i", bytes(4 * nf))
        me.polygons.foreach_get("loop_start", loop_start)
        me.polygons.foreach_get("loop_total", loop_total)
        loop_vert = array.array("i", bytes(4 * nl))
        loop_edge = array.array("i", bytes(4 * nl))
        me.loops.foreach_get("vertex_index", loop_vert)
        me.loops.foreach_get("edge_index", loop_edge)
    finally:
        ev.to_mesh_clear()

    faces_of_edge = array.array("i", bytes(4 * ne))
    for e in loop_edge:
        faces_of_edge[e] += 1
    boundary = sum(1 for n in faces_of_edge if n == 1)
    nonmanifold = sum(1 for n in faces_of_edge if n > 2)
    loose = sum(1 for n in faces_of_edge if n == 0)

    volume = 0.0
    tris = quads = other = 0
    for s, t in zip(loop_start, loop_total):
        if t == 3:
            tris += 1
        elif t == 4:
            quads += 1
        else:
            other += 1
        ax, ay, az = pts[loop_vert[s]]
        for q in range(s + 1, s + t - 1):
            bx, by, bz = pts[loop_vert[q]]
            cx, cy, cz = pts[loop_vert[q + 1]]
            volume += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    volume /= 6.0

    if pts:
        lo = [min(p[i] for p in pts) for i in range(3)]
        hi = [max(p[i] for p in pts) for i in range(3)]
    else:
        lo = hi = None
    open_edges = boundary + nonmanifold + loose
    return {"object": obj.name, "grid": grid, "vertices": nv, "faces": nf, "triangles": tris,
            "quads": quads, "other_faces": other, "edges": ne, "boundary_edges": boundary,
            "nonmanifold_edges": nonmanifold, "loose_edges": loose, "open_edges": open_edges,
            "closed": open_edges == 0 and nf > 0, "volume": volume, "bbox_min": lo,
            "bbox_max": hi}


def _attr_value(attr, index):
    d = attr.data[index]
    if attr.data_type == 'FLOAT_VECTOR':
        return Vector(d.vector)
    return d.value


def _evaluated_point_cloud(obj, depsgraph):
    """The evaluated point cloud of @a obj's Geometry Nodes, or None (Blender 3.4: an instance)."""
    for inst in depsgraph.object_instances:
        o = inst.object
        if o.type == 'POINTCLOUD' and o.original == obj:
            return o
    return None


def _points_report(sb, root, group, obj, depsgraph):
    me = obj.data   # the vertices the add-on's frame handler loaded for this frame
    names = sorted(a.name for a in me.attributes if not a.name.startswith("."))
    n = len(me.vertices)
    rep = {"object": obj.name, "count": n, "attributes": names, "min_id": None,
           "evaluated_count": None, "evaluated_attributes": None}
    pc = _evaluated_point_cloud(obj, depsgraph)
    pc_index = None
    if pc is not None:
        rep["evaluated_count"] = len(pc.data.points)
        rep["evaluated_attributes"] = sorted(a.name for a in pc.data.attributes
                                             if not a.name.startswith("."))
    if n == 0 or "id" not in me.attributes:
        return rep
    ids = me.attributes["id"]
    best = min(range(n), key=lambda i: ids.data[i].value)
    m = _to_spindrift(sb, root, obj)
    r = m.to_3x3()
    p = m @ Vector(me.vertices[best].co)
    point = {"id": int(ids.data[best].value), "position": _vec(p)}
    if "pscale" in me.attributes:
        point["pscale"] = float(me.attributes["pscale"].data[best].value)
    if "v" in me.attributes:
        point["v"] = _vec(r @ _attr_value(me.attributes["v"], best))
    if "age" in me.attributes:
        point["age"] = float(me.attributes["age"].data[best].value)
    if pc is not None and "id" in pc.data.attributes:
        pids = pc.data.attributes["id"].data
        for i in range(len(pids)):
            if pids[i].value == point["id"]:
                pc_index = i
                break
        if pc_index is not None and "radius" in pc.data.attributes:
            point["radius"] = float(pc.data.attributes["radius"].data[pc_index].value)
    rep["min_id"] = point
    return rep


def main():
    cache_dir, out_path, frame = _args()
    sb, addon_path = _load_addon()
    sb.register()
    made = sb.import_cache(cache_dir)
    cache = made["cache"]
    scene = bpy.context.scene
    if frame is None:
        frame = cache["first"]
    scene.frame_set(frame)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    depsgraph.update()
    root = made["root"]
    vol = made["volume"]
    out = {
        "ok": True,
        "blender_version": bpy.app.version_string,
        "addon": addon_path,
        "cache_dir": cache["dir"],
        "scene_name": cache["name"],
        "first_frame": cache["first"],
        "last_frame": cache["last"],
        "frame": scene.frame_current,
        # Scene frames are cache frames (import_cache's default frame_start); the sequence
        # holds its first / last frame outside the cache.
        "cache_frame": min(max(frame, cache["first"]), cache["last"]),
        "voxel_size": cache.get("voxel_size"),
        "half_voxel_fix": list(vol["spindrift_half_voxel_fix"]) if vol is not None else None,
        "objects": {k: v.name for k, v in made.items()
                    if isinstance(v, bpy.types.Object)},
        "messages": list(made["messages"]),
        "surface": None,
        "ocean": None,
        "points": {},
    }
    for g, o in made["points"].items():
        out["objects"]["points_" + g] = o.name
    if made["surface"] is not None:
        out["surface"] = _surface_report(sb, root, made["surface"], "surface", depsgraph)
    if made["ocean"] is not None:
        out["ocean"] = _surface_report(sb, root, made["ocean"], "ocean", depsgraph)
    for g, o in made["points"].items():
        out["points"][g] = _points_report(sb, root, g, o, depsgraph)
    out["log"] = list(getattr(sb, "LOG", []))   # also the frame handler's messages
    with open(out_path, "w") as f:
        json.dump(out, f, indent=1)
    print("check_import: wrote %s" % out_path)


if __name__ == "__main__":
    try:
        main()
    except SystemExit:
        raise
    except BaseException as e:
        traceback.print_exc()
        msg = "check_import failed: %s: %s" % (type(e).__name__, e)
        print(msg, file=sys.stderr)
        try:
            argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
            if len(argv) >= 2:
                with open(argv[1], "w") as f:
                    json.dump({"ok": False, "error": msg, "traceback": traceback.format_exc()},
                              f, indent=1)
        except Exception:
            pass
        sys.stdout.flush()
        sys.stderr.flush()
        sys.exit(1)
    sys.exit(0)
