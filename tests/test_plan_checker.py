"""Runs the CLI on the bundled scenes and on seeded random scenes, and checks every plan it writes
with the independent checker `plan_checker.py` (numpy only, no rpp import) against the SPEC.

Also checks the checker: its kinematics against numbers the SPEC fixes, its Jacobian against finite
differences, and that it catches plans tampered with in each way it is meant to detect.

The CLI is `$RPP_BIN`, else `target/release/rpp` after `cargo build --release -p rpp-cli`.
"""

from __future__ import annotations

import copy
import json
import math
import os
import random
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import plan_checker as pc  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
#: Each plan run must end within this (SPEC has no figure; the brief's budget per run).
RUN_TIMEOUT_S = 20.0

PAPER_DH = [
    (0.0, 0.0, 0.0, -180, 180),
    (90.0, 0.0, -1.14, -160, 160),
    (0.0, -3.0, 1.14, -160, 160),
    (0.0, -3.0, -1.06, -180, 180),
    (90.0, 0.0, 1.14, -180, 180),
    (-90.0, 0.0, 1.0, -360, 360),
]


def dh_dicts(rows):
    return [
        {"alpha_deg": al, "a": a, "d": d, "offset_deg": 0.0, "min_deg": lo, "max_deg": hi} for al, a, d, lo, hi in rows
    ]


# ------------------------------------------------------------------------------------------ the CLI


@pytest.fixture(scope="session")
def rpp_bin() -> str:
    if os.environ.get("RPP_BIN"):
        return os.environ["RPP_BIN"]
    exe = ROOT / "target" / "release" / "rpp"
    if shutil.which("cargo"):
        r = subprocess.run(
            ["cargo", "build", "--release", "-q", "-p", "rpp-cli"], cwd=ROOT, capture_output=True, text=True, timeout=1800
        )
        if r.returncode != 0 and not exe.exists():
            pytest.fail(f"cargo build failed:\n{r.stderr[-2000:]}")
    if not exe.exists():
        pytest.skip("no RPP_BIN and no target/release/rpp")
    return str(exe)


def run_plan(rpp_bin: str, scene: Path, out: Path, *extra: str):
    """`rpp plan SCENE -o OUT --quiet`: (exit code, plan document or None, stderr, seconds)."""
    t0 = time.monotonic()
    try:
        r = subprocess.run(
            [rpp_bin, "plan", str(scene), "-o", str(out), "--quiet", *extra],
            capture_output=True,
            text=True,
            timeout=RUN_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"rpp plan {scene} {' '.join(extra)} ran longer than {RUN_TIMEOUT_S} s")
    dt = time.monotonic() - t0
    doc = json.loads(out.read_text()) if out.exists() else None
    return r.returncode, doc, r.stderr, dt


def assert_plan_valid(rc: int, doc, stderr: str, scene: Path):
    """Exit 0 → an ok plan with no violation; exit 1 → a valid failed plan; anything else fails.

    A `target_infeasible` failure is audited too: a numerical IK of our own (damped least squares
    from random starts) must not find a valid configuration at the target.
    """
    where = f"{scene}\n{scene.read_text() if scene.suffix == '.toml' and scene.parent != ROOT / 'scenes' else ''}"
    assert rc in (0, 1), f"exit {rc} (stderr: {stderr.strip()}) for {where}"
    assert doc is not None, f"exit {rc} but no plan JSON written for {where}"
    assert doc["status"] == ("ok" if rc == 0 else "failed"), f"exit {rc} with status {doc['status']!r} for {where}"
    violations = pc.check_plan(doc)
    assert not violations, f"{len(violations)} violation(s) for {where}:\n" + "\n".join(violations)
    if doc["status"] == "failed" and doc["error"]["kind"] == "target_infeasible":
        q = pc.find_valid_configuration(doc, doc["target"]["position"], doc["target"]["rpy_deg"], seeds=300)
        assert q is None, f"target_infeasible, but joints {q.tolist()} reach the target validly, for {where}"


# --------------------------------------------------------------------------------- scene generators


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    return repr(float(v)) if isinstance(v, float) else str(v)


def scene_toml(scene: dict) -> str:
    """A scene dict (SPEC §6 layout) as TOML; `robot.joints` and `obstacles` become arrays of tables."""
    lines = []
    for key in ("name", "mode", "seed"):
        if key in scene:
            lines.append(f"{key} = {toml_value(scene[key])}")
    for table in ("robot", "workspace", "start", "target", "planner"):
        if table not in scene:
            continue
        lines.append(f"\n[{table}]")
        for k, v in scene[table].items():
            if k != "joints":
                lines.append(f"{k} = {toml_value(v)}")
        for row in scene[table].get("joints", []):
            lines.append(f"\n[[{table}.joints]]")
            lines += [f"{k} = {toml_value(v)}" for k, v in row.items()]
    for ob in scene.get("obstacles", []):
        lines.append("\n[[obstacles]]")
        lines += [f"{k} = {toml_value(v)}" for k, v in ob.items()]
    return "\n".join(lines) + "\n"


def random_obstacles(rng: random.Random, keep_free, box_lo, box_hi, n_spheres, n_boxes, r_range, h_range, base_clear):
    """Spheres and boxes inside the workspace that leave `keep_free` points strictly outside (margin
    0.1 × the largest radius) and keep `base_clear` off the base (an obstacle on link 1 makes every plan fail)."""
    scale = r_range[1]
    out = []
    while sum(1 for o in out if o["kind"] == "sphere") < n_spheres:
        c = [round(rng.uniform(box_lo, box_hi), 2) for _ in range(3)]
        r = round(rng.uniform(*r_range), 3)
        if math.dist(c, (0, 0, 0)) < base_clear + r:
            continue
        if all(math.dist(c, p) > r + 0.1 * scale for p in keep_free):
            out.append({"kind": "sphere", "center": c, "radius": r})
    while sum(1 for o in out if o["kind"] == "box") < n_boxes:
        c = [round(rng.uniform(box_lo, box_hi), 2) for _ in range(3)]
        h = [round(rng.uniform(*h_range), 3) for _ in range(3)]
        if all(abs(c[a]) < h[a] + base_clear for a in range(3)):
            continue
        if all(any(abs(p[a] - c[a]) > h[a] + 0.1 * scale for a in range(3)) for p in keep_free):
            out.append({"kind": "box", "center": c, "half_extents": h})
    return out


def lattice_point(rng: random.Random, lo: float, step: float, n: int, rmin: float, rmax: float, z0: float = 0.0):
    """A lattice point `lo + step * i` whose distance from (0, 0, z0) is in [rmin, rmax], off the base axis."""
    while True:
        p = [round(lo + step * rng.randrange(n), 6) for _ in range(3)]
        if rmin <= math.dist(p, (0, 0, z0)) <= rmax and (abs(p[0]) > 1e-9 or abs(p[1]) > 1e-9):
            return p


def random_rpy(rng: random.Random):
    return [rng.randint(-179, 180), rng.randint(-90, 90), rng.randint(-179, 180)]


def paper_scene(i: int, base: int = 7000) -> dict:
    """Generated scene number i: the paper arm in [-5, 5]^3, step 1, options varied by i."""
    rng = random.Random(base + i)
    start = lattice_point(rng, -5.0, 1.0, 11, 2.0, 6.5)
    target = lattice_point(rng, -5.0, 1.0, 11, 2.0, 6.5)
    while target == start:
        target = lattice_point(rng, -5.0, 1.0, 11, 2.0, 6.5)
    planner = {"search": "astar"}
    if i % 10 == 3:
        planner = {"search": "dyna-q", "episodes": 2000}
    if i % 3 == 1:
        planner["collision_model"] = "paper"
    if i % 4 == 2:
        planner["safety_factor"] = 1.2
    if i % 7 == 6:
        planner["interpolation"] = "joint"
    if i % 11 == 9:
        planner["selection"] = "first"
    scene = {
        "name": f"gen{i}",
        "mode": "fp" if i % 8 == 5 else "rpp",
        "seed": i + 1,
        "robot": {"preset": "paper-6dof"},
        "workspace": {"step": 1.0, "min": [-5.0, -5.0, -5.0], "max": [5.0, 5.0, 5.0]},
        "start": {"position": start},
        "target": {"position": target, "rpy_deg": random_rpy(rng)},
        "obstacles": random_obstacles(
            rng, [start, target], -5.0, 5.0, rng.randint(3, 15), rng.randint(0, 2), (0.2, 0.6), (0.2, 1.0), 1.0
        ),
        "planner": planner,
    }
    if scene["mode"] == "fp" and i % 16 == 13:
        scene["start"]["rpy_deg"] = random_rpy(rng)
    return scene


def custom_scenes() -> list[dict]:
    """Custom-DH robots and the small presets (ur5e at step 0.1, puma560)."""
    out = []
    # UR5e geometry × 5 with joint offsets (checks that FK adds offset to the joint angle), own limits.
    ur5x = [
        (0.0, 0.0, 0.8125, 0.0, -180, 180),
        (90.0, 0.0, 0.0, 90.0, -170, 170),
        (0.0, -2.125, 0.0, 0.0, -170, 170),
        (0.0, -1.961, 0.6665, -90.0, -180, 180),
        (90.0, 0.0, 0.4985, 0.0, -180, 180),
        (-90.0, 0.0, 0.498, 0.0, -360, 360),
    ]
    joints = [
        {"alpha_deg": al, "a": a, "d": d, "offset_deg": off, "min_deg": lo, "max_deg": hi}
        for al, a, d, off, lo, hi in ur5x
    ]
    for j in range(3):
        rng = random.Random(9100 + j)
        start = lattice_point(rng, -4.0, 1.0, 9, 1.5, 3.6, 0.8125)
        target = lattice_point(rng, -4.0, 1.0, 9, 1.5, 3.6, 0.8125)
        while target == start:
            target = lattice_point(rng, -4.0, 1.0, 9, 1.5, 3.6, 0.8125)
        out.append(
            {
                "name": f"ur5x{j}",
                "seed": 3,
                "robot": {"name": "ur5x", "joints": joints, "link_radius": 0.2},
                "workspace": {"step": 1.0, "min": [-4.0, -4.0, -4.0], "max": [4.0, 4.0, 4.0]},
                "start": {"position": start},
                "target": {"position": target, "rpy_deg": random_rpy(rng)},
                "obstacles": random_obstacles(rng, [start, target], -4.0, 4.0, 5, 1, (0.1, 0.4), (0.1, 0.5), 1.2),
                "planner": {"search": "astar", "collision_model": "paper" if j == 1 else "full"},
            }
        )
    # The paper arm written out row by row, narrower limits, per-link radii.
    rows = [
        {"alpha_deg": al, "a": a, "d": d, "offset_deg": 0.0, "min_deg": lo * 0.9, "max_deg": hi * 0.9}
        for al, a, d, lo, hi in PAPER_DH
    ]
    for j in range(2):
        rng = random.Random(9200 + j)
        start = lattice_point(rng, -5.0, 1.0, 11, 2.0, 6.5)
        target = lattice_point(rng, -5.0, 1.0, 11, 2.0, 6.5)
        out.append(
            {
                "name": f"paper-rows{j}",
                "seed": 5,
                "robot": {"joints": rows, "link_radii": [0.5, 0.45, 0.4, 0.35, 0.3, 0.3]},
                "workspace": {"step": 1.0, "min": [-5.0, -5.0, -5.0], "max": [5.0, 5.0, 5.0]},
                "start": {"position": start},
                "target": {"position": target, "rpy_deg": random_rpy(rng)},
                "obstacles": random_obstacles(rng, [start, target], -5.0, 5.0, 8, 1, (0.2, 0.6), (0.2, 0.8), 1.0),
                "planner": {"search": "astar", "safety_factor": 1.1 if j else 1.0},
            }
        )
    # ur5e preset on a small box, lattice step 0.1.
    for j in range(3):
        rng = random.Random(9300 + j)
        start = lattice_point(rng, -0.6, 0.1, 13, 0.35, 0.75, 0.1625)
        target = lattice_point(rng, -0.6, 0.1, 13, 0.35, 0.75, 0.1625)
        while target == start:
            target = lattice_point(rng, -0.6, 0.1, 13, 0.35, 0.75, 0.1625)
        out.append(
            {
                "name": f"ur5e{j}",
                "seed": 11,
                "robot": {"preset": "ur5e"},
                "workspace": {"step": 0.1, "min": [-0.6, -0.6, -0.6], "max": [0.6, 0.6, 0.6]},
                "start": {"position": start},
                "target": {"position": target, "rpy_deg": random_rpy(rng)},
                "obstacles": random_obstacles(rng, [start, target], -0.6, 0.6, 4, j % 2, (0.03, 0.06), (0.03, 0.1), 0.2),
                "planner": {"search": "astar", "motion_step_m": 0.02, "interpolation": "joint" if j == 2 else "cartesian"},
            }
        )
    # puma560 (spherical wrist): a different IK family.
    rng = random.Random(9400)
    start = lattice_point(rng, -0.8, 0.1, 17, 0.3, 0.8)
    target = lattice_point(rng, -0.8, 0.1, 17, 0.3, 0.8)
    out.append(
        {
            "name": "puma",
            "seed": 2,
            "robot": {"preset": "puma560"},
            "workspace": {"step": 0.1, "min": [-0.8, -0.8, -0.8], "max": [0.8, 0.8, 0.8]},
            "start": {"position": start},
            "target": {"position": target, "rpy_deg": random_rpy(rng)},
            "obstacles": random_obstacles(rng, [start, target], -0.8, 0.8, 3, 0, (0.03, 0.06), (0.03, 0.1), 0.25),
            "planner": {"search": "astar", "motion_step_m": 0.05},
        }
    )
    return out


def mounted_scenes() -> list[dict]:
    """SPEC §8.4: the ur5 preset on a pedestal (base off the origin, turned) with a gripper (tool
    offset and turned, tool_radius, two finger capsules). Not pinned by the regression guard (new
    robot keys); planned and checked with base and tool applied by the checker."""
    out = []
    for j in range(3):
        rng = random.Random(9500 + j)
        base = [0.2 * j, -0.1 * j, 0.4]
        lo = [base[0] - 0.7, base[1] - 0.7, 0.0]

        def point():
            while True:
                p = [round(lo[0] + 0.1 * rng.randrange(15), 10), round(lo[1] + 0.1 * rng.randrange(15), 10),
                     round(0.1 * rng.randrange(3, 10), 10)]
                r = math.dist(p, base)
                if 0.35 < r < 0.75 and max(abs(p[0] - base[0]), abs(p[1] - base[1])) > 0.2:
                    return p

        start = point()
        target = point()
        while target == start:
            target = point()
        out.append(
            {
                "name": f"ur5-pedestal{j}",
                "seed": 2,
                "robot": {
                    "preset": "ur5",
                    "link_radius": 0.05,
                    "base": {"position": base, "rpy_deg": [0.0, 0.0, 30.0 * j]},
                    "tool": {"position": [0.0, 0.02 * j, 0.12], "rpy_deg": [0.0, 0.0, 15.0 * j]},
                    "tool_radius": 0.025,
                    "tool_capsules": [
                        {"a": [0.0, 0.03, -0.04], "b": [0.0, 0.03, 0.0], "radius": 0.01},
                        {"a": [0.0, -0.03, -0.04], "b": [0.0, -0.03, 0.0], "radius": 0.01},
                    ],
                },
                "workspace": {"step": 0.1, "min": lo, "max": [lo[0] + 1.4, lo[1] + 1.4, 1.0]},
                "start": {"position": start},
                "target": {"position": target, "rpy_deg": [180.0, 0.0, 45.0 * j]},
                "obstacles": [
                    {"kind": "box", "center": [base[0], base[1], 0.175], "half_extents": [0.12, 0.12, 0.175]},
                ],
                "planner": {"search": "astar", "posture_step_deg": 45.0},
            }
        )
    return out


N_GENERATED = 40
CUSTOM = custom_scenes()
MOUNTED = mounted_scenes()


# ------------------------------------------------------------------------------------ CLI × checker


@pytest.mark.parametrize("search", ["astar", "dyna-q"])
@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_bundled_scene_plans_pass_the_checker(rpp_bin, tmp_path, scene, search):
    extra = ["--search", "astar"] if search == "astar" else []
    rc, doc, err, _ = run_plan(rpp_bin, scene, tmp_path / "plan.json", *extra)
    assert rc == 0, f"{scene.name} {search}: exit {rc}: {err}"
    assert_plan_valid(rc, doc, err, scene)


@pytest.mark.parametrize("i", range(N_GENERATED))
def test_generated_scene_plans_pass_the_checker(rpp_bin, tmp_path, i):
    path = tmp_path / f"gen{i}.toml"
    path.write_text(scene_toml(paper_scene(i)))
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "plan.json")
    assert_plan_valid(rc, doc, err, path)


@pytest.mark.parametrize("scene", CUSTOM, ids=[s["name"] for s in CUSTOM])
def test_custom_robot_plans_pass_the_checker(rpp_bin, tmp_path, scene):
    path = tmp_path / f"{scene['name']}.toml"
    path.write_text(scene_toml(scene))
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "plan.json")
    assert_plan_valid(rc, doc, err, path)


@pytest.mark.parametrize("scene", MOUNTED, ids=[s["name"] for s in MOUNTED])
def test_mounted_robot_plans_pass_the_checker(rpp_bin, tmp_path, scene):
    path = tmp_path / f"{scene['name']}.toml"
    path.write_text(scene_toml(scene))
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "plan.json")
    assert rc == 0, f"{scene['name']}: exit {rc}: {err}"
    assert_plan_valid(rc, doc, err, path)
    assert "base" in doc["robot"] and "tool" in doc["robot"] and len(doc["robot"]["tool_capsules"]) == 2
    # The checker really applies them: without the base (or the tool) the FK misses every node.
    no_base = copy.deepcopy(doc)
    del no_base["robot"]["base"]
    assert "fk" in _kinds(pc.check_plan(no_base))
    no_tool = copy.deepcopy(doc)
    del no_tool["robot"]["tool"]
    assert "fk" in _kinds(pc.check_plan(no_tool))


def without_times(doc):
    if isinstance(doc, dict):
        return {k: without_times(v) for k, v in doc.items() if not k.endswith("time_s")}
    if isinstance(doc, list):
        return [without_times(v) for v in doc]
    return doc


@pytest.mark.parametrize("which", ["exp3-dyna-q", "gen3-dyna-q", "gen2-astar"])
def test_plans_do_not_depend_on_the_thread_count(rpp_bin, tmp_path, which):
    """SPEC §5.2/§5.3: the same scene and seed give the same plan on any number of threads."""
    if which.startswith("exp3"):
        path = ROOT / "scenes" / "exp3.toml"
    else:
        path = tmp_path / "s.toml"
        path.write_text(scene_toml(paper_scene(int(which[3]))))
    docs = []
    for threads in ("1", "2"):
        rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / f"p{threads}.json", "--threads", threads)
        assert rc in (0, 1), err
        docs.append(without_times(doc))
    assert docs[0] == docs[1]


# Defects beyond §5.4's letter (every sample valid, but the motion between two samples is not), each a
# reproducer found by this file's generator. SPEC §8.5's certified motion check (the default) must
# remove them; with `motion_check = "sampled"` they are still there, so the dense check can fail.
CONTINUITY_CASES = [
    # segment 0 samples 3->4: det J -0.567 -> +0.584 (IK branch switch across a singularity within a
    # 3.76° step; joint-linear |det J| drops to 5e-4 < eps).
    pytest.param(ROOT / "scenes" / "exp3.toml", ["--search", "astar"], id="exp3-det-sign-change"),
    # cartesian, segment 4 samples 80->81: link M2->O3 enters sphere 12 by 2.7 mm between samples.
    pytest.param((47, 20000), [], id="gen20047-collision-between-samples"),
]


def _continuity_path(tmp_path, scene):
    if isinstance(scene, tuple):
        path = tmp_path / "s.toml"
        path.write_text(scene_toml(paper_scene(*scene)))
        return path
    return scene


@pytest.mark.parametrize("scene, extra", CONTINUITY_CASES)
def test_certified_motion_is_free_between_samples(rpp_bin, tmp_path, scene, extra):
    """SPEC §8.5: with the certified check a plan is free and non-singular between samples (dense
    joint-linear check, 100 points per interval); a scene that then cannot be planned fails cleanly."""
    path = _continuity_path(tmp_path, scene)
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "p.json", *extra, "--set", "planner.motion_check=certified")
    assert rc in (0, 1), err
    assert doc["planner"]["motion_check"] == "certified"
    violations = pc.check_plan(doc, dense=100)
    assert not violations, "\n".join(violations)


@pytest.mark.parametrize("scene, extra", CONTINUITY_CASES)
def test_sampled_motion_still_shows_the_defect(rpp_bin, tmp_path, scene, extra):
    """The same scenes with §5.4's sampled check: every sample passes, the dense check does not."""
    path = _continuity_path(tmp_path, scene)
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "p.json", *extra, "--set", "planner.motion_check=sampled")
    assert rc == 0, err
    assert pc.check_plan(doc) == []
    violations = pc.check_plan(doc, dense=100)
    assert any("between samples" in v for v in violations), violations


def test_joint_motion_may_cross_a_singularity(rpp_bin, tmp_path):
    """SPEC §8.5 rejects a det J sign change in Cartesian motion only: gen20006's joint-space move
    passes theta5 = 0 between samples, which the dense check accepts, and is otherwise free."""
    path = _continuity_path(tmp_path, (6, 20000))
    rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / "p.json")
    assert rc in (0, 1), err
    assert doc["planner"]["interpolation"] == "joint"
    violations = pc.check_plan(doc, dense=100)
    assert not violations, "\n".join(violations)


#: Generated plans the dense check runs over: 100 in CI (about 5 s each on a loaded 2-core machine);
#: `RPP_DENSE_PLANS=1000` for the issue-14 acceptance run.
N_DENSE = int(os.environ.get("RPP_DENSE_PLANS", "100"))


def test_certified_generated_plans_are_free_between_samples(rpp_bin, tmp_path):
    """N_DENSE generated scenes (A*, small lattice) planned with the certified check: no plan has a
    penetration, self-contact or (Cartesian) singular crossing at 100 joint-linear points per interval."""
    bad, planned = [], 0
    for i in range(N_DENSE):
        scene = paper_scene(i, 40000)
        scene["planner"]["search"] = "astar"
        path = tmp_path / f"g{i}.toml"
        path.write_text(scene_toml(scene))
        rc, doc, err, _ = run_plan(rpp_bin, path, tmp_path / f"g{i}.json")
        assert rc in (0, 1), f"gen40000+{i}: exit {rc}: {err}"
        if rc == 0:
            planned += 1
            v = pc.check_plan(doc, dense=100)
            if v:
                bad.append(f"gen{40000 + i}: {v[:3]}")
    assert not bad, "\n".join(bad[:20])
    assert planned >= N_DENSE // 4, f"only {planned} of {N_DENSE} scenes planned"


# ------------------------------------------------------------------------------ checking the checker


def test_fk_matches_the_spec_home_pose():
    """SPEC §3: at q = 0 the paper arm's end-effector is at (-6, 0.06, -1.14)."""
    f = pc.fk_frames(pc.dh_table({"dh": dh_dicts(PAPER_DH)}), np.zeros(6))
    np.testing.assert_allclose(f[0, 6, :3, 3], [-6.0, 0.06, -1.14], atol=1e-12)


def test_rpy_is_extrinsic_xyz():
    """SPEC §2: R = Rz Ry Rx; rolling 90° sends world y to z, then yaw 90° sends x to y."""
    r = pc.rpy_matrix([90.0, 0.0, 0.0])
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    r = pc.rpy_matrix([90.0, 0.0, 90.0])
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)  # roll leaves x, yaw turns it to y
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, 1], atol=1e-15)  # roll y -> z, yaw leaves z


def test_jacobian_det_matches_finite_differences():
    """det J from the checker equals det of a numerically differentiated twist Jacobian."""
    dh = pc.dh_table({"dh": dh_dicts(PAPER_DH)})
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-150, 150, 6)
        f0 = pc.fk_frames(dh, q)[0, 6]
        cols = []
        h = 1e-6
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = math.degrees(h)
            f1 = pc.fk_frames(dh, q + dq)[0, 6]
            v = (f1[:3, 3] - f0[:3, 3]) / h
            w_hat = (f1[:3, :3] @ f0[:3, :3].T - np.eye(3)) / h
            cols.append(np.r_[v, w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]])
        num = np.linalg.det(np.array(cols).T)
        assert abs(num - pc.jacobian_det(pc.fk_frames(dh, q))[0]) < 1e-4 * max(1.0, abs(num))


def test_wrist_singularity_has_zero_det():
    """θ5 = 0 aligns z4 and z6 (a wrist singularity of the UR family): det J = 0."""
    dh = pc.dh_table({"dh": dh_dicts(PAPER_DH)})
    assert abs(pc.jacobian_det(pc.fk_frames(dh, [10, 20, 30, 40, 0, 50]))[0]) < 1e-9
    assert abs(pc.jacobian_det(pc.fk_frames(dh, [10, 20, 30, 40, 60, 50]))[0]) > 1e-2


def test_segment_box_distance_is_exact():
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0])
    a = np.array([[2.0, -1.0, 0.5], [3.0, 3.0, 3.0], [0.5, 0.5, 0.5]])
    b = np.array([[2.0, 2.0, 0.5], [4.0, 3.0, 3.0], [5.0, 5.0, 5.0]])
    np.testing.assert_allclose(pc.segment_box_distance(a, b, lo, hi), [1.0, math.sqrt(12.0), 0.0], atol=1e-12)


@pytest.fixture(scope="module")
def good_plan(rpp_bin, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("good") / "exp3.json"
    rc, doc, err, _ = run_plan(rpp_bin, ROOT / "scenes" / "exp3.toml", out, "--search", "astar")
    assert rc == 0, err
    assert pc.check_plan(doc) == []
    return doc


def _tamper(doc, fn):
    d = copy.deepcopy(doc)
    fn(d)
    return pc.check_plan(d)


def _kinds(violations):
    return {v.split("]")[0].lstrip("[") for v in violations}


def test_checker_catches_tampered_plans(good_plan):
    """Each kind of defect the checker exists for is reported under its name."""
    mid = len(good_plan["trajectory"]) // 2

    def joint_nudge(d):
        d["nodes"][2]["joints_deg"][1] += 1e-3

    def non_neighbour(d):
        d["nodes"][1]["position"][0] += 2.0

    def big_jump(d):
        d["trajectory"][mid]["joints_deg"][0] += 30.0

    def metric(d):
        d["metrics"]["joint_travel_deg"][3] += 1e-4

    def limits(d):
        d["robot"]["dh"][1]["max_deg"] = 10.0

    def singular(d):
        d["robot"]["singularity_eps"] = 1e9

    def sphere_on_elbow(d):
        q = d["trajectory"][mid]["joints_deg"]
        f = pc.fk_frames(pc.dh_table(d["robot"]), q)[0]
        elbow = f[3, :3, 3]
        d["obstacles"].append({"kind": "sphere", "center": elbow.tolist(), "radius": 0.01})

    def box_on_wrist(d):
        q = d["trajectory"][mid]["joints_deg"]
        f = pc.fk_frames(pc.dh_table(d["robot"]), q)[0]
        # A box whose face is 0.45 m from the O4->O5 segment's start: within the 0.5 m capsule.
        c = f[4, :3, 3] + np.array([0.0, 0.0, 0.55])
        d["obstacles"].append({"kind": "box", "center": c.tolist(), "half_extents": [0.1, 0.1, 0.1]})

    def target_rpy(d):
        d["target"]["rpy_deg"][0] += 1.0

    def failed_bad(d):
        d.update(status="failed", nodes=[], trajectory=[])
        d["error"] = {"kind": "oops", "message": "", "blocked": [{"position": [0, 0], "reasons": {"limits:j9": 0}}]}

    cases = {
        "fk": joint_nudge,
        "nodes": non_neighbour,
        "jump": big_jump,
        "metrics": metric,
        "limits": limits,
        "singular": singular,
        "collision": sphere_on_elbow,
        "target": target_rpy,
        "failed": failed_bad,
    }
    for kind, fn in cases.items():
        got = _tamper(good_plan, fn)
        want = "nodes" if kind == "target" else kind
        assert want in _kinds(got), f"{kind}: {got}"
    assert "collision" in _kinds(_tamper(good_plan, box_on_wrist))
    # a failed plan with every field right passes
    ok_fail = copy.deepcopy(good_plan)
    ok_fail.update(status="failed", nodes=[], trajectory=[])
    ok_fail["error"] = {
        "kind": "max_alternations",
        "message": "no plan",
        "blocked": [{"position": [0.0, 1.0, 2.0], "reasons": {"no_ik": 3, "limits:j4": 2, "collision:O2->M2": 5}}],
    }
    assert pc.check_plan(ok_fail) == []


def test_checker_catches_a_point_off_the_line(good_plan):
    """Cartesian samples must lie on the segment: replacing one with a joint-space midpoint is caught."""
    d = copy.deepcopy(good_plan)
    tr = d["trajectory"]
    i = next(k for k in range(1, len(tr) - 1) if tr[k - 1]["segment"] == tr[k + 1]["segment"] == tr[k]["segment"])
    tr[i]["joints_deg"] = ((np.array(tr[i - 1]["joints_deg"]) + np.array(tr[i + 1]["joints_deg"])) / 2 + 2.0).tolist()
    assert "line" in _kinds(pc.check_plan(d))


def test_checker_catches_a_collision_between_sparse_samples(good_plan):
    """With `dense`, an obstacle the arm sweeps through between two samples is reported."""
    d = copy.deepcopy(good_plan)
    tr = d["trajectory"]
    idx = [i for i, s in enumerate(tr) if s["segment"] == 0]
    mid = tr[idx[len(idx) // 2]]["joints_deg"]
    d["trajectory"] = [tr[idx[0]], tr[idx[-1]]] + tr[idx[-1] + 1 :]
    f = pc.fk_frames(pc.dh_table(d["robot"]), mid)[0]
    d["obstacles"] = [{"kind": "sphere", "center": f[6, :3, 3].tolist(), "radius": 0.01}]
    p0 = pc.fk_frames(pc.dh_table(d["robot"]), [tr[idx[0]]["joints_deg"], tr[idx[-1]]["joints_deg"]])
    # the obstacle is clear of both kept samples' tool link, so only the dense pass can see it
    assert all(pc.point_segment_distance(f[6, :3, 3][None], p0[i, 5, :3, 3][None], p0[i, 6, :3, 3][None])[0] > 0.6 for i in (0, 1))
    assert "between_samples" in _kinds(pc.check_plan(d, dense=20))


def test_cli_entry_point(good_plan, tmp_path):
    p = tmp_path / "p.json"
    p.write_text(json.dumps(good_plan))
    r = subprocess.run([sys.executable, str(Path(pc.__file__)), str(p)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    bad = copy.deepcopy(good_plan)
    bad["metrics"]["path_length_m"] += 1.0
    p.write_text(json.dumps(bad))
    r = subprocess.run([sys.executable, str(Path(pc.__file__)), str(p)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "path_length_m" in r.stdout


# ------------------------------------------------------------ real cells (SPEC §8.2, §8.3)

CELLS = sorted((ROOT / "scenes" / "cells").glob("*.toml"))


@pytest.mark.parametrize("scene", CELLS, ids=[p.stem for p in CELLS])
def test_cell_scene_plans_pass_the_checker(rpp_bin, tmp_path, scene):
    """The bundled UR5 cells (rotated boxes, a MoveIt YAML, cylinders, a capsule; ends off the
    lattice) plan with A* and pass the independent checker, ending exactly at the target."""
    rc, doc, err, _ = run_plan(rpp_bin, scene, tmp_path / "plan.json", "--search", "astar")
    assert rc == 0, f"{scene.name}: exit {rc}: {err}"
    assert_plan_valid(rc, doc, err, scene)
    assert doc["target"].get("anchor") is not None and doc["start"].get("anchor") is not None
    assert doc["nodes"][-1]["position"] == doc["target"]["position"]
    assert doc["nodes"][0]["position"] == doc["start"]["position"]
    assert doc["metrics"]["target_pose_error"]["position_m"] <= 1e-9
    assert doc["metrics"]["target_pose_error"]["rotation_deg"] <= 1e-9
    kinds = {o["kind"] for o in doc["obstacles"]}
    assert kinds & {"cylinder", "capsule"} or any(o.get("quat_xyzw") for o in doc["obstacles"])


def test_segment_distance_to_rotated_box_cylinder_capsule():
    """Worked by hand: a box turned 90° about z swaps its x and y extents; a cylinder along z; a
    capsule's distance is to its axis segment minus nothing (the radius is returned apart)."""
    a, b = np.array([[0.0, 0.5, 0.0]]), np.array([[0.0, 2.0, 0.0]])
    box = {"kind": "box", "center": [0, 0, 0], "half_extents": [0.3, 0.1, 0.1]}
    turned = dict(box, quat_xyzw=[0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)])
    assert abs(pc.segment_obstacle_distance(a, b, box)[0][0] - 0.4) < 1e-9
    assert abs(pc.segment_obstacle_distance(a, b, turned)[0][0] - 0.2) < 1e-9
    cyl = {"kind": "cylinder", "center": [0, 0, 0], "radius": 0.2, "length": 1.0}
    assert abs(pc.segment_obstacle_distance(a, b, cyl)[0][0] - 0.3) < 1e-9
    cap = {"kind": "capsule", "a": [-1, 0, 0], "b": [1, 0, 0], "radius": 0.1}
    d, extra = pc.segment_obstacle_distance(a, b, cap)
    assert abs(d[0] - 0.5) < 1e-9 and extra == 0.1


def test_checker_catches_a_bad_anchor_and_a_blocked_connector(rpp_bin, tmp_path):
    scene = ROOT / "scenes" / "cells" / "shelf.toml"
    rc, doc, err, _ = run_plan(rpp_bin, scene, tmp_path / "plan.json", "--search", "astar")
    assert rc == 0, err

    def far_anchor(d):
        d["target"]["anchor"] = [v + 0.5 for v in d["target"]["anchor"]]

    def cylinder_on_connector(d):
        t, an = np.array(d["target"]["position"]), np.array(d["target"]["anchor"])
        mid = ((t + an) / 2).tolist()
        d["obstacles"].append({"kind": "cylinder", "center": mid, "radius": 0.002, "length": 0.01})

    assert "nodes" in _kinds(_tamper(doc, far_anchor))
    assert "obstacle" in _kinds(_tamper(doc, cylinder_on_connector))
