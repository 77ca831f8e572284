"""SPEC §8.6 corner blends (`planner.blend_radius_m > 0`), end to end through the CLI and the Python
API, checked by the independent checker (`plan_checker.py`): blend samples within the radius of
their corner node, the rest on the polyline, every sample valid, the timing within the limits;
radius 0 is exactly the sharp plan; the plan does not depend on the thread count.

The CLI is `$RPP_BIN`, else `target/release/rpp`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import rpp

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plan_checker as pc  # noqa: E402
from test_plan_checker import ROOT, rpp_bin, run_plan, without_times  # noqa: E402,F401

TIMING = {"t_s", "velocity_deg_s", "acceleration_deg_s2", "duration_s", "max_velocity_ratio", "max_acceleration_ratio"}


def strip(doc):
    """The plan without wall times, timing fields and the blend-only fields."""
    if isinstance(doc, dict):
        return {k: strip(v) for k, v in doc.items() if k not in TIMING and k != "blend_radius_m" and k != "blends"}
    if isinstance(doc, list):
        return [strip(v) for v in doc]
    return doc


def tool_positions(doc: dict) -> np.ndarray:
    robot = doc["robot"]
    tq = np.array([s["joints_deg"] for s in doc["trajectory"]], dtype=float)
    frames = pc.fk_frames(pc.dh_table(robot), tq, pc.frame_matrix(robot.get("base")))
    return (frames[:, 6] @ pc.frame_matrix(robot.get("tool")))[:, :3, 3]


def polyline_distance(p: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    return np.min([pc.point_segment_distance(p, a[None, :], b[None, :]) for a, b in zip(nodes[:-1], nodes[1:])], axis=0)


@pytest.mark.parametrize("scene", ["exp1", "exp3", "ur5_pedestal"])
def test_bundled_scenes_blend_within_the_radius(rpp_bin, tmp_path, scene):  # noqa: F811
    path = ROOT / "scenes" / f"{scene}.toml"
    rc, sharp, err, _ = run_plan(rpp_bin, path, tmp_path / "sharp.json", "--search", "astar")
    assert rc == 0, err
    rc0, zero, err, _ = run_plan(rpp_bin, path, tmp_path / "zero.json", "--search", "astar", "--set", "planner.blend_radius_m=0")
    assert rc0 == 0, err
    # Radius 0 is the sharp plan exactly, and every sample is on the polyline.
    assert without_times(zero) == without_times(sharp)
    nodes = np.array([n["position"] for n in sharp["nodes"]], dtype=float)
    assert np.max(polyline_distance(tool_positions(sharp), nodes)) < 1e-6
    radius = 0.3
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "blend.json", "--search", "astar", "--set", f"planner.blend_radius_m={radius}")
    assert rc == 0, err
    assert pc.check_plan(doc, dense=4 if scene == "ur5_pedestal" else 0) == []
    b = doc["metrics"]["blends"]
    assert b["radius_m"] == radius and b["corners"] == len(doc["nodes"]) - 2 and b["blended"] + b["sharp"] == b["corners"]
    assert b["blended"] >= 1
    # The nodes (and so the target pose and configuration) are the sharp plan's, bit for bit.
    assert doc["nodes"] == sharp["nodes"]
    assert doc["trajectory"][-1]["joints_deg"] == sharp["trajectory"][-1]["joints_deg"]
    assert doc["trajectory"][0]["joints_deg"] == sharp["trajectory"][0]["joints_deg"]
    # Independently of the checker: the tool stays within the radius of the polyline, leaves it
    # only on blend samples, and does cut the corners.
    p = tool_positions(doc)
    off = polyline_distance(p, nodes)
    flags = np.array([s.get("blend", False) for s in doc["trajectory"]])
    assert np.max(off) <= radius + 1e-6
    assert np.max(off[~flags]) < 1e-6
    assert np.max(off[flags]) > 1e-3
    assert doc["metrics"]["path_length_m"] < sharp["metrics"]["path_length_m"]
    # Timed within the limits.
    m = doc["metrics"]
    assert m["max_velocity_ratio"] <= 1 + 1e-6 and m["max_acceleration_ratio"] <= 1 + 1e-6


def with_radius(scene: rpp.Scene, radius: float, tmp: Path, i: int) -> rpp.Scene:
    path = tmp / f"g{i}.toml"
    path.write_text(scene.to_toml())
    return rpp.Scene.from_toml(path, blend_radius_m=radius)


@pytest.mark.parametrize(("robot", "count", "seed", "radius"), [("paper-6dof", 30, 21, 0.4), ("ur5", 20, 22, 0.05)])
def test_blended_plans_do_not_depend_on_the_thread_count(tmp_path, robot, count, seed, radius):
    scenes = [with_radius(s, radius, tmp_path, i) for i, s in enumerate(rpp.generate(count, seed, robot=robot))]
    one = rpp.plan_many(scenes, threads=1)
    two = rpp.plan_many(scenes, threads=2)
    blended = 0
    for a, b in zip(one, two):
        assert type(a) is type(b)
        if isinstance(a, rpp.Plan):
            da, db = json.loads(a.to_json()), json.loads(b.to_json())
            assert without_times(da) == without_times(db)
            blended += da["metrics"]["blends"]["blended"]
            # Python's view of the blend flags is the JSON's.
            assert a.on_blend.tolist() == [s.get("blend", False) for s in da["trajectory"]]
    assert blended > 0


def test_joint_interpolation_refuses_a_radius(tmp_path):
    with pytest.raises(rpp.SceneError, match="blend_radius_m"):
        rpp.Scene.from_toml(ROOT / "scenes" / "exp1.toml", blend_radius_m=0.2, interpolation="joint")
