"""PyBullet bodies of the case's objects: collision and visual shapes per solid model
(``model.type``, docs/object-models.md).

Frames: shapes are built in the object's *body* frame, the object frame (case polygon
frame, origin = suction point, ``z = 0`` on the table, metres) shifted by ``com_offset``
(the solid's centre of mass in the object frame), with the object frame's axes; so
:class:`robot.sim.scene.Scene` places a body at ``pose`` by moving ``com_offset`` with it.

- ``prism`` (no model): the polygon extruded to ``height``; a concave polygon's collision
  shape is a compound of convex prisms (:func:`robot.sim.convex.convex_pieces`, OBJ files
  in ``mesh_dir``), the visual one (possibly concave) prism mesh.
- ``cylinder``: a ``GEOM_CYLINDER`` collision shape of the polygon's circumradius about
  its area centroid; the visual is a mesh of revolution of the same cylinder (TinyRenderer
  draws ``GEOM_CYLINDER`` visuals as a coarse hull about 1 mm too tall).
- ``box``: ``GEOM_BOX`` over the rectangle (:func:`planning.object_models.rectangle_fit`).
- ``bowl``: dynamic bodies cannot have concave mesh collision shapes, so the collision
  shape is a compound of convex pieces written as OBJ files: the bottom (a frustum of
  ``BOWL_PIECES`` sides up to the floor height) and ``BOWL_PIECES`` wall segments (each the
  wall's cross-section swept over one sector; flat chords between sector edges, so the
  wall is up to ``r (1 - cos(pi / BOWL_PIECES))`` thicker mid-sector). The visual is one
  mesh of revolution (outside, rim, inside, floor) with ``BOWL_VISUAL_SEGMENTS`` sectors,
  so the wrist camera sees its inside. The body is loaded from a one-link URDF (more than
  16 compound children, and the solid's own inertia), whose mesh hulls PyBullet gives a
  fixed ``URDF_MESH_MARGIN``: the pieces are inset by it.

Masses are ``density`` (kg/m^3) times the solid's volume (the prism: footprint area times
height, as before the models existed). Other bodies' inertias are PyBullet's (from the
shapes' bounding boxes).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from scipy.spatial import ConvexHull, HalfspaceIntersection
from scipy.spatial.transform import Rotation
from shapely.geometry import Polygon

from planning.case import BOWL, BOX, CYLINDER, ObjectSpec
from planning.object_models import bowl_geometry, rectangle_fit, round_fit
from robot.sim.convex import convex_pieces

#: Wall segments (and sides of the bottom piece) of a bowl's collision compound.
BOWL_PIECES = 24
#: Collision margin (m) PyBullet gives the convex hulls of a URDF's meshes
#: (``gUrdfDefaultCollisionMargin``; ``changeDynamics`` does not reach a compound's
#: children): a bowl's pieces are inset by it.
URDF_MESH_MARGIN = 0.001
#: Sectors of the visual meshes of revolution of a bowl and of a cylinder.
BOWL_VISUAL_SEGMENTS = 48
CYLINDER_VISUAL_SEGMENTS = 48


@dataclass(frozen=True)
class ObjectBody:
    """One object's PyBullet body: its id, ``com_offset`` ``(3,)`` (m, object frame: the
    body frame's origin) and ``mass`` (kg)."""

    body: int
    com_offset: np.ndarray
    mass: float


def ccw(polygon) -> np.ndarray:
    """``(m, 2)`` vertices of ``polygon`` counter-clockwise, closing vertex dropped."""
    poly = shapely.geometry.polygon.orient(Polygon(np.asarray(polygon, float)).buffer(0), 1.0)
    return np.asarray(poly.exterior.coords, dtype=float)[:-1]


def create_object_body(client, spec: ObjectSpec, index: int, mesh_dir: Path, density: float,
                       rgba, position) -> ObjectBody:
    """The body of object number ``index`` (``density`` kg/m^3, ``rgba`` 0..1), created at
    ``position`` ``(3,)`` (m, world) with the identity orientation; mesh files go to
    ``mesh_dir``."""
    kind = spec.model_type
    if kind == BOWL:
        return _bowl(client, spec, index, Path(mesh_dir), density, rgba, position)
    if kind == CYLINDER:
        col, vis, com, mass = _cylinder(client, spec, density, rgba)
    elif kind == BOX:
        col, vis, com, mass = _box(client, spec, density, rgba)
    else:
        col, vis, com, mass = _prism(client, spec, index, Path(mesh_dir), density, rgba)
    body = client.createMultiBody(baseMass=mass, baseCollisionShapeIndex=col,
                                  baseVisualShapeIndex=vis, basePosition=list(position))
    return ObjectBody(body, com, mass)


# -- prism --------------------------------------------------------------------------
def prism_mesh(polygon: np.ndarray, height: float, offset: np.ndarray):
    """Flat-shaded prism triangles: (vertices (k, 3), indices (3t,), normals (k, 3))."""
    poly = Polygon(polygon)
    tris = shapely.constrained_delaunay_triangles(poly).geoms
    verts, norms, idx = [], [], []

    def add(tri, n):
        base = len(verts)
        verts.extend(tri)
        norms.extend([n] * 3)
        idx.extend([base, base + 1, base + 2])

    for t in tris:
        c = shapely.geometry.polygon.orient(t, 1.0)
        a, b, cc = np.asarray(c.exterior.coords)[:3]
        add([[*a, height], [*b, height], [*cc, height]], [0, 0, 1])
        add([[*a, 0.0], [*cc, 0.0], [*b, 0.0]], [0, 0, -1])
    m = len(polygon)
    for i in range(m):
        p, q = polygon[i], polygon[(i + 1) % m]
        e = q - p
        n = np.array([e[1], -e[0], 0.0]) / (np.linalg.norm(e) + 1e-15)
        add([[*p, 0.0], [*q, 0.0], [*q, height]], n)
        add([[*p, 0.0], [*q, height], [*p, height]], n)
    verts = (np.asarray(verts) - offset).tolist()
    return verts, idx, np.asarray(norms).tolist()


def write_prism_obj(path: Path, piece: np.ndarray, height: float, offset: np.ndarray) -> None:
    """Write a convex prism (``piece`` ``(k, 2)`` extruded to ``height``, shifted by
    ``-offset``) as a Wavefront OBJ file; PyBullet takes its convex hull."""
    k = len(piece)
    v = np.vstack([np.c_[piece, np.zeros(k)], np.c_[piece, np.full(k, height)]]) - offset
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in v]
    lines.append("f " + " ".join(str(i + 1) for i in reversed(range(k))))
    lines.append("f " + " ".join(str(k + i + 1) for i in range(k)))
    lines += [f"f {i + 1} {(i + 1) % k + 1} {k + (i + 1) % k + 1} {k + i + 1}" for i in range(k)]
    path.write_text("\n".join(lines) + "\n")


def _prism(client, spec, index, mesh_dir, density, rgba):
    p = client
    polygon = ccw(spec.polygon)
    poly = Polygon(polygon)
    h = float(spec.height)
    com = np.array([poly.centroid.x, poly.centroid.y, h / 2])
    mass = float(density * poly.area * h)
    files = []
    for k, piece in enumerate(convex_pieces(polygon)):
        path = Path(mesh_dir) / f"object{index}_piece{k}.obj"
        write_prism_obj(path, piece, h, com)
        files.append(str(path))
    col = p.createCollisionShapeArray([p.GEOM_MESH] * len(files), fileNames=files)
    verts, idx, norms = prism_mesh(polygon, h, com)
    vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx, normals=norms,
                              rgbaColor=list(rgba))
    return col, vis, com, mass


# -- cylinder, box --------------------------------------------------------------------
def _cylinder(client, spec, density, rgba):
    p = client
    centre, radius, _ = round_fit(spec.polygon)
    h = float(spec.height)
    com = np.array([centre[0], centre[1], h / 2])
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=h)
    # TinyRenderer draws GEOM_CYLINDER visuals as a coarse hull about 1 mm too tall with
    # ball-like shading: the visual is a mesh of revolution instead
    profile = [[0.0, 0.0], [radius, 0.0], [radius, h], [0.0, h]]
    verts, idx, norms = revolution_mesh(profile, np.array([0.0, 0.0, h / 2]),
                                        CYLINDER_VISUAL_SEGMENTS)
    vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx, normals=norms,
                              rgbaColor=list(rgba))
    return col, vis, com, float(density * math.pi * radius ** 2 * h)


def _box(client, spec, density, rgba):
    p = client
    centre, (length, width), yaw, _ = rectangle_fit(ccw(spec.polygon))
    h = float(spec.height)
    com = np.array([centre[0], centre[1], h / 2])
    half = [length / 2, width / 2, h / 2]
    q = Rotation.from_euler("z", yaw).as_quat().tolist()
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, collisionFrameOrientation=q)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, visualFrameOrientation=q,
                              rgbaColor=list(rgba))
    return col, vis, com, float(density * length * width * h)


# -- bowl -----------------------------------------------------------------------------
def _ring(radius: float, z: float, angles: np.ndarray) -> np.ndarray:
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles),
                            np.full(len(angles), z)])


def _write_obj(path: Path, vertices: np.ndarray, faces: list[list[int]]) -> None:
    """A Wavefront OBJ file of ``vertices`` ``(k, 3)`` (m) and 0-based polygon ``faces``."""
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in vertices]
    lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def bowl_pieces(geo, pieces: int = BOWL_PIECES) -> list[np.ndarray]:
    """Vertices ``(k, 3)`` (m, relative to the bowl's axis on the table) of the convex
    pieces of a :class:`~planning.object_models.BowlGeometry`: the bottom frustum first,
    then one wall segment per sector."""
    angles = np.linspace(0.0, 2.0 * np.pi, pieces, endpoint=False)
    out = [np.vstack([_ring(geo.base, 0.0, angles),
                      _ring(geo.outer_at_bottom, geo.bottom, angles)])]
    section = [(geo.outer_at_bottom, geo.bottom), (geo.rim, geo.height),
               (geo.inner_rim, geo.height), (geo.floor, geo.bottom)]
    for k in range(pieces):
        a = angles[k:k + 2] if k + 1 < pieces else np.array([angles[k], 2.0 * np.pi])
        out.append(np.vstack([_ring(r, z, a) for r, z in section]))
    return out


def inset_convex(vertices: np.ndarray, distance: float) -> np.ndarray:
    """Vertices of the convex hull of ``vertices`` ``(k, 3)`` with every face moved inwards
    by ``distance`` (m): Bullet grows a convex hull by its collision margin on all sides,
    so the inset piece with that margin is the piece (edges rounded)."""

    hull = ConvexHull(vertices)
    eq = hull.equations.copy()                  # n . x + d <= 0 inside, |n| = 1
    eq[:, 3] += distance
    inside = vertices.mean(axis=0)
    return HalfspaceIntersection(eq, inside).intersections


def _piece_faces(vertices: np.ndarray) -> list[list[int]]:
    """Faces of a convex piece: its convex hull's triangles (outward)."""

    hull = ConvexHull(vertices)
    faces = []
    centre = vertices.mean(axis=0)
    for tri in hull.simplices:
        a, b, c = vertices[tri]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            tri = tri[::-1]
        faces.append([int(i) for i in tri])
    return faces


def revolution_mesh(profile: np.ndarray, offset: np.ndarray,
                    segments: int = BOWL_VISUAL_SEGMENTS):
    """Triangles of the surface of the solid of revolution about the z axis of a
    counter-clockwise half cross-section ``profile`` ``(k, 2)`` of ``(r, z)`` points (m),
    smooth around the axis and creased at the profile's corners: (vertices (k, 3),
    indices (3t,), normals (k, 3)), shifted by ``-offset``; counter-clockwise seen from
    outside the solid."""
    prof = np.asarray(profile, dtype=float)
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    verts, norms, idx = [], [], []
    for (r0, z0), (r1, z1) in zip(prof, np.roll(prof, -1, axis=0)):
        if r0 == 0.0 and r1 == 0.0:
            continue                     # the axis: no surface
        dr, dz = r1 - r0, z1 - z0
        nr, nz = np.array([dz, -dr]) / math.hypot(dr, dz)     # outward (profile is CCW)
        base = len(verts)
        for f in phi:
            c, s = math.cos(f), math.sin(f)
            verts += [[r0 * c, r0 * s, z0], [r1 * c, r1 * s, z1]]
            norms += [[nr * c, nr * s, nz]] * 2
        for j in range(segments):
            a, b, c2, d = base + 2 * j, base + 2 * j + 1, base + 2 * j + 3, base + 2 * j + 2
            for tri in ((a, d, c2), (a, c2, b)):
                pa, pb, pc = (np.asarray(verts[i]) for i in tri)
                n = np.cross(pb - pa, pc - pa)
                if np.linalg.norm(n) < 1e-14:
                    continue             # degenerate at the axis
                if np.dot(n, norms[tri[0]]) < 0:
                    tri = tri[::-1]
                idx += list(tri)
    verts = (np.asarray(verts) - offset).tolist()
    return verts, idx, norms


def _write_mesh_obj(path: Path, vertices, indices, normals) -> None:
    """A Wavefront OBJ file of a triangle mesh with per-vertex normals."""
    lines = [f"v {x:.9f} {y:.9f} {z:.9f}" for x, y, z in vertices]
    lines += [f"vn {x:.9f} {y:.9f} {z:.9f}" for x, y, z in normals]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}"
              for a, b, c in np.asarray(indices).reshape(-1, 3)]
    path.write_text("\n".join(lines) + "\n")


def _bowl(client, spec, index, mesh_dir, density, rgba, position) -> ObjectBody:
    """A bowl as a one-link URDF: PyBullet's ``createCollisionShapeArray`` keeps at most 16
    children of a compound (``MAX_COMPOUND_COLLISION_SHAPES``) and drops the rest silently,
    a URDF link takes any number; its inertia is the solid's, from the file."""
    geo = bowl_geometry(spec)
    volume, com_z = geo.volume_and_com_z()
    com = np.array([geo.centre[0], geo.centre[1], com_z])
    axis = np.array([geo.centre[0], geo.centre[1], 0.0])
    mass = float(density * volume)
    ixx, iyy, izz = geo.inertia(density)
    collisions = []
    for k, piece in enumerate(bowl_pieces(geo)):
        path = mesh_dir / f"object{index}_piece{k}.obj"
        piece = inset_convex(piece, URDF_MESH_MARGIN)
        _write_obj(path, piece + axis - com, _piece_faces(piece))
        collisions.append(f'<collision><geometry><mesh filename="{path.name}"/></geometry>'
                          f'</collision>')
    visual = mesh_dir / f"object{index}_visual.obj"
    _write_mesh_obj(visual, *revolution_mesh(geo.profile(), com - axis))
    r, g, b, a = (float(c) for c in rgba)
    urdf = mesh_dir / f"object{index}.urdf"
    urdf.write_text(
        f'<?xml version="1.0"?>\n<robot name="object{index}"><link name="bowl">'
        f'<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" ixy="0" ixz="0" iyz="0"/>'
        f'</inertial><visual><geometry><mesh filename="{visual.name}"/></geometry>'
        f'<material name="object{index}"><color rgba="{r} {g} {b} {a}"/></material></visual>'
        + "".join(collisions) + '</link></robot>\n')
    body = client.loadURDF(str(urdf), basePosition=list(position),
                           flags=client.URDF_USE_INERTIA_FROM_FILE)
    client.changeVisualShape(body, -1, rgbaColor=[r, g, b, a])
    return ObjectBody(body, com, mass)
