"""Refactoring guard: every bundled, generated and custom scene plans byte-identically (timings
aside) to the plans recorded in `tests/data/plan_digests.json`.

The digests are not evidence that a plan is right (the checker in `test_plan_checker.py` is); they
pin behaviour across a change that must not alter it, such as the restructuring of issue 10 (they were
recorded with the commit before it, 9c899f1). A change that alters plans on purpose re-records them
with `python tests/test_plan_regression.py --write` and says so in its commit message.

Scenes are planned with the settings in `PINNED` so that later defaults (SPEC §8) do not move the
paper's plans: the guard covers the paper's algorithm (greedy Phase 2, sampled motion checks).
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_plan_checker import (  # noqa: E402
    CUSTOM,
    N_GENERATED,
    SCENES,
    paper_scene,
    rpp_bin,  # noqa: F401  (the fixture)
    run_plan,
    scene_toml,
    without_times,
)

DIGESTS = Path(__file__).resolve().parent / "data" / "plan_digests.json"
#: Overrides that keep the paper's algorithm where a newer default differs: SPEC §8.5 certifies the
#: motion between samples and tests self-collision by default; the paper checks samples only. SPEC
#: §8.4 scales the default `singularity_eps` with the arm (1e-3 stays for the paper arm; the
#: ur5e/puma scenes would move).
PINNED: list[str] = [
    "--set",
    "planner.motion_check=sampled",
    "--set",
    "planner.self_collision=false",
    # SPEC §8.1 made Phase 2 `global` the default; the guard pins greedy (Algorithm 1).
    "--set",
    "planner.phase2=greedy",
    "--set",
    "planner.singularity_eps=0.001",
]

#: Fields SPEC §8.8 adds to the plan document that only state the settings (the pinned ones above):
#: left out of the digest, so that it pins the plan as SPEC §7 defines it.
SETTINGS_ONLY = {"planner": ("motion_check", "certify_depth", "self_collision"), "robot": ("self_collision_exempt",)}




def cases() -> list[tuple[str, str | None, dict | None, list[str]]]:
    """(case id, bundled scene path or None, generated scene dict or None, extra CLI args)."""
    out = []
    for p in SCENES:
        out.append((f"{p.stem}-dyna-q", str(p), None, []))
        out.append((f"{p.stem}-astar", str(p), None, ["--search", "astar"]))
    for i in range(N_GENERATED):
        out.append((f"gen{i}", None, paper_scene(i), []))
    for s in CUSTOM:
        out.append((s["name"], None, s, []))
    return out


#: Fields SPEC §8.6 adds to every plan (the timing of the trajectory and the limits it used). The
#: digests were recorded before timing existed; the geometry they pin does not depend on it.
TIMING_FIELDS = {"t_s", "duration_s", "max_velocity_ratio", "max_acceleration_ratio",
                 "max_velocity_deg_s", "max_acceleration_deg_s2"}


def without_timing(doc):
    if isinstance(doc, dict):
        return {k: without_timing(v) for k, v in doc.items() if k not in TIMING_FIELDS}
    if isinstance(doc, list):
        return [without_timing(v) for v in doc]
    return doc


def digest(doc) -> str:
    doc = without_timing(without_times(doc))
    for block, keys in SETTINGS_ONLY.items():
        for k in keys:
            doc.get(block, {}).pop(k, None)
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def plan_digest(binary: str, tmp: Path, case) -> str:
    name, path, scene, extra = case
    if path is None:
        path = tmp / f"{name}.toml"
        Path(path).write_text(scene_toml(scene))
    rc, doc, err, _ = run_plan(binary, Path(path), tmp / f"{name}.json", *PINNED, *extra)
    assert rc in (0, 1), f"{name}: exit {rc}: {err}"
    return digest(doc)


CASES = cases()


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_plan_is_unchanged(rpp_bin, tmp_path, case):  # noqa: F811
    recorded = json.loads(DIGESTS.read_text())
    assert case[0] in recorded, f"no recorded digest for {case[0]}: re-record with --write"
    assert plan_digest(rpp_bin, tmp_path, case) == recorded[case[0]], f"plan of {case[0]} changed"


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: RPP_BIN=target/release/rpp python tests/test_plan_regression.py --write")
    import os
    import tempfile

    binary = os.environ.get("RPP_BIN", str(Path(__file__).resolve().parent.parent / "target/release/rpp"))
    with tempfile.TemporaryDirectory() as d:
        out = {c[0]: plan_digest(binary, Path(d), c) for c in CASES}
    DIGESTS.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"recorded {len(out)} digests in {DIGESTS}")
