"""Figures of a plan with matplotlib (optional: ``pip install rpp[plot]``).

Each function draws on the axes given (or new ones) and returns them, so figures compose:

>>> import rpp, rpp.plot
>>> scene = rpp.Scene.from_toml("scenes/exp3.toml", search="astar")
>>> plan = rpp.plan(scene)
>>> ax = rpp.plot.plot_path(plan, scene)  # doctest: +SKIP

Only drawing happens here: every number comes from the plan document or the core (``Robot.fk``).
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any

import numpy as np

from rpp._extras import require

if TYPE_CHECKING:
    from rpp._rpp import Plan, Robot, Scene

__all__ = ["plot_arm", "plot_joints", "plot_path"]


def _pyplot() -> Any:
    """matplotlib.pyplot, imported on first use so that ``import rpp`` never needs it."""
    return require("matplotlib.pyplot", "plot", "rpp.plot", package="matplotlib")


def _axes3d(ax: Any) -> Any:
    if ax is None:
        return _pyplot().figure().add_subplot(projection="3d")
    return ax


def _sphere(ax: Any, center: list[float], radius: float, **kw: Any) -> None:
    u, v = np.mgrid[0 : 2 * np.pi : 16j, 0 : np.pi : 9j]
    ax.plot_surface(
        center[0] + radius * np.cos(u) * np.sin(v),
        center[1] + radius * np.sin(u) * np.sin(v),
        center[2] + radius * np.cos(v),
        **kw,
    )


def _box(ax: Any, center: list[float], half: list[float], **kw: Any) -> None:
    c, h = np.asarray(center), np.asarray(half)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h + c
    for i in range(8):
        for j in range(i + 1, 8):
            # Edges join corners that differ in exactly one coordinate.
            if np.count_nonzero(corners[i] != corners[j]) == 1:
                ax.plot(*zip(corners[i], corners[j]), **kw)


def plot_path(plan: Plan, scene: Scene | None = None, ax: Any = None) -> Any:
    """The end-effector node path in 3D among the plan's obstacles, start and target marked.

    ``scene`` only titles the figure; the obstacles come from the plan document itself.
    """
    ax = _axes3d(ax)
    doc = json.loads(plan.to_json())
    p = plan.positions
    ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color="tab:blue", ms=3, label="path")
    ax.scatter(*p[0], color="tab:green", s=40, label="start")
    ax.scatter(*p[-1], color="tab:red", s=40, label="target")
    for o in doc["obstacles"]:
        if o["kind"] == "sphere":
            _sphere(ax, o["center"], o["radius"], color="0.5", alpha=0.4, linewidth=0)
        elif o["kind"] == "box":
            _box(ax, o["center"], o["half_extents"], color="0.4")
    if scene is not None:
        ax.set_title(f"{scene.name}: {doc['metrics']['path_length_m']:.2f} m")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left")
    return ax


def plot_joints(plan: Plan, ax: Any = None) -> Any:
    """The six joint angles (degrees) along the trajectory samples, node boundaries dashed."""
    if ax is None:
        ax = _pyplot().figure().add_subplot()
    traj = plan.trajectory
    x = np.arange(len(traj))
    for j in range(6):
        ax.plot(x, traj[:, j], label=f"θ{j + 1}")
    seg = plan.segments
    for k in np.flatnonzero(np.diff(seg)) + 1:
        ax.axvline(k, color="0.8", ls="--", lw=0.8)
    ax.set_xlabel("trajectory sample")
    ax.set_ylabel("joint angle (deg)")
    ax.legend(ncol=3, fontsize="small")
    return ax


def plot_arm(plan: Plan, robot: Robot, ax: Any = None, every: int = 1) -> Any:
    """The arm's stick figure (frame origins O_0..O_6 from ``robot.frames``) at every ``every``-th
    node, with the end-effector path dotted."""
    ax = _axes3d(ax)
    p = plan.positions
    ax.plot(p[:, 0], p[:, 1], p[:, 2], ":", color="tab:blue")
    q = plan.joints
    for k in range(0, len(q), max(1, every)):
        o = robot.frames(q[k])[:, :3, 3]
        ax.plot(o[:, 0], o[:, 1], o[:, 2], "-o", ms=2, color="tab:orange", alpha=0.7)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    return ax
