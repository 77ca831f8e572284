"""Planning from Python: the JSON equals the CLI's, arrays agree with it, failures raise PlanningError."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import rpp
from conftest import exp3_dict


def without_times(doc):
    """The plan document without its wall-clock fields (`*_time_s`), which differ run to run."""
    if isinstance(doc, dict):
        return {k: without_times(v) for k, v in doc.items() if not k.endswith("time_s")}
    if isinstance(doc, list):
        return [without_times(v) for v in doc]
    return doc


@pytest.fixture(scope="module")
def exp3_plan(exp3_path: Path) -> rpp.Plan:
    return rpp.plan(rpp.Scene.from_toml(exp3_path, search="astar"))


def cli_plan_json(root: Path, scene: Path, out: Path, *extra: str) -> dict:
    """Runs `rpp plan` (the CLI binary: $RPP_BIN, else `cargo run --release`) and reads its JSON."""
    if os.environ.get("RPP_BIN"):
        cmd = [os.environ["RPP_BIN"]]
    elif shutil.which("cargo"):
        cmd = ["cargo", "run", "--quiet", "--release", "-p", "rpp-cli", "--"]
    else:
        pytest.skip("neither RPP_BIN nor cargo is available to run the CLI")
    subprocess.run([*cmd, "plan", str(scene), *extra, "-o", str(out), "--quiet"], cwd=root, check=False, timeout=900)
    return json.loads(out.read_text())


def test_plan_json_equals_cli(root: Path, exp3_path: Path, exp3_plan: rpp.Plan, tmp_path: Path) -> None:
    cli = cli_plan_json(root, exp3_path, tmp_path / "plan.json", "--search", "astar")
    ours = json.loads(exp3_plan.to_json())
    assert ours["status"] == "ok" and ours["format"] == "rpp-plan/1"
    assert without_times(ours) == without_times(cli)


def test_plan_views_agree_with_json(exp3_plan: rpp.Plan) -> None:
    doc = json.loads(exp3_plan.to_json())
    nodes = exp3_plan.nodes
    assert nodes == doc["nodes"]
    # Execution order: start first, target last (SPEC §7).
    assert nodes[0]["position"] == [0.0, -2.0, 4.0] and nodes[-1]["position"] == [0.0, 3.0, -2.0]
    np.testing.assert_array_equal(exp3_plan.joints, [n["joints_deg"] for n in doc["nodes"]])
    np.testing.assert_array_equal(exp3_plan.positions, [n["position"] for n in doc["nodes"]])
    np.testing.assert_array_equal(exp3_plan.trajectory, [s["joints_deg"] for s in doc["trajectory"]])
    np.testing.assert_array_equal(exp3_plan.segments, [s["segment"] for s in doc["trajectory"]])
    assert without_times(exp3_plan.metrics) == without_times(doc["metrics"])
    assert exp3_plan.metrics["nodes"] == len(nodes)
    assert exp3_plan.status == "ok" and exp3_plan.scene == "exp3"
    assert "exp3" in repr(exp3_plan)


def test_plan_reaches_the_target_pose(exp3_path: Path, exp3_plan: rpp.Plan) -> None:
    # The last node's joints put the end-effector at the target (independent check through FK).
    scene = rpp.Scene.from_toml(exp3_path)
    t = scene.robot.fk(exp3_plan.joints[-1])
    np.testing.assert_allclose(t[:3, 3], scene.target, atol=1e-6)
    # No sample of the trajectory touches an obstacle.
    assert not scene.collides(exp3_plan.trajectory).any()
    # Segment k begins with node k's configuration and the last sample is the target's.
    segs = exp3_plan.segments
    for k, q in enumerate(exp3_plan.joints[:-1]):
        np.testing.assert_allclose(exp3_plan.trajectory[np.argmax(segs == k)], q, atol=1e-9)
    np.testing.assert_allclose(exp3_plan.trajectory[-1], exp3_plan.joints[-1], atol=1e-9)


def test_plan_is_deterministic_across_threads(exp3_path: Path, exp3_plan: rpp.Plan) -> None:
    scene = rpp.Scene.from_toml(exp3_path, search="astar")
    one = rpp.plan(scene, threads=1)
    assert without_times(json.loads(one.to_json())) == without_times(json.loads(exp3_plan.to_json()))


def test_infeasible_target_raises_planning_error() -> None:
    d = exp3_dict()
    d["target"]["position"] = [5.0, 5.0, 5.0]  # 8.7 m from the base: beyond the arm's reach
    with pytest.raises(rpp.PlanningError) as e:
        rpp.plan(rpp.Scene.from_dict(d))
    err = e.value
    assert isinstance(err, rpp.RppError)
    assert err.kind == "target_infeasible"
    doc = json.loads(err.to_json())
    assert doc["status"] == "failed" and doc["error"]["kind"] == "target_infeasible"
    assert doc["nodes"] == [] and doc["trajectory"] == []
    assert err.blocked == doc["error"]["blocked"]


def test_progress_callback_is_called_and_its_exception_propagates() -> None:
    d = exp3_dict()
    d["planner"] = {"search": "dyna-q", "episodes": 300}
    scene = rpp.Scene.from_dict(d)
    seen: list[dict] = []
    try:
        rpp.plan(scene, progress=seen.append)
    except rpp.PlanningError:
        pass  # 300 episodes may not converge; the callback is what is tested here
    assert seen, "progress was never called"
    assert set(seen[0]) == {"stage", "done", "total", "run", "episode", "episodes", "greedy_steps"}
    assert seen[0]["episodes"] == 300 and all(0 <= p["episode"] <= 300 for p in seen)

    calls = []

    def boom(p: dict) -> None:
        calls.append(p)
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        rpp.plan(scene, progress=boom)
    assert len(calls) == 1  # not called again after it raised


def test_bad_threads() -> None:
    with pytest.raises(ValueError):
        rpp.plan(rpp.Scene.from_dict(exp3_dict()), threads=0)


def test_check_reports_the_lattice_and_reachability(exp3_path) -> None:
    report = rpp.check(rpp.Scene.from_toml(exp3_path))
    assert report["lattice_dims"] == [11, 11, 11] and report["lattice_states"] == 1331
    assert report["blocked_by_obstacles"] == 7
    # RPP: one orientation at the fixed target, the whole posture grid at the free start.
    assert report["target"]["orientations"] == 1 and report["start"]["orientations"] > 1
    for end in ("start", "target"):
        r = report[end]
        assert r["ik_solutions"] >= r["within_limits"] >= r["non_singular"] >= r["collision_free"] >= 1


def test_learning_curve_of_dyna_q_and_of_astar(exp3_path) -> None:
    plan = rpp.plan(rpp.Scene.from_toml(exp3_path, episodes=300, planning_steps=5))
    curve = plan.learning_curve
    assert len(curve["steps"]) == len(curve["reached_goal"]) == len(curve["greedy_steps"]) == 300
    assert curve["steps"].min() >= 1
    empty = rpp.plan(rpp.Scene.from_toml(exp3_path, search="astar")).learning_curve
    assert [len(v) for v in empty.values()] == [0, 0, 0]
