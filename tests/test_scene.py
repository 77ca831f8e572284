"""Scenes: loading from TOML and dicts, overrides, collision queries, and error mapping."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import rpp
from conftest import exp3_dict


def test_from_toml_and_overrides(exp3_path: Path) -> None:
    s = rpp.Scene.from_toml(exp3_path)
    assert s.name == "exp3" and s.search == "dyna-q" and s.seed == 1
    assert s.start == [0.0, -2.0, 4.0] and s.target == [0.0, 3.0, -2.0] and s.n_obstacles == 7
    o = rpp.Scene.from_toml(str(exp3_path), seed=7, search="astar", reward="length", episodes=10)
    assert o.search == "astar" and o.seed == 7
    assert "exp3" in repr(o) and "astar" in repr(o)


def test_from_dict_equals_file(exp3_path: Path) -> None:
    d = rpp.Scene.from_dict(exp3_dict())
    f = rpp.Scene.from_toml(exp3_path, search="astar")
    assert d.name == "exp3-dict" and d.source == "<dict>"
    q = np.random.default_rng(0).uniform(-150, 150, size=(200, 6))
    np.testing.assert_array_equal(d.collides(q), f.collides(q))
    np.testing.assert_allclose(d.clearance(q), f.clearance(q), atol=0)


def test_collision_queries_single_and_batch(exp3_path: Path) -> None:
    s = rpp.Scene.from_toml(exp3_path)
    qs = np.random.default_rng(1).uniform(-160, 160, size=(2000, 6))
    hits = s.collides(qs)
    clear = s.clearance(qs)
    assert hits.shape == (2000,) and hits.dtype == np.bool_ and clear.shape == (2000,)
    # Touching is exactly clearance <= 0 (distance <= r_i + R_j, SPEC §4).
    np.testing.assert_array_equal(hits, clear <= 0)
    assert hits.any() and not hits.all()
    for q, h, c in zip(qs[:50], hits[:50], clear[:50]):
        assert s.collides(q) is bool(h)
        assert s.clearance(q) == pytest.approx(c, abs=0)


def test_clearance_at_home_is_the_hand_computed_gap() -> None:
    # At q = 0 every DH offset of the paper arm points along -x or along y/z from the base (a = -3,
    # d = ±1.14, ...), so no capsule centre point has x > 0 and the point nearest to a sphere at
    # (4, 0, 0) is the base origin O1: gap = 4 - R_j (0.3) - r_i (0.5) = 3.2 m.
    d = exp3_dict()
    d["obstacles"] = [{"kind": "sphere", "center": [4.0, 0.0, 0.0], "radius": 0.3}]
    s = rpp.Scene.from_dict(d)
    assert s.clearance(np.zeros(6)) == pytest.approx(3.2, abs=1e-9)
    assert s.collides(np.zeros(6)) is False
    # Moved to 0.79 m from the origin, the sphere overlaps the first capsule (0.79 < 0.3 + 0.5).
    d["obstacles"][0]["center"] = [0.79, 0.0, 0.0]
    d["target"]["position"] = [0.0, 3.0, -2.0]
    s = rpp.Scene.from_dict(d)
    assert s.collides(np.zeros(6)) is True
    assert s.clearance(np.zeros(6)) == pytest.approx(-0.01, abs=1e-9)


def test_unknown_key_is_scene_error_with_key() -> None:
    d = exp3_dict()
    d["planner"]["episodez"] = 5
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_dict(d)
    assert e.value.key is not None and "episodez" in str(e.value)
    assert e.value.source == "<dict>"
    assert isinstance(e.value, rpp.RppError)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["planner"].update(episodes=0), "planner.episodes"),
        (lambda d: d["target"].update(position=[9.0, 0.0, 0.0]), "target.position"),
        (lambda d: d["start"].update(position=[0.0, 2.0, 0.0]), "start.position"),
        (lambda d: d["workspace"].update(step=-1.0), "workspace.step"),
    ],
)
def test_bad_values_name_their_key(edit, key: str) -> None:
    d = copy.deepcopy(exp3_dict())
    edit(d)
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_dict(d)
    assert e.value.key == key


def test_bad_overrides(exp3_path: Path) -> None:
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(exp3_path, search="dijkstra")
    assert e.value.key == "planner.search" and "astar" in str(e.value)
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(exp3_path, episodes=0)
    assert e.value.key == "planner.episodes"
    # Overrides are scene keys: an unknown one is named as the file would spell it.
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(exp3_path, nonsense=1)
    assert e.value.key == "planner.nonsense"
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(exp3_path, **{"workspace.step": -1.0})
    assert e.value.key == "workspace.step"


def test_any_scene_key_can_be_overridden(exp3_path: Path) -> None:
    s = rpp.Scene.from_toml(exp3_path, **{"planner.search": "astar", "seed": 9, "target.rpy_deg": [0, 45, 0]})
    assert (s.search, s.seed, s.target_rpy_deg) == ("astar", 9, [0.0, 45.0, 0.0])
    # The overridden document reads back to the same scene.
    again = rpp.Scene.from_dict(__import__("tomllib").loads(s.to_toml()))
    assert (again.search, again.seed, again.target_rpy_deg) == (s.search, s.seed, s.target_rpy_deg)


def test_missing_file_is_file_not_found(tmp_path: Path) -> None:
    missing = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError) as e:
        rpp.Scene.from_toml(missing)
    assert e.value.filename == str(missing)


def test_bad_toml_is_scene_error(tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text("name = [unclosed\n")
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(p)
    assert e.value.source == str(p)


@pytest.mark.parametrize("q", [[0, 0, 0], np.zeros((3, 5)), [0, 0, 0, 0, float("inf"), 0], np.zeros((2, 2, 6))])
def test_bad_configurations_raise_value_error(exp3_path: Path, q) -> None:
    s = rpp.Scene.from_toml(exp3_path)
    with pytest.raises(ValueError):
        s.collides(q)
    with pytest.raises(ValueError):
        s.clearance(q)


@pytest.mark.parametrize(
    "obstacle",
    [
        {"kind": "box", "center": [4.5, 0.0, 0.0], "half_extents": [0.5, 5.0, 5.0]},
        # The same solid as a box 10 m long in x turned 90° about z (SPEC §8.3 orientation).
        {"kind": "box", "center": [4.5, 0.0, 0.0], "half_extents": [5.0, 0.5, 5.0], "rpy_deg": [0.0, 0.0, 90.0]},
        {"kind": "box", "center": [4.5, 0.0, 0.0], "half_extents": [5.0, 0.5, 5.0],
         "quat_xyzw": [0.0, 0.0, 0.7071067811865476, 0.7071067811865476]},
        {"kind": "cylinder", "center": [4.5, 0.0, 0.0], "radius": 0.5, "length": 20.0},
        {"kind": "capsule", "a": [4.5, 0.0, -10.0], "b": [4.5, 0.0, 10.0], "radius": 0.5, "name": "pole"},
    ],
    ids=["box", "box-rpy", "box-quat", "cylinder", "capsule"],
)
def test_clearance_against_every_shape_is_the_hand_computed_gap(obstacle) -> None:
    # As above, at q = 0 no capsule centre point has x > 0, and each solid here has its face
    # nearest the arm on the plane x = 4 (or is the set of points within 0.5 m of the line
    # x = 4.5, y = 0), so the least clearance is 4 - r_i (0.5) = 3.5 m, at the base origin.
    d = exp3_dict()
    d["obstacles"] = [obstacle]
    s = rpp.Scene.from_dict(d)
    assert s.clearance(np.zeros(6)) == pytest.approx(3.5, abs=1e-9)
    assert s.collides(np.zeros(6)) is False
    # Moved 3.6 m towards the arm, the solid reaches x = 0.4 < r_i: it touches the first capsule.
    moved = copy.deepcopy(obstacle)
    for key in ("center", "a", "b"):
        if key in moved:
            moved[key][0] -= 3.6
    d["obstacles"] = [moved]
    s = rpp.Scene.from_dict(d)
    assert s.collides(np.zeros(6)) is True
    assert s.clearance(np.zeros(6)) == pytest.approx(-0.1, abs=1e-9)


def test_unrotated_long_box_is_not_the_rotated_one() -> None:
    # Without its 90° turn the box spans x in [-0.5, 9.5], y in [-0.5, 0.5]: it holds the base
    # origin, so the arm at q = 0 is inside it.
    d = exp3_dict()
    d["obstacles"] = [{"kind": "box", "center": [4.5, 0.0, 0.0], "half_extents": [5.0, 0.5, 5.0]}]
    s = rpp.Scene.from_dict(d)
    assert s.collides(np.zeros(6)) is True
    assert s.clearance(np.zeros(6)) < 0
