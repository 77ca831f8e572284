"""Many scenes at once (SPEC §8.7, issue 16): `rpp batch` and `rpp.plan_many` each give, for every
scene of a mix of ok, failing and invalid ones, the plan `rpp plan` gives of that scene alone
(timings aside), on 1 and 2 jobs; a scene that does not load is reported with its file and key;
`Plan` pickles (its JSON and learning curve), also out of a spawn pool.
"""

from __future__ import annotations

import copy
import csv
import json
import multiprocessing
import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import SCENES
from test_plan_checker import rpp_bin, run_plan, without_times  # noqa: F401  (rpp_bin: the fixture)

import rpp

#: A scene that does not load: the error names this key.
INVALID = 'name = "broken"\n[start]\nposition = [0, 0, 0]\n[target]\nposition = [1, 1, 1]\nrpy_deg = [0, 0, 0]\n[planner]\nepisodes = -3\n'


def mixed_scenes(tmp: Path) -> list[Path]:
    """Generated scenes, two that fail (exp3 without reruns; a target out of reach) and an invalid one."""
    paths = []
    for s in rpp.generate(8, 16):
        p = tmp / f"{s.name}.toml"
        p.write_text(s.to_toml())
        paths.append(p)
    exp3 = (SCENES / "exp3.toml").read_text().replace('search = "dyna-q"', 'search = "astar"')
    assert 'search = "astar"' in exp3
    (tmp / "no-reruns.toml").write_text(exp3.replace("[planner]", "[planner]\nmax_alternations = 0", 1))
    (tmp / "far.toml").write_text(exp3.replace("position = [0.0, 3.0, -2.0]", "position = [5.0, 5.0, 5.0]"))
    (tmp / "broken.toml").write_text(INVALID)
    return paths + [tmp / "no-reruns.toml", tmp / "far.toml", tmp / "broken.toml"]


@pytest.fixture(scope="module")
def mix(rpp_bin, tmp_path_factory):  # noqa: F811
    """(scene files, `rpp plan` document of each loadable one by stem, `rpp plan` stderr of the invalid one)."""
    tmp = tmp_path_factory.mktemp("mix")
    paths = mixed_scenes(tmp)
    alone, rcs = {}, {}
    for p in paths:
        rc, doc, err, _ = run_plan(rpp_bin, p, tmp / f"{p.stem}.alone.json")
        rcs[p.stem] = rc
        if rc == 2:
            assert doc is None and p.stem == "broken", err
            alone_err = err
            continue
        assert rc in (0, 1), err
        alone[p.stem] = doc
    statuses = [d["status"] for d in alone.values()]
    assert statuses.count("ok") >= 3 and statuses.count("failed") >= 2, rcs
    return paths, alone, alone_err


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_batch_equals_plan_alone_and_names_the_invalid_scene(rpp_bin, tmp_path, mix, jobs):  # noqa: F811
    paths, alone, alone_err = mix
    out = tmp_path / "out"
    r = subprocess.run(
        [rpp_bin, "batch", *map(str, paths), "-o", str(out), "--jobs", jobs, "--quiet"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 2, r.stderr
    for stem, want in alone.items():
        got = json.loads((out / f"{stem}.json").read_text())
        assert without_times(got) == without_times(want), f"{stem} with {jobs} job(s)"
    assert not (out / "broken.json").exists()
    rows = json.loads((out / "summary.json").read_text())
    assert [row["file"] for row in rows] == [str(p) for p in paths]
    bad = rows[-1]
    assert bad["status"] == "invalid" and bad["error_kind"] == "invalid_scene"
    # The file and the key, in the summary and on stderr, as `rpp plan` says them.
    assert str(paths[-1]) in bad["message"] and "planner.episodes" in bad["message"]
    assert str(paths[-1]) in r.stderr and "planner.episodes" in r.stderr and "planner.episodes" in alone_err
    assert [row["status"] for row in rows[:-1]] == [alone[p.stem]["status"] for p in paths[:-1]]
    table = list(csv.reader((out / "summary.csv").read_text().splitlines()))
    assert len(table) == len(paths) + 1 and table[-1][:4] == [str(paths[-1]), "", "invalid", "invalid_scene"]


def loadable(paths: list[Path]) -> list[rpp.Scene]:
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(paths[-1])
    assert e.value.key == "planner.episodes" and e.value.source == str(paths[-1])
    return [rpp.Scene.from_toml(p) for p in paths[:-1]]


def result_doc(r: rpp.Plan | rpp.PlanningError) -> dict:
    return without_times(json.loads(r.to_json()))


@pytest.mark.parametrize("threads", [1, 2])
def test_plan_many_equals_rpp_plan_alone(mix, threads):
    paths, alone, _ = mix
    results = rpp.plan_many(loadable(paths), threads=threads)
    assert len(results) == len(paths) - 1
    for p, r in zip(paths, results):
        want = alone[p.stem]
        assert isinstance(r, rpp.Plan if want["status"] == "ok" else rpp.PlanningError), p.stem
        assert result_doc(r) == without_times(want), p.stem
        if isinstance(r, rpp.PlanningError):
            assert r.kind == want["error"]["kind"]


def test_plan_pickles_and_copies_exactly():
    dyna = rpp.plan(rpp.Scene.from_toml(SCENES / "exp1.toml", episodes=300))
    astar = rpp.plan(rpp.Scene.from_toml(SCENES / "exp3.toml", search="astar"))
    assert len(dyna.learning_curve["steps"]) == 300
    for plan in (dyna, astar):
        for back in (pickle.loads(pickle.dumps(plan)), copy.copy(plan), copy.deepcopy(plan)):
            assert isinstance(back, rpp.Plan)
            assert back.to_json() == plan.to_json()
            np.testing.assert_array_equal(back.trajectory, plan.trajectory)
            np.testing.assert_array_equal(back.times, plan.times)
            assert back.metrics == plan.metrics and back.nodes == plan.nodes
            a, b = back.learning_curve, plan.learning_curve
            np.testing.assert_array_equal(a["steps"], b["steps"])
            np.testing.assert_array_equal(a["reached_goal"], b["reached_goal"])
            assert a["greedy_steps"] == b["greedy_steps"]
            assert repr(back) == repr(plan)


def test_a_plan_document_that_is_not_one_is_refused():
    plan = rpp.plan(rpp.Scene.from_toml(SCENES / "exp3.toml", search="astar"))
    rebuild, (text, curve) = plan.__reduce__()
    with pytest.raises(ValueError, match="not a plan document"):
        rebuild(text.replace('"status": "ok"', '"status": "failed"'), curve)
    with pytest.raises(ValueError, match="not a plan document"):
        rebuild("{}", [])


def _plan_in_worker(scene: rpp.Scene) -> rpp.Plan | rpp.PlanningError:
    try:
        return rpp.plan(scene)
    except rpp.PlanningError as e:
        return e


def test_plans_and_failures_come_back_from_a_spawn_pool(mix):
    paths, alone, _ = mix
    scenes = loadable(paths)
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(2) as pool:
        results = pool.map(_plan_in_worker, scenes, chunksize=1)
    for p, r in zip(paths, results):
        want = alone[p.stem]
        assert result_doc(r) == without_times(want), p.stem
        if isinstance(r, rpp.PlanningError):
            assert r.kind == want["error"]["kind"]
            assert r.blocked == want["error"]["blocked"]
    assert any(isinstance(r, rpp.Plan) for r in results) and any(isinstance(r, rpp.PlanningError) for r in results)
