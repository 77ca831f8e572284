"""rpp against the peers a user would pick instead, in one run on one machine (issue 17).

Run from the repository root after `pip install ".[peers]"` (the peers are optional):

    python benchmarks/peers.py [--runs 20] [--quick] [--threads 2] [--markdown]

What is compared (each figure is the median over `--runs` runs; ratio = rpp / peer, below 1 means
rpp is faster):

- **IK** — all solutions of a batch of reachable poses: `Robot.ik_batch` against EAIK's
  `IK_batched` (`eaik` on PyPI) on the paper arm (`paper-6dof`, SPEC Table 1) and the UR5, both
  given the same standard-DH table (rpp's modified DH regrouped) and the same poses; time per pose.
  rpp returns the solutions within the joint limits, EAIK every branch (mean counts are printed).
- **collision** — one full configuration of the arm (rpp's capsules, SPEC §4) against the 14 spheres
  of obstacle set 1 (`scenes/exp1.toml`, the collision benchmark's scene): rpp's `Scene.collides`
  on a batch and one call at a time, both forward kinematics included, against coal (`coal`)
  narrowphase (`coal.collide` capsule by capsule, sphere by sphere, stopping at the first contact)
  and coal's broadphase (a `DynamicAABBTreeCollisionManager` of the spheres, one query per
  capsule). coal is given the capsule poses, computed beforehand and not timed. The colliding
  fractions of both are printed: they must agree.
- **planning** — rpp end to end (`rpp.plan`, A*, Cartesian start position to an exact target pose,
  posture selection, IK, motion checks) against OMPL (`ompl`) RRTConnect in joint space from rpp's
  own first to last configuration of the same plan, with rpp's `Scene.collides` as validity checker
  (motion resolution: the scene's `max_joint_step_deg`) on exp1, exp3 and the cell scenes
  (`scenes/cells/`). OMPL's time is `solve` (no path simplification).

A peer that is not installed is skipped with the reason (its ImportError); with no peer at all the
script still measures rpp. `--quick` (3 runs, small batches, exp1 and exp3 only) is for tests.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import rpp

try:
    import tomllib
except ImportError:  # Python 3.10: the scene's motion step is read as the default
    tomllib = None  # type: ignore[assignment]

ROOT = Path(__file__).resolve().parent.parent
PEERS = ("eaik", "coal", "ompl")
PLAN_SCENES = ["exp1.toml", "exp3.toml", "cells/table.toml", "cells/shelf.toml"]
QUICK_SCENES = ["exp1.toml", "exp3.toml"]


def load_peer(name: str, skipped: dict[str, str]) -> Any | None:
    """The peer's module, or None with the reason recorded in `skipped`."""
    try:
        if name == "ompl":
            mod = importlib.import_module("ompl")
            importlib.import_module("ompl.base")
            importlib.import_module("ompl.geometric")
            importlib.import_module("ompl.util")
            return mod
        if name == "eaik":
            importlib.import_module("eaik")
            return importlib.import_module("eaik.IK_DH")
        return importlib.import_module(name)
    except ImportError as e:  # also ModuleNotFoundError
        skipped[name] = f"{type(e).__name__}: {e}"
        return None


def version(dist: str) -> str:
    """The installed version of distribution `dist` ("" when unknown)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return ""


def median_time(runs: int, f: Callable[[], object]) -> float:
    """Median wall time (s) of `runs` calls of `f`, after one warm-up call."""
    f()
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def fmt_time(s: float) -> str:
    if s < 1e-6:
        return f"{s * 1e9:.0f} ns"
    if s < 1e-3:
        return f"{s * 1e6:.2f} µs"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


class Table:
    """Rows of (what, rpp, peer, peer figure, ratio, note), printed as Markdown at the end."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, str, str, str, str, str]] = []

    def add(self, what: str, rpp_s: float | None, peer: str, peer_s: float | None, note: str = "") -> None:
        ratio = f"{rpp_s / peer_s:.3g}" if rpp_s is not None and peer_s else "—"
        self.rows.append(
            (what, fmt_time(rpp_s) if rpp_s is not None else "—", peer, fmt_time(peer_s) if peer_s else "—", ratio, note)
        )
        print(f"  {what}: rpp {self.rows[-1][1]}, {peer} {self.rows[-1][3]}, rpp/peer {ratio}  {note}", flush=True)

    def markdown(self) -> str:
        head = "| what | rpp | peer | peer time | rpp / peer | note |\n|---|---|---|---|---|---|\n"
        return head + "".join(f"| {' | '.join(r)} |\n" for r in self.rows)


def standard_dh(robot: rpp.Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rpp's modified DH (alpha_{i-1}, a_{i-1}, d_i) regrouped as standard DH (alpha_i, a_i, d_i).

    Exact when joint 1's `alpha` and `a` are 0 and every offset is 0 (the paper arm and the UR5): the
    product `RotX(α_{i-1}) TransX(a_{i-1}) RotZ(θ_i) TransZ(d_i)` regroups into `RotZ(θ_i) TransZ(d_i)
    TransX(a_i) RotX(α_i)` with the next row's alpha and a, and a last row of zeros.
    """
    dh = robot.dh
    assert all(r["offset_deg"] == 0 for r in dh), "joint offsets are not regrouped"
    alpha = np.deg2rad([r["alpha_deg"] for r in dh])
    a = np.array([r["a"] for r in dh], dtype=float)
    d = np.array([r["d"] for r in dh], dtype=float)
    assert alpha[0] == 0 and a[0] == 0, "joint 1 must have alpha = a = 0 for the regrouping"
    return np.r_[alpha[1:], 0.0], np.r_[a[1:], 0.0], d


def joint_limits_deg(robot: rpp.Robot) -> np.ndarray:
    return np.array([[r["min_deg"], r["max_deg"]] for r in robot.dh], dtype=float)


def bench_ik(args: argparse.Namespace, eaik: Any | None, table: Table, rng: np.random.Generator) -> None:
    print("IK (all solutions, batch):", flush=True)
    for name in ("paper-6dof", "ur5"):
        robot = rpp.Robot.preset(name)
        lim = joint_limits_deg(robot)
        qs = rng.uniform(lim[:, 0], lim[:, 1], size=(args.n_ik, 6))
        poses = np.ascontiguousarray(robot.fk(qs))
        n = len(poses)
        t_rpp = median_time(args.runs, lambda: robot.ik_batch(poses)) / n
        _, counts = robot.ik_batch(poses)
        if eaik is None:
            table.add(f"IK {name}, per pose", t_rpp, "EAIK", None, "skipped")
            continue
        alpha, a, d = standard_dh(robot)
        peer = eaik.DhRobot(alpha, a, d)
        fk_err = max(np.abs(peer.fwdKin(np.deg2rad(q)) - robot.fk(q)).max() for q in qs[:50])
        assert fk_err < 1e-9, f"EAIK's FK of the regrouped DH table differs from rpp's by {fk_err}"
        pose_list = [p for p in poses]  # EAIK's IK_batched splits an array into this list itself
        t_peer = median_time(args.runs, lambda: peer.IK_batched(pose_list, args.threads)) / n
        sols = peer.IK_batched(pose_list[:1000], args.threads)
        peer_count = np.mean([s.num_solutions() - int(np.sum(s.is_LS)) for s in sols])
        table.add(
            f"IK {name}, per pose",
            t_rpp,
            f"EAIK {version('eaik')}".strip(),
            t_peer,
            f"{n} poses, {args.threads} threads; mean solutions rpp {counts.mean():.2f} (in limits), "
            f"EAIK {peer_count:.2f} (exact, any angle); family {peer.getKinematicFamily()}",
        )


def capsule_transform(coal: Any, a: np.ndarray, b: np.ndarray) -> Any:
    """coal's pose of a capsule (axis = local z, centred) around segment a-b."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length if length > 0 else np.array([0.0, 0.0, 1.0])
    # Rotation taking e_z onto z (Rodrigues; the antiparallel case turns about x).
    v = np.cross([0.0, 0.0, 1.0], z)
    c = float(z[2])
    if c < -1 + 1e-12:
        rot = np.diag([1.0, -1.0, -1.0])
    else:
        vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
        rot = np.eye(3) + vx + vx @ vx / (1 + c)
    return coal.Transform3s(rot, (a + b) / 2.0)


def bench_collision(args: argparse.Namespace, coal: Any | None, table: Table, rng: np.random.Generator) -> None:
    print("Collision (one configuration, 14 spheres, exp1):", flush=True)
    scene = rpp.Scene.from_toml(ROOT / "scenes" / "exp1.toml")
    assert scene.n_obstacles == 14
    robot = scene.robot
    lim = joint_limits_deg(robot)
    qs = rng.uniform(lim[:, 0], lim[:, 1], size=(args.n_col, 6))
    t_batch = median_time(args.runs, lambda: scene.collides(qs)) / len(qs)
    hits = scene.collides(qs)
    few = qs[: args.n_coal]
    t_single = median_time(args.runs, lambda: [scene.collides(q) for q in few]) / len(few)
    if coal is None:
        table.add("collision, per configuration (batch)", t_batch, "coal", None, "skipped")
        table.add("collision, per configuration (one call)", t_single, "coal", None, "skipped")
        return
    caps = robot.capsules(few)  # (N, k, 3) ends; the scene's model: full, safety factor 1
    radius = np.asarray(caps["radius"], dtype=float).reshape(-1)[: caps["a"].shape[1]]
    geoms = [coal.Capsule(float(r), float(np.linalg.norm(caps["b"][0, k] - caps["a"][0, k])))
             for k, r in enumerate(radius)]
    # Capsule lengths are fixed by the arm, so one geometry per link serves every configuration.
    tfs = [[capsule_transform(coal, caps["a"][i, k], caps["b"][i, k]) for k in range(len(geoms))]
           for i in range(len(few))]
    centers = [[0, 2, -5], [0, 2, -4], [0, 2, -3], [0, 2, -2], [0, 2, -1], [0, 2, 0], [0, 2, 1], [0, 2, 2],
               [0, 2, 3], [0, 3, -5], [0, 3, -4], [0, 3, -3], [0, 3, -2], [0, 3, -1]]
    sphere = coal.Sphere(0.3)
    sphere_tfs = [coal.Transform3s(np.eye(3), np.array(c, dtype=float)) for c in centers]
    req = coal.CollisionRequest()

    def narrow() -> list[bool]:
        out = []
        for tf in tfs:
            hit = False
            for g, t in zip(geoms, tf):
                for st in sphere_tfs:
                    res = coal.CollisionResult()
                    if coal.collide(g, t, sphere, st, req, res):
                        hit = True
                        break
                if hit:
                    break
            out.append(hit)
        return out

    mgr = coal.DynamicAABBTreeCollisionManager()
    spheres = [coal.CollisionObject(sphere, st) for st in sphere_tfs]
    for o in spheres:
        mgr.registerObject(o)
    mgr.setup()
    links = [coal.CollisionObject(g, coal.Transform3s()) for g in geoms]

    def broad() -> list[bool]:
        out = []
        for tf in tfs:
            hit = False
            for obj, t in zip(links, tf):
                obj.setTransform(t)
                obj.computeAABB()
                cb = coal.CollisionCallBackDefault()
                mgr.collide(obj, cb)
                if cb.data.result.isCollision():
                    hit = True
                    break
            out.append(hit)
        return out

    agree_n = np.mean(np.array(narrow()) == hits[: len(few)])
    agree_b = np.mean(np.array(broad()) == hits[: len(few)])
    t_narrow = median_time(args.runs, narrow) / len(few)
    t_broad = median_time(args.runs, broad) / len(few)
    ver = version("coal")
    note = (f"{len(qs)} configurations batch, {len(few)} one by one; {hits.mean() * 100:.1f}% colliding; "
            f"coal agrees on {agree_n * 100:.1f}% (narrow), {agree_b * 100:.1f}% (broad); coal without FK")
    table.add("collision, per configuration (rpp batch vs coal narrowphase)", t_batch, f"coal {ver}", t_narrow, note)
    table.add("collision, per configuration (rpp batch vs coal broadphase)", t_batch, f"coal {ver}", t_broad, "")
    table.add("collision, per configuration (rpp one call vs coal narrowphase)", t_single, f"coal {ver}", t_narrow,
              "both from a Python loop")


def bench_plan(args: argparse.Namespace, ompl: Any | None, table: Table) -> None:
    print("Planning (end to end, A*):", flush=True)
    if ompl is not None:
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        ou.setLogLevel(ou.LogLevel.LOG_WARN)
        ou.RNG.setSeed(1)
    for rel in args.scenes:
        scene = rpp.Scene.from_toml(ROOT / "scenes" / rel, search="astar")
        plan = rpp.plan(scene, threads=args.threads)
        t_rpp = median_time(args.runs, lambda: rpp.plan(scene, threads=args.threads))
        if ompl is None:
            table.add(f"plan {scene.name}", t_rpp, "OMPL RRTConnect", None, "skipped")
            continue
        robot = scene.robot
        lim = joint_limits_deg(robot)
        q_start, q_goal = plan.joints[0], plan.joints[-1]
        space = ob.RealVectorStateSpace(6)
        bounds = ob.RealVectorBounds(6)
        for i in range(6):
            bounds.setLow(i, float(lim[i, 0]))
            bounds.setHigh(i, float(lim[i, 1]))
        space.setBounds(bounds)
        ss = og.SimpleSetup(space)
        collides = scene.collides

        checks = [0]

        def valid(s: Any) -> bool:
            checks[0] += 1
            return not collides([s[0], s[1], s[2], s[3], s[4], s[5]])

        ss.setStateValidityChecker(valid)
        planner = tomllib.loads(scene.to_toml()).get("planner", {}) if tomllib else {}
        step = float(planner.get("max_joint_step_deg", 10.0))
        si = ss.getSpaceInformation()
        si.setStateValidityCheckingResolution(step / space.getMaximumExtent())
        st, gl = space.allocState(), space.allocState()
        for i in range(6):
            st[i] = float(q_start[i])
            gl[i] = float(q_goal[i])
        ss.setStartAndGoalStates(st, gl)
        ss.setPlanner(og.RRTConnect(si))
        solved, times, counts = 0, [], []
        for _ in range(args.runs):
            ss.clear()
            checks[0] = 0
            t0 = time.perf_counter()
            ok = ss.solve(args.ompl_timeout)
            times.append(time.perf_counter() - t0)
            counts.append(checks[0])
            solved += bool(ok) and ss.haveExactSolutionPath()
        t_peer = statistics.median(times)
        table.add(
            f"plan {scene.name}",
            t_rpp,
            f"OMPL {version('ompl')} RRTConnect",
            t_peer,
            f"rpp: {len(plan.nodes)} nodes, exact target pose; OMPL: joint-space goal given, "
            f"solved {solved}/{args.runs} within {args.ompl_timeout} s, median {statistics.median(counts):.0f} "
            "validity checks",
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=20, help="runs per median (>= 20 for the README)")
    ap.add_argument("--threads", type=int, default=2, help="threads for the batch calls and planning")
    ap.add_argument("--n-ik", type=int, default=20_000, help="poses per IK batch")
    ap.add_argument("--n-col", type=int, default=200_000, help="configurations per rpp collision batch")
    ap.add_argument("--n-coal", type=int, default=2_000, help="configurations per one-by-one loop")
    ap.add_argument("--ompl-timeout", type=float, default=10.0, help="seconds per OMPL solve")
    ap.add_argument("--skip", default="", help="comma-separated peers not to load (eaik, coal, ompl)")
    ap.add_argument("--quick", action="store_true", help="3 runs, small batches, exp1 and exp3 (for tests)")
    args = ap.parse_args()
    args.scenes = PLAN_SCENES
    if args.quick:
        args.runs, args.n_ik, args.n_col, args.n_coal, args.ompl_timeout = 3, 500, 2000, 100, 2.0
        args.scenes = QUICK_SCENES

    skipped: dict[str, str] = {}
    wanted = {s.strip() for s in args.skip.split(",") if s.strip()}
    mods: dict[str, Any | None] = {}
    for name in PEERS:
        if name in wanted:
            skipped[name] = "--skip"
            mods[name] = None
        else:
            mods[name] = load_peer(name, skipped)
    print(f"rpp {rpp.__version__}, Python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
          f"{args.runs} runs per median, {args.threads} threads")
    for name in PEERS:
        print(f"  {name}: " + (f"skipped ({skipped[name]})" if name in skipped else "loaded"))
    rng = np.random.default_rng(1)
    table = Table()
    bench_ik(args, mods["eaik"], table, rng)
    bench_collision(args, mods["coal"], table, rng)
    bench_plan(args, mods["ompl"], table)
    print()
    print(table.markdown(), end="")
    sys.stdout.flush()
    if mods["ompl"] is not None:
        # OMPL's nanobind module reports leaked references at interpreter exit; nothing is left to do.
        os._exit(0)


if __name__ == "__main__":
    main()
