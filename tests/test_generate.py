"""`rpp generate` and `rpp.generate` (SPEC §8.7): random scenes, deterministic in the seed.

Reachability is checked here independently of the generator: IK of the target pose (and of the
start position under a grid of orientations) through `Robot.ik_batch`, then `Scene.collides` on the
solutions; a generated scene must have a collision-free solution within the limits at both ends.
"""

from __future__ import annotations

import itertools
import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_plan_checker import rpp_bin  # noqa: F401  (the fixture)

import rpp


def generate_cli(binary: str, out: Path, *args: str) -> dict[str, bytes]:
    r = subprocess.run([binary, "generate", *args, "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.toml"))}


def test_same_seed_gives_the_same_bytes_on_any_thread_count(rpp_bin, tmp_path):  # noqa: F811
    a = generate_cli(rpp_bin, tmp_path / "a", "--count", "12", "--seed", "42", "--threads", "1")
    b = generate_cli(rpp_bin, tmp_path / "b", "--count", "12", "--seed", "42", "--threads", "2")
    c = generate_cli(rpp_bin, tmp_path / "c", "--count", "12", "--seed", "42")
    assert len(a) == 12 and a == b == c
    # Scene i depends on (seed, i) alone: a shorter run is a prefix, another seed differs.
    assert generate_cli(rpp_bin, tmp_path / "d", "--count", "5", "--seed", "42") == dict(list(a.items())[:5])
    other = generate_cli(rpp_bin, tmp_path / "e", "--count", "12", "--seed", "43")
    assert not set(a.values()) & set(other.values())


def test_python_generate_is_the_cli_files(rpp_bin, tmp_path):  # noqa: F811
    files = generate_cli(rpp_bin, tmp_path, "--count", "6", "--seed", "5", "--robot", "ur5e")
    scenes = rpp.generate(6, 5, robot="ur5e", threads=2)
    assert [s.name + ".toml" for s in scenes] == list(files)
    for s, name in zip(scenes, files):
        loaded = rpp.Scene.from_toml(tmp_path / name)
        assert loaded.to_toml() == s.to_toml()
    assert [s.to_toml() for s in rpp.generate(6, 5, robot="ur5e", threads=1)] == [s.to_toml() for s in scenes]


def _valid_configurations(scene: rpp.Scene, poses: np.ndarray) -> np.ndarray:
    """Every IK solution within the limits of `poses` `(N, 4, 4)` that does not collide."""
    sols, counts = scene.robot.ik_batch(poses)
    qs = np.concatenate([sols[i, :n] for i, n in enumerate(counts)] or [np.zeros((0, 6))])
    return qs[~scene.collides(qs)] if len(qs) else qs


def _pose(position, rpy_deg) -> np.ndarray:
    rx, ry, rz = np.radians(rpy_deg)
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    t = np.eye(4)
    # R = Rz Ry Rx (SPEC §2).
    t[:3, :3] = [
        [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
        [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
        [-sy, cy * sx, cy * cx],
    ]
    t[:3, 3] = position
    return t


@pytest.mark.parametrize("robot", ["paper-6dof", "ur5e", "puma560"])
def test_generated_scenes_load_with_reachable_collision_free_ends(robot):
    scenes = rpp.generate(15, 3, robot=robot)
    assert len(scenes) == 15 and len({s.name for s in scenes}) == 15
    # 45° steps about every axis from the target orientation: the posture grid of the start.
    grid = [np.array(k) * 45.0 for k in itertools.product(range(8), range(8), range(8))]
    for s in scenes:
        assert s.n_obstacles >= 1 and s.search == "astar"
        assert s.start != s.target
        target = _valid_configurations(s, _pose(s.target, s.target_rpy_deg)[None])
        assert len(target) >= 1, f"{s.name}: no collision-free IK solution at the target"
        for q in target[:1]:
            np.testing.assert_allclose(s.robot.fk(q)[:3, 3], s.target, atol=1e-9)
        starts = _valid_configurations(s, np.stack([_pose(s.start, s.target_rpy_deg + g) for g in grid]))
        assert len(starts) >= 1, f"{s.name}: no collision-free IK solution at the start"


def test_generate_bad_input_is_a_clear_error(rpp_bin, tmp_path):  # noqa: F811
    with pytest.raises(rpp.UnknownPresetError, match="nope"):
        rpp.generate(2, 1, robot="nope")
    with pytest.raises(ValueError, match="count"):
        rpp.generate(10**9, 1)
    with pytest.raises(ValueError, match="threads"):
        rpp.generate(2, 1, threads=0)
    assert rpp.generate(0, 1) == []
    r = subprocess.run(
        [rpp_bin, "generate", "--count", "2", "--seed", "1", "--robot", "nope", "-o", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "nope" in r.stderr and "paper-6dof" in r.stderr and "panick" not in r.stderr
    r = subprocess.run([rpp_bin, "generate", "--count", "x", "--seed", "1", "-o", str(tmp_path)], capture_output=True, text=True)
    assert r.returncode == 2 and "--count" in r.stderr
