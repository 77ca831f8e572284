"""Many scenes on a Ray cluster (SPEC §8.7; optional: ``pip install rpp[ray]``).

:func:`plan_many` cuts the scenes into batches and runs :func:`rpp.plan_many` on each batch as one
Ray task (one task per scene would cost more in scheduling than a fast plan takes), then returns the
same list as the local call: a :class:`rpp.Plan` or a :class:`rpp.PlanningError` per scene, in
input order. Scenes travel as their TOML document and plans as their JSON (both pickle).

>>> import rpp, rpp.distributed
>>> scenes = rpp.generate(100, seed=1)
>>> results = rpp.distributed.plan_many(scenes, batch_size=25)  # doctest: +SKIP

Every machine of the cluster needs the same ``rpp`` installed. Only transport happens here: each
plan is the one ``rpp.plan`` makes of that scene alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from rpp._extras import require

if TYPE_CHECKING:
    from rpp._rpp import Plan, PlanningError, Scene

__all__ = ["plan_many"]

#: Scenes per Ray task when ``batch_size`` is not given.
DEFAULT_BATCH_SIZE = 16


def _ray() -> Any:
    """The ``ray`` module, imported on first use so that ``import rpp`` never needs it."""
    return require("ray", "ray", "rpp.distributed")


def _plan_batch(scenes: list[Scene], threads: int | None) -> list[Plan | PlanningError]:
    """One Ray task: the local :func:`rpp.plan_many` of one batch."""
    import rpp

    return rpp.plan_many(scenes, threads=threads)


def plan_many(
    scenes: Sequence[Scene],
    batch_size: int = DEFAULT_BATCH_SIZE,
    address: str | None = None,
    threads: int | None = 1,
) -> list[Plan | PlanningError]:
    """Plans ``scenes`` on Ray in batches of ``batch_size``: for each scene, in input order, its
    ``Plan`` or its ``PlanningError`` (returned, not raised), as :func:`rpp.plan_many` gives.

    Ray is started with ``ray.init(address=address)`` unless it is already initialised (then the
    running session is used and ``address`` is ignored); ``address=None`` starts a local Ray, an
    address such as ``"ray://head:10001"`` or ``"auto"`` joins an existing cluster. Each task asks
    Ray for ``threads`` CPUs and plans its batch on that many threads (``None``: every core of the
    worker's machine, one CPU asked).
    """
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ValueError(f"batch_size must be an integer >= 1, got {batch_size!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads must be an integer >= 1 or None, got {threads!r}")
    scenes = list(scenes)
    ray = _ray()
    if not scenes:
        return []
    if not ray.is_initialized():
        ray.init(address=address)
    task = ray.remote(num_cpus=threads or 1)(_plan_batch)
    futures = [task.remote(scenes[k : k + batch_size], threads) for k in range(0, len(scenes), batch_size)]
    return [result for batch in ray.get(futures) for result in batch]
