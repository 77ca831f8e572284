"""rpp.plot draws without error (when matplotlib is installed) and imports lazily."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rpp


def test_import_rpp_does_not_import_matplotlib() -> None:
    code = "import sys, rpp, rpp.plot; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_frames_end_at_the_flange(paper_arm: rpp.Robot) -> None:
    q = [10, -20, 30, 40, -50, 60]
    f = paper_arm.frames(q)
    assert f.shape == (7, 4, 4)
    np.testing.assert_allclose(f[0], np.eye(4), atol=0)
    np.testing.assert_allclose(f[6], paper_arm.fk(q), atol=1e-12)  # the paper arm has no tool


def test_plots(exp3_path: Path, paper_arm: rpp.Robot) -> None:
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import rpp.plot

    scene = rpp.Scene.from_toml(exp3_path, search="astar")
    plan = rpp.plan(scene)
    ax = rpp.plot.plot_path(plan, scene)
    assert len(ax.lines) >= 1
    ax = rpp.plot.plot_joints(plan)
    assert len(ax.lines) >= 6
    ax = rpp.plot.plot_arm(plan, paper_arm)
    assert len(ax.lines) == 1 + len(plan.nodes)


def test_plot_path_draws_every_shape_and_the_anchors() -> None:
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import rpp.plot
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    table = Path(__file__).resolve().parent.parent / "scenes" / "cells" / "table.toml"
    scene = rpp.Scene.from_toml(table, search="astar")
    plan = rpp.plan(scene)
    ax = rpp.plot.plot_path(plan, scene)
    surfaces = [c for c in ax.collections if isinstance(c, Poly3DCollection)]
    # Two cans (one surface each) and a bottle (a band and two end spheres); the table is a wire box.
    assert len(surfaces) == 2 + 3
    labels = ax.get_legend_handles_labels()[1]
    assert "start anchor" in labels and "target anchor" in labels
    # The table's 12 edges are drawn as lines besides the path.
    assert len(ax.lines) == 1 + 12


def test_velocities_and_accelerations_come_from_the_timing(exp3_path: Path) -> None:
    """SPEC §8.6: per-sample joint velocities/accelerations (the core's, not re-derived) within the
    robot's limits and consistent with finite differences of the samples over ``times``."""
    import json

    plan = rpp.plan(rpp.Scene.from_toml(exp3_path, search="astar"))
    robot = json.loads(plan.to_json())["robot"]
    vmax = np.array(robot["max_velocity_deg_s"])
    amax = np.array(robot["max_acceleration_deg_s2"])
    t, q, v, a = plan.times, plan.trajectory, plan.velocities, plan.accelerations
    assert v.shape == a.shape == q.shape and v.dtype == np.float64
    assert np.all(np.abs(v) <= vmax * (1 + 1e-6))
    assert np.all(np.abs(a) <= amax * (1 + 1e-6))
    np.testing.assert_allclose(v[0], 0, atol=1e-9)
    np.testing.assert_allclose(v[-1], 0, atol=1e-9)
    # Between samples the finite difference is the mean velocity, which differs from the mean of
    # the end velocities by at most amax·Δt/4 (|q̈| ≤ amax), and the timed path is within the
    # blends' δ = 1e-4 rad of each sample (TIMING_MAX_DEVIATION): 2δ/Δt more.
    dt = np.diff(t)
    keep = dt > 1e-6
    fd = np.diff(q, axis=0)[keep] / dt[keep, None]
    mean = 0.5 * (v[1:] + v[:-1])[keep]
    bound = amax * dt[keep, None] / 4 + 2 * np.degrees(1e-4) / dt[keep, None] + 1e-6
    assert np.all(np.abs(fd - mean) <= bound), np.max(np.abs(fd - mean) / bound)
    assert np.median(np.abs(fd - mean) / vmax) < 1e-2


def test_plot_velocities_and_accelerations(exp3_path: Path) -> None:
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import json

    import rpp.plot

    plan = rpp.plan(rpp.Scene.from_toml(exp3_path, search="astar"))
    robot = json.loads(plan.to_json())["robot"]
    for fn, values, key in (
        (rpp.plot.plot_velocities, plan.velocities, "max_velocity_deg_s"),
        (rpp.plot.plot_accelerations, plan.accelerations, "max_acceleration_deg_s2"),
    ):
        ax = fn(plan)
        assert len(ax.lines) == 6 + 12, "one line per joint, then ±limit per joint"
        for j in range(6):
            np.testing.assert_array_equal(ax.lines[3 * j].get_ydata(), values[:, j])
            np.testing.assert_array_equal(ax.lines[3 * j].get_xdata(), plan.times)
            limits = sorted(ax.lines[3 * j + k].get_ydata()[0] for k in (1, 2))
            assert limits == [-robot[key][j], robot[key][j]]
