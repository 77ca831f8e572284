"""An independent checker of rpp plan JSON files against SPEC §2, §4, §5.3–5.4 and §7.

It reads only the plan document and uses only numpy: forward kinematics, the capsule model, the
geometric Jacobian and every metric are recomputed here from the `robot`, `planner` and `obstacles`
blocks the plan carries (SPEC §7: "The `robot` and `obstacles` blocks make a plan checkable on its
own"), without importing rpp, so a bug shared by the planner and its own checks cannot hide.

    python tests/plan_checker.py PLAN.json [PLAN.json ...]

prints one line per violation and exits 1 when any plan has one (0: all pass, 2: unreadable file).
From Python: `check_plan(doc) -> list[str]` (empty = pass).
"""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np

#: Tolerances. Plans round joint angles to 1e-9°, which moves a 7 m arm's tip by ~1e-10 m, far
#: below these.
POS_TOL = 1e-6  # metres: FK position, straight-line deviation
ROT_TOL = 1e-6  # radians: FK orientation, geodesic deviation
METRIC_TOL = 1e-6  # metric agreement (degrees or metres)
LIMIT_TOL = 1e-7  # degrees: joint limits (values are rounded to 1e-9°)
STEP_TOL = 1e-9  # the slack the spec's "at most" gets (max joint step, motion step)
CONTACT_TOL = 1e-9  # metres: distance slack before a capsule/obstacle touch is called a collision

ERROR_KINDS = {"target_infeasible", "start_infeasible", "phase1_no_path", "phase1_not_converged", "max_alternations"}

#: Centre segments of SPEC §4 as (start point, end point, link number); a point is ("O", i) = origin
#: of frame i or ("M", i) = O_i + a_i x_i, with a_i the DH `a` of row i+1. The segment starting at
#: frame i belongs to link i (radius `link_radii[i-1]`).
FULL_SEGMENTS = [
    (("O", 1), ("O", 2), 1),
    (("O", 2), ("M", 2), 2),
    (("M", 2), ("O", 3), 2),
    (("O", 3), ("M", 3), 3),
    (("M", 3), ("O", 4), 3),
    (("O", 4), ("O", 5), 4),
    (("O", 5), ("O", 6), 5),
]
PAPER_SEGMENTS = [
    (("O", 1), ("O", 2), 1),
    (("O", 2), ("M", 2), 2),
    (("O", 3), ("M", 3), 3),
    (("O", 4), ("O", 5), 4),
    (("O", 5), ("O", 6), 5),
]
SEGMENT_LABELS = {f"{a[0]}{a[1]}->{b[0]}{b[1]}" for a, b, _ in FULL_SEGMENTS}
REASON_RE = re.compile(r"^(no_ik|singular|jump|clearance|limits:j[1-6]|collision:(?P<seg>[^\s]+)|self:(?P<pair>[^\s]+))$")


def _is_label_pair(pair: str) -> bool:
    """SPEC §8.5 `self:A-B`: two segment labels joined by `-` (labels contain `->` themselves)."""
    return any(
        pair[:i] in SEGMENT_LABELS and pair[i + 1 :] in SEGMENT_LABELS for i, c in enumerate(pair) if c == "-"
    )


# --------------------------------------------------------------------------------------------- math


def rot_x(t: np.ndarray) -> np.ndarray:
    """Rotations about X by the angles `t` (radians), shape (..., 3, 3)."""
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def rot_z(t: np.ndarray) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    o, z = np.ones_like(t), np.zeros_like(t)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def rpy_matrix(rpy_deg) -> np.ndarray:
    """SPEC §2: `R = Rz(rz) Ry(ry) Rx(rx)` of `[rx, ry, rz]` in degrees; works on (..., 3) arrays."""
    r = np.radians(np.asarray(rpy_deg, dtype=float))
    return rot_z(r[..., 2]) @ rot_y(r[..., 1]) @ rot_x(r[..., 0])


def rotation_angle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Angle (radians) of `m = r1^T r2`, as `atan2(sin θ, cos θ)` with `sin θ = |vee(m - m^T)| / 2`
    and `cos θ = (tr m - 1) / 2`: accurate near 0 and near 180° alike (an arcsin of the chordal
    distance loses half its digits at 180°, where posture increments of 4 x 45° land)."""
    m = np.swapaxes(np.asarray(r1), -1, -2) @ np.asarray(r2)
    v = np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    s = 0.5 * np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(m, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


def dh_table(robot: dict) -> np.ndarray:
    """Rows (alpha[i-1] rad, a[i-1], d[i], offset[i] rad) of the modified-DH table, shape (6, 4)."""
    rows = robot["dh"]
    return np.array(
        [[math.radians(r["alpha_deg"]), r["a"], r["d"], math.radians(r.get("offset_deg", 0.0))] for r in rows]
    )


def frame_matrix(frame) -> np.ndarray:
    """4x4 transform of a plan's `{position, rpy_deg}` block (SPEC §8.4); identity when absent."""
    t = np.eye(4)
    if frame:
        t[:3, :3] = rpy_matrix(_vec(frame.get("rpy_deg", [0, 0, 0]), 3))
        t[:3, 3] = _vec(frame.get("position", [0, 0, 0]), 3)
    return t


def fk_frames(dh: np.ndarray, q_deg: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    """Frames T_0..T_6 (world) for each configuration: shape (N, 7, 4, 4); T_0 is `base` (the world
    pose of frame 0, SPEC §8.4; identity by default).

    SPEC §2: `T(i-1 -> i) = RotX(alpha[i-1]) TransX(a[i-1]) RotZ(theta[i] + offset[i]) TransZ(d[i])`.
    """
    q = np.radians(np.atleast_2d(np.asarray(q_deg, dtype=float)))
    n = q.shape[0]
    frames = np.zeros((n, 7, 4, 4))
    t = np.broadcast_to(np.eye(4) if base is None else base, (n, 4, 4)).copy()
    frames[:, 0] = t
    for i in range(6):
        alpha, a, d, off = dh[i]
        link = np.zeros((n, 4, 4))
        rx = rot_x(np.array(alpha))
        rz = rot_z(q[:, i] + off)
        link[:, :3, :3] = rx @ rz
        # RotX TransX RotZ TransZ: translation = RotX * (a, 0, 0) + RotX RotZ (0, 0, d)
        link[:, :3, 3] = rx @ np.array([a, 0.0, 0.0]) + (rx @ rz)[:, :, 2] * d
        link[:, 3, 3] = 1.0
        t = t @ link
        frames[:, i + 1] = t
    return frames


def jacobian_det(frames: np.ndarray) -> np.ndarray:
    """det of the 6x6 geometric Jacobian `[z_i x (p - O_i); z_i]` at the frame-6 origin.

    The determinant does not depend on the reference point or the frame it is expressed in (both
    change J by a factor of determinant 1), so any correct implementation agrees with this one.
    """
    p = frames[:, 6, :3, 3]
    z = frames[:, 1:7, :3, 2]  # (N, 6, 3)
    o = frames[:, 1:7, :3, 3]
    jv = np.cross(z, p[:, None, :] - o)
    j = np.concatenate([jv, z], axis=2).transpose(0, 2, 1)  # (N, 6 rows, 6 cols)
    return np.linalg.det(j)


def segment_points(frames: np.ndarray, dh: np.ndarray, model: str, k: float):
    """Centre segments (a, b, link) at each configuration with the safety factor applied about `a`."""
    defs = PAPER_SEGMENTS if model == "paper" else FULL_SEGMENTS

    def point(p):
        kind, i = p
        o = frames[:, i, :3, 3]
        if kind == "O":
            return o
        a_next = dh[i][1] if i < 6 else 0.0  # a_i is the `a` of row i+1
        return o + a_next * frames[:, i, :3, 0]

    out = []
    for pa, pb, link in defs:
        a, b = point(pa), point(pb)
        if np.all(np.linalg.norm(b - a, axis=1) < 1e-12):
            continue  # zero-length pieces are dropped (SPEC §4)
        out.append((a, a + k * (b - a), link, f"{pa[0]}{pa[1]}->{pb[0]}{pb[1]}"))
    return out


def tool_segments(frames: np.ndarray, robot: dict, k: float):
    """The tool's capsules (SPEC §8.4) as (a, b, link 6, label, radius): O6 -> TCP with
    `tool_radius`, then each `tool_capsules` entry (tool frame) mapped through frame 6 and the tool;
    the safety factor applied about `a` as for the arm."""
    out = []
    f6 = frames[:, 6]
    tool = frame_matrix(robot.get("tool"))
    tcp = f6 @ tool
    r = robot.get("tool_radius")
    if r:
        a = f6[:, :3, 3]
        out.append((a, a + k * (tcp[:, :3, 3] - a), 6, "O6->TCP", float(r)))
    for i, c in enumerate(robot.get("tool_capsules") or []):
        a = tcp[:, :3, :3] @ _vec(c["a"], 3) + tcp[:, :3, 3]
        b = tcp[:, :3, :3] @ _vec(c["b"], 3) + tcp[:, :3, 3]
        out.append((a, a + k * (b - a), 6, f"tool[{i}]", float(c["radius"])))
    return out


def capsules(frames: np.ndarray, dh, model: str, k: float, robot: dict, radii) -> list:
    """Every capsule of the envelope as (a, b, link, label, radius): the arm's segments with their
    link radius, then the tool's (SPEC §8.4)."""
    arm = [(a, b, link, label, float(radii[link - 1])) for a, b, link, label in segment_points(frames, dh, model, k)]
    return arm + tool_segments(frames, robot, k)


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a-b (rows broadcast)."""
    d = b - a
    l2 = np.einsum("...i,...i->...", d, d)
    t = np.where(l2 > 0, np.einsum("...i,...i->...", p - a, d) / np.where(l2 > 0, l2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * d), axis=-1)


def quat_matrix(q_xyzw) -> np.ndarray:
    """Rotation matrix of a unit quaternion given in ROS order (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q_xyzw)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def segment_convex_distance(a: np.ndarray, b: np.ndarray, point_distance) -> np.ndarray:
    """Exact distance from segments a-b to a convex set given by its point distance.

    The distance from `a + t (b - a)` to a convex set is convex in t, so a golden-section search on
    [0, 1] converges to its minimum; 90 iterations shrink the bracket below 1e-18.
    """

    def f(t):
        return point_distance(a + t[:, None] * (b - a))

    n = a.shape[0]
    lo_t, hi_t = np.zeros(n), np.ones(n)
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(90):
        m1 = hi_t - g * (hi_t - lo_t)
        m2 = lo_t + g * (hi_t - lo_t)
        left = f(m1) <= f(m2)
        hi_t = np.where(left, m2, hi_t)
        lo_t = np.where(left, lo_t, m1)
    return np.minimum.reduce([f(np.zeros(n)), f(np.ones(n)), f((lo_t + hi_t) / 2.0)])


def segment_box_distance(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact distance from segments a-b to the axis-aligned box [lo, hi]."""
    return segment_convex_distance(a, b, lambda p: np.linalg.norm(p - np.clip(p, lo, hi), axis=1))


def obstacle_point_distance(ob: dict):
    """(distance from points (n, 3) to the obstacle's solid, extra radius): SPEC §8.3 shapes.

    Spheres and capsules are reduced to their centre point / segment with the radius returned
    apart; boxes and cylinders are solids in their own frame (`quat_xyzw`, identity when absent).
    """
    kind = ob["kind"]
    if kind == "sphere":
        c = _vec(ob["center"], 3)
        return (lambda p: np.linalg.norm(p - c, axis=1)), float(ob["radius"])
    if kind == "capsule":
        ca, cb = _vec(ob["a"], 3)[None, :], _vec(ob["b"], 3)[None, :]
        return (lambda p: point_segment_distance(p, ca, cb)), float(ob["radius"])
    c = _vec(ob["center"], 3)
    r = quat_matrix(ob["quat_xyzw"]) if ob.get("quat_xyzw") is not None else np.eye(3)

    def local(p):
        return (p - c) @ r  # rows: R^T (p - c)

    if kind == "box":
        h = _vec(ob["half_extents"], 3)
        return (lambda p: np.linalg.norm(local(p) - np.clip(local(p), -h, h), axis=1)), 0.0
    if kind == "cylinder":
        rad, half = float(ob["radius"]), float(ob["length"]) / 2.0

        def cyl(p):
            q = local(p)
            dr = np.maximum(np.linalg.norm(q[:, :2], axis=1) - rad, 0.0)
            dz = np.maximum(np.abs(q[:, 2]) - half, 0.0)
            return np.hypot(dr, dz)

        return cyl, 0.0
    return None


def segment_obstacle_distance(a: np.ndarray, b: np.ndarray, ob: dict):
    """(distance from segments a-b to the obstacle's core, the obstacle's own radius) or None for
    an unknown kind."""
    got = obstacle_point_distance(ob)
    if got is None:
        return None
    fn, extra = got
    if ob["kind"] == "sphere":
        return point_segment_distance(_vec(ob["center"], 3)[None, :], a, b), extra
    return segment_convex_distance(a, b, fn), extra


def wrap180(x):
    """Angle in degrees wrapped to (-180, 180]."""
    y = np.mod(np.asarray(x, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(y == -180.0, 180.0, y)


# ------------------------------------------------------------------------------------------ checker


class _Report:
    """Collects violations; caps repeats of one kind so a broken trajectory gives a readable list."""

    def __init__(self, cap: int = 5):
        self.items: list[str] = []
        self.counts: dict[str, int] = {}
        self.cap = cap

    def add(self, kind: str, msg: str):
        c = self.counts.get(kind, 0) + 1
        self.counts[kind] = c
        if c <= self.cap:
            self.items.append(f"[{kind}] {msg}")

    def finish(self) -> list[str]:
        extra = [f"[{k}] ... {c - self.cap} more" for k, c in self.counts.items() if c > self.cap]
        return self.items + extra


def _vec(x, n=None) -> np.ndarray:
    v = np.asarray(x, dtype=float)
    if n is not None and v.shape != (n,):
        raise ValueError(f"expected {n} numbers, got {x!r}")
    return v


def check_plan(doc: dict, dense: int = 0) -> list[str]:
    """All SPEC violations of one plan document (the parsed JSON); an empty list means it passes.

    `dense > 0` adds two continuity checks that go beyond the SPEC's letter (which asks every
    *sample* to be valid), kind `between_samples`: `dense` joint-linear points between consecutive
    samples must be collision-free and non-singular, and det J must keep its sign from one sample
    to the next within a segment (det J is continuous in q, so a sign change proves that every
    continuous motion between the two samples passes a singular configuration).
    """
    rep = _Report()
    try:
        _check(doc, rep, dense)
    except (KeyError, TypeError, ValueError, IndexError) as e:
        rep.add("schema", f"plan is malformed: {type(e).__name__}: {e}")
    return rep.finish()


def _check(doc: dict, rep: _Report, dense: int = 0):
    if doc.get("format") != "rpp-plan/1":
        rep.add("schema", f"format is {doc.get('format')!r}, expected 'rpp-plan/1'")
    status = doc.get("status")
    if status == "failed":
        _check_failed(doc, rep)
    elif status == "ok":
        if doc.get("error") is not None:
            rep.add("schema", f"status ok but error is {doc.get('error')!r}")
        _check_ok(doc, rep, dense)
    else:
        rep.add("schema", f"status is {status!r}, expected 'ok' or 'failed'")


def _check_failed(doc: dict, rep: _Report):
    err = doc.get("error")
    if not isinstance(err, dict):
        rep.add("failed", f"error is {err!r}, expected an object")
        return
    if err.get("kind") not in ERROR_KINDS:
        rep.add("failed", f"error.kind {err.get('kind')!r} not in {sorted(ERROR_KINDS)}")
    if not isinstance(err.get("message"), str) or not err["message"].strip():
        rep.add("failed", f"error.message {err.get('message')!r} is not a non-empty string")
    blocked = err.get("blocked")
    if not isinstance(blocked, list):
        rep.add("failed", f"error.blocked is {blocked!r}, expected a list")
        blocked = []
    for i, b in enumerate(blocked):
        pos = b.get("position") if isinstance(b, dict) else None
        if not (isinstance(pos, list) and len(pos) == 3 and all(isinstance(x, (int, float)) for x in pos)):
            rep.add("failed", f"blocked[{i}].position {pos!r} is not 3 numbers")
        reasons = b.get("reasons") if isinstance(b, dict) else None
        if not isinstance(reasons, dict):
            rep.add("failed", f"blocked[{i}].reasons {reasons!r} is not an object")
            continue
        for key, val in reasons.items():
            m = REASON_RE.match(key)
            if (
                not m
                or (m.group("seg") is not None and m.group("seg") not in SEGMENT_LABELS)
                or (m.group("pair") is not None and not _is_label_pair(m.group("pair")))
            ):
                rep.add(
                    "failed",
                    f"blocked[{i}] reason key {key!r} is not no_ik/limits:jN/singular/collision:<seg>/jump/"
                    "clearance/self:<seg>-<seg>",
                )
            if not (isinstance(val, int) and not isinstance(val, bool) and val > 0):
                rep.add("failed", f"blocked[{i}] reason {key!r} count {val!r} is not a positive integer")
    for key in ("nodes", "trajectory"):
        if doc.get(key) != []:
            rep.add("failed", f"{key} must be an empty list on failure, got {str(doc.get(key))[:80]}")


def _check_ok(doc: dict, rep: _Report, dense: int = 0):
    robot, planner, metrics = doc["robot"], doc["planner"], doc["metrics"]
    dh = dh_table(robot)
    if dh.shape != (6, 4):
        rep.add("schema", f"robot.dh has shape {dh.shape}, expected 6 rows")
        return
    base = frame_matrix(robot.get("base"))
    tool = frame_matrix(robot.get("tool"))
    qmin = np.array([r["min_deg"] for r in robot["dh"]], dtype=float)
    qmax = np.array([r["max_deg"] for r in robot["dh"]], dtype=float)
    radii = _vec(robot.get("link_radii") or [robot["link_radius"]] * 6, 6)
    weights = _vec(robot["weights"], 6)
    model = robot.get("collision_model", "full")
    if model not in ("full", "paper"):
        rep.add("schema", f"robot.collision_model {model!r} is not full/paper")
    k = float(robot.get("safety_factor", 1.0))
    eps = float(robot["singularity_eps"])
    step = float(planner["lattice_step_m"])
    mode = doc.get("mode", "rpp")
    interp = planner.get("interpolation", "cartesian")
    smoothed = planner.get("smoothing", "none") != "none"
    blend_r = float(planner.get("blend_radius_m", 0.0) or 0.0)

    nodes = doc["nodes"]
    traj = doc["trajectory"]
    if len(nodes) < 2:
        rep.add("nodes", f"{len(nodes)} node(s): a plan needs at least start and target")
        return
    npos = np.array([_vec(n["position"], 3) for n in nodes])
    nrpy = np.array([_vec(n["rpy_deg"], 3) for n in nodes])
    nq = np.array([_vec(n["joints_deg"], 6) for n in nodes])
    start = _vec(doc["start"]["position"], 3)
    target = _vec(doc["target"]["position"], 3)
    target_r = rpy_matrix(_vec(doc["target"]["rpy_deg"], 3))

    # ---- nodes
    if np.max(np.abs(npos[0] - start)) > POS_TOL:
        rep.add("nodes", f"first node {npos[0].tolist()} is not the start {start.tolist()}")
    if np.max(np.abs(npos[-1] - target)) > POS_TOL:
        rep.add("nodes", f"last node {npos[-1].tolist()} is not the target {target.tolist()}")
    # SPEC §8.2: an end off the lattice is joined to its anchor, a corner of its lattice cell, by a
    # straight connector that keeps the end-effector point outside every obstacle.
    connectors = set()
    for which, t_end, t_anchor in (("start", 0, 1), ("target", len(nodes) - 1, len(nodes) - 2)):
        anchor = doc[which].get("anchor")
        if anchor is None:
            continue
        anchor = _vec(anchor, 3)
        connectors.add(min(t_end, t_anchor))
        if np.max(np.abs(npos[t_anchor] - anchor)) > POS_TOL:
            rep.add("nodes", f"{which}.anchor {anchor.tolist()} is not the node next to the {which} ({npos[t_anchor].tolist()})")
        end = npos[t_end]
        if np.any(np.abs(anchor - end) > step + POS_TOL):
            rep.add("nodes", f"{which}.anchor {anchor.tolist()} is not a corner of the lattice cell of {end.tolist()}")
        for ob in doc.get("obstacles", []):
            got = obstacle_point_distance(ob)
            if got is not None:
                fn, extra = got
                dist = segment_convex_distance(end[None, :], anchor[None, :], fn)
                if float(dist[0]) <= extra:
                    rep.add("obstacle", f"the connector {end.tolist()} -> {anchor.tolist()} touches obstacle {ob}")
    for t in range(len(nodes) - 1):
        if t in connectors:
            continue
        d = (npos[t + 1] - npos[t]) / step
        # SPEC §8.6: a shortcut joins lattice points that need not be neighbours.
        far = smoothed and np.max(np.abs(np.round(d))) > 1
        if np.max(np.abs(d - np.round(d))) > 1e-6 or (np.max(np.abs(np.round(d))) > 1 and not far) or np.all(np.round(d) == 0):
            rep.add("nodes", f"nodes {t}->{t + 1} {npos[t].tolist()} -> {npos[t + 1].tolist()} are not lattice neighbours (step {step})")
    on_lattice = [t for t in range(len(nodes)) if not (
        (t == 0 and doc["start"].get("anchor") is not None)
        or (t == len(nodes) - 1 and doc["target"].get("anchor") is not None))]
    _, first_idx = np.unique(np.round(npos[on_lattice] / step).astype(np.int64), axis=0, return_index=True)
    if len(first_idx) != len(on_lattice):
        rep.add("nodes", "the path visits a lattice point twice")
    frames_n = fk_frames(dh, nq, base)
    tcp_n = frames_n[:, 6] @ tool
    fk_p = tcp_n[:, :3, 3]
    fk_r = tcp_n[:, :3, :3]
    rpy_r = rpy_matrix(nrpy)
    for t in range(len(nodes)):
        e = float(np.linalg.norm(fk_p[t] - npos[t]))
        if e > POS_TOL:
            rep.add("fk", f"node {t}: FK of joints_deg is at {fk_p[t].round(9).tolist()}, position is {npos[t].tolist()} (off {e:.3g} m)")
        a = float(rotation_angle(fk_r[t], rpy_r[t]))
        if a > ROT_TOL:
            rep.add("fk", f"node {t}: FK rotation differs from Rz Ry Rx of rpy_deg {nrpy[t].tolist()} by {math.degrees(a):.6g} deg")
        if np.any(nrpy[t] <= -180.0) or np.any(nrpy[t] > 180.0):
            rep.add("nodes", f"node {t}: rpy_deg {nrpy[t].tolist()} not in (-180, 180]")
        if np.any(nq[t] < qmin - LIMIT_TOL) or np.any(nq[t] > qmax + LIMIT_TOL):
            rep.add("limits", f"node {t}: joints {nq[t].tolist()} outside limits")
    if mode == "rpp":
        a = float(rotation_angle(fk_r[-1], target_r))
        if a > ROT_TOL:
            rep.add("nodes", f"last node's rotation is {math.degrees(a):.6g} deg from the target rpy {doc['target']['rpy_deg']}")
    elif mode == "fp" and doc["start"].get("rpy_deg") is not None:
        a = float(rotation_angle(fk_r[0], rpy_matrix(_vec(doc["start"]["rpy_deg"], 3))))
        if a > ROT_TOL:
            rep.add("nodes", f"fp: first node's rotation is {math.degrees(a):.6g} deg from the start rpy {doc['start']['rpy_deg']}")

    # ---- obstacles (nodes inside or on one)
    obstacles = doc.get("obstacles", [])
    for t in range(len(nodes)):
        for j, ob in enumerate(obstacles):
            got = obstacle_point_distance(ob)
            if got is None:
                rep.add("schema", f"obstacle {j} has unknown kind {ob.get('kind')!r}")
                continue
            fn, extra = got
            if float(fn(npos[t][None, :])[0]) <= extra:
                rep.add("obstacle", f"node {t} {npos[t].tolist()} lies in {ob['kind']} obstacle {j} {ob}")

    # ---- trajectory
    if not traj:
        rep.add("trajectory", "trajectory is empty")
        return
    seg = np.array([int(s["segment"]) for s in traj])
    tq = np.array([_vec(s["joints_deg"], 6) for s in traj])
    # SPEC §8.6 blends: `blend: true` marks the samples of the curve that rounds the corner at node
    # segment + 1; they end their segment, and the next segment starts where the blend ends.
    on_blend = np.array([s.get("blend", False) is True for s in traj])
    if on_blend.any() and blend_r <= 0.0:
        rep.add("blend", f"{int(on_blend.sum())} sample(s) marked blend but planner.blend_radius_m is {blend_r}")
    blended_corner = np.zeros(len(nodes), dtype=bool)  # node t is rounded by a blend
    for kseg in range(len(nodes) - 1):
        idx = np.nonzero(seg == kseg)[0]
        fl = on_blend[idx]
        if fl.any():
            first = int(np.argmax(fl))
            if not fl[first:].all() or first == 0:
                rep.add("blend", f"segment {kseg}: blend samples are not one run that ends the segment")
            if kseg == len(nodes) - 2:
                rep.add("blend", "the last segment ends in a blend: the target is not a corner")
            blended_corner[kseg + 1] = True
    if seg[0] != 0 or np.any(np.diff(seg) < 0) or np.any(np.diff(seg) > 1) or seg[-1] != len(nodes) - 2:
        rep.add("trajectory", f"segment indices are not 0..{len(nodes) - 2} in order (got {sorted(set(seg.tolist()))[:12]}...)")
    for kseg in range(len(nodes) - 1):
        idx = np.nonzero(seg == kseg)[0]
        # After a blend the segment starts at the blend's end, the previous segment's last sample.
        if len(idx) < (1 if blended_corner[kseg] else 2):
            rep.add("trajectory", f"segment {kseg} has {len(idx)} sample(s)")
            continue
        if not blended_corner[kseg] and np.max(np.abs(tq[idx[0]] - nq[kseg])) > 1e-9:
            rep.add("trajectory", f"segment {kseg} starts at {tq[idx[0]].tolist()}, node {kseg} has {nq[kseg].tolist()}")
        if not blended_corner[kseg + 1] and np.max(np.abs(tq[idx[-1]] - nq[kseg + 1])) > 1e-9:
            rep.add("trajectory", f"segment {kseg} ends at {tq[idx[-1]].tolist()}, node {kseg + 1} has {nq[kseg + 1].tolist()}")
        dq = np.max(np.abs(np.diff(tq[idx], axis=0)), axis=1)
        lim = float(planner["max_joint_step_deg"]) + STEP_TOL
        for i in np.nonzero(dq > lim)[0]:
            rep.add("jump", f"segment {kseg} samples {i}->{i + 1}: a joint moves {dq[i]:.9g} deg > {lim - STEP_TOL}")
    # Where a blend ends one segment, the next one continues from its last sample: no jump there.
    for i in np.nonzero(np.diff(seg) == 1)[0]:
        if blended_corner[seg[i + 1]] and np.max(np.abs(tq[i + 1] - tq[i])) > float(planner["max_joint_step_deg"]) + STEP_TOL:
            rep.add("jump", f"samples {i}->{i + 1} after the blend at node {seg[i + 1]}: a joint moves more than max_joint_step_deg")

    bad = np.nonzero(np.any(tq < qmin - LIMIT_TOL, axis=1) | np.any(tq > qmax + LIMIT_TOL, axis=1))[0]
    for i in bad:
        rep.add("limits", f"sample {i} (segment {seg[i]}): joints {tq[i].tolist()} outside [{qmin.tolist()}, {qmax.tolist()}]")

    frames = fk_frames(dh, tq, base)
    det = jacobian_det(frames)
    for i in np.nonzero(np.abs(det) <= eps)[0]:
        rep.add("singular", f"sample {i} (segment {seg[i]}): |det J| = {abs(det[i]):.6g} <= {eps}, joints {tq[i].tolist()}")

    segs = capsules(frames, dh, model, k, robot, radii)
    for j, ob in enumerate(obstacles):
        for a, b, link, label, r in segs:
            got = segment_obstacle_distance(a, b, ob)
            if got is None:
                continue
            dist, lim = got[0], r + got[1]
            for i in np.nonzero(dist <= lim + CONTACT_TOL)[0]:
                rep.add(
                    "collision",
                    f"sample {i} (segment {seg[i]}): link {link} {label} is {dist[i]:.9g} m from obstacle {j} "
                    f"{ob} (<= {lim:.6g}), joints {tq[i].tolist()}",
                )

    self_pairs = None
    if planner.get("self_collision") is True:
        exempt = {tuple(p) for p in robot.get("self_collision_exempt") or []}
        labels = [c[3] for c in segs]
        self_pairs = [(x, y) for i, x in enumerate(labels) for y in labels[i + 1 :] if (x, y) not in exempt]
        _check_self(segs, self_pairs, None, rep)
    if dense > 0:
        cartesian = planner.get("interpolation", "cartesian") == "cartesian"
        _check_between(dh, tq, seg, obstacles, model, k, radii, eps, dense, rep, robot, cartesian, self_pairs)

    ee = frames[:, 6] @ tool
    ee_p = ee[:, :3, 3]
    ee_r = ee[:, :3, :3]
    if interp == "cartesian":
        ms = float(planner["motion_step_m"]) + STEP_TOL
        # Blend samples: within the blend radius of their corner node (so within it of the
        # polyline), and no farther apart than motion_step_m from their neighbours.
        for i in np.nonzero(on_blend)[0]:
            corner = npos[seg[i] + 1]
            off = float(np.linalg.norm(ee_p[i] - corner))
            if off > blend_r + POS_TOL:
                rep.add("blend", f"sample {i} (segment {seg[i]}): tool {ee_p[i].round(6).tolist()} is {off:.9g} m from "
                        f"its corner {corner.tolist()}, over blend_radius_m {blend_r}")
        gaps_all = np.linalg.norm(np.diff(ee_p, axis=0), axis=1)
        for i in np.nonzero((on_blend[1:] | on_blend[:-1]) & (gaps_all > ms))[0]:
            rep.add("motion_step", f"samples {i}->{i + 1} at a blend: end-effector moves {gaps_all[i]:.9g} m > {ms - STEP_TOL}")
        for kseg in range(len(nodes) - 1):
            # The straight part of the segment (all of it without blends) lies on its line.
            idx = np.nonzero((seg == kseg) & ~on_blend)[0]
            if len(idx) < 2:
                continue
            p0, p1 = npos[kseg], npos[kseg + 1]
            dev = point_segment_distance(ee_p[idx], p0[None, :], p1[None, :])
            for i in np.nonzero(dev > POS_TOL)[0]:
                rep.add("line", f"segment {kseg} sample {i}: end-effector {ee_p[idx[i]].round(6).tolist()} is {dev[i]:.3g} m off the line {p0.tolist()}->{p1.tolist()}")
            u = p1 - p0
            s = (ee_p[idx] - p0) @ u / (u @ u)
            for i in np.nonzero(np.diff(s) < -1e-9)[0]:
                rep.add("line", f"segment {kseg} samples {i}->{i + 1}: end-effector moves backwards along the line")
            gaps = np.linalg.norm(np.diff(ee_p[idx], axis=0), axis=1)
            for i in np.nonzero(gaps > ms)[0]:
                rep.add("motion_step", f"segment {kseg} samples {i}->{i + 1}: end-effector moves {gaps[i]:.9g} m > {ms - STEP_TOL}")
            # Slerp: every sample's orientation lies on a shortest geodesic between the node rotations,
            # so its angles to both ends add up to the angle between them (SPEC §5.4).
            r0, r1 = fk_r[kseg], fk_r[kseg + 1]
            total = float(rotation_angle(r0, r1))
            sums = rotation_angle(ee_r[idx], r0) + rotation_angle(ee_r[idx], r1)
            for i in np.nonzero(np.abs(sums - total) > ROT_TOL)[0]:
                rep.add("slerp", f"segment {kseg} sample {i}: orientation off the geodesic between its nodes by {math.degrees(sums[i] - total):.6g} deg")
            if total > 1e-9:
                frac = rotation_angle(ee_r[idx], r0) / total
                for i in np.nonzero(np.abs(frac - s) > 1e-6)[0]:
                    rep.add("slerp", f"segment {kseg} sample {i}: orientation fraction {frac[i]:.9g} != position fraction {s[i]:.9g}")

    # ---- posture lattice (SPEC §5.3): neighbouring nodes' rpy triples differ by multiples of the step
    pstep = planner.get("posture_step_deg")
    if pstep:
        for t in range(len(nodes) - 1):
            m = wrap180(nrpy[t] - nrpy[t + 1]) / pstep
            if np.max(np.abs(m - np.round(m))) > 1e-6:
                rep.add("posture", f"nodes {t}->{t + 1}: rpy {nrpy[t].tolist()} vs {nrpy[t + 1].tolist()} differ by no multiple of {pstep} deg")
    if mode == "rpp" and np.max(np.abs(wrap180(nrpy[-1] - _vec(doc["target"]["rpy_deg"], 3)))) > 1e-6:
        rep.add("posture", f"last node rpy_deg {nrpy[-1].tolist()} is not the target's {doc['target']['rpy_deg']} (wrapped)")

    # ---- metrics
    def close(name, got, want, tol=METRIC_TOL):
        got_a, want_a = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
        if got_a.shape != want_a.shape or np.max(np.abs(got_a - want_a), initial=0.0) > tol:
            rep.add("metrics", f"{name} = {got} but the plan gives {np.round(want_a, 9).tolist()}")

    polyline = np.sum(np.linalg.norm(np.diff(npos, axis=0), axis=1))
    if blended_corner.any():
        # Blends cut corners: the tool path is no longer than the polyline and no shorter than the
        # chords between its samples (a polyline inscribed in a curve is never longer than it).
        ee_chords = float(np.sum(np.linalg.norm(np.diff(ee_p, axis=0), axis=1)))
        if not (ee_chords - METRIC_TOL <= metrics["path_length_m"] <= polyline + METRIC_TOL):
            rep.add("metrics", f"path_length_m {metrics['path_length_m']} of a blended path is not between its chords "
                    f"{ee_chords:.9g} and the polyline {polyline:.9g}")
    else:
        close("path_length_m", metrics["path_length_m"], polyline)
    bm = metrics.get("blends")
    if blend_r > 0.0:
        if not isinstance(bm, dict):
            rep.add("blend", "planner.blend_radius_m > 0 but metrics.blends is missing")
        else:
            if bm.get("corners") != len(nodes) - 2 or bm.get("blended", 0) + bm.get("sharp", 0) != len(nodes) - 2:
                rep.add("blend", f"metrics.blends {bm} does not count the {len(nodes) - 2} corners")
            if bm.get("blended") != int(blended_corner.sum()):
                rep.add("blend", f"metrics.blends.blended {bm.get('blended')} but {int(blended_corner.sum())} corners have blend samples")
    elif bm is not None:
        rep.add("blend", f"metrics.blends {bm} without planner.blend_radius_m")
    if metrics["nodes"] != len(nodes):
        rep.add("metrics", f"nodes = {metrics['nodes']} but the plan has {len(nodes)}")
    rng = tq.max(axis=0) - tq.min(axis=0)
    close("joint_range_deg", metrics["joint_range_deg"], rng)
    close("mean_range_joints_1_3_deg", metrics["mean_range_joints_1_3_deg"], rng[:3].mean())
    close("joint_travel_deg", metrics["joint_travel_deg"], np.abs(np.diff(tq, axis=0)).sum(axis=0))
    close("weighted_joint_motion_deg", metrics["weighted_joint_motion_deg"], (np.abs(np.diff(nq, axis=0)) @ weights).sum())
    close("posture_change_deg", metrics["posture_change_deg"], np.degrees(rotation_angle(rpy_r[:-1], rpy_r[1:])))
    tpe = metrics["target_pose_error"]
    close("target_pose_error.position_m", tpe["position_m"], np.linalg.norm(fk_p[-1] - target))
    close("target_pose_error.rotation_deg", tpe["rotation_deg"], math.degrees(float(rotation_angle(fk_r[-1], target_r))))
    if mode == "rpp" and (tpe["position_m"] > POS_TOL or tpe["rotation_deg"] > 1e-4):
        rep.add("metrics", f"rpp mode: target_pose_error {tpe} is not ~0")
    if not (isinstance(metrics.get("alternations"), int) and metrics["alternations"] >= 0):
        rep.add("metrics", f"alternations {metrics.get('alternations')!r} is not a non-negative integer")
    ph1 = metrics.get("phase1") or {}
    opt = ph1.get("optimal_length_m")
    # Shortcuts leave the lattice and blends cut corners: both may beat the lattice optimum.
    cut = smoothed or bool(blended_corner.any())
    if isinstance(opt, (int, float)) and metrics["path_length_m"] < opt - 1e-9 and not cut:
        rep.add("metrics", f"path_length_m {metrics['path_length_m']} is shorter than the optimum {opt}")
    ms_ = ph1.get("min_steps")
    if isinstance(ms_, int) and len(nodes) - 1 < ms_ and not smoothed:
        rep.add("metrics", f"{len(nodes) - 1} moves is fewer than min_steps {ms_}")

    sm = metrics.get("smoothing")
    if smoothed:
        if not isinstance(sm, dict):
            rep.add("smoothing", "planner.smoothing is set but metrics.smoothing is missing")
        else:
            if sm["nodes_before"] < len(nodes):
                rep.add("smoothing", f"{len(nodes)} nodes after smoothing, {sm['nodes_before']} before: a shortcut only removes nodes")
            if metrics["path_length_m"] > sm["path_length_m_before"] + 1e-9:
                rep.add("smoothing", f"path_length_m {metrics['path_length_m']} > {sm['path_length_m_before']} before smoothing")
            if metrics["weighted_joint_motion_deg"] > sm["weighted_joint_motion_deg_before"] + METRIC_TOL:
                rep.add("smoothing", f"weighted_joint_motion_deg {metrics['weighted_joint_motion_deg']} > {sm['weighted_joint_motion_deg_before']} before")
    _check_timing(doc, tq, rep)


#: TOTG's blend deviation δ in joint space (radians, `TIMING_MAX_DEVIATION` of the core, SPEC
#: §8.6): the timed path passes within δ of each sample, so a finite difference of two samples can
#: exceed the true mean velocity by at most 2δ/Δt.
TIMING_DEVIATION_RAD = 1e-4
#: Relative slack of the limits (the module's ratios are ≤ 1 up to rounding).
TIMING_REL_TOL = 1e-6


def _check_timing(doc: dict, tq: np.ndarray, rep: _Report):
    """SPEC §8.6: `t_s` per sample from 0, non-decreasing, to `duration_s`; every joint's finite-
    difference velocity within its limit; at rest at both ends (the first and last interval no
    longer than accelerating from rest at the joint's limit allows); the ratio metrics ≤ 1."""
    robot, metrics, traj = doc["robot"], doc["metrics"], doc["trajectory"]
    if "max_velocity_deg_s" not in robot or "max_acceleration_deg_s2" not in robot:
        rep.add("timing", "robot.max_velocity_deg_s / max_acceleration_deg_s2 missing")
        return
    vmax = np.radians(_vec(robot["max_velocity_deg_s"], 6))
    amax = np.radians(_vec(robot["max_acceleration_deg_s2"], 6))
    if any("t_s" not in s for s in traj):
        rep.add("timing", "a trajectory sample has no t_s")
        return
    t = np.array([float(s["t_s"]) for s in traj])
    if not np.all(np.isfinite(t)):
        rep.add("timing", "t_s is not finite")
        return
    if t[0] != 0.0:
        rep.add("timing", f"t_s starts at {t[0]}, not 0")
    for i in np.nonzero(np.diff(t) < 0)[0]:
        rep.add("timing", f"t_s decreases from sample {i} ({t[i]}) to {i + 1} ({t[i + 1]})")
    dur = metrics.get("duration_s")
    if not isinstance(dur, (int, float)) or abs(t[-1] - dur) > 1e-9:
        rep.add("timing", f"duration_s {dur} is not the last sample's t_s {t[-1]}")
    for key in ("max_velocity_ratio", "max_acceleration_ratio"):
        r = metrics.get(key)
        if not isinstance(r, (int, float)) or not (0.0 <= r <= 1.0 + TIMING_REL_TOL):
            rep.add("timing", f"{key} = {r!r} is not in [0, 1]")
    q = np.radians(tq)
    dq = np.abs(np.diff(q, axis=0))
    dt = np.diff(t)
    slack = 2.0 * TIMING_DEVIATION_RAD
    over = dq > vmax[None, :] * dt[:, None] * (1.0 + TIMING_REL_TOL) + slack
    for i, j in zip(*np.nonzero(over)):
        rep.add("velocity", f"samples {i}->{i + 1}: joint {j + 1} moves {dq[i, j]:.6g} rad in {dt[i]:.6g} s, "
                f"over {vmax[j]:.6g} rad/s")
    # From rest, |Δq_j| ≤ amax_j Δt²/2 over the first interval (and symmetrically the last).
    for i in sorted({0, len(dt) - 1}):
        lim = 0.5 * amax * dt[i] ** 2 * (1.0 + TIMING_REL_TOL) + slack
        for j in np.nonzero(dq[i] > lim)[0] if len(dt) else []:
            rep.add("rest", f"interval {i}: joint {j + 1} moves {dq[i, j]:.6g} rad in {dt[i]:.6g} s, more than from rest "
                    f"at {amax[j]:.6g} rad/s^2")


def _segment_pair_distance(a1, b1, a2, b2, n: int = 41) -> np.ndarray:
    """Distance between segments a1-b1 and a2-b2 (arrays over configurations), from `n` points on
    each: an upper bound of the true distance, within (|b1-a1| + |b2-a2|) / (2 (n-1))."""
    t = np.linspace(0.0, 1.0, n)
    p = a1[:, None, :] + (b1 - a1)[:, None, :] * t[None, :, None]
    r = a2[:, None, :] + (b2 - a2)[:, None, :] * t[None, :, None]
    d = np.linalg.norm(p[:, :, None, :] - r[:, None, :, :], axis=3)
    return d.min(axis=(1, 2))


def _check_self(caps, pairs, owner, rep):
    """SPEC §8.5: the plan's non-exempt capsule pairs (of `caps`, see `capsules`) do not touch (at
    samples, or at dense points when `owner` maps each configuration to its interval)."""
    segs = {c[3]: c for c in caps}
    for x, y in pairs:
        (a1, b1, _, _, r1), (a2, b2, _, _, r2) = segs[x], segs[y]
        d = _segment_pair_distance(a1, b1, a2, b2)
        lim = r1 + r2
        for i in np.unique(np.nonzero(d <= lim)[0] if owner is None else owner[d <= lim]):
            where = f"sample {i}" if owner is None else f"between samples {i} and {i + 1}"
            rep.add("self_collision", f"{where}: {x} and {y} touch (distance {d.min():.6g} <= {lim:.6g})")


def _check_between(dh, tq, seg, obstacles, model, k, radii, eps, dense, rep, robot=None, cartesian=True, self_pairs=None):
    """Collision, self-contact and singularity at `dense` joint-linear points inside each sample
    interval; a sign change of det J between samples only for Cartesian motion (SPEC §8.5: it
    crosses a singular configuration; a joint-space move may pass one)."""
    robot = robot or {}
    base = frame_matrix(robot.get("base"))
    same = np.nonzero(seg[1:] == seg[:-1])[0]
    if len(same) == 0:
        return
    det_s = jacobian_det(fk_frames(dh, tq, base))
    for i in same[np.sign(det_s[same]) != np.sign(det_s[same + 1])] if cartesian else []:
        rep.add(
            "between_samples",
            f"det J changes sign between samples {i} and {i + 1} (segment {seg[i]}): {det_s[i]:.6g} -> "
            f"{det_s[i + 1]:.6g}, joints {tq[i].tolist()} -> {tq[i + 1].tolist()}",
        )
    f = np.linspace(0.0, 1.0, dense + 2)[1:-1]
    q = (tq[same, None, :] * (1 - f)[None, :, None] + tq[same + 1, None, :] * f[None, :, None]).reshape(-1, 6)
    owner = np.repeat(same, dense)
    frames = fk_frames(dh, q, base)
    det = np.abs(jacobian_det(frames))
    for i in np.unique(owner[det <= eps]) if cartesian else []:
        rep.add("between_samples", f"singular between samples {i} and {i + 1} (segment {seg[i]})")
    caps = capsules(frames, dh, model, k, robot, radii)
    if self_pairs:
        _check_self(caps, self_pairs, owner, rep)
    for j, ob in enumerate(obstacles):
        for a, b, link, label, r in caps:
            got = segment_obstacle_distance(a, b, ob)
            if got is None:
                continue
            dist, lim = got[0], r + got[1]
            hit = dist <= lim + CONTACT_TOL
            for i in np.unique(owner[hit]):
                sel = hit & (owner == i)
                rep.add(
                    "between_samples",
                    f"link {link} {label} hits obstacle {j} {ob} between samples {i} and {i + 1} (segment {seg[i]}): "
                    f"distance {dist[sel].min():.6g} <= {lim:.6g}",
                )


def _jacobian(frames: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """Geometric Jacobian (world frame, at points `p`, default the frame-6 origin), shape (N, 6, 6),
    columns per joint."""
    p = frames[:, 6, :3, 3] if p is None else p
    z = frames[:, 1:7, :3, 2]
    o = frames[:, 1:7, :3, 3]
    return np.concatenate([np.cross(z, p[:, None, :] - o), z], axis=2).transpose(0, 2, 1)


def _rot_log(r: np.ndarray) -> np.ndarray:
    """Rotation vectors of rotations (N, 3, 3) (stable enough away from 180°, which is all DLS needs)."""
    w = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], 1) / 2.0
    s = np.linalg.norm(w, axis=1)
    c = (np.trace(r, axis1=1, axis2=2) - 1.0) / 2.0
    ang = np.arctan2(s, c)
    scale = np.where(s > 1e-12, ang / np.where(s > 1e-12, s, 1.0), 1.0)
    return w * scale[:, None]


def find_valid_configuration(doc: dict, position, rpy_deg, seeds: int = 400, rng_seed: int = 0):
    """A configuration reaching the pose `position`/`rpy_deg` that is within limits, non-singular and
    collision-free for the plan's robot and obstacles, found by damped least squares from random
    starts (independent of rpp's closed-form IK), or None. Used to audit `target_infeasible`."""
    robot = doc["robot"]
    dh = dh_table(robot)
    qmin = np.array([r["min_deg"] for r in robot["dh"]], dtype=float)
    qmax = np.array([r["max_deg"] for r in robot["dh"]], dtype=float)
    radii = _vec(robot.get("link_radii") or [robot["link_radius"]] * 6, 6)
    base = frame_matrix(robot.get("base"))
    tool = frame_matrix(robot.get("tool"))
    goal_p = _vec(position, 3)
    goal_r = rpy_matrix(_vec(rpy_deg, 3))
    rng = np.random.default_rng(rng_seed)
    q = np.radians(rng.uniform(np.maximum(qmin, -180), np.minimum(qmax, 180), (seeds, 6)))
    for it in range(300):
        f = fk_frames(dh, np.degrees(q), base)
        ee = f[:, 6] @ tool
        e = np.concatenate([goal_p - ee[:, :3, 3], _rot_log(goal_r @ np.transpose(ee[:, :3, :3], (0, 2, 1)))], 1)
        j = _jacobian(f, ee[:, :3, 3])
        lam2 = 1e-4 if it < 250 else 1e-10
        dq = np.einsum("nji,nj->ni", j, np.linalg.solve(j @ j.transpose(0, 2, 1) + lam2 * np.eye(6), e[:, :, None])[:, :, 0])
        n = np.linalg.norm(dq, axis=1, keepdims=True)
        q = q + dq * np.minimum(1.0, 0.5 / np.maximum(n, 1e-300))
    f = fk_frames(dh, np.degrees(q), base)
    ee = f[:, 6] @ tool
    ok = (np.linalg.norm(ee[:, :3, 3] - goal_p, axis=1) < 1e-9) & (rotation_angle(ee[:, :3, :3], goal_r) < 1e-9)
    qd = np.degrees(q)
    # the 2π-equivalent nearest the middle of each joint's range
    mid = (qmin + qmax) / 2.0
    qd = qd - 360.0 * np.round((qd - mid) / 360.0)
    ok &= np.all((qd >= qmin) & (qd <= qmax), axis=1)
    ok &= np.abs(jacobian_det(f)) > float(robot["singularity_eps"])
    for ob in doc.get("obstacles", []):
        kf = float(robot.get("safety_factor", 1.0))
        for a, b, link, _, r in capsules(f, dh, robot.get("collision_model", "full"), kf, robot, radii):
            got = segment_obstacle_distance(a, b, ob)
            if got is not None:
                ok &= got[0] > r + got[1]
    hits = np.nonzero(ok)[0]
    return qd[hits[0]] if len(hits) else None


def check_file(path: str | Path) -> list[str]:
    """Violations of the plan stored at `path`."""
    return check_plan(json.loads(Path(path).read_text()))


def main(argv: list[str]) -> int:
    if not argv:
        print("usage: python tests/plan_checker.py PLAN.json [PLAN.json ...]", file=sys.stderr)
        return 2
    failed = False
    for p in argv:
        try:
            v = check_file(p)
        except (OSError, json.JSONDecodeError) as e:
            print(f"{p}: cannot read: {e}", file=sys.stderr)
            return 2
        for line in v:
            print(f"{p}: {line}")
        if not v:
            print(f"{p}: ok")
        failed |= bool(v)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
