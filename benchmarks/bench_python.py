"""Throughput of the Python binding: batch IK, batch collision, single-call latency.

Run from the repository root after `pip install .` (or `maturin develop --release`):

    python benchmarks/bench_python.py [--n-ik 200000] [--n-col 1000000] [--repeat 5]

Targets: batch IK > 2 million poses/s; batch collision > 10 million configurations/s against the
14 spheres of obstacle set 1 (scenes/exp1.toml). Each figure is the best of `--repeat` runs; batch
lines also give the CPU time per item summed over threads (the wall figure is at most
`CPUs / cpu time`, less when other processes share the cores).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

import rpp

ROOT = Path(__file__).resolve().parent.parent
LIMITS = np.array([[-180, 180], [-160, 160], [-160, 160], [-180, 180], [-180, 180], [-360, 360]], dtype=float)


CPU = {}


def best_of(repeat: int, f) -> float:
    """Best wall time of `repeat` runs; the best CPU time (all threads) goes to `CPU["last"]`.

    On a shared machine the wall figure depends on what else runs; CPU time per item does not
    (much), so the batch lines print both.
    """
    times, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        f()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    CPU["last"] = min(cpu)
    return min(times)


def cpu_ns(n: int) -> str:
    return f"cpu {CPU['last'] / n * 1e9:6.0f} ns/item"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n-ik", type=int, default=200_000)
    ap.add_argument("--n-col", type=int, default=1_000_000)
    ap.add_argument("--n-single", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    robot = rpp.Robot.preset("paper-6dof")
    scene = rpp.Scene.from_toml(ROOT / "scenes" / "exp1.toml")
    assert scene.n_obstacles == 14

    print(f"rpp {rpp.__version__}, {os.cpu_count()} CPUs")
    qs = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(args.n_ik, 6))
    poses = robot.fk(qs)
    t = best_of(args.repeat, lambda: robot.ik_batch(poses))
    _, counts = robot.ik_batch(poses)
    print(f"ik_batch:   {args.n_ik / t / 1e6:8.2f} M poses/s   ({args.n_ik} poses, {t * 1e3:.1f} ms, "
          f"mean {counts.mean():.2f} solutions/pose, {cpu_ns(args.n_ik)})   target > 2 M/s")

    t = best_of(args.repeat, lambda: robot.fk(qs))
    print(f"fk (batch): {args.n_ik / t / 1e6:8.2f} M configs/s ({cpu_ns(args.n_ik)})")

    cq = rng.uniform(LIMITS[:, 0], LIMITS[:, 1], size=(args.n_col, 6))
    t = best_of(args.repeat, lambda: scene.collides(cq))
    hits = scene.collides(cq)
    cpu = cpu_ns(args.n_col)
    print(f"collides:   {args.n_col / t / 1e6:8.2f} M configs/s ({args.n_col} configs, {t * 1e3:.1f} ms, "
          f"{hits.mean() * 100:.1f}% colliding, {cpu})   target > 10 M/s")
    t = best_of(args.repeat, lambda: scene.clearance(cq))
    print(f"clearance:  {args.n_col / t / 1e6:8.2f} M configs/s ({cpu_ns(args.n_col)})")

    n = args.n_single
    q0, t0 = qs[0], poses[0]
    for name, f in [
        ("fk(q)", lambda: robot.fk(q0)),
        ("ik(T)", lambda: robot.ik(t0)),
        ("jacobian(q)", lambda: robot.jacobian(q0)),
        ("collides(q)", lambda: scene.collides(q0)),
    ]:
        t = best_of(args.repeat, lambda: [f() for _ in range(n)])
        print(f"latency {name:12s} {t / n * 1e6:7.2f} µs/call")

    # A whole plan from Python against the core's own clock for it (`metrics.total_time_s`): what
    # the binding adds (a wait that polled every 20 ms rounded each plan up to a multiple of it).
    plan_scene = rpp.Scene.from_toml(ROOT / "scenes" / "exp1.toml", search="astar")
    walls, cores = [], []
    for _ in range(max(args.repeat, 10)):
        t0 = time.perf_counter()
        p = rpp.plan(plan_scene)
        walls.append(time.perf_counter() - t0)
        cores.append(p.metrics["total_time_s"])
    wall, core = statistics.median(walls), statistics.median(cores)
    print(f"plan exp1 (A*): {wall * 1e3:6.2f} ms from Python, {core * 1e3:6.2f} ms in the core "
          f"(binding adds {(wall - core) * 1e3:.2f} ms)")


if __name__ == "__main__":
    main()
