"""SPEC §8.6: shortcut smoothing and the time parameterisation of plans, through the CLI and the
independent checker (`plan_checker.py`, numpy only).

Every plan the other checker tests write is timed too (timing is always on), so the velocity and
rest checks of `plan_checker._check_timing` run on every bundled, generated and custom plan there;
here the same checker runs on shortcut plans, and the properties that need two plans are compared.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plan_checker as pc  # noqa: E402
from test_plan_checker import (  # noqa: E402
    CUSTOM,
    N_GENERATED,
    ROOT,
    SCENES,
    assert_plan_valid,
    paper_scene,
    rpp_bin,  # noqa: F401  (the fixture)
    run_plan,
    scene_toml,
    without_times,
)

SHORTCUT = ["--set", 'planner.smoothing="shortcut"']


def _scene_path(tmp_path: Path, case) -> Path:
    if isinstance(case, Path):
        return case
    path = tmp_path / f"{case['name'] if 'name' in case else 'gen'}.toml"
    path.write_text(scene_toml(case))
    return path


CASES = [*SCENES, *(paper_scene(i) for i in range(N_GENERATED)), *CUSTOM]
IDS = [*(p.stem for p in SCENES), *(f"gen{i}" for i in range(N_GENERATED)), *(s["name"] for s in CUSTOM)]


@pytest.mark.parametrize("case", CASES, ids=IDS)
def test_shortcut_plan_passes_the_checker_and_keeps_the_ends(rpp_bin, tmp_path, case):  # noqa: F811
    """Every kept segment is a valid motion (the checker's samples, lines, jumps, collisions,
    velocity limits); the path is never longer; start and target nodes are bit-identical."""
    path = _scene_path(tmp_path, case)
    rc0, plain, err0, _ = run_plan(rpp_bin, path, tmp_path / "plain.json")
    rc1, short, err1, _ = run_plan(rpp_bin, path, tmp_path / "short.json", *SHORTCUT)
    assert rc0 == rc1, f"{err0}\n{err1}"
    assert_plan_valid(rc1, short, err1, path)
    if rc0 != 0:
        return
    assert short["planner"]["smoothing"] == "shortcut"
    m0, m1 = plain["metrics"], short["metrics"]
    assert m1["smoothing"]["nodes_before"] == m0["nodes"]
    assert m1["smoothing"]["path_length_m_before"] == pytest.approx(m0["path_length_m"], abs=1e-12)
    assert m1["path_length_m"] <= m0["path_length_m"] + 1e-9
    assert m1["weighted_joint_motion_deg"] <= m0["weighted_joint_motion_deg"] + 1e-6
    for end in (0, -1):
        assert short["nodes"][end] == plain["nodes"][end]
    assert short["trajectory"][-1]["joints_deg"] == plain["trajectory"][-1]["joints_deg"]
    # The kept nodes are nodes of the unsmoothed plan, in the same order.
    keys = [tuple(n["position"]) + tuple(n["joints_deg"]) for n in plain["nodes"]]
    idx = [keys.index(tuple(n["position"]) + tuple(n["joints_deg"])) for n in short["nodes"]]
    assert idx == sorted(idx) and idx[0] == 0 and idx[-1] == len(keys) - 1


def test_shortcut_removes_nodes_somewhere(rpp_bin, tmp_path):  # noqa: F811
    """Not a no-op: on the bundled scenes at least one plan loses nodes (exp1 does, 7 → 3)."""
    removed = 0
    for p in SCENES:
        rc, doc, err, _ = run_plan(rpp_bin, p, tmp_path / f"{p.stem}.json", *SHORTCUT)
        assert rc == 0, err
        removed += doc["metrics"]["smoothing"]["nodes_before"] - doc["metrics"]["nodes"]
    assert removed > 0


def test_shortcut_plans_do_not_depend_on_the_thread_count(rpp_bin, tmp_path):  # noqa: F811
    docs = []
    for threads in ("1", "2"):
        rc, doc, err, _ = run_plan(rpp_bin, ROOT / "scenes" / "exp3.toml", tmp_path / f"p{threads}.json",
                                   "--threads", threads, *SHORTCUT)
        assert rc == 0, err
        docs.append(without_times(doc))
    assert docs[0] == docs[1]
    assert "t_s" in docs[0]["trajectory"][1], "t_s is compared too"


def test_limits_bound_the_duration(rpp_bin, tmp_path):  # noqa: F811
    """Halving every speed limit and quartering every acceleration limit doubles the time-optimal
    duration (t → 2t maps each feasible profile onto one of the slower limits, both ways), and a
    joint that moves Δq from rest to rest needs at least max(Δq/v, 2√(Δq/a)) seconds."""
    scene = ROOT / "scenes" / "exp1.toml"
    rc, fast, err, _ = run_plan(rpp_bin, scene, tmp_path / "a.json")
    assert rc == 0, err
    slow_args = ["--set", "robot.max_velocity_deg_s=[45,45,45,45,45,45]",
                 "--set", "robot.max_acceleration_deg_s2=[45,45,45,45,45,45]"]
    rc, slow, err, _ = run_plan(rpp_bin, scene, tmp_path / "b.json", *slow_args)
    assert rc == 0, err
    assert pc.check_plan(slow) == []
    assert slow["robot"]["max_velocity_deg_s"] == [45.0] * 6
    # Same geometry, twice the time, up to the integration step (1 ms per switching point).
    assert slow["nodes"] == fast["nodes"]
    assert slow["metrics"]["duration_s"] == pytest.approx(2 * fast["metrics"]["duration_s"], rel=2e-3)
    q = np.radians([s["joints_deg"] for s in fast["trajectory"]])
    v, a = np.radians(90.0), np.radians(180.0)
    dq = np.abs(q[-1] - q[0])
    lower = np.max(np.maximum(dq / v, 2 * np.sqrt(dq / a)))
    assert fast["metrics"]["duration_s"] >= lower


def test_bad_limits_are_named(rpp_bin, tmp_path):  # noqa: F811
    for key, value in [("robot.max_velocity_deg_s", "[90,90,0,90,90,90]"),
                       ("robot.max_acceleration_deg_s2", "[1,2,3]"),
                       ("planner.smoothing", '"spline"'),
                       ("planner.blend_radius_m", "-1.0")]:
        rc, doc, err, _ = run_plan(rpp_bin, ROOT / "scenes" / "exp1.toml", tmp_path / "x.json", "--set", f"{key}={value}")
        assert rc == 2, f"{key}={value}: exit {rc}"
        assert key.split(".")[-1] in err, err


@pytest.fixture(scope="module")
def timed_plan(rpp_bin, tmp_path_factory) -> dict:  # noqa: F811
    out = tmp_path_factory.mktemp("timed") / "exp1.json"
    rc, doc, err, _ = run_plan(rpp_bin, ROOT / "scenes" / "exp1.toml", out, *SHORTCUT)
    assert rc == 0, err
    assert pc.check_plan(doc) == []
    return doc


def _kinds(doc) -> set[str]:
    return {v.split("]")[0].lstrip("[") for v in pc.check_plan(doc)}


def test_checker_catches_bad_timing(timed_plan):
    def tampered(fn):
        d = copy.deepcopy(timed_plan)
        fn(d)
        return _kinds(d)

    def faster(d):
        for s in d["trajectory"]:
            s["t_s"] *= 0.5
        d["metrics"]["duration_s"] *= 0.5

    assert "velocity" in tampered(faster)
    assert "timing" in tampered(lambda d: d["trajectory"][3].update(t_s=-1.0))
    assert "timing" in tampered(lambda d: d["trajectory"][0].update(t_s=0.01))
    assert "timing" in tampered(lambda d: d["metrics"].update(max_velocity_ratio=1.5))

    def jolt(d):  # leave the start at speed: the first interval shrinks to a tenth
        t = [s["t_s"] for s in d["trajectory"]]
        d["trajectory"][1]["t_s"] = 0.1 * t[1]

    assert "rest" in tampered(jolt)

    def longer(d):  # smoothing that lengthens the path
        d["metrics"]["smoothing"]["path_length_m_before"] = d["metrics"]["path_length_m"] - 0.5

    assert "smoothing" in tampered(longer)
