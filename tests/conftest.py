"""Shared fixtures of the Python suite: the repository root, the bundled scenes, the paper arm."""

from __future__ import annotations

from pathlib import Path

import pytest

import rpp

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def paper_arm() -> rpp.Robot:
    return rpp.Robot.preset("paper-6dof")


@pytest.fixture(scope="session")
def exp3_path() -> Path:
    return SCENES / "exp3.toml"


def exp3_dict() -> dict:
    """Scene exp3 (SPEC §6) as the dict `tomllib` would give, written out so tests can vary it."""
    return {
        "name": "exp3-dict",
        "mode": "rpp",
        "seed": 1,
        "robot": {"preset": "paper-6dof", "link_radius": 0.5, "weights": [1.0, 1.2, 1.2, 0.6, 0.2, 0.1]},
        "workspace": {"step": 1.0, "min": [-5.0, -5.0, -5.0], "max": [5.0, 5.0, 5.0]},
        "start": {"position": [0.0, -2.0, 4.0]},
        "target": {"position": [0.0, 3.0, -2.0], "rpy_deg": [43.0, 8.0, 21.0]},
        "obstacles": [
            {
                "kind": "spheres",
                "radius": 0.3,
                "centers": [[0, 2, 0], [0, 2, 2], [0, 2, 1], [0, 1, -1], [0, 2, -1], [0, 1, 1], [0, 1, 2]],
            }
        ],
        "planner": {"search": "astar"},
    }
