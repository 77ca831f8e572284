"""SPEC §8.6 on many plans: 200 scenes from ``rpp.generate`` (two robots), and 70 more planned with corner
blends (``blend_radius_m`` > 0), each plan checked by the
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

#: (robot, scenes, seed, blend_radius_m): the sharp plans, and blended ones (SPEC §8.6 blends, whose
#: samples the timing follows like any other).
CASES = [("paper-6dof", 150, 7, 0.0), ("ur5", 50, 8, 0.0), ("paper-6dof", 40, 17, 0.4), ("ur5", 30, 18, 0.05)]


@pytest.mark.parametrize(("robot", "count", "seed", "radius"), CASES)
def test_generated_plans_are_timed_within_the_limits(robot: str, count: int, seed: int, radius: float, tmp_path) -> None:
    scenes = rpp.generate(count, seed, robot=robot)
    if radius > 0:
        blended = []
        for i, s in enumerate(scenes):
            path = tmp_path / f"g{i}.toml"
            path.write_text(s.to_toml())
            blended.append(rpp.Scene.from_toml(path, blend_radius_m=radius))
        scenes = blended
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
    if radius > 0:
        assert sum(json.loads(p.to_json())["metrics"]["blends"]["blended"] for p in planned) > 0, "nothing was blended"
    assert not bad, "\n".join(bad[:20])
