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
