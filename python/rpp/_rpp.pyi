"""Type stubs of the extension module ``rpp._rpp`` (every public name; see ``rpp.__all__``)."""

from os import PathLike
from typing import Any, Callable, Literal, Mapping, NotRequired, Sequence, TypedDict, final

import numpy as np
import numpy.typing as npt

__version__: str

_ArrayLike = npt.ArrayLike
_FloatArray = npt.NDArray[np.float64]

class _DhRow(TypedDict):
    alpha_deg: float
    a: float
    d: float
    offset_deg: float
    min_deg: float
    max_deg: float

class _Node(TypedDict):
    position: list[float]
    rpy_deg: list[float]
    joints_deg: list[float]

class _BlockedNode(TypedDict, total=False):
    position: list[float]
    reasons: dict[str, int]
    failed_at: list[float]
    """Where Phase 2 failed, when that node (the Phase-1 goal) could not be blocked."""

class _Capsules(TypedDict):
    a: _FloatArray
    """One end of each centre segment, ``(k, 3)`` (``(N, k, 3)`` for a batch), metres."""
    b: _FloatArray
    """The other end, same shape."""
    radius: _FloatArray
    link: npt.NDArray[np.int64]
    label: list[str]

class _LearningCurve(TypedDict):
    steps: npt.NDArray[np.int64]
    reached_goal: npt.NDArray[np.bool_]
    greedy_steps: list[int | None]

class _Reachability(TypedDict):
    position: list[float]
    orientations: int
    feasible_orientations: int
    ik_solutions: int
    within_limits: int
    non_singular: int
    collision_free: int
    anchor: NotRequired[list[float] | None]
    """SPEC §8.2: present for an end off the lattice, its first anchor (None: no anchor)."""

class _SceneReport(TypedDict):
    scene: str
    lattice_dims: list[int]
    lattice_states: int
    blocked_by_obstacles: int
    pruned_unreachable: int
    start: _Reachability
    target: _Reachability
    self_collision: bool
    self_collision_exempt: list[tuple[str, str]]

class _Progress(TypedDict):
    stage: Literal["phase1", "prune", "phase2"]
    done: int
    total: int
    run: int
    episode: int
    episodes: int
    greedy_steps: int | None

class RppError(Exception):
    """Base class of every error rpp raises (besides FileNotFoundError and ValueError)."""

class SceneError(RppError):
    """A scene is malformed."""

    key: str | None
    """Dotted key path (``planner.episodes``), when the problem is at one key."""
    source: str
    """The file (or ``<dict>``) the scene came from."""

class UnknownPresetError(RppError):
    """No built-in robot of that name; the message lists the known ones."""

class UnsupportedRobotError(RppError):
    """The arm is not one the closed-form IK solves; the message says which structure was found."""

class PlanningError(RppError):
    """Planning ran and failed."""

    kind: str
    """``target_infeasible``, ``start_infeasible``, ``phase1_no_path``, ``phase1_not_converged``
    or ``max_alternations``."""
    blocked: list[_BlockedNode]
    def to_json(self) -> str:
        """The failed-plan document ``rpp-plan/1`` (``status: "failed"``)."""

@final
class Robot:
    """A 6R arm in modified (Craig) DH. Angles in degrees, lengths in metres."""

    @staticmethod
    def preset(name: str) -> Robot: ...
    @staticmethod
    def from_dh(
        rows: Sequence[Sequence[float] | Mapping[str, float]],
        link_radius: float = 0.5,
        weights: Sequence[float] | None = None,
        name: str = "custom",
        link_radii: Sequence[float] | None = None,
    ) -> Robot: ...
    @staticmethod
    def from_urdf(
        path: str | PathLike[str],
        base_link: str,
        tip_link: str,
        base: _ArrayLike | None = None,
        tool: _ArrayLike | None = None,
    ) -> Robot:
        """The chain from `base_link` to `tip_link` of a URDF file (SPEC §8.4), mounted at `base`
        (4x4 world pose of `base_link`) with `tool` (4x4 `tip_link` -> TCP)."""
    @property
    def base(self) -> _FloatArray:
        """World pose of frame 0, (4, 4)."""
    @property
    def tool(self) -> _FloatArray:
        """Flange (frame 6) -> tool centre point, (4, 4)."""
    @property
    def name(self) -> str: ...
    @property
    def dh(self) -> list[_DhRow]: ...
    @property
    def link_radii(self) -> list[float]: ...
    @property
    def weights(self) -> list[float]: ...
    def fk(self, q_deg: _ArrayLike) -> _FloatArray:
        """``(6,)`` → ``(4, 4)``; ``(N, 6)`` → ``(N, 4, 4)``."""
    def frames(self, q_deg: _ArrayLike) -> _FloatArray:
        """Frames 0..6 at ``(6,)`` degrees, ``(7, 4, 4)``."""
    def capsules(self, q_deg: _ArrayLike, collision_model: str = "full", safety_factor: float = 1.0) -> _Capsules:
        """The collision capsules (SPEC §4) at ``(6,)`` or ``(N, 6)`` degrees, as the planner builds them."""
    def ik(self, pose: _ArrayLike) -> _FloatArray:
        """All solutions within the limits, ``(k, 6)`` degrees."""
    def ik_batch(self, poses_in: _ArrayLike) -> tuple[_FloatArray, npt.NDArray[np.int64]]:
        """``(N, 4, 4)`` → ``((N, 8, 6)`` NaN-padded degrees, ``(N,)`` counts)."""
    def jacobian(self, q_deg: _ArrayLike) -> _FloatArray:
        """``(6, 6)`` geometric Jacobian."""

@final
class Scene:
    """A loaded, validated scene (SPEC §6)."""

    @staticmethod
    def from_toml(path: str | PathLike[str], **overrides: Any) -> Scene:
        """Loads a TOML scene; ``**overrides`` set any scene key as the file spells it
        (``search="astar"``, ``episodes=2000``, ``seed=3``, ``**{"workspace.step": 0.5}``; a bare
        name is a ``[planner]`` key except ``seed``, ``mode`` and ``name``)."""
    @staticmethod
    def from_dict(d: Mapping[str, Any], **overrides: Any) -> Scene:
        """A scene from a dict of the TOML schema; ``**overrides`` as ``from_toml``."""
    def to_toml(self) -> str:
        """The scene document as TOML text, overrides set."""
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def search(self) -> str: ...
    @property
    def robot(self) -> Robot: ...
    @property
    def start(self) -> list[float]: ...
    @property
    def target(self) -> list[float]: ...
    @property
    def target_rpy_deg(self) -> list[float]: ...
    @property
    def n_obstacles(self) -> int: ...
    def collides(self, q_deg: _ArrayLike) -> Any:
        """``(6,)`` → bool; ``(N, 6)`` → ``(N,)`` bool array."""
    def clearance(self, q_deg: _ArrayLike) -> Any:
        """``(6,)`` → float metres; ``(N, 6)`` → ``(N,)`` array."""

@final
class Plan:
    """A successful plan."""

    @property
    def status(self) -> str: ...
    @property
    def scene(self) -> str: ...
    @property
    def nodes(self) -> list[_Node]: ...
    @property
    def positions(self) -> _FloatArray: ...
    @property
    def joints(self) -> _FloatArray: ...
    @property
    def trajectory(self) -> _FloatArray: ...
    @property
    def segments(self) -> npt.NDArray[np.int64]: ...
    @property
    def on_blend(self) -> npt.NDArray[np.bool_]:
        """Whether each sample lies on a corner blend (SPEC §8.6), ``(m,)`` bool."""
    @property
    def times(self) -> _FloatArray:
        """Time of each trajectory sample, ``(m,)`` seconds (SPEC §8.6)."""
    @property
    def velocities(self) -> _FloatArray:
        """Joint velocities at each trajectory sample, ``(m, 6)`` deg/s (the core's timing)."""
    @property
    def accelerations(self) -> _FloatArray:
        """Joint accelerations at each trajectory sample, ``(m, 6)`` deg/s² (the core's timing)."""
    @property
    def metrics(self) -> dict[str, Any]: ...
    @property
    def learning_curve(self) -> _LearningCurve: ...
    def tool_path(self, scene: Scene) -> _FloatArray:
        """The tool point at every trajectory sample, ``(m, 3)`` metres."""
    def to_json(self) -> str: ...

def plan(
    scene: Scene,
    progress: Callable[[_Progress], object] | None = None,
    threads: int | None = None,
) -> Plan:
    """Plans a scene with the GIL released; a failed plan raises PlanningError."""

def check(scene: Scene) -> _SceneReport:
    """What the planner makes of a scene without planning (as ``rpp check``)."""

def plan_many(scenes: Sequence[Scene], threads: int | None = None) -> list[Plan | PlanningError]:
    """Plans many scenes with the GIL released; each entry is the scene's Plan or its PlanningError."""

def generate(count: int, seed: int, robot: str = "paper-6dof", threads: int | None = None) -> list[Scene]:
    """Random scenes (as ``rpp generate``): obstacles, a reachable collision-free start and target;
    deterministic in ``seed`` on any ``threads``."""
