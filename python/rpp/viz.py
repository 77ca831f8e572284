"""An animated 3D view of a plan, in the browser (optional: ``pip install "rpp[viz]"``, Plotly).

>>> import rpp, rpp.viz
>>> plan = rpp.plan(rpp.Scene.from_toml("scenes/exp3.toml", search="astar"))
>>> rpp.viz.to_html(plan, "exp3.html")  # doctest: +SKIP
>>> rpp.viz.show(plan)  # doctest: +SKIP

The view holds the arm as the capsules the planner checked (``Robot.capsules``, from the core), the
obstacles of the plan document (spheres, boxes, oriented boxes, cylinders, capsules), the tool path,
the nodes numbered in execution order, start and target, and the blocked nodes of a failed plan.
A play button and a slider run the arm along the trajectory, timed by each sample's ``t_s`` (frames
at even times, the nearest sample at or after each), or by sample index when the plan is untimed.

It is drawn with Plotly: ``to_html`` writes one self-contained file (plotly.js embedded) that
works offline from ``file://`` with no server, which MeshCat's live viewer (a zmq server) does not.

Every number comes from the plan document or the core: the capsules from ``Robot.capsules``, the
tool path from ``Robot.fk``. Nothing here re-derives kinematics; only meshes are made.

``python -m rpp.viz PLAN.json OUT.html`` is what ``rpp view`` and ``rpp plan --html`` run.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import rpp

if TYPE_CHECKING:
    from rpp._rpp import Plan, PlanningError, Robot, Scene

__all__ = ["figure", "show", "to_html"]

#: The one-line instruction every missing-Plotly error carries.
INSTALL_HINT = 'pip install "rpp[viz]"'

#: Most animation frames; a longer trajectory is sampled at even times (or sample steps).
MAX_FRAMES = 150

#: Frame length of an untimed plan, milliseconds.
UNTIMED_FRAME_MS = 60

_ARM_COLOR = "#e07b39"
_AROUND = 12  # vertices per ring of a round mesh
_LATITUDES = 3  # rings per hemisphere


def _plotly() -> Any:
    """``plotly.graph_objects``, imported on first use so that ``import rpp.viz`` never needs it."""
    try:
        import plotly.graph_objects as go
    except ImportError as e:
        raise ImportError(
            f"rpp.viz needs Plotly, which the `viz` extra installs: {INSTALL_HINT} (or `pip install plotly`)",
            name="plotly",
        ) from e
    return go


# --- the plan document ------------------------------------------------------------------------


def _document(plan: Any) -> dict[str, Any]:
    """The ``rpp-plan/1`` document of a ``Plan``, a ``PlanningError``, a dict, JSON text or a file."""
    if isinstance(plan, dict):
        return plan
    to_json = getattr(plan, "to_json", None)
    if callable(to_json):  # rpp.Plan, or rpp.PlanningError (its to_json is an instance attribute)
        return json.loads(to_json())
    if isinstance(plan, str) and plan.lstrip().startswith("{"):
        return json.loads(plan)
    if isinstance(plan, (str, os.PathLike)):
        return json.loads(Path(plan).read_text(encoding="utf-8"))
    raise TypeError(f"expected an rpp.Plan, an rpp.PlanningError, a plan dict, JSON text or a path, got {type(plan)!r}")


def _robot(doc: dict[str, Any], scene: Scene | None) -> Robot:
    """The arm of the plan: the scene's when given, else rebuilt from the document's DH block."""
    if scene is not None:
        return scene.robot
    r = doc["robot"]
    beyond_dh = sorted(k for k in ("urdf", "base", "tool", "tool_capsules") if k in r)
    if beyond_dh:
        raise ValueError(f"the plan's robot has {', '.join(beyond_dh)}: pass the scene (scene=...) to draw it")
    return rpp.Robot.from_dh(
        r["dh"], link_radius=r["link_radius"], weights=r["weights"], name=r["name"], link_radii=r.get("link_radii")
    )


def _frame_samples(doc: dict[str, Any], max_frames: int) -> tuple[np.ndarray, list[str], int]:
    """Sample index of each frame, its slider label, and the frame length in milliseconds.

    Timed plans get frames at even times (the first sample at or after each), untimed ones at even
    sample steps; the first and last samples are always frames.
    """
    traj = doc["trajectory"]
    m = len(traj)
    n = max(2, min(max_frames, m))
    t = [s.get("t_s") for s in traj]
    if all(v is not None for v in t) and t[-1] > 0:
        times = np.asarray(t, dtype=float)
        at = np.linspace(0.0, times[-1], n)
        idx = np.minimum(np.searchsorted(times, at - 1e-12), m - 1)
        labels = [f"t = {times[i]:.2f} s" for i in idx]
        return idx, labels, max(1, round(1000 * times[-1] / (n - 1)))
    idx = np.unique(np.round(np.linspace(0, m - 1, n)).astype(int))
    return idx, [f"sample {i}" for i in idx], UNTIMED_FRAME_MS


# --- meshes -----------------------------------------------------------------------------------


def _capsule_mesh(a: np.ndarray, b: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangle meshes of capsules with axis ends ``a``, ``b`` ``(..., k, 3)`` and radii ``(k,)``.

    Returns vertices ``(..., k * V, 3)`` and faces ``(k * F, 3)`` (the faces do not depend on the
    ends, so an animation only moves vertices). A zero-length capsule is a sphere.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    r = np.broadcast_to(np.asarray(r, float), a.shape[:-1])
    d = b - a
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    w = np.where(length > 1e-12, d / np.where(length > 1e-12, length, 1.0), [0.0, 0.0, 1.0])
    helper = np.where(np.abs(w[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    u = np.cross(w, helper)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    v = np.cross(w, u)
    # Rings: offset along w from its end, and ring radius, both in units of r.
    theta = np.linspace(0.0, np.pi / 2, _LATITUDES + 1)[1:]
    along = np.concatenate([-np.cos(theta), np.cos(theta[::-1])])
    rad = np.concatenate([np.sin(theta), np.sin(theta[::-1])])
    at_b = np.concatenate([np.zeros(_LATITUDES), np.ones(_LATITUDES)])
    phi = np.linspace(0.0, 2 * np.pi, _AROUND, endpoint=False)
    cs, sn = np.cos(phi), np.sin(phi)
    ex = lambda x: x[..., None, None, :]  # noqa: E731  (…, k, 3) -> (…, k, 1, 1, 3)
    rr = r[..., None, None, None]
    ring = (
        ex(a)
        + ex(d) * at_b[:, None, None]
        + rr * (ex(w) * along[:, None, None] + rad[:, None, None] * (ex(u) * cs[:, None] + ex(v) * sn[:, None]))
    )  # (..., k, rings, around, 3)
    rings = ring.shape[-3]
    poles = np.stack([a - w * r[..., None], b + w * r[..., None]], axis=-2)  # (..., k, 2, 3)
    verts = np.concatenate([poles[..., :1, :], ring.reshape(*ring.shape[:-3], -1, 3), poles[..., 1:, :]], axis=-2)
    nv = verts.shape[-2]
    # One capsule's faces: a fan at each pole, two triangles per quad between rings.
    j = np.arange(_AROUND)
    jn = (j + 1) % _AROUND
    faces = [np.stack([np.zeros(_AROUND, int), 1 + jn, 1 + j], axis=1)]
    for q in range(rings - 1):
        lo, hi = 1 + q * _AROUND, 1 + (q + 1) * _AROUND
        faces += [np.stack([lo + j, lo + jn, hi + j], axis=1), np.stack([lo + jn, hi + jn, hi + j], axis=1)]
    last = 1 + (rings - 1) * _AROUND
    faces.append(np.stack([last + j, last + jn, np.full(_AROUND, nv - 1)], axis=1))
    one = np.concatenate(faces)
    k = a.shape[-2]
    all_faces = np.concatenate([one + c * nv for c in range(k)]) if k else np.zeros((0, 3), int)
    return verts.reshape(*verts.shape[:-3], k * nv, 3), all_faces


def _rotation(quat_xyzw: list[float] | None) -> np.ndarray:
    """Rotation matrix of a unit quaternion in ROS order ``[x, y, z, w]`` (identity when absent)."""
    if quat_xyzw is None:
        return np.eye(3)
    x, y, z, w = np.asarray(quat_xyzw, float) / np.linalg.norm(quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _box_mesh(center: list[float], half: list[float], quat_xyzw: list[float] | None) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    verts = (corners * np.asarray(half, float)) @ _rotation(quat_xyzw).T + np.asarray(center, float)
    # Two triangles per face; corner index = 4*[x>0] + 2*[y>0] + [z>0].
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for p, q, s, e in quads for t in ((p, q, s), (p, s, e))])
    return verts, faces


def _cylinder_mesh(
    center: list[float], radius: float, length: float, quat_xyzw: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(0.0, 2 * np.pi, 2 * _AROUND, endpoint=False)
    n = len(phi)
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(n)], axis=1)
    local = np.concatenate(
        [[[0, 0, -length / 2]], ring - [0, 0, length / 2], ring + [0, 0, length / 2], [[0, 0, length / 2]]]
    )
    verts = local @ _rotation(quat_xyzw).T + np.asarray(center, float)
    j = np.arange(n)
    jn = (j + 1) % n
    faces = np.concatenate(
        [
            np.stack([np.zeros(n, int), 1 + jn, 1 + j], axis=1),
            np.stack([1 + j, 1 + jn, 1 + n + j], axis=1),
            np.stack([1 + jn, 1 + n + jn, 1 + n + j], axis=1),
            np.stack([1 + n + j, 1 + n + jn, np.full(n, 2 * n + 1)], axis=1),
        ]
    )
    return verts, faces


def _obstacle_mesh(o: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """Mesh of one entry of the document's ``obstacles`` (None for a kind this viewer does not know)."""
    kind = o.get("kind")
    if kind == "sphere":
        c = np.asarray(o["center"], float)[None]
        return _capsule_mesh(c, c, np.array([o["radius"]]))
    if kind == "capsule":
        return _capsule_mesh(np.asarray(o["a"], float)[None], np.asarray(o["b"], float)[None], np.array([o["radius"]]))
    if kind == "box":
        return _box_mesh(o["center"], o["half_extents"], o.get("quat_xyzw"))
    if kind == "cylinder":
        return _cylinder_mesh(o["center"], o["radius"], o["length"], o["quat_xyzw"])
    return None


# --- the figure -------------------------------------------------------------------------------


def _mesh(go: Any, verts: np.ndarray, faces: np.ndarray, **kw: Any) -> Any:
    """A Mesh3d of triangles ``faces`` over ``verts`` (32-bit in the page: half the bytes)."""
    v, f = verts.astype(np.float32), faces.astype(np.int32)
    return go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], flatshading=False, **kw)


def _points(go: Any, p: Any, **kw: Any) -> Any:
    """A Scatter3d of points ``p`` (array-like, one point or ``(n, 3)``)."""
    p = np.asarray(p, float).reshape(-1, 3)
    return go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], **kw)


def _scene_traces(go: Any, doc: dict[str, Any]) -> list[Any]:
    """The still part: obstacles, start, target, the numbered nodes and a failed plan's blocked nodes."""
    traces: list[Any] = []
    for n, o in enumerate(doc.get("obstacles", [])):
        mesh = _obstacle_mesh(o)
        if mesh is None:
            print(f"rpp.viz: obstacle {n} of kind {o.get('kind')!r} is not drawn (unknown kind)", file=sys.stderr)
            continue
        label = o.get("name") or f"{o['kind']} {n}"
        traces.append(
            _mesh(go, *mesh, color="#8c8c8c", opacity=0.45, name="obstacles", hovertext=label, hoverinfo="text",
                  legendgroup="obstacles", showlegend=not traces)
        )  # fmt: skip
    for name, color in (("start", "#2ca02c"), ("target", "#d62728")):
        traces.append(
            _points(go, doc[name]["position"], mode="markers+text", text=[name], textposition="bottom center",
                    name=name, marker=dict(size=6, color=color))
        )  # fmt: skip
    nodes = doc.get("nodes") or []
    if nodes:
        hover = [f"node {i + 1}<br>rpy {n['rpy_deg']} deg<br>joints {n['joints_deg']} deg" for i, n in enumerate(nodes)]
        traces.append(
            _points(go, [n["position"] for n in nodes], mode="markers+text", text=[str(i + 1) for i in range(len(nodes))],
                    textposition="top center", hovertext=hover, hoverinfo="text", name="nodes",
                    marker=dict(size=4, color="#1f77b4"))
        )  # fmt: skip
    blocked = (doc.get("error") or {}).get("blocked") or []
    if blocked:
        hover = [
            f"blocked {b['position']}<br>" + "<br>".join(f"{k} x{v}" for k, v in b.get("reasons", {}).items())
            for b in blocked
        ]
        traces.append(
            _points(go, [b["position"] for b in blocked], mode="markers", hovertext=hover, hoverinfo="text",
                    name="blocked nodes", marker=dict(size=6, color="#d62728", symbol="x"))
        )  # fmt: skip
    return traces


def _animate(ms: int) -> dict[str, Any]:
    """Arguments of ``Plotly.animate`` for frames of ``ms`` milliseconds (3D needs ``redraw``)."""
    return dict(frame=dict(duration=ms, redraw=True), mode="immediate", transition=dict(duration=0))


def _arm_animation(go: Any, doc: dict[str, Any], scene: Scene | None, max_frames: int, first: int) -> Any:
    """``(traces, frames, sliders, menus)``: the tool path, the arm and the tool point (trace indices
    ``first``, ``first + 1``, ``first + 2``), the frames that move the last two, the slider and the
    Play/Pause buttons."""
    robot = _robot(doc, scene)
    q = np.array([s["joints_deg"] for s in doc["trajectory"]], float)
    tool = robot.fk(q)[:, :3, 3]
    idx, labels, frame_ms = _frame_samples(doc, max_frames)
    caps = robot.capsules(q[idx], doc["robot"]["collision_model"], doc["robot"]["safety_factor"])
    verts, faces = _capsule_mesh(caps["a"], caps["b"], caps["radius"])
    traces = [
        _points(go, tool, mode="lines", name="tool path", line=dict(color="#1f77b4", width=4)),
        _mesh(go, verts[0], faces, color=_ARM_COLOR, name="arm (capsules)", showlegend=True, hoverinfo="skip"),
        _points(go, tool[idx[0]], mode="markers", name="tool", marker=dict(size=5, color="black")),
    ]
    frames = []
    for v, i, label in zip(verts.astype(np.float32), idx, labels):
        data = [go.Mesh3d(x=v[:, 0], y=v[:, 1], z=v[:, 2]), go.Scatter3d(x=tool[i, :1], y=tool[i, 1:2], z=tool[i, 2:])]
        frames.append(go.Frame(name=label, data=data, traces=[first + 1, first + 2]))
    steps = [dict(label=f.name, method="animate", args=[[f.name], _animate(0)]) for f in frames]
    sliders = [dict(active=0, currentvalue=dict(prefix=""), pad=dict(t=30), steps=steps)]
    buttons = [
        dict(label="Play", method="animate", args=[None, {**_animate(frame_ms), "fromcurrent": True}]),
        dict(label="Pause", method="animate", args=[[None], _animate(0)]),
    ]
    menus = [
        dict(type="buttons", showactive=False, x=0.0, y=0.0, xanchor="right", yanchor="top", pad=dict(t=30, r=10),
             buttons=buttons)
    ]  # fmt: skip
    return traces, frames, sliders, menus


def _title(doc: dict[str, Any]) -> str:
    m = doc.get("metrics") or {}
    if doc.get("status", "ok") != "ok":
        return f"{doc.get('scene', 'plan')}: planning failed ({(doc.get('error') or {}).get('kind', '?')})"
    duration = f", {m['duration_s']:.2f} s" if m.get("duration_s") is not None else ""
    return f"{doc.get('scene', 'plan')}: {m['path_length_m']:.2f} m, {len(doc['nodes'])} nodes{duration}"


def figure(
    plan: Plan | PlanningError | dict[str, Any] | str | os.PathLike[str],
    scene: Scene | None = None,
    max_frames: int = MAX_FRAMES,
) -> Any:
    """The animated Plotly figure of a plan (what ``show`` opens and ``to_html`` writes).

    ``plan`` is an ``rpp.Plan``, an ``rpp.PlanningError`` (a failed plan: obstacles, start, target
    and its blocked nodes, no arm), the plan document as a dict or JSON text, or a plan JSON file.
    ``scene`` gives the exact arm (needed only for robots the document's DH block does not
    describe, such as URDF arms); by default the arm is rebuilt from the document.
    """
    go = _plotly()
    doc = _document(plan)
    traces = _scene_traces(go, doc)
    frames, sliders, menus = [], [], []
    if doc.get("trajectory"):
        arm, frames, sliders, menus = _arm_animation(go, doc, scene, max_frames, len(traces))
        traces += arm
    fig = go.Figure(data=traces, frames=frames)
    fig.update_layout(
        title=_title(doc),
        scene=dict(aspectmode="data", xaxis_title="x (m)", yaxis_title="y (m)", zaxis_title="z (m)"),
        sliders=sliders,
        updatemenus=menus,
        margin=dict(l=0, r=0, t=40, b=0),
        legend=dict(x=0.0, y=1.0),
    )
    return fig


def show(
    plan: Plan | PlanningError | dict[str, Any] | str | os.PathLike[str],
    scene: Scene | None = None,
    max_frames: int = MAX_FRAMES,
) -> Any:
    """Opens the live view of a plan (a browser tab, or inline in a notebook) and returns the figure.

    Arguments as :func:`figure`; drag to turn the view, Play or the slider to move the arm.
    """
    fig = figure(plan, scene, max_frames)
    fig.show()
    return fig


def to_html(
    plan: Plan | PlanningError | dict[str, Any] | str | os.PathLike[str],
    path: str | os.PathLike[str],
    scene: Scene | None = None,
    max_frames: int = MAX_FRAMES,
) -> Path:
    """Writes the view as one self-contained HTML file (plotly.js embedded: offline, no server).

    Written atomically: into a temporary file in the same folder, then renamed over ``path``, so a
    failure leaves any old file whole. Arguments as :func:`figure`; returns the path.
    """
    fig = figure(plan, scene, max_frames)
    html = fig.to_html(include_plotlyjs=True, full_html=True, div_id="rpp-viewer", auto_play=False)
    out = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m rpp.viz PLAN.json OUT.html``: exit 0 written, 2 bad input or Plotly missing."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -m rpp.viz PLAN.json OUT.html", file=sys.stderr)
        return 2
    try:
        to_html(Path(args[0]), args[1])
    except ImportError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (OSError, ValueError, KeyError, TypeError) as e:
        print(
            f"error: {args[0]}: cannot draw the plan: {e!r}" if isinstance(e, KeyError) else f"error: {e}",
            file=sys.stderr,
        )
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
