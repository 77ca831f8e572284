"""Many scenes at once (SPEC §8.7): plans per second, serial against 2 jobs, and the Ray overhead.

Run from the repository root after `pip install ".[ray]"` (or `maturin develop --release` and
`pip install ray`):

    python benchmarks/bench_many.py [--count 200] [--seed 1] [--robot paper-6dof] [--batch-size 16]

Plans `--count` scenes of `rpp.generate` with `rpp.plan_many` on 1 thread and on 2 (target: ≥ 1.8×
on two free cores), then through `rpp.distributed.plan_many` on a local Ray with 2 CPUs (one
thread per task), and prints plans per second and Ray's overhead (its wall time over
`plan_many`'s on 2 threads; Ray's start-up is timed apart). Not a test: the figures depend on what
else runs on the machine, so each line gives the CPU time of this process too (Ray's workers are
other processes).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import rpp
import rpp.distributed


def timed(f):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f()
    return out, time.perf_counter() - t0, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--robot", default="paper-6dof")
    ap.add_argument("--batch-size", type=int, default=16)
    ap.add_argument("--no-ray", action="store_true", help="skip the Ray part")
    args = ap.parse_args()

    scenes, dt, _ = timed(lambda: rpp.generate(args.count, args.seed, robot=args.robot))
    print(f"generate      {args.count} scenes ({args.robot}, seed {args.seed}) in {dt:.2f} s")
    serial, t1, c1 = timed(lambda: rpp.plan_many(scenes, threads=1))
    ok = sum(isinstance(r, rpp.Plan) for r in serial)
    print(f"               {ok} planned, {len(serial) - ok} failed")
    print(f"plan_many  1  {t1:7.2f} s  {args.count / t1:7.1f} plans/s  (cpu {c1:.2f} s)")
    two, t2, c2 = timed(lambda: rpp.plan_many(scenes, threads=2))
    print(f"plan_many  2  {t2:7.2f} s  {args.count / t2:7.1f} plans/s  (cpu {c2:.2f} s)  speed-up {t1 / t2:.2f}x")
    assert [r.to_json().count("\n") for r in two] == [r.to_json().count("\n") for r in serial]
    # What two free cores allow: the serial run's per-scene times dealt, in input order, to
    # whichever of two workers is free first (the longest scenes bound the speed-up).
    times = [json.loads(r.to_json())["metrics"]["total_time_s"] for r in serial]
    workers = [0.0, 0.0]
    for t in times:
        workers[workers.index(min(workers))] += t
    print(
        f"               2 free cores at most {sum(times) / max(workers):.2f}x (longest scene {max(times):.2f} s of "
        f"{sum(times):.1f} s); load average now {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs"
    )
    if args.no_ray:
        return
    import ray

    _, ts, _ = timed(lambda: ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False))
    print(f"ray.init      {ts:7.2f} s (not counted below)")
    try:
        # The first call also starts the workers and imports rpp in them: timed apart too.
        _, tw, _ = timed(lambda: rpp.distributed.plan_many(scenes[:4], batch_size=2))
        print(f"ray warm-up   {tw:7.2f} s (4 scenes, not counted below)")
        remote, tr, cr = timed(lambda: rpp.distributed.plan_many(scenes, batch_size=args.batch_size))
        print(
            f"ray 2 CPUs    {tr:7.2f} s  {args.count / tr:7.1f} plans/s  (driver cpu {cr:.2f} s)  "
            f"batch {args.batch_size}: overhead {tr / t2 - 1:+.0%} against plan_many on 2 threads"
        )
        assert len(remote) == len(scenes)
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()
