"""Type stubs of the extension module ``rpp._rpp`` (every public name; see ``rpp.__all__``)."""

from os import PathLike
from typing import Any, Callable, Mapping, Sequence, TypedDict, final

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]

class DhRow(TypedDict):
    alpha_deg: float
    a: float
    d: float
    offset_deg: float
    min_deg: float
    max_deg: float

class Node(TypedDict):
    position: list[float]
    rpy_deg: list[float]
    joints_deg: list[float]

class BlockedNode(TypedDict):
    position: list[float]
    reasons: dict[str, int]

class Progress(TypedDict):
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

class PlanningError(RppError):
    """Planning ran and failed."""

    kind: str
    """``target_infeasible``, ``start_infeasible``, ``phase1_no_path``, ``phase1_not_converged``
    or ``max_alternations``."""
    blocked: list[BlockedNode]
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
    ) -> Robot: ...
    @property
    def name(self) -> str: ...
    @property
    def dh(self) -> list[DhRow]: ...
    @property
    def link_radii(self) -> list[float]: ...
    @property
    def weights(self) -> list[float]: ...
    def fk(self, q_deg: ArrayLike) -> FloatArray:
        """``(6,)`` → ``(4, 4)``; ``(N, 6)`` → ``(N, 4, 4)``."""
    def frames(self, q_deg: ArrayLike) -> FloatArray:
        """Frames 0..6 at ``(6,)`` degrees, ``(7, 4, 4)``."""
    def ik(self, pose: ArrayLike) -> FloatArray:
        """All solutions within the limits, ``(k, 6)`` degrees."""
    def ik_batch(self, poses_in: ArrayLike) -> tuple[FloatArray, npt.NDArray[np.int64]]:
        """``(N, 4, 4)`` → ``((N, 8, 6)`` NaN-padded degrees, ``(N,)`` counts)."""
    def jacobian(self, q_deg: ArrayLike) -> FloatArray:
        """``(6, 6)`` geometric Jacobian."""

@final
class Scene:
    """A loaded, validated scene (SPEC §6)."""

    @staticmethod
    def from_toml(
        path: str | PathLike[str],
        *,
        seed: int | None = None,
        mode: str | None = None,
        search: str | None = None,
        reward: str | None = None,
        episodes: int | None = None,
        planning_steps: int | None = None,
        early_stop: bool | None = None,
        max_alternations: int | None = None,
        selection: str | None = None,
        interpolation: str | None = None,
        prune_unreachable: bool | None = None,
    ) -> Scene: ...
    @staticmethod
    def from_dict(
        d: Mapping[str, Any],
        *,
        seed: int | None = None,
        mode: str | None = None,
        search: str | None = None,
        reward: str | None = None,
        episodes: int | None = None,
        planning_steps: int | None = None,
        early_stop: bool | None = None,
        max_alternations: int | None = None,
        selection: str | None = None,
        interpolation: str | None = None,
        prune_unreachable: bool | None = None,
    ) -> Scene: ...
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
    def collides(self, q_deg: ArrayLike) -> Any:
        """``(6,)`` → bool; ``(N, 6)`` → ``(N,)`` bool array."""
    def clearance(self, q_deg: ArrayLike) -> Any:
        """``(6,)`` → float metres; ``(N, 6)`` → ``(N,)`` array."""

@final
class Plan:
    """A successful plan."""

    @property
    def status(self) -> str: ...
    @property
    def scene(self) -> str: ...
    @property
    def nodes(self) -> list[Node]: ...
    @property
    def positions(self) -> FloatArray: ...
    @property
    def joints(self) -> FloatArray: ...
    @property
    def trajectory(self) -> FloatArray: ...
    @property
    def segments(self) -> npt.NDArray[np.int64]: ...
    @property
    def metrics(self) -> dict[str, Any]: ...
    def to_json(self) -> str: ...

def plan(
    scene: Scene,
    progress: Callable[[Progress], object] | None = None,
    threads: int | None = None,
) -> Plan:
    """Plans a scene with the GIL released; a failed plan raises PlanningError."""
