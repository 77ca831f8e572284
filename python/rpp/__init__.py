"""rpp: reverse path planning for 6-joint industrial arms.

A thin Python layer over the Rust core ``rpp-core``: load a scene, plan it, and work with the arm's
kinematics and collision model through numpy arrays. Angles are in degrees, lengths in metres.

>>> import rpp
>>> scene = rpp.Scene.from_toml("scenes/exp3.toml", search="astar")
>>> plan = rpp.plan(scene)
>>> plan.joints.shape[1]
6

Plotting lives in :mod:`rpp.plot` (``pip install rpp[plot]`` for matplotlib), the animated 3D viewer
in :mod:`rpp.viz` (``pip install rpp[viz]`` for Plotly), planning on a Ray cluster in
:mod:`rpp.distributed` (``pip install rpp[ray]``).
"""

from rpp._rpp import (
    Plan,
    PlanningError,
    Robot,
    RppError,
    Scene,
    SceneError,
    UnknownPresetError,
    UnsupportedRobotError,
    __version__,
    check,
    generate,
    plan,
    plan_many,
)

__all__ = [
    "Plan",
    "PlanningError",
    "Robot",
    "RppError",
    "Scene",
    "SceneError",
    "UnknownPresetError",
    "UnsupportedRobotError",
    "__version__",
    "check",
    "generate",
    "plan",
    "plan_many",
]
