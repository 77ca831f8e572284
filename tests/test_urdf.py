"""`Robot.from_urdf` (SPEC §8.4): a URDF chain, mounted on a base with a tool, from Python."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import numpy as np
import pytest

import rpp

UR5 = Path(__file__).resolve().parent.parent / "robots" / "ur5.urdf"


def _pose(xyz, rz_deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(rz_deg)), np.sin(np.radians(rz_deg))
    t = np.eye(4)
    t[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    t[:3, 3] = xyz
    return t


def test_base_and_tool_compose_around_the_chain() -> None:
    plain = rpp.Robot.from_urdf(UR5, "base_link", "tool0")
    base, tool = _pose([0.2, -0.1, 0.4], 30.0), _pose([0.0, 0.0, 0.15], 0.0)
    mounted = rpp.Robot.from_urdf(str(UR5), "base_link", "tool0", base=base, tool=tool)
    np.testing.assert_allclose(mounted.base @ np.eye(4), mounted.base)
    rng = np.random.default_rng(3)
    for q in rng.uniform(-170, 170, (50, 6)):
        np.testing.assert_allclose(mounted.fk(q), base @ plain.fk(q) @ tool, atol=1e-12)
        # Every IK answer reproduces the pose, and the sampled q is among them (mod 360°).
        pose = mounted.fk(q)
        sols = mounted.ik(pose)
        assert len(sols) > 0
        for s in sols:
            np.testing.assert_allclose(mounted.fk(s), pose, atol=1e-9)
        wrapped = (sols - q[None, :] + 180.0) % 360.0 - 180.0
        assert np.min(np.max(np.abs(wrapped), axis=1)) < 1e-6


def test_a_mounted_urdf_arm_pickles_with_its_base_and_tool() -> None:
    base, tool = _pose([0.0, 0.0, 0.4], 90.0), _pose([0.0, 0.05, 0.1], 0.0)
    r = rpp.Robot.from_urdf(UR5, "base_link", "tool0", base=base, tool=tool)
    q = [10, -40, 60, -20, 30, 50]
    for other in (pickle.loads(pickle.dumps(r)), copy.deepcopy(r)):
        np.testing.assert_array_equal(other.fk(q), r.fk(q))
        np.testing.assert_array_equal(other.base, r.base)
        np.testing.assert_array_equal(other.tool, r.tool)


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("base_link", "no_such_link"), "no_such_link"),
        (("nowhere", "tool0"), "nowhere"),
    ],
)
def test_a_missing_link_is_named(args: tuple[str, str], needle: str) -> None:
    with pytest.raises(Exception, match=needle):
        rpp.Robot.from_urdf(UR5, *args)


def test_a_bad_base_matrix_is_refused() -> None:
    with pytest.raises(ValueError, match="base"):
        rpp.Robot.from_urdf(UR5, "base_link", "tool0", base=np.ones((4, 4)))
    with pytest.raises(ValueError, match="4x4"):
        rpp.Robot.from_urdf(UR5, "base_link", "tool0", tool=np.eye(3))
