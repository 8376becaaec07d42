"""The one configuration of remp-app: a YAML file loaded into nested dataclasses.

Sections (every field is optional; defaults are the dataclass defaults):

```yaml
planning:
  margin: 0.004        # m, safety inflation of the moved footprint
  max_actions: null    # actions before a plan stops unsolved (null: max(20, 2 x the case's sound lower bound))
robot_time:            # planning.cost.RobotTimeModel; see its docstring for units (it times the tool section's TCP)
  table_z: 0.0         # m, the table in the base frame (any sign: a table below the base is < 0)
  joint_speed: 1.05    # rad/s, joint-space transits
  tool_speed: 0.5
  push_speed: 0.1
perception:            # perception.config.PerceptionConfig; see its docstring for units
  pixel_size: 0.002    # m per heightmap pixel
  sam_checkpoint: /path/to/sam_vit_b_01ec64.pth   # for --segmenter sam
  sam_model_type: vit_b
cell:                  # CellConfig: the table area the arm serves, where it waits and looks
  workspace: [-0.36, 0.42, -0.76, -0.24]   # m, x_min x_max y_min y_max (required by --robot ur5e)
  home: [0.03, -0.50, 0.45]   # m, base frame (default: 0.45 m above the workspace centre)
  home_yaw_deg: 180           # tool yaw at home and at the observe pose (default: the rule)
  observe_height: 0.58        # m, camera above the table at the observe pose
case_building:         # perception.config.CaseBuildingConfig: cases from two frames
  push_only_above: 0.02   # m^2: larger footprints are push-only
ur5e:                  # robot.ur.settings.UR5eSettings: the real cell's controller
  host: ur5e.example   # your controller's address (no default)
  suction_pin: 0
  vacuum_input: 0      # the vacuum switch's digital input (default null: no vacuum sensing)
  vacuum_settle_s: 0.5 # s the input is given to report the seal, before the lift
  calibration: calibration.yaml   # the camera mount from remp-app calibrate
  speed_fraction: 0.5  # (0, 1]: every program's speeds scaled by it (accelerations by its square)
  power_on_timeout_s: 60   # s, --power-on waits this long for each robot mode
loopback:              # robot.ur.loopback.LoopbackSettings: the loopback controller (ur5e-loopback)
  remote_control: true # false: Local mode (primary connections dropped)
  robot_mode: RUNNING  # at start: RUNNING, IDLE or POWER_OFF
  power_on_delay_s: 1.0
  brake_release_delay_s: 1.0
  unlock_lockout_s: 5.0   # s after a protective stop the unlock is refused
  camera_mount_offset: {xyz_m: [0.004, -0.003, 0.005], rpy_deg: [0.8, -0.6, 1.0]}
                       # the world camera's true mount against the nominal (m, deg; default none)
camera:                # robot.realsense.CameraSettings: the real cell's RealSense
  serial: "123456789012"   # default: the first device found
  width: 848           # px (and height: 480, fps: 30)
  preset: high_accuracy    # a D4xx visual preset (default: the device's)
  warmup_frames: 30    # framesets dropped after start (auto exposure settles)
  settle_frames: 3     # framesets dropped before each capture
  distortion: refuse   # refuse or ignore a non-zero distortion model (frames are pinhole)
calibration:           # calibration.board.BoardSettings: the printed board (remp-app board), as measured
  square_m: 0.035      # m, a chessboard square on the print (drawn at 35 mm)
  marker_m: 0.026      # m, an ArUco marker on the print (drawn at 26 mm)
tool:                  # planning.arm.tool.Tool: the suction tool on the flange (DH frame 6)
  tcp_xyz_m: [0.0, 0.0, 0.10]   # m, the cup tip (TCP) in the flange frame (z > 0)
  tcp_rpy_deg: [0, 0, 0]        # degrees, the TCP frame's roll, pitch, yaw in the flange frame
  mass_kg: 0.0         # kg, the tool; 0: no payload is sent (the installation's stays)
  cog_m: [0.0, 0.0, 0.05]       # m, its centre of gravity in the flange frame
suction:               # robot.suction_model.SuctionModel: the cup's seal and hold
  cup_diameter_m: 0.016   # m (with seal_margin_m: the suction clearances' defaults)
  seal_margin_m: 0.001
  seal_tolerance_m: 0.003 # m, the margin a seal point keeps (perception + execution error)
  vacuum_kpa: 60.0
  press_depth_m: 0.003    # m below the perceived top the cup is driven to seal (UR5e cells; default 0)
  press_speed_mps: 0.01   # m/s, the speed-limited final approach of that press
safety:                # robot.ur.envelope.SafetyEnvelope: every program is checked first
  box: [-0.95, 0.95, -0.95, 0.95, -0.05, 1.0]   # m, cup tip: x_min x_max y_min y_max z_min z_max
                       # (without box: z_min is 0.05 m below robot_time.table_z)
  min_tool_height: 0.0   # m above the table
  max_tool_speed: 1.0    # m/s (also max_tool_accel m/s^2, max_joint_speed rad/s)
recovery:              # app.run.recovery.RecoveryPolicy: what the run loop does after a fault
  retries_per_action: 2
  retries_per_run: 10
  backoff_s: 0.5         # s, doubled per retry up to backoff_max_s
  protective_stop_wait_s: 5.5
  reconnect_timeout_s: 60
  off_pose_m: 0.02       # m (and off_pose_deg): farther off is an off_pose fault
  unlock_protective_stops: false   # UR5e: true unlocks a first stop without contact, cup off
```

Command-line flags override the file. Unknown sections or fields are errors that
name the file and the field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from app.run.recovery import RecoveryPolicy
from calibration.board import BoardSettings
from perception.config import CaseBuildingConfig, PerceptionConfig
from planning.arm.tool import Tool
from planning.case import PAPER_WORKSPACE
from planning.cell_layout import OBSERVE_CAMERA_HEIGHT
from planning.cost import FROM_SECTION, RobotTimeModel
from planning.errors import BadInputError
from planning.input_numbers import NON_NEGATIVE, integer_problem, is_finite_number, number_problem
from robot.realsense import CameraSettings
from robot.sim.depth_camera_noise import DepthCameraNoise
from robot.suction_model import SuctionModel
from robot.ur.envelope import SafetyEnvelope
from robot.ur.loopback import LoopbackSettings
from robot.ur.settings import UR5eSettings


@dataclass(frozen=True)
class PlanningConfig:
    """Planning settings shared by all planners.

    Attributes:
        margin: safety inflation (m) of the moved object's footprint in collision checks.
        max_actions: a plan stops unsolved after this many actions; ``None`` (the
            default): derived from each case (:func:`planning.planners.default_max_actions`);
            a value below a case's sound lower bound is refused (exit 2) naming this field.
    """

    margin: float = 0.004
    max_actions: int | None = None


@dataclass(frozen=True)
class CellConfig:
    """The cell the robot works in.

    Attributes:
        workspace: ``(x_min, x_max, y_min, y_max)`` (m, base frame) of the table area the
            arm serves: the workspace of cases built from robot frames (``cases
            from-frames``, ``run --goal-frame``) and of the observe pose when no case is
            given (``record --robot ur5e``).
        home: ``(x, y, z)`` (m, base frame) of the cup tip at home, where every action
            starts and ends; ``None``: ``HOME_HEIGHT`` above the workspace centre
            (:mod:`planning.cell_layout`). Copied into the robot-time model, so planner,
            simulator, loopback and arm share it.
        home_yaw_deg: tool yaw (degrees) at home and at the observe pose; ``None``: the
            right angle closest to the workspace's azimuth minus 90 degrees.
        observe_height: height (m) of the camera above the table at the observe pose.
    """

    workspace: tuple[float, float, float, float] = PAPER_WORKSPACE
    home: tuple[float, float, float] | None = None
    home_yaw_deg: float | None = None
    observe_height: float = OBSERVE_CAMERA_HEIGHT


@dataclass(frozen=True)
class AppConfig:
    """The whole configuration."""

    planning: PlanningConfig = field(default_factory=PlanningConfig)
    robot_time: RobotTimeModel = field(default_factory=RobotTimeModel)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    ur5e: UR5eSettings = field(default_factory=UR5eSettings)
    case_building: CaseBuildingConfig = field(default_factory=CaseBuildingConfig)
    cell: CellConfig = field(default_factory=CellConfig)
    safety: SafetyEnvelope = field(default_factory=SafetyEnvelope)
    recovery: RecoveryPolicy = field(default_factory=RecoveryPolicy)
    sim_camera: DepthCameraNoise = field(default_factory=DepthCameraNoise)
    suction: SuctionModel = field(default_factory=SuctionModel)
    tool: Tool = field(default_factory=Tool)
    loopback: LoopbackSettings = field(default_factory=LoopbackSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)
    calibration: BoardSettings = field(default_factory=BoardSettings)


#: The sections of the file.
SECTIONS = tuple(f.name for f in fields(AppConfig))
#: Float fields that may take any finite value, negative included (all others are >= 0).
SIGNED_FIELDS = frozenset({"robot_time.table_z"})
#: How far (m) below the table the safety box's floor lies when ``safety.box`` is not
#: given (the default box's -0.05 m for a table at z = 0).
BOX_FLOOR_BELOW_TABLE = 0.05


#: Share of the envelope's ``max_tool_speed`` the time model's transits may use (the
#: finite-difference bound of their tool speed is a few percent short of the envelope's).
TRANSIT_SPEED_SHARE = 0.95


#: Integers in the configuration (counts, ports, pins) lie below this.
INT_LIMIT = 2 ** 31


def _short(value: Any, limit: int = 40) -> str:
    """``repr(value)``, cut to ``limit`` characters (a 400-digit number stays one line)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


#: The reason a float field's value is refused (any problem: a template of ``value``).
_NON_NEGATIVE = "expected a non-negative number, got {value!r}"


def _coerce(value: Any, default: Any, source: str, name: str, type_hint: str = "") -> Any:
    """``value`` checked against the field's default (its type) or, for optional fields
    (default ``None``), the annotation ``type_hint``; errors name ``source`` and ``name``.
    ``null`` for an optional field means its default, ``None``."""
    if default is None and value is None:
        return None
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise BadInputError(f"expected true or false, got {value!r}", source=source, field=name)
        return value
    if isinstance(default, int):
        if integer_problem(value, low=0, below=INT_LIMIT) is not None:
            raise BadInputError(f"expected an integer from 0 to {INT_LIMIT - 1}, got "
                                f"{_short(value)}", source=source, field=name)
        return value
    if isinstance(default, float) and name in SIGNED_FIELDS:
        problem = number_problem(value)
        if problem is not None:
            raise BadInputError(problem, source=source, field=name)
        return float(value)
    if isinstance(default, float):
        problem = number_problem(value, NON_NEGATIVE, not_a_number=_NON_NEGATIVE,
                                 wrong_sign=_NON_NEGATIVE)
        if problem is not None:
            raise BadInputError(problem, source=source, field=name)
        return float(value)
    if isinstance(default, tuple):
        if not isinstance(value, list) or len(value) != len(default):
            raise BadInputError(f"expected a list of {len(default)} numbers, got {value!r}",
                                source=source, field=name)
        if not all(is_finite_number(v) for v in value):
            raise BadInputError(f"expected finite numbers, got {value!r}", source=source,
                                field=name)
        return tuple(float(v) for v in value)
    if default is None and "tuple" in type_hint:
        # optional coordinates (cell.home, robot_time.home)
        if not isinstance(value, list) or not value or not all(is_finite_number(v)
                                                                for v in value):
            raise BadInputError(f"expected a list of finite numbers, got {value!r}",
                                source=source, field=name)
        return tuple(float(v) for v in value)
    if default is None and type_hint.replace(" ", "") == "int|None":
        # an optional count (planning.max_actions: None is derived from the case)
        if integer_problem(value, low=0, below=INT_LIMIT) is not None:
            raise BadInputError(f"expected an integer from 0 to {INT_LIMIT - 1}, got "
                                f"{_short(value)}", source=source, field=name)
        return value
    if default is None and "float" in type_hint:
        # optional numbers of any sign (cell.home_yaw_deg)
        problem = number_problem(value)
        if problem is not None:
            raise BadInputError(problem, source=source, field=name)
        return float(value)
    if default is None and "dict" in type_hint:
        # an optional mapping (loopback.camera_mount_offset): its section's own check
        # (__post_init__) reads its keys and names the one that is wrong
        if not isinstance(value, dict):
            raise BadInputError(f"expected a mapping, got {_short(value)}", source=source,
                                field=name)
        return value
    if default is None:
        # optional strings without a default (paths, the controller's address)
        if value is not None and not isinstance(value, str):
            raise BadInputError(f"expected a string, got {value!r}", source=source, field=name)
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise BadInputError(f"expected a string, got {value!r}", source=source, field=name)
        return value
    return value


def section_keys(section: Any) -> tuple[str, ...]:
    """The keys a section's dataclass takes from the file: its fields, less those copied
    from another section (metadata ``FROM_SECTION``: ``robot_time.tool`` is the ``tool``
    section)."""
    return tuple(f.name for f in fields(section) if FROM_SECTION not in f.metadata)


def _section(cls_default: Any, raw: Any, source: str, prefix: str) -> Any:
    if raw is None:
        return cls_default
    if not isinstance(raw, dict):
        raise BadInputError("expected a mapping", source=source, field=prefix)
    known = set(section_keys(cls_default))
    unknown = sorted(set(raw) - known)
    if unknown:
        raise BadInputError(f"unknown field (known: {', '.join(sorted(known))})", source=source,
                            field=f"{prefix}.{unknown[0]}")
    hints = {f.name: str(f.type) for f in fields(cls_default)}
    updates = {k: _coerce(v, getattr(cls_default, k), source, f"{prefix}.{k}", hints[k])
               for k, v in raw.items()}
    try:
        return replace(cls_default, **updates)
    except ValueError as exc:  # a section's own consistency check: ``field``, ``reason``
        name = getattr(exc, "field", None)
        raise BadInputError(getattr(exc, "reason", str(exc)), source=source,
                            field=f"{prefix}.{name}" if name else prefix) from None


def load_config(path: str | Path | None) -> AppConfig:
    """Load the YAML configuration at ``path`` (``None``: the defaults); the ``tool``
    section, the cell's home and home yaw are copied into the robot-time model, its
    ``max_joint_rate`` is lowered to ``safety.max_joint_speed`` and its
    ``max_transit_tool_speed`` to ``TRANSIT_SPEED_SHARE`` of ``safety.max_tool_speed``
    when those are lower; without ``safety.box`` the box's floor is
    ``BOX_FLOOR_BELOW_TABLE`` below ``robot_time.table_z``."""
    config, given = _read_config(path)
    # one tool for all: the time model's transits solve for the configured cup tip
    config = replace(config, robot_time=replace(config.robot_time, tool=config.tool))
    config = _cell_into_time_model(config, str(path))
    config = _box_floor_from_table(config, given, str(path))
    # the time model slows straight lines so that no joint outruns the envelope's limit
    limit = config.safety.max_joint_speed
    if limit < config.robot_time.max_joint_rate:
        config = replace(config, robot_time=replace(config.robot_time, max_joint_rate=limit))
    speed = config.safety.max_tool_speed * TRANSIT_SPEED_SHARE
    if speed < config.robot_time.max_transit_tool_speed:
        config = replace(config, robot_time=replace(config.robot_time,
                                                    max_transit_tool_speed=speed))
    return config


def given_keys(path: str | Path | None) -> frozenset[str]:
    """The ``section.field`` keys the configuration file at ``path`` sets (``None``: none),
    read and checked as :func:`load_config` does: what the real cell must be told rather
    than defaulted (``cell.workspace``)."""
    return _read_config(path)[1]


def _box_floor_from_table(config: AppConfig, given: frozenset[str], source: str) -> AppConfig:
    """Without ``safety.box`` in the file, its floor follows the table: ``z_min =
    table_z - BOX_FLOOR_BELOW_TABLE`` (a table below the base lowers it)."""
    floor = config.robot_time.table_z - BOX_FLOOR_BELOW_TABLE
    box = config.safety.box
    if "safety.box" in given or box[4] == floor:
        return config
    if floor >= box[5]:
        raise BadInputError(f"a table at z {config.robot_time.table_z:g} m is above the "
                            f"safety box's top {box[5]:g} m; set safety.box", source=source,
                            field="robot_time.table_z")
    return replace(config, safety=replace(config.safety, box=(*box[:4], floor, box[5])))


def _cell_into_time_model(config: AppConfig, source: str) -> AppConfig:
    """Put ``cell.home`` / ``cell.home_yaw_deg`` into ``robot_time`` (one home for all)."""
    cell, model = config.cell, config.robot_time
    for name, value in (("cell.home", cell.home), ("robot_time.home", model.home)):
        if value is not None and len(value) != 3:
            raise BadInputError(f"expected [x, y, z] in metres, got {list(value)}", source=source,
                                field=name)
    if cell.home is not None and model.home is not None and tuple(cell.home) != tuple(model.home):
        raise BadInputError("set home in one place: cell.home (robot_time.home disagrees)",
                            source=source, field="cell.home")
    home = cell.home if cell.home is not None else model.home
    yaw = model.home_yaw if cell.home_yaw_deg is None else math.radians(cell.home_yaw_deg)
    if home == model.home and yaw == model.home_yaw:
        return config
    return replace(config, robot_time=replace(model, home=home, home_yaw=yaw))


def _read_config(path: str | Path | None) -> tuple[AppConfig, frozenset[str]]:
    """The configuration at ``path`` and the ``section.field`` keys the file sets."""
    config = AppConfig()
    if path is None:
        return config, frozenset()
    source = str(path)
    try:
        raw = yaml.safe_load(Path(path).read_text())
        if raw is None:  # an empty file: the defaults
            raw = {}
    except OSError as exc:
        raise BadInputError(f"cannot read file ({exc.strerror})", source=source) from exc
    except UnicodeDecodeError as exc:
        raise BadInputError(f"not UTF-8 text (byte {exc.start})", source=source) from exc
    except yaml.YAMLError as exc:
        raise BadInputError("not valid YAML", source=source) from exc
    if not isinstance(raw, dict):
        raise BadInputError("a configuration file must be a YAML mapping", source=source)
    known = set(SECTIONS)
    unknown = sorted(set(raw) - known)
    if unknown:
        raise BadInputError(f"unknown section (known: {', '.join(sorted(known))})", source=source,
                            field=unknown[0])
    given = frozenset(f"{name}.{key}" for name in SECTIONS if isinstance(raw.get(name), dict)
                      for key in raw[name])
    return AppConfig(loopback=_section(config.loopback, raw.get("loopback"), source,
                                       "loopback"),
                     calibration=_section(config.calibration, raw.get("calibration"), source,
                                          "calibration"),
                     camera=_section(config.camera, raw.get("camera"), source, "camera"),
                     planning=_section(config.planning, raw.get("planning"), source, "planning"),
                     robot_time=_section(config.robot_time, raw.get("robot_time"), source,
                                         "robot_time"),
                     perception=_section(config.perception, raw.get("perception"), source,
                                         "perception"),
                     ur5e=_section(config.ur5e, raw.get("ur5e"), source, "ur5e"),
                     case_building=_section(config.case_building, raw.get("case_building"),
                                            source, "case_building"),
                     cell=_section(config.cell, raw.get("cell"), source, "cell"),
                     safety=_section(config.safety, raw.get("safety"), source, "safety"),
                     recovery=_section(config.recovery, raw.get("recovery"), source,
                                       "recovery"),
                     sim_camera=_section(config.sim_camera, raw.get("sim_camera"), source,
                                         "sim_camera"),
                     suction=_section(config.suction, raw.get("suction"), source,
                                      "suction"),
                     tool=_section(config.tool, raw.get("tool"), source, "tool")), given
