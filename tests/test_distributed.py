"""`rpp.distributed` (SPEC §8.7): batches of scenes as Ray tasks give the local `plan_many` list.

Needs the `ray` extra (`pip install .[ray]`; `scripts/test-all.sh` installs it); skipped, saying
so, only when Ray is not installed.
"""

from __future__ import annotations

import json
import sys

import pytest
from conftest import SCENES
from test_plan_checker import without_times

import rpp
import rpp.distributed

ray = pytest.importorskip("ray", reason="Ray is not installed (the `ray` extra: pip install .[ray])")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield ray
    ray.shutdown()


def doc(r: rpp.Plan | rpp.PlanningError) -> tuple[str, dict]:
    return type(r).__name__, without_times(json.loads(r.to_json()))


def test_ray_gives_the_local_plan_many_list(local_ray):
    scenes = rpp.generate(50, 2024)
    # A failure travels too: the target out of reach.
    far = rpp.Scene.from_toml(SCENES / "exp3.toml", search="astar", **{"target.position": [5.0, 5.0, 5.0]})
    scenes.insert(17, far)
    local = rpp.plan_many(scenes, threads=2)
    remote = rpp.distributed.plan_many(scenes, batch_size=8)
    assert len(remote) == len(scenes) == 51
    assert [doc(r) for r in remote] == [doc(r) for r in local]
    assert isinstance(remote[17], rpp.PlanningError) and remote[17].kind == local[17].kind
    assert remote[17].blocked == local[17].blocked
    assert sum(isinstance(r, rpp.Plan) for r in remote) >= 30
    # Tasks of 2 threads (2 CPUs each); a batch larger than the list, one task. The running Ray
    # session is reused (no second init).
    two = rpp.distributed.plan_many(scenes[10:20], batch_size=4, threads=2)
    assert [doc(r) for r in two] == [doc(r) for r in local[10:20]]
    assert [doc(r) for r in rpp.distributed.plan_many(scenes[:5], batch_size=100)] == [doc(r) for r in local[:5]]
    assert rpp.distributed.plan_many([]) == []


def test_bad_batch_size_and_threads(local_ray):
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="batch_size"):
            rpp.distributed.plan_many(rpp.generate(1, 1), batch_size=bad)
    with pytest.raises(ValueError, match="threads"):
        rpp.distributed.plan_many(rpp.generate(1, 1), threads=0)


def test_without_ray_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ImportError, match=r"rpp\[ray\]"):
        rpp.distributed.plan_many(rpp.generate(1, 1))
