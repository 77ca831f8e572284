"""`rpp.plan_many` (SPEC §8.7): many scenes at once, each result the same as `rpp.plan` alone."""

from __future__ import annotations

import json

import pytest
from conftest import exp3_dict
from test_plan_checker import without_times

import rpp


def scenes() -> list[rpp.Scene]:
    out = []
    for i, target in enumerate(([0.0, 3.0, -2.0], [-1.0, 3.0, -2.0], [5.0, 5.0, 5.0], [2.0, 2.0, 2.0])):
        d = exp3_dict()
        d["name"] = f"many{i}"
        d["target"]["position"] = target  # [5, 5, 5] is out of reach: a failed plan in the list
        out.append(rpp.Scene.from_dict(d, seed=i + 1))
    return out


@pytest.mark.parametrize("threads", [1, 2])
def test_plan_many_equals_plan_alone_in_input_order(threads: int) -> None:
    batch = rpp.plan_many(scenes(), threads=threads)
    assert len(batch) == 4
    for scene, got in zip(scenes(), batch):
        try:
            want = rpp.plan(scene)
        except rpp.PlanningError as e:
            assert isinstance(got, rpp.PlanningError), scene.name
            assert (got.kind, got.blocked) == (e.kind, e.blocked)
            assert without_times(json.loads(got.to_json())) == without_times(json.loads(e.to_json()))
            continue
        assert isinstance(got, rpp.Plan), scene.name
        assert without_times(json.loads(got.to_json())) == without_times(json.loads(want.to_json()))
    assert sum(isinstance(r, rpp.PlanningError) for r in batch) >= 1


def test_plan_many_of_nothing_and_bad_threads() -> None:
    assert rpp.plan_many([]) == []
    with pytest.raises(ValueError, match="threads"):
        rpp.plan_many(scenes(), threads=0)
