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


def _rotation(quat_xyzw: list[float] | None) -> np.ndarray:
    """The matrix of the plan's unit quaternion (ROS order), for drawing; identity when absent."""
    if quat_xyzw is None:
        return np.eye(3)
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _box(ax: Any, center: list[float], half: list[float], quat_xyzw: list[float] | None = None, **kw: Any) -> None:
    c, h, r = np.asarray(center), np.asarray(half), _rotation(quat_xyzw)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = (signs * h) @ r.T + c
    for i in range(8):
        for j in range(i + 1, 8):
            # Edges join corners whose signs differ in exactly one coordinate.
            if np.count_nonzero(signs[i] != signs[j]) == 1:
                ax.plot(*zip(corners[i], corners[j]), **kw)


def _cylinder(ax: Any, center: list[float], radius: float, length: float, quat_xyzw: list[float] | None, **kw: Any) -> None:
    u, z = np.mgrid[0 : 2 * np.pi : 24j, -0.5 : 0.5 : 2j]
    local = np.stack([radius * np.cos(u), radius * np.sin(u), length * z], axis=-1)
    pts = local @ _rotation(quat_xyzw).T + np.asarray(center)
    ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], **kw)


def _capsule(ax: Any, a: list[float], b: list[float], radius: float, **kw: Any) -> None:
    pa, pb = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    axis = pb - pa
    n = float(np.linalg.norm(axis))
    zdir = axis / n if n > 0 else np.array([0.0, 0.0, 1.0])
    # Any two unit vectors orthogonal to the axis span the round cross-section.
    helper = np.array([1.0, 0.0, 0.0]) if abs(zdir[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    xdir = np.cross(zdir, helper)
    xdir /= np.linalg.norm(xdir)
    ydir = np.cross(zdir, xdir)
    u, t = np.mgrid[0 : 2 * np.pi : 24j, 0 : 1 : 2j]
    pts = pa + t[..., None] * axis + radius * (np.cos(u)[..., None] * xdir + np.sin(u)[..., None] * ydir)
    ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], **kw)
    _sphere(ax, list(pa), radius, **kw)
    _sphere(ax, list(pb), radius, **kw)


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
            _box(ax, o["center"], o["half_extents"], o.get("quat_xyzw"), color="0.4")
        elif o["kind"] == "cylinder":
            _cylinder(ax, o["center"], o["radius"], o["length"], o.get("quat_xyzw"), color="0.5", alpha=0.4, linewidth=0)
        elif o["kind"] == "capsule":
            _capsule(ax, o["a"], o["b"], o["radius"], color="0.5", alpha=0.4, linewidth=0)
    for which, colour in (("start", "tab:green"), ("target", "tab:red")):
        anchor = doc[which].get("anchor")
        if anchor is not None:
            # SPEC §8.2: the lattice point an off-lattice end is joined to.
            ax.scatter(*anchor, facecolors="none", edgecolors=colour, marker="s", s=40, label=f"{which} anchor")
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
