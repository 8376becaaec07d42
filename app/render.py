"""PNG drawings of cases and plans (matplotlib, Agg canvas, no pyplot state).

Every panel is drawn in the case frame (metres, x right, y up) with equal
aspect and shows the workspace rectangle. Objects are filled with their
``color`` (a tab10 palette entry when it is ``None``); push-only objects are
shaded darker and hatched. Figure sizes follow the workspace aspect: each
panel is ``PANEL_WIDTH_IN`` inches wide, see :func:`figure_size`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.patches import Rectangle
from shapely.geometry import Polygon

from planning.actions import Action
from planning.case import PUSH, Case
from planning.geometry import transform_vertices

#: Width (in) of one panel; its height follows the workspace aspect.
PANEL_WIDTH_IN = 6.0
#: Extra height (in) for the panel titles and the figure title.
TITLE_SPACE_IN = 0.7
#: Height (in) below the panels for the x tick labels and axis label.
BOTTOM_SPACE_IN = 0.5
#: Margin (m) drawn around the workspace.
VIEW_MARGIN = 0.02
#: Pixels per inch of the written PNG.
DPI = 100
#: Multiplier of the fill colour of push-only objects.
PUSH_SHADE = 0.62


def object_color(case: Case, i: int) -> tuple[float, float, float]:
    """Fill RGB (0..1) of object ``i``: its colour or a palette entry, darker when push-only."""
    obj = case.objects[i]
    rgb = np.asarray(obj.display_color(i), float)
    if obj.push_only:
        rgb = rgb * PUSH_SHADE
    return tuple(float(c) for c in rgb)


def figure_size(case: Case, panels: int) -> tuple[float, float]:
    """``(width, height)`` in inches of a figure of ``panels`` side-by-side panels."""
    ws = case.workspace
    aspect = (ws.depth + 2 * VIEW_MARGIN) / (ws.width + 2 * VIEW_MARGIN)
    return PANEL_WIDTH_IN * panels, PANEL_WIDTH_IN * aspect + TITLE_SPACE_IN + BOTTOM_SPACE_IN


def _new_figure(case: Case, panels: int, title: str | None):
    width, height = figure_size(case, panels)
    fig = Figure(figsize=(width, height), dpi=DPI)
    FigureCanvasAgg(fig)
    top = 1.0 - TITLE_SPACE_IN / height
    fig.subplots_adjust(left=0.06 / panels, right=1 - 0.02 / panels,
                        bottom=BOTTOM_SPACE_IN / height, top=top,
                        wspace=0.12)
    axes = [fig.add_subplot(1, panels, k + 1) for k in range(panels)]
    ws = case.workspace
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xlim(ws.x_min - VIEW_MARGIN, ws.x_max + VIEW_MARGIN)
        ax.set_ylim(ws.y_min - VIEW_MARGIN, ws.y_max + VIEW_MARGIN)
        ax.add_patch(Rectangle((ws.x_min, ws.y_min), ws.width, ws.depth, fill=False,
                               edgecolor="0.3", linewidth=1.2, linestyle="-"))
        ax.tick_params(labelsize=7)
        ax.set_xlabel("x (m)", fontsize=8)
        ax.grid(True, linewidth=0.3, alpha=0.5)
    axes[0].set_ylabel("y (m)", fontsize=8)
    fig.suptitle(title if title is not None else case.name, fontsize=11)
    return fig, axes


def _label_point(vertices: np.ndarray) -> tuple[float, float]:
    poly = Polygon(vertices)
    c = poly.centroid
    if not poly.contains(c):
        c = poly.representative_point()
    return c.x, c.y


def draw_state(ax, case: Case, state: np.ndarray, names: bool = True) -> None:
    """Filled footprints of every object at ``state`` ``(n, 3)``, names at their centroids."""
    for i, (obj, pose) in enumerate(zip(case.objects, state)):
        verts = transform_vertices(obj.polygon, pose)
        rgb = object_color(case, i)
        edge = tuple(0.55 * c for c in rgb)
        ax.add_patch(PolygonPatch(verts, closed=True, facecolor=rgb, edgecolor=edge,
                                  linewidth=1.0, alpha=0.9, hatch="///" if obj.push_only else None,
                                  zorder=2))
        ax.plot([pose[0]], [pose[1]], marker="+", color="k", markersize=4, zorder=3)
        if names:
            x, y = _label_point(verts)
            ax.text(x, y, obj.name, ha="center", va="center", fontsize=7, zorder=4,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white", alpha=0.7,
                              linewidth=0))


def draw_ghosts(ax, case: Case, state: np.ndarray, linestyle: str = "--") -> None:
    """Unfilled outlines of every object at ``state``, in its colour."""
    for i, (obj, pose) in enumerate(zip(case.objects, state)):
        verts = transform_vertices(obj.polygon, pose)
        ax.add_patch(PolygonPatch(verts, closed=True, fill=False, linestyle=linestyle,
                                  edgecolor=object_color(case, i), linewidth=0.9, alpha=0.8,
                                  zorder=1))


def _save(fig: Figure, path_png) -> Path:
    path = Path(path_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=DPI)
    return path


def render_case(case: Case, path_png, state: np.ndarray | None = None,
                title: str | None = None) -> Path:
    """Draw ``state`` (default: the start) and the goal side by side; write a PNG.

    The goal panel also shows the left panel's poses as dashed ghost outlines.
    Push-only objects are darker and hatched. Returns the written path.
    """
    left = np.asarray(case.start if state is None else state, dtype=float)
    fig, (ax_s, ax_g) = _new_figure(case, 2, title)
    draw_state(ax_s, case, left)
    ax_s.set_title("start" if state is None else "state", fontsize=9)
    draw_ghosts(ax_g, case, left)
    draw_state(ax_g, case, case.goal)
    n_push = sum(o.push_only for o in case.objects)
    ax_g.set_title(f"goal ({case.n} objects, {n_push} push-only hatched; dashed: "
                   f"{'start' if state is None else 'state'})", fontsize=9)
    return _save(fig, path_png)


def replay(case: Case, actions: Sequence[Action], start: np.ndarray | None = None) -> np.ndarray:
    """The state ``(n, 3)`` after applying ``actions`` to ``start`` (default the case's start)."""
    state = np.array(case.start if start is None else start, dtype=float)
    for action in actions:
        state = action.apply(state)
    return state


def draw_actions(ax, case: Case, actions: Sequence[Action]) -> None:
    """Every action as a numbered arrow from its from-pose to its to-pose.

    Pick-n-place moves are curved arrows; pushes are polylines through their
    waypoints ending in an arrow head.
    """
    for k, action in enumerate(actions, 1):
        rgb = tuple(0.8 * c for c in object_color(case, action.obj))
        xy = action.path[:, :2]
        style = dict(arrowstyle="-|>", mutation_scale=12, color=rgb, linewidth=1.6, zorder=5)
        if action.kind == PUSH:
            if len(xy) > 2:
                ax.plot(xy[:-1, 0], xy[:-1, 1], color=rgb, linewidth=1.6, zorder=5)
            ax.add_patch(FancyArrowPatch(tuple(xy[-2]), tuple(xy[-1]), **style))
            mid = xy[len(xy) // 2] if len(xy) > 2 else xy.mean(axis=0)
        else:
            ax.add_patch(FancyArrowPatch(tuple(xy[0]), tuple(xy[-1]),
                                         connectionstyle="arc3,rad=0.25", linestyle="--",
                                         **style))
            mid = xy.mean(axis=0)
        ax.text(mid[0], mid[1], str(k), ha="center", va="center", fontsize=7, color="white",
                zorder=6, bbox=dict(boxstyle="circle,pad=0.2", facecolor=rgb, linewidth=0))


def render_plan(case: Case, actions: Sequence[Action], path_png,
                title: str | None = None) -> Path:
    """Draw the start with every action (numbered arrows) and the final state; write a PNG.

    Args:
        case: the case.
        actions: :class:`~planning.actions.Action` list, applied in order from the start.
        path_png: output path.
        title: figure title (default: the case name and the number of actions).

    The final panel also shows the goal as dashed outlines and says whether the
    final state solves the case. Returns the written path.
    """
    actions = list(actions)
    final = replay(case, actions)
    fig, (ax_p, ax_f) = _new_figure(case, 2, title if title is not None
                                    else f"{case.name}: {len(actions)} actions")
    draw_state(ax_p, case, case.start)
    draw_actions(ax_p, case, actions)
    n_push = sum(a.kind == PUSH for a in actions)
    ax_p.set_title(f"start and plan ({len(actions) - n_push} pick-n-place dashed, "
                   f"{n_push} push solid)", fontsize=9)
    draw_ghosts(ax_f, case, case.goal)
    draw_state(ax_f, case, final)
    done = int(np.count_nonzero(case.at_goal(final)))
    ax_f.set_title(f"final state ({done}/{case.n} at goal; dashed: goal)", fontsize=9)
    return _save(fig, path_png)


def render_step(case: Case, state: np.ndarray, path_png, title: str | None = None,
                camera: np.ndarray | None = None, masks: np.ndarray | None = None) -> Path:
    """A frame of a run's GIF: the observed ``state`` filled, the goal dashed; with
    ``camera`` (``(H, W, 3)`` uint8 RGB, the wrist camera's colour image) and ``masks``
    (``(h, w, 3)`` uint8 RGB, :func:`perception.overlay.draw_overlay` of what perception
    found, the table seen from above) those two first, then the plot."""
    state = np.asarray(state, dtype=float)
    pictures = [(img, label) for img, label in ((camera, "wrist camera (colour)"),
                                                 (masks, "perceived masks and poses"))
                if img is not None]
    fig, axes = _new_figure(case, len(pictures) + 1, title)
    for ax, (img, label) in zip(axes, pictures):
        ax.clear()
        ax.imshow(img, interpolation="bilinear")
        ax.set_axis_off()
        ax.set_title(label, fontsize=9)
    ax = axes[-1]
    draw_ghosts(ax, case, case.goal)
    draw_state(ax, case, state)
    done = int(np.count_nonzero(case.at_goal(state)))
    ax.set_title(f"{done}/{case.n} at goal (dashed: goal)", fontsize=9)
    return _save(fig, path_png)


def _draw_render(ax, heightmap) -> None:
    """The orthographic colour render under a panel, in the frame's metres (unknown grey)."""
    img = heightmap.color.astype(float) / 255.0
    img[~heightmap.valid] = 0.25
    x0, x1, y0, y1 = heightmap.grid.bounds
    ax.imshow(img, origin="lower", extent=(x0, x1, y0, y1), interpolation="nearest", zorder=0)


def render_built_case(built, path_png, title: str | None = None) -> Path:
    """The start and goal frames of a case built from two frames
    (:class:`perception.case_builder.BuiltCase`) side by side: each frame's colour render,
    every object's polygon where it was found and its name, and start -> goal arrows on
    both (push-only objects hatched; look-alike objects, paired by least travel, are
    listed in the title). Returns the written path."""
    case = built.case
    fig, (ax_s, ax_g) = _new_figure(case, 2, title if title is not None else
                                    f"{case.name}: built from {built.start_scene.frame} and "
                                    f"{built.goal_scene.frame}")
    for ax, scene in ((ax_s, built.start_scene), (ax_g, built.goal_scene)):
        _draw_render(ax, scene.heightmap)
    for ax, state in ((ax_s, case.start), (ax_g, case.goal)):
        for i, (obj, pose) in enumerate(zip(case.objects, state)):
            verts = transform_vertices(obj.polygon, pose)
            ax.add_patch(PolygonPatch(verts, closed=True, fill=False, edgecolor="white",
                                      linewidth=1.6, hatch="///" if obj.push_only else None,
                                      zorder=2))
            x, y = _label_point(verts)
            ax.text(x, y, obj.name, ha="center", va="center", fontsize=7, zorder=4,
                    bbox=dict(boxstyle="round,pad=0.15", facecolor="white", alpha=0.8,
                              linewidth=0))
        for i, obj in enumerate(case.objects):
            a = np.mean(transform_vertices(obj.polygon, case.start[i]), axis=0)
            b = np.mean(transform_vertices(obj.polygon, case.goal[i]), axis=0)
            if np.linalg.norm(b - a) > 1e-3:
                ax.add_patch(FancyArrowPatch(tuple(a), tuple(b), arrowstyle="-|>",
                                             mutation_scale=10, color="k", linewidth=1.0,
                                             alpha=0.8, zorder=3))
    frame_note = "table frame" if built.reference_frame == "table_plane" else "base frame"
    ax_s.set_title(f"start ({case.n} objects, {frame_note})", fontsize=9)
    alike = "; ".join("=".join(g) for g in built.alike)
    ax_g.set_title("goal" + (f" (look alike, paired by least travel: {alike})" if alike else ""),
                   fontsize=9)
    return _save(fig, path_png)
