# SPDX-License-Identifier: Apache-2.0
"""Spindrift cache importer for Blender (3.4 and later), in one file.

Install: Edit > Preferences > Add-ons > Install... > tools/spindrift_blender.py, enable
"Import-Export: Spindrift cache". Then File > Import > Spindrift cache (.vdb sequence) and pick
the cache folder (or any file in it: a frame's .vdb or report.json).

From a script (no registration needed)::

    import importlib.util
    spec = importlib.util.spec_from_file_location("spindrift_blender", "tools/spindrift_blender.py")
    sb = importlib.util.module_from_spec(spec); spec.loader.exec_module(sb)
    made = sb.import_cache("/path/to/cache", frame_start=None, points=True, mesh=True)

What an import creates (all under one empty "Spindrift <name>" at the origin, which moves the
whole cache):

* ``<name>_volume``: a Volume object reading ``<name>.FFFF.vdb`` as a sequence (grids ``surface``,
  ``vel``, ...), hidden from render (the mesh below is the liquid). Its velocity grid is ``vel``
  (m/s, unit 'SECOND', scale 1) for Cycles' volume motion blur.
* ``<name>_surface``: a mesh object with a Volume to Mesh modifier on ``surface`` at threshold 0,
  resolution 'GRID' (the liquid's surface, smooth shaded, a simple water material).
* ``<name>_ocean_volume`` / ``<name>_ocean``: the same for the far-field sea (grid ``ocean``),
  when the cache has one (its own object: its voxel size differs from the surface's).
* ``<name>_spray``, ``_foam``, ``_bubbles``, ``_mist``: one mesh object per points group, its
  vertices the particles with point attributes ``pscale`` (FLOAT, radius in m), ``v``
  (FLOAT_VECTOR, m/s), ``id`` (INT) and ``age`` (FLOAT, s) when the files have it, reloaded on
  every frame change from ``<cache>/points/<name>_<group>.FFFF.ply`` by a persistent
  ``frame_change_post`` handler, and a Geometry Nodes modifier "Mesh to Points" whose radius is
  the ``pscale`` attribute, so they render as spheres in Cycles. Blender cannot read VDB points
  grids: write the PLY files with ``spindrift export CACHE_DIR --points ply``.

Axes: Spindrift is Y-up (gravity along -y), Blender Z-up. Spindrift's world point (x, y, z) is
placed at Blender's (x, -z, y): the volume and surface objects carry a +90 degree rotation about
X (so the surface mesh's own coordinates are Spindrift's), and the points' vertices and ``v`` are
written already converted to Blender's axes (their objects are not rotated).
``spindrift_to_blender()`` gives that map as a matrix.

Half a voxel: Blender (3.4) shows a grid half a voxel further along the grid's +i, +j, +k than
its VDB transform puts it (as if voxel ijk were the cell from ijk to ijk + 1; OpenVDB and
Spindrift put the value at ijk itself). Measured with Volume to Mesh against Spindrift's own mesh
(``output.mesh`` "ply") of the same frames: +0.02 m on x, y and z at 4 cm voxels, +0.025 m at
5 cm, +0.04 m at 8 cm (a moving ``domain.follow`` window). Each volume object is therefore moved
back by half its grid's voxel, -M (0.5, 0.5, 0.5) with M the grid's ``VolumeGrid.matrix_object``
in the first frame (``surface``'s for the liquid, ``ocean``'s for the sea, whose voxel differs);
the meshes then lie on Spindrift's to 3e-6 m (float rounding). The offset is stored on the
volume object as ``spindrift_half_voxel_fix`` (Spindrift axes). Should a later Blender drop its
shift, set the volume objects' location to (0, 0, 0).

Frames: cache frame ``first + k`` is shown at scene frame ``frame_start + k``; ``frame_start``
defaults to the cache's first frame, so scene frames equal cache frame numbers. Outside the
cache's frames the first / last frame is held ('EXTEND').

Limits: EEVEE in Blender 3.x does not draw point clouds (the particles render in Cycles; the
viewport shows them in Solid mode). If the Geometry Nodes modifier cannot be built, the points
stay plain vertices (a message says so). The surface mesh has no motion blur (its topology
changes every frame and Volume to Mesh gives it no velocity); the volume's ``vel`` grid serves
volume rendering only. The particles are reloaded by a frame handler: when rendering an
animation from the UI, turn on Render > Lock Interface (Blender's advice for any handler that
edits data). A .blend keeps the last frame's particles; they follow the frame again once the
add-on is enabled. No numpy and no module beyond Blender's own are needed.
"""

bl_info = {
    "name": "Spindrift cache",
    "author": "Spindrift",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > Spindrift cache (.vdb sequence)",
    "description": "Import a Spindrift liquid cache: surface mesh, far-field sea, spray, foam, "
                   "bubbles and mist",
    "category": "Import-Export",
}

import array
import glob
import json
import math
import os
import re
import struct
import sys

import bpy
from bpy.app.handlers import persistent
from mathutils import Matrix, Vector

POINT_GROUPS = ("spray", "foam", "bubbles", "mist")
PROP_KEY = "spindrift_points"   # custom property marking a points object (its group name)
_FRAME_RE = re.compile(r"^(?P<name>.+)\.(?P<frame>\d+)\.vdb$")
_warned = set()                 # one warning per missing group / file problem
LOG = []                        # every message of this session (import and frame handler)


def _log(messages, text):
    print("Spindrift: " + text)
    if len(LOG) < 1000:
        LOG.append(text)
    if messages is not None:
        messages.append(text)


def spindrift_to_blender():
    """4x4 matrix taking Spindrift's world (Y-up) to Blender's (Z-up): (x, y, z) -> (x, -z, y)."""
    return Matrix(((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, -1.0, 0.0), (0.0, 1.0, 0.0, 0.0),
                   (0.0, 0.0, 0.0, 1.0)))   # a +90 degree rotation about X, exactly


# ------------------------------------------------------------------------------------------------
# The cache folder
# ------------------------------------------------------------------------------------------------

def scan_cache(cache_dir):
    """The cache's name, frames and files: {'dir', 'name', 'first', 'last', 'frames', 'padding',
    'files': {frame: path}, 'report': dict or None}. Raises ValueError when there is no cache."""
    cache_dir = os.path.abspath(bpy.path.abspath(cache_dir))
    if os.path.isfile(cache_dir):
        cache_dir = os.path.dirname(cache_dir)
    if not os.path.isdir(cache_dir):
        raise ValueError("not a folder: %s" % cache_dir)
    report = None
    report_path = os.path.join(cache_dir, "report.json")
    if os.path.isfile(report_path):
        try:
            with open(report_path, "r") as f:
                report = json.load(f)
        except (OSError, ValueError) as e:
            print("Spindrift: cannot read %s (%s); using the .vdb names" % (report_path, e))
    by_name = {}
    for path in glob.glob(os.path.join(glob.escape(cache_dir), "*.vdb")):
        m = _FRAME_RE.match(os.path.basename(path))
        if m:
            by_name.setdefault(m.group("name"), {})[int(m.group("frame"))] = path
    if not by_name:
        raise ValueError("no <name>.FFFF.vdb frames in %s" % cache_dir)
    name = report.get("scene") if isinstance(report, dict) else None
    if name not in by_name:
        # The report's scene name, else the name with the most frames.
        name = max(sorted(by_name), key=lambda n: len(by_name[n]))
    files = by_name[name]
    frames = sorted(files)
    padding = len(_FRAME_RE.match(os.path.basename(files[frames[0]])).group("frame"))
    return {"dir": cache_dir, "name": name, "first": frames[0], "last": frames[-1],
            "frames": frames, "padding": padding, "files": files, "report": report}


def _probe_grids(path):
    """{grid name: (data_type, matrix_object)} of one .vdb file, read through a temporary Volume."""
    vol = bpy.data.volumes.new("spindrift_probe")
    try:
        vol.filepath = path
        vol.grids.load()
        if not vol.grids.is_loaded:
            raise ValueError("Blender cannot read %s: %s" % (path, vol.grids.error_message))
        out = {}
        for g in vol.grids:
            m = getattr(g, "matrix_object", None)
            out[g.name] = (g.data_type, Matrix(m) if m is not None else None)
        return out
    finally:
        bpy.data.volumes.remove(vol)


def _voxel_size(matrix):
    return matrix.to_3x3().col[0].length if matrix is not None else None


def _half_voxel_fix(matrix, voxel_size):
    """Spindrift-axes offset undoing Blender's half-voxel shift of a grid: -M3 (0.5, 0.5, 0.5)."""
    if matrix is not None:
        return -(matrix.to_3x3() @ Vector((0.5, 0.5, 0.5)))
    if voxel_size:
        return Vector((-0.5 * voxel_size,) * 3)
    return Vector((0.0, 0.0, 0.0))


# ------------------------------------------------------------------------------------------------
# PLY points
# ------------------------------------------------------------------------------------------------

_PLY_TYPES = {
    "char": "b", "int8": "b", "uchar": "B", "uint8": "B",
    "short": "h", "int16": "h", "ushort": "H", "uint16": "H",
    "int": "i", "int32": "i", "uint": "I", "uint32": "I",
    "float": "f", "float32": "f", "double": "d", "float64": "d",
}


def read_ply_points(path):
    """Read the vertex element of a PLY file (binary little/big endian or ascii), in any property
    order. Returns (count, {property name: array}) with arrays of the file's types (float props
    as array('f') / array('d'), integer props as array of their type)."""
    with open(path, "rb") as f:
        if f.readline().strip() != b"ply":
            raise ValueError("%s: not a PLY file" % path)
        fmt = None
        elements = []   # [name, count, [(prop name, type code or None for lists, list types)]]
        while True:
            line = f.readline()
            if not line:
                raise ValueError("%s: no end_header" % path)
            words = line.decode("ascii", "replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "end_header":
                break
            if words[0] == "format":
                fmt = words[1]
            elif words[0] == "element":
                elements.append([words[1], int(words[2]), []])
            elif words[0] == "property":
                if not elements:
                    raise ValueError("%s: property before element" % path)
                if words[1] == "list":
                    elements[-1][2].append((words[4], None, (_PLY_TYPES[words[2]],
                                                             _PLY_TYPES[words[3]])))
                else:
                    if words[1] not in _PLY_TYPES:
                        raise ValueError("%s: unknown PLY type %s" % (path, words[1]))
                    elements[-1][2].append((words[2], _PLY_TYPES[words[1]], None))
        if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
            raise ValueError("%s: unknown PLY format %r" % (path, fmt))
        body = f.read()

    vertex = None
    offset = 0          # binary: bytes before the vertex element; ascii: lines before it
    for el in elements:
        if el[0] == "vertex":
            vertex = el
            break
        if any(p[1] is None for p in el[2]):
            raise ValueError("%s: list properties before the vertex element" % path)
        if fmt == "ascii":
            offset += el[1]
        else:
            offset += el[1] * struct.calcsize("<" + "".join(p[1] for p in el[2]))
    if vertex is None:
        return 0, {}
    _, count, props = vertex
    if any(p[1] is None for p in props):
        raise ValueError("%s: list property in the vertex element" % path)
    names = [p[0] for p in props]
    codes = [p[1] for p in props]
    columns = {n: array.array(c) for n, c in zip(names, codes)}
    if count == 0:
        return 0, columns

    if fmt == "ascii":
        lines = body.decode("ascii", "replace").splitlines()
        lines = [l for l in lines if l.strip()][offset:offset + count]
        if len(lines) < count:
            raise ValueError("%s: %d of %d vertices" % (path, len(lines), count))
        for l in lines:
            vals = l.split()
            for n, c, s in zip(names, codes, vals):
                columns[n].append(float(s) if c in "fd" else int(s))
        return count, columns

    order = "<" if fmt == "binary_little_endian" else ">"
    record = struct.calcsize(order + "".join(codes))
    need = offset + count * record
    if len(body) < need:
        raise ValueError("%s: truncated (%d of %d bytes)" % (path, len(body), need))
    data = body[offset:need]
    swap = (order == "<") != (sys.byteorder == "little")
    if all(struct.calcsize(c) == 4 for c in codes):
        # Fast path: every property 4 bytes, view the records as a flat array per type.
        k = len(codes)
        views = {}
        for c in set(codes):
            a = array.array(c)
            a.frombytes(data)
            if swap:
                a.byteswap()
            views[c] = a
        for i, (n, c) in enumerate(zip(names, codes)):
            columns[n] = views[c][i::k]
    else:
        for rec in struct.iter_unpack(order + "".join(codes), data):
            for n, v in zip(names, rec):
                columns[n].append(v)
    return count, columns


def write_ply_points(path, columns, count, ascii=False):
    """Write a points PLY of @a columns ({name: sequence}, 'id' as int, the rest float) in the
    order given. For tests and tools; Spindrift's own writer is `spindrift export --points ply`."""
    names = list(columns)
    header = ["ply", "format %s 1.0" % ("ascii" if ascii else "binary_little_endian"),
              "element vertex %d" % count]
    header += ["property %s %s" % ("int" if n == "id" else "float", n) for n in names]
    header.append("end_header")
    with open(path, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        if ascii:
            for i in range(count):
                f.write((" ".join(repr(columns[n][i]) for n in names) + "\n").encode("ascii"))
        else:
            fmt = "<" + "".join("i" if n == "id" else "f" for n in names)
            for i in range(count):
                f.write(struct.pack(fmt, *[columns[n][i] for n in names]))


def points_ply_path(points_dir, name, group, frame, padding=4):
    return os.path.join(points_dir, "%s_%s.%0*d.ply" % (name, group, padding, frame))


def _find_point_groups(points_dir, name):
    """Groups with at least one <name>_<group>.FFFF.ply in @a points_dir."""
    groups = set()
    pattern = re.compile(r"^%s_(?P<g>.+)\.\d+\.ply$" % re.escape(name))
    for path in glob.glob(os.path.join(glob.escape(points_dir), "*.ply")):
        m = pattern.match(os.path.basename(path))
        if m:
            groups.add(m.group("g"))
    return groups


def _fill_points_mesh(mesh, count, columns):
    """Replace @a mesh's vertices by the particles (Blender axes) with pscale, v, id, age."""
    mesh.clear_geometry()
    for a in [a.name for a in mesh.attributes if a.name in ("pscale", "v", "id", "age")]:
        mesh.attributes.remove(mesh.attributes[a])
    for axis in ("x", "y", "z"):
        if axis not in columns:
            if count:
                raise ValueError("no property %s" % axis)
            columns[axis] = array.array("f")
    if count:
        mesh.vertices.add(count)
        xs, ys, zs = columns["x"], columns["y"], columns["z"]
        co = array.array("f", bytes(12 * count))
        co[0::3] = array.array("f", xs)
        co[1::3] = array.array("f", (-z for z in zs))
        co[2::3] = array.array("f", ys)
        mesh.vertices.foreach_set("co", co)
    # Look the layers up after making them all: a new layer invalidates older references.
    mesh.attributes.new("pscale", 'FLOAT', 'POINT')
    mesh.attributes.new("v", 'FLOAT_VECTOR', 'POINT')
    mesh.attributes.new("id", 'INT', 'POINT')
    if "age" in columns:
        mesh.attributes.new("age", 'FLOAT', 'POINT')
    ps, vel, ids = mesh.attributes["pscale"], mesh.attributes["v"], mesh.attributes["id"]
    age = mesh.attributes["age"] if "age" in columns else None
    if count:
        if "pscale" in columns:
            ps.data.foreach_set("value", array.array("f", columns["pscale"]))
        if all(k in columns for k in ("vx", "vy", "vz")):
            v = array.array("f", bytes(12 * count))
            v[0::3] = array.array("f", columns["vx"])
            v[1::3] = array.array("f", (-z for z in columns["vz"]))
            v[2::3] = array.array("f", columns["vy"])
            vel.data.foreach_set("vector", v)
        if "id" in columns:
            ids.data.foreach_set("value", array.array("i", (int(i) for i in columns["id"])))
        if age is not None:
            age.data.foreach_set("value", array.array("f", columns["age"]))
    mesh.update()


def _cache_frame(obj, scene_frame):
    """The cache frame an object shows at @a scene_frame (None: none, 'CLIP' outside the range)."""
    first, last = int(obj["spindrift_first"]), int(obj["spindrift_last"])
    f = int(scene_frame) - int(obj["spindrift_frame_start"]) + first
    if f < first or f > last:
        if obj.get("spindrift_mode", "EXTEND") == 'CLIP':
            return None
        f = min(max(f, first), last)
    return f


def update_points_object(obj, scene_frame, messages=None):
    """Load @a obj's points group for @a scene_frame (no-op when that frame is already loaded)."""
    frame = _cache_frame(obj, scene_frame)
    key = -10 ** 9 if frame is None else frame
    if obj.get("spindrift_loaded") == key:
        return
    count, columns = 0, {}
    if frame is not None:
        path = points_ply_path(bpy.path.abspath(obj["spindrift_points_dir"]), obj["spindrift_name"],
                               obj[PROP_KEY], frame, int(obj.get("spindrift_padding", 4)))
        if os.path.isfile(path):
            try:
                count, columns = read_ply_points(path)
            except (OSError, ValueError, KeyError, struct.error) as e:
                w = "cannot read %s (%s): group %s empty" % (path, e, obj[PROP_KEY])
                if w not in _warned:
                    _warned.add(w)
                    _log(messages, w)
                count, columns = 0, {}
        else:
            w = "%s: no %s PLY files for some frames (e.g. %s): empty there" % (
                obj.name, obj[PROP_KEY], os.path.basename(path))
            if (obj.name, "missing") not in _warned:
                _warned.add((obj.name, "missing"))
                _log(messages, w)
    _fill_points_mesh(obj.data, count, columns)
    obj["spindrift_loaded"] = key


def update_all_points(scene, messages=None):
    frame = scene.frame_current
    for obj in scene.objects:
        if PROP_KEY in obj.keys() and obj.type == 'MESH':
            try:
                update_points_object(obj, frame, messages)
            except Exception as e:  # never break playback or rendering
                w = "%s: %s" % (obj.name, e)
                if w not in _warned:
                    _warned.add(w)
                    _log(messages, w)


@persistent
def spindrift_frame_change_post(scene, *args):
    update_all_points(scene)


@persistent
def spindrift_load_post(*args):
    for scene in bpy.data.scenes:
        for obj in scene.objects:
            if PROP_KEY in obj.keys():
                obj["spindrift_loaded"] = -10 ** 9 - 1   # reload: the files may have changed
        update_all_points(scene)


def _install_handlers():
    """Add the handlers once (also after the module was reloaded: matched by name)."""
    for lst, fn in ((bpy.app.handlers.frame_change_post, spindrift_frame_change_post),
                    (bpy.app.handlers.load_post, spindrift_load_post)):
        for h in list(lst):
            if getattr(h, "__name__", "") == fn.__name__:
                lst.remove(h)
        lst.append(fn)


def _remove_handlers():
    for lst in (bpy.app.handlers.frame_change_post, bpy.app.handlers.load_post):
        for h in list(lst):
            if getattr(h, "__name__", "") in ("spindrift_frame_change_post",
                                              "spindrift_load_post"):
                lst.remove(h)


# ------------------------------------------------------------------------------------------------
# Objects
# ------------------------------------------------------------------------------------------------

def _points_node_group():
    """Geometry Nodes "Spindrift Points": Mesh to Points (vertices), radius = attribute pscale."""
    name = "Spindrift Points"
    ng = bpy.data.node_groups.get(name)
    if ng is not None and ng.bl_idname == 'GeometryNodeTree':
        return ng
    ng = bpy.data.node_groups.new(name, 'GeometryNodeTree')
    if hasattr(ng, "interface"):   # Blender 4.0+
        ng.interface.new_socket("Geometry", in_out='INPUT', socket_type='NodeSocketGeometry')
        ng.interface.new_socket("Geometry", in_out='OUTPUT', socket_type='NodeSocketGeometry')
    else:
        ng.inputs.new('NodeSocketGeometry', "Geometry")
        ng.outputs.new('NodeSocketGeometry', "Geometry")
    nodes, links = ng.nodes, ng.links
    gin = nodes.new('NodeGroupInput')
    gin.location = (-500, 0)
    gout = nodes.new('NodeGroupOutput')
    gout.location = (300, 0)
    attr = nodes.new('GeometryNodeInputNamedAttribute')
    attr.location = (-500, -200)
    attr.data_type = 'FLOAT'
    attr.inputs["Name"].default_value = "pscale"
    m2p = nodes.new('GeometryNodeMeshToPoints')
    m2p.location = (0, 0)
    m2p.mode = 'VERTICES'
    value_out = [s for s in attr.outputs if s.type == 'VALUE' and getattr(s, "enabled", True)]
    links.new(gin.outputs[0], m2p.inputs["Mesh"])
    links.new(value_out[0], m2p.inputs["Radius"])
    links.new(m2p.outputs[0], gout.inputs[0])
    return ng


def _water_material():
    mat = bpy.data.materials.get("Spindrift Water")
    if mat is not None:
        return mat
    mat = bpy.data.materials.new("Spindrift Water")
    try:
        mat.use_nodes = True
        bsdf = mat.node_tree.nodes.get("Principled BSDF")
        for key, value in (("Base Color", (0.8, 0.9, 1.0, 1.0)), ("Roughness", 0.02),
                           ("IOR", 1.333), ("Transmission", 1.0), ("Transmission Weight", 1.0)):
            if bsdf is not None and key in bsdf.inputs:
                bsdf.inputs[key].default_value = value
    except Exception as e:  # cosmetic only
        print("Spindrift: water material left plain (%s)" % e)
    return mat


def _new_object(name, data, collection, parent):
    obj = bpy.data.objects.new(name, data)
    collection.objects.link(obj)
    obj.parent = parent
    return obj


def _volume_sequence(cache, grid, frame_start, collection, parent, label, mode, messages):
    """A Volume object reading the cache's frames, moved back by half of @a grid's voxel."""
    c = cache
    vol = bpy.data.volumes.new("%s_%s" % (c["name"], label))
    vol.filepath = c["files"][c["first"]]
    if "vel" in c["grid_info"]:
        vol.grids.load()   # velocity_grid must name a loaded grid: set it before the sequence
        vol.velocity_grid = "vel"
        vol.velocity_unit = 'SECOND'
        vol.velocity_scale = 1.0
    vol.is_sequence = True
    vol.frame_start = frame_start
    vol.frame_duration = c["last"] - c["first"] + 1
    vol.frame_offset = c["first"] - 1   # file = scene frame - frame_start + 1 + offset
    vol.sequence_mode = mode
    obj = _new_object("%s_%s" % (c["name"], label), vol, collection, parent)
    matrix = c["grid_info"].get(grid, (None, None))[1]
    fix = _half_voxel_fix(matrix, c.get("voxel_size"))
    obj.rotation_mode = 'XYZ'
    obj.rotation_euler = (math.pi / 2.0, 0.0, 0.0)
    obj.location = spindrift_to_blender().to_3x3() @ fix
    obj["spindrift_half_voxel_fix"] = list(fix)   # in Spindrift's axes
    obj.hide_render = True
    obj.display_type = 'BOUNDS'
    _log(messages, "%s: %s moved by %s m (half a voxel of grid %s) to sit where Spindrift put it"
         % (obj.name, label, tuple(round(x, 6) for x in fix), grid))
    return obj


def _surface_mesh(cache, volume_obj, grid, collection, parent, label):
    me = bpy.data.meshes.new("%s_%s" % (cache["name"], label))
    obj = _new_object(me.name, me, collection, parent)
    obj.rotation_mode = 'XYZ'
    obj.rotation_euler = (math.pi / 2.0, 0.0, 0.0)   # local coordinates = Spindrift's
    md = obj.modifiers.new("Volume to Mesh", 'VOLUME_TO_MESH')
    md.object = volume_obj
    md.grid_name = grid
    md.threshold = 0.0
    md.adaptivity = 0.0
    md.resolution_mode = 'GRID'
    if hasattr(md, "use_smooth_shade"):
        md.use_smooth_shade = True
    me.materials.append(_water_material())
    return obj


def import_cache(cache_dir, frame_start=None, points=True, mesh=True, *, ocean=True,
                 points_dir=None, sequence_mode='EXTEND', set_frame_range=False,
                 collection=None):
    """Import the Spindrift cache in @a cache_dir (a folder, or any file in it).

    frame_start: the scene frame showing the cache's first frame (default: that frame's number,
    so scene frames equal cache frames). points: one object per points group from the PLY files
    (points_dir, default <cache>/points). mesh: the Volume to Mesh surface. ocean: the far-field
    sea's volume and mesh when the cache has an `ocean` grid. sequence_mode: 'EXTEND' holds the
    first / last frame outside the cache, 'CLIP' shows nothing there. set_frame_range: set the
    scene's frame range (and fps, from report.json) to the cache's.

    Returns {'root', 'volume', 'surface', 'ocean_volume', 'ocean': objects or None,
    'points': {group: object}, 'cache': scan_cache()'s dict, 'messages': [str]}."""
    messages = []
    cache = scan_cache(cache_dir)
    name = cache["name"]
    scene = bpy.context.scene
    if frame_start is None:
        frame_start = cache["first"]
    frame_start = int(frame_start)
    cache["grid_info"] = _probe_grids(cache["files"][cache["first"]])
    info = cache["grid_info"]
    vs = _voxel_size(info.get("surface", (None, None))[1])
    if vs is None and isinstance(cache["report"], dict):
        vs = cache["report"].get("voxel_size")
    cache["voxel_size"] = vs
    if collection is None:
        collection = scene.collection
    _log(messages, "%s: frames %d..%d of %s.%s.vdb, voxel %s m, grids %s" % (
        cache["dir"], cache["first"], cache["last"], name, "#" * cache["padding"], vs,
        ", ".join(sorted(info))))

    root = _new_object("Spindrift %s" % name, None, collection, None)
    root.empty_display_type = 'PLAIN_AXES'
    root["spindrift_cache"] = cache["dir"]
    made = {"root": root, "volume": None, "surface": None, "ocean_volume": None, "ocean": None,
            "points": {}, "cache": cache, "messages": messages}

    if "surface" not in info:
        _log(messages, "no grid 'surface' in %s: no liquid surface"
             % cache["files"][cache["first"]])
    else:
        made["volume"] = _volume_sequence(cache, "surface", frame_start, collection, root,
                                          "volume", sequence_mode, messages)
        if mesh:
            made["surface"] = _surface_mesh(cache, made["volume"], "surface", collection, root,
                                            "surface")
    if ocean and "ocean" in info:
        made["ocean_volume"] = _volume_sequence(cache, "ocean", frame_start, collection, root,
                                                "ocean_volume", sequence_mode, messages)
        if mesh:
            made["ocean"] = _surface_mesh(cache, made["ocean_volume"], "ocean", collection, root,
                                          "ocean")

    if points:
        pdir = os.path.abspath(bpy.path.abspath(points_dir)) if points_dir else \
            os.path.join(cache["dir"], "points")
        vdb_groups = {n for n, (t, _) in info.items() if t == 'POINTS'}
        if not os.path.isdir(pdir):
            _log(messages, "no points folder %s: points skipped (Blender cannot read VDB points%s;"
                 " run `spindrift export %s --points ply`)" % (
                     pdir, " grids: " + ", ".join(sorted(vdb_groups)) if vdb_groups else "",
                     cache["dir"]))
        else:
            ply_groups = _find_point_groups(pdir, name)
            groups = sorted(ply_groups | vdb_groups,
                            key=lambda g: (POINT_GROUPS.index(g) if g in POINT_GROUPS else 99, g))
            try:
                node_group = _points_node_group()
            except Exception as e:
                node_group = None
                _log(messages, "Geometry Nodes 'Mesh to Points' not available (%s): the points "
                     "stay plain vertices" % e)
            for g in groups:
                if g not in ply_groups:
                    _log(messages, "group %s is in the cache but %s has no %s_%s.*.ply: empty "
                         "(run `spindrift export %s --points ply`)" % (g, pdir, name, g,
                                                                       cache["dir"]))
                me = bpy.data.meshes.new("%s_%s" % (name, g))
                obj = _new_object(me.name, me, collection, root)
                obj[PROP_KEY] = g
                obj["spindrift_name"] = name
                obj["spindrift_points_dir"] = pdir
                obj["spindrift_first"] = cache["first"]
                obj["spindrift_last"] = cache["last"]
                obj["spindrift_frame_start"] = frame_start
                obj["spindrift_padding"] = cache["padding"]
                obj["spindrift_mode"] = sequence_mode
                if g not in ply_groups:
                    _warned.add((obj.name, "missing"))   # said above
                if node_group is not None:
                    md = obj.modifiers.new("Mesh to Points", 'NODES')
                    md.node_group = node_group
                made["points"][g] = obj
                update_points_object(obj, scene.frame_current, messages)
            _install_handlers()

    if set_frame_range:
        scene.frame_start = frame_start
        scene.frame_end = frame_start + cache["last"] - cache["first"]
        if not scene.frame_start <= scene.frame_current <= scene.frame_end:
            scene.frame_set(frame_start)
        fps = cache["report"].get("fps") if isinstance(cache["report"], dict) else None
        if fps:
            scene.render.fps = int(round(fps))
            scene.render.fps_base = scene.render.fps / float(fps)
    return made


# ------------------------------------------------------------------------------------------------
# UI
# ------------------------------------------------------------------------------------------------

from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty  # noqa: E402
from bpy_extras.io_utils import ImportHelper  # noqa: E402


class IMPORT_OT_spindrift_cache(bpy.types.Operator, ImportHelper):
    """Import a Spindrift cache folder: surface mesh, far-field sea and particles"""
    bl_idname = "import_scene.spindrift_cache"
    bl_label = "Import Spindrift cache"
    bl_options = {'REGISTER', 'UNDO'}

    filename_ext = ".vdb"
    filter_glob: StringProperty(default="*.vdb;*.json;*.ply", options={'HIDDEN'})
    use_frame_start: BoolProperty(name="Set start frame", default=False,
                                  description="Show the cache's first frame at Start Frame "
                                              "(off: scene frames equal cache frames)")
    frame_start: IntProperty(name="Start frame", default=1)
    mesh: BoolProperty(name="Surface mesh", default=True,
                       description="Mesh the liquid's surface (Volume to Mesh)")
    ocean: BoolProperty(name="Far-field sea", default=True,
                        description="Mesh the cache's `ocean` grid when it has one")
    points: BoolProperty(name="Particles", default=True,
                         description="Spray, foam, bubbles, mist from <cache>/points/*.ply")
    sequence_mode: EnumProperty(name="Outside the cache",
                                items=(('EXTEND', "Hold", "Hold the first / last frame"),
                                       ('CLIP', "Nothing", "Show nothing")),
                                default='EXTEND')
    set_frame_range: BoolProperty(name="Set scene frame range", default=True,
                                  description="Scene frame range and fps from the cache")

    def execute(self, context):
        path = self.filepath
        cache_dir = path if os.path.isdir(path) else os.path.dirname(path)
        try:
            made = import_cache(cache_dir,
                                frame_start=self.frame_start if self.use_frame_start else None,
                                points=self.points, mesh=self.mesh, ocean=self.ocean,
                                sequence_mode=self.sequence_mode,
                                set_frame_range=self.set_frame_range)
        except Exception as e:
            self.report({'ERROR'}, "Spindrift import failed: %s" % e)
            return {'CANCELLED'}
        for m in made["messages"]:
            if "skipped" in m or "empty" in m or "cannot" in m or "not available" in m:
                self.report({'WARNING'}, m)
        self.report({'INFO'}, "Spindrift: imported %s" % made["cache"]["name"])
        return {'FINISHED'}


def menu_func_import(self, context):
    self.layout.operator(IMPORT_OT_spindrift_cache.bl_idname,
                         text="Spindrift cache (.vdb sequence)")


def register():
    bpy.utils.register_class(IMPORT_OT_spindrift_cache)
    bpy.types.TOPBAR_MT_file_import.append(menu_func_import)
    _install_handlers()


def unregister():
    _remove_handlers()
    bpy.types.TOPBAR_MT_file_import.remove(menu_func_import)
    bpy.utils.unregister_class(IMPORT_OT_spindrift_cache)


if __name__ == "__main__":
    register()
