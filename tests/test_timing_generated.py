"""SPEC §8.6 on many plans: 200 scenes from ``rpp.generate`` (two robots), each plan checked by the
independent checker (`plan_checker.py`): every joint within its velocity and acceleration limits
(≤ 1 + 1e-6 of them), at rest at both ends, the tool on the planned polyline, and everything else of
SPEC §7."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

import rpp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plan_checker as pc  # noqa: E402

CASES = [("paper-6dof", 150, 7), ("ur5", 50, 8)]


@pytest.mark.parametrize(("robot", "count", "seed"), CASES)
def test_generated_plans_are_timed_within_the_limits(robot: str, count: int, seed: int) -> None:
    scenes = rpp.generate(count, seed, robot=robot)
    results = rpp.plan_many(scenes, threads=2)
    planned = [r for r in results if isinstance(r, rpp.Plan)]
    assert len(planned) >= count // 3, f"only {len(planned)} of {count} {robot} scenes planned"
    bad = []
    for i, plan in enumerate(planned):
        doc = json.loads(plan.to_json())
        m = doc["metrics"]
        if not (m["max_velocity_ratio"] <= 1 + 1e-6 and m["max_acceleration_ratio"] <= 1 + 1e-6):
            bad.append(f"{doc['scene']}: ratios {m['max_velocity_ratio']}, {m['max_acceleration_ratio']}")
        v = pc.check_plan(doc)
        if v:
            bad.append(f"{doc['scene']}: {v[:3]}")
    assert not bad, "\n".join(bad[:20])
