"""Large batches (the threaded path of the binding, chunked over Rayon) against per-item calls.

The other suites use small batches, which run on the calling thread; these sizes exceed the
binding's thresholds (256 poses, 1024 configurations) and span several chunks, so a row written
to the wrong place, a chunk boundary off by one or an error reported for the wrong item shows.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import rpp

LIMITS = np.array([[-180, 180], [-160, 160], [-160, 160], [-180, 180], [-180, 180], [-360, 360]], dtype=float)
N = 5000
# Rows next to every plausible chunk boundary, plus the ends.
PROBES = sorted({0, 1, 255, 256, 257, 511, 512, 1023, 1024, 1025, 2047, 2048, 2049, 4095, 4096, N - 1})


@pytest.fixture(scope="module")
def qs() -> np.ndarray:
    return np.random.default_rng(11).uniform(LIMITS[:, 0], LIMITS[:, 1], size=(N, 6))


@pytest.fixture(scope="module")
def scene(exp1_path) -> rpp.Scene:
    return rpp.Scene.from_toml(exp1_path)


@pytest.fixture(scope="module")
def exp1_path(root):
    return root / "scenes" / "exp1.toml"


def test_fk_batch_rows_are_single_calls(paper_arm: rpp.Robot, qs: np.ndarray) -> None:
    ts = paper_arm.fk(qs)
    assert ts.shape == (N, 4, 4)
    for i in PROBES:
        np.testing.assert_array_equal(ts[i], paper_arm.fk(qs[i]))


def test_ik_batch_rows_solve_their_own_pose(paper_arm: rpp.Robot, qs: np.ndarray) -> None:
    poses = paper_arm.fk(qs)
    sols, counts = paper_arm.ik_batch(poses)
    assert sols.shape == (N, 8, 6) and counts.shape == (N,)
    # Every pose came from a configuration inside the limits, so it has a solution, and each one
    # found reproduces that pose (a row written for a neighbour would not).
    assert counts.min() >= 1
    for i in PROBES:
        n = counts[i]
        assert not np.isnan(sols[i, :n]).any() and np.isnan(sols[i, n:]).all()
        for s in sols[i, :n]:
            np.testing.assert_allclose(paper_arm.fk(s), poses[i], atol=1e-8)
        single = paper_arm.ik(poses[i])
        for r in sols[i, :n]:
            assert np.min(np.max(np.abs(single - r), axis=1)) < 1e-9


def test_ik_batch_is_the_same_in_one_call_or_in_small_serial_calls(paper_arm: rpp.Robot, qs: np.ndarray) -> None:
    poses = paper_arm.fk(qs)
    sols, counts = paper_arm.ik_batch(poses)
    # Slices of 100 stay below the threading threshold: bit-identical results on any path.
    parts = [paper_arm.ik_batch(poses[k : k + 100]) for k in range(0, N, 100)]
    np.testing.assert_array_equal(sols, np.concatenate([p[0] for p in parts]))
    np.testing.assert_array_equal(counts, np.concatenate([p[1] for p in parts]))


def test_non_contiguous_inputs_give_the_same_rows(paper_arm: rpp.Robot, qs: np.ndarray, scene) -> None:
    poses = paper_arm.fk(qs)
    strided = poses[::2]
    assert not strided.flags.c_contiguous
    a, ca = paper_arm.ik_batch(strided)
    b, cb = paper_arm.ik_batch(np.ascontiguousarray(strided))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ca, cb)
    fortran = np.asfortranarray(qs)
    np.testing.assert_array_equal(scene.collides(fortran), scene.collides(qs))
    np.testing.assert_array_equal(paper_arm.fk(fortran), paper_arm.fk(qs))


def test_collides_and_clearance_batches_are_single_calls(scene, qs: np.ndarray) -> None:
    hits = scene.collides(qs)
    clear = scene.clearance(qs)
    assert hits.dtype == np.bool_ and hits.shape == (N,) and clear.shape == (N,)
    # Both outcomes occur, else the probes would not tell rows apart.
    assert 0 < hits.sum() < N
    np.testing.assert_array_equal(hits, clear <= 0.0)
    for i in PROBES:
        assert scene.collides(qs[i]) is bool(hits[i])
        assert scene.clearance(qs[i]) == clear[i]


def test_first_bad_pose_of_a_large_batch_is_reported(paper_arm: rpp.Robot, qs: np.ndarray) -> None:
    poses = paper_arm.fk(qs)
    poses[4321, 3, 3] = 2.0
    poses[2100, :3, :3] *= 1.5
    with pytest.raises(ValueError, match=re.escape("poses[2100] is not a rigid transform")):
        paper_arm.ik_batch(poses)


def test_first_non_finite_entry_of_a_large_batch_is_reported(scene, qs: np.ndarray) -> None:
    bad = qs.copy()
    bad[3001, 0] = np.inf
    bad[1500, 3] = np.nan
    for call in (scene.collides, scene.clearance, rpp.Robot.preset("paper-6dof").fk):
        with pytest.raises(ValueError, match=re.escape("at [1500, 3]")):
            call(bad)
