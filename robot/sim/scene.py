"""The table, the workspace outline and the case's objects in a PyBullet world.

Frames: the world frame is the robot base frame (z up); the table top is the plane
``z = table_z``. An object's pose is SE(2) ``[x, y, yaw]`` of its object frame (the case
polygon's frame, origin = suction point) on the table; one rigid body per object, whose
solid is given by the object's ``model`` (:mod:`robot.sim.object_models`): by default the
polygon extruded from the table top to its ``height`` (m) (a concave polygon's collision
shape a compound of convex prisms written as OBJ files to a temporary folder), else a
cylinder, a box or a bowl (a compound of convex pieces) over the polygon. Each body's frame
is its centre of mass, offset from the object frame by ``com_offset`` (for a prism the
polygon centroid at half height), with the object frame's axes.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from planning.case import Case, ObjectSpec, Workspace
from planning.object_models import solid_volume
from robot.sim.object_models import create_object_body

#: Table top size (m) and thickness (m); the top is centred on the workspace.
TABLE_SIZE = (1.5, 1.2)
TABLE_THICKNESS = 0.05
TABLE_RGBA = (0.78, 0.74, 0.68, 1.0)
#: Workspace outline: line width (m), height above the table (m), colour.
OUTLINE_WIDTH = 0.005
OUTLINE_HEIGHT = 0.001
OUTLINE_RGBA = (0.1, 0.1, 0.1, 1.0)
#: Friction coefficients (unitless) of the table and the objects.
TABLE_FRICTION = 0.5
OBJECT_FRICTION = 0.5
#: Torsional (spinning) and rolling friction of the objects (m). Resting objects creep at
#: most about 0.05 deg in yaw and 0.05 mm per 30 s (measured on demo and case_8_1).
OBJECT_SPINNING_FRICTION = 0.02
OBJECT_ROLLING_FRICTION = 0.001
#: Collision margin (m) of the object shapes. Bullet's default (about 1 mm per shape) makes
#: objects touch 2 mm before their surfaces meet and float 1 mm above the table.
OBJECT_COLLISION_MARGIN = 0.0002
#: Object density (kg/m^3): light objects (pick-n-place allowed) and push-only ones.
LIGHT_DENSITY = 500.0
HEAVY_DENSITY = 1200.0


@dataclass(frozen=True)
class SceneObject:
    """One object's PyBullet body.

    Attributes:
        name: the case object's name.
        body: PyBullet body id.
        com_offset: ``(3,)`` centre of mass in the object frame (m).
        height: object height (m).
        mass: total mass (kg).
    """

    name: str
    body: int
    com_offset: np.ndarray
    height: float
    mass: float


class Scene:
    """Table, workspace outline and objects, built in the physics client ``client``.

    ``client`` is a ``pybullet_utils.bullet_client.BulletClient`` (owned by the backend).
    """

    def __init__(self, client, case: Case, table_z: float = 0.0):
        self.client = client
        self.case = case
        self.table_z = float(table_z)
        #: folder of the objects' convex-piece OBJ files (removed by :meth:`close`)
        self._mesh_dir = tempfile.TemporaryDirectory(prefix="remp_scene_")
        self.table = self._add_table(case.workspace)
        self.outline = self._add_outline(case.workspace)
        self.objects: list[SceneObject] = [self._add_object(i, o) for i, o in enumerate(case.objects)]

    # -- building -------------------------------------------------------------------
    def _add_table(self, ws: Workspace) -> int:
        p = self.client
        half = [TABLE_SIZE[0] / 2, TABLE_SIZE[1] / 2, TABLE_THICKNESS / 2]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=TABLE_RGBA)
        cx, cy = (ws.x_min + ws.x_max) / 2, (ws.y_min + ws.y_max) / 2
        body = p.createMultiBody(0.0, col, vis, [cx, cy, self.table_z - TABLE_THICKNESS / 2])
        p.changeDynamics(body, -1, lateralFriction=TABLE_FRICTION)
        return body

    def _add_outline(self, ws: Workspace) -> list[int]:
        p = self.client
        z = self.table_z + OUTLINE_HEIGHT / 2
        w = OUTLINE_WIDTH
        bars = [((ws.x_min + ws.x_max) / 2, ws.y_min - w / 2, ws.width / 2 + w, w / 2),
                ((ws.x_min + ws.x_max) / 2, ws.y_max + w / 2, ws.width / 2 + w, w / 2),
                (ws.x_min - w / 2, (ws.y_min + ws.y_max) / 2, w / 2, ws.depth / 2),
                (ws.x_max + w / 2, (ws.y_min + ws.y_max) / 2, w / 2, ws.depth / 2)]
        out = []
        for x, y, hx, hy in bars:
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[hx, hy, OUTLINE_HEIGHT / 2],
                                      rgbaColor=OUTLINE_RGBA)
            out.append(p.createMultiBody(0.0, -1, vis, [x, y, z]))
        return out

    def _add_object(self, index: int, spec: ObjectSpec) -> SceneObject:
        p = self.client
        if spec.mass is not None:  # the case says what it weighs

            density = spec.mass / solid_volume(spec)
        else:
            density = LIGHT_DENSITY if spec.can_pick else HEAVY_DENSITY
        rgb = spec.display_color(index)
        made = create_object_body(p, spec, index, Path(self._mesh_dir.name), density,
                                  [*rgb, 1.0], [0, 0, 5.0 + index])
        body = made.body
        p.changeDynamics(body, -1, lateralFriction=OBJECT_FRICTION,
                         spinningFriction=OBJECT_SPINNING_FRICTION,
                         rollingFriction=OBJECT_ROLLING_FRICTION,
                         collisionMargin=OBJECT_COLLISION_MARGIN)
        return SceneObject(spec.name, body, made.com_offset, float(spec.height), made.mass)

    def close(self) -> None:
        """Remove the temporary mesh files (the bodies live on in the client)."""
        self._mesh_dir.cleanup()

    # -- poses ----------------------------------------------------------------------
    @property
    def bodies(self) -> list[int]:
        """Body ids of the objects, in case order."""
        return [o.body for o in self.objects]

    def body_pose_from_object_pose(self, i: int, pose) -> tuple[list[float], tuple]:
        """PyBullet (position, quaternion) of object ``i``'s body for SE(2) ``pose`` on the table."""
        x, y, yaw = (float(v) for v in pose)
        c, s = np.cos(yaw), np.sin(yaw)
        off = self.objects[i].com_offset
        pos = [x + c * off[0] - s * off[1], y + s * off[0] + c * off[1], self.table_z + off[2]]
        return pos, Rotation.from_euler("z", yaw).as_quat().tolist()

    def set_poses(self, poses) -> None:
        """Place every object at ``poses`` ``(n, 3)`` on the table, at rest."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        for i in range(len(self.objects)):
            self.set_pose(i, poses[i])

    def set_pose(self, i: int, pose) -> None:
        """Place object ``i`` at SE(2) ``pose`` on the table, at rest."""
        pos, quat = self.body_pose_from_object_pose(i, pose)
        b = self.objects[i].body
        self.client.resetBasePositionAndOrientation(b, pos, quat)
        self.client.resetBaseVelocity(b, [0, 0, 0], [0, 0, 0])

    def object_transform(self, i: int) -> np.ndarray:
        """``(4, 4)`` pose of object ``i``'s object frame (origin at the table top) in 3-D."""
        pos, quat = self.client.getBasePositionAndOrientation(self.objects[i].body)
        R = np.asarray(self.client.getMatrixFromQuaternion(quat)).reshape(3, 3)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = np.asarray(pos) - R @ self.objects[i].com_offset
        return T

    def poses(self) -> np.ndarray:
        """``(n, 3)`` current ``[x, y, yaw]`` of the objects (yaw of the object x axis)."""
        out = np.zeros((len(self.objects), 3))
        for i in range(len(self.objects)):
            T = self.object_transform(i)
            out[i] = (T[0, 3], T[1, 3], np.arctan2(T[1, 0], T[0, 0]))
        return out

    def tilt(self, i: int) -> float:
        """Angle (rad) between object ``i``'s z axis and the world z axis."""
        T = self.object_transform(i)
        return float(np.arccos(np.clip(T[2, 2], -1.0, 1.0)))
