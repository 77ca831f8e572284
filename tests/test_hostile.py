"""Hostile and careless input (issue 19): no hang, no silently wrong answer, no lost file.

Each test names the numbered item of the issue it guards; each failed on the code before the fix.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import rpp
from conftest import exp3_dict

ROOT = Path(__file__).resolve().parent.parent
EXP3 = ROOT / "scenes" / "exp3.toml"


def _rpy_pose(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = [x, y, z]
    return t


def _poses(n: int) -> np.ndarray:
    robot = rpp.Robot.preset("paper-6dof")
    rng = np.random.default_rng(0)
    q = rng.uniform(-150, 150, size=(n, 6))
    return robot.fk(q)


def _child_ik(_: int) -> int:
    robot = rpp.Robot.preset("paper-6dof")
    _, counts = robot.ik_batch(_poses(2000))
    return int(counts.sum())


def _child_plan(_: int) -> int:
    scene = rpp.Scene.from_toml(str(EXP3), search="astar")
    return len(rpp.plan(scene).nodes)


# 1. Forked children hang ----------------------------------------------------------------------


@pytest.mark.skipif(sys.platform != "linux", reason="fork start method")
def test_forked_children_run_batches_and_plans_after_the_parent_used_the_pool() -> None:
    robot = rpp.Robot.preset("paper-6dof")
    _, counts = robot.ik_batch(_poses(2000))  # the parent's pool is now running
    expected = int(counts.sum())
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(2) as pool:
        ik = pool.map_async(_child_ik, range(2))
        plans = pool.map_async(_child_plan, range(2))
        assert ik.get(timeout=60) == [expected, expected]
        assert all(n >= 2 for n in plans.get(timeout=120))


# 2. Ctrl-C stops planning from Python -------------------------------------------------------


def _interrupt_after(code: str, delay: float) -> tuple[subprocess.CompletedProcess[str], float]:
    """Runs `code` in a fresh interpreter, sends SIGINT once it printed `ready`; returns the
    result and the seconds from the signal to the exit."""
    proc = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(code)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    assert proc.stdout is not None
    assert proc.stdout.readline().strip() == "ready"
    time.sleep(delay)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the plan did not stop on SIGINT")
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), time.monotonic() - t0


LONG_PLAN = """
import sys, rpp
scene = rpp.Scene.from_toml("scenes/exp3.toml", episodes=10**6, early_stop=False)
print("ready", flush=True)
try:
    rpp.plan(scene{extra})
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(7)
print("finished", flush=True)
"""


def test_sigint_stops_a_long_plan_with_keyboard_interrupt() -> None:
    r, took = _interrupt_after(LONG_PLAN.format(extra=""), 1.0)
    assert r.returncode == 7, r.stderr
    assert "interrupted" in r.stdout
    assert took < 2.0  # 0.2 s of planning latency plus interpreter shutdown


def test_sigint_stops_a_plan_with_a_progress_callback() -> None:
    r, took = _interrupt_after(LONG_PLAN.format(extra=", progress=lambda p: None"), 1.0)
    assert r.returncode == 7, r.stderr
    assert took < 2.0


def test_sigint_stops_plan_many() -> None:
    # Three plans of minutes each: without the signal reaching the core the call would run on.
    code = LONG_PLAN.replace("rpp.plan(scene{extra})", "rpp.plan_many([scene, scene, scene])")
    r, took = _interrupt_after(code, 1.0)
    assert r.returncode == 7, r.stderr
    assert "interrupted" in r.stdout
    assert took < 2.0


def test_a_raising_progress_callback_cancels_the_plan() -> None:
    scene = rpp.Scene.from_toml(str(EXP3), episodes=10**6, early_stop=False)
    calls = []

    def progress(p: dict) -> None:
        calls.append(p["episode"])
        raise RuntimeError("stop")

    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="stop"):
        rpp.plan(scene, progress=progress)
    assert time.monotonic() - t0 < 5.0  # 10^6 episodes would take minutes
    assert len(calls) == 1


def _cli() -> list[str] | None:
    return [os.environ["RPP_BIN"]] if os.environ.get("RPP_BIN") else None


def test_cli_stops_on_sigint_with_status_130() -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    proc = subprocess.Popen(
        [*cli, "plan", str(EXP3), "--set", "planner.episodes=1000000", "--set", "planner.early_stop=false", "-q"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=10)
    # Rust keeps the default SIGINT disposition: killed by the signal, which a shell shows as 130.
    assert proc.returncode in (-signal.SIGINT, 130)


# 3. One threads limit ----------------------------------------------------------------------


def test_threads_above_the_core_limit_are_refused_before_any_thread_starts(exp3_path: Path) -> None:
    scene = rpp.Scene.from_toml(str(exp3_path), search="astar")
    t0 = time.monotonic()
    with pytest.raises(ValueError, match=r"1\.\.=1024"):
        rpp.plan(scene, threads=10000)
    with pytest.raises(ValueError, match=r"1\.\.=1024"):
        rpp.plan(scene, threads=0)
    assert time.monotonic() - t0 < 1.0
    assert len(rpp.plan(scene, threads=1024).nodes) >= 2


# 4. Wide joint limits ------------------------------------------------------------------------


def _dh_wide(deg: float) -> list[dict]:
    rows = rpp.Robot.preset("paper-6dof").dh
    for r in rows:
        r["min_deg"], r["max_deg"] = -deg, deg
    return rows


def test_joint_limits_beyond_720_degrees_are_refused_naming_the_key() -> None:
    with pytest.raises(ValueError, match=r"`min_deg`.*±720"):
        rpp.Robot.from_dh(_dh_wide(3600))
    rows = _dh_wide(180)
    rows[5]["max_deg"] = 1e6
    with pytest.raises(ValueError, match=r"joint 6: `max_deg` = (1000000|1e6)°"):
        rpp.Robot.from_dh(rows)


def test_joint_limits_of_720_degrees_still_list_their_equivalents() -> None:
    robot = rpp.Robot.from_dh(_dh_wide(720))
    t = robot.fk([10, 20, 30, 40, 50, 60])
    sols = robot.ik(t)
    # Each joint has at least 4 equivalents in [-720, 720]: 8 branches would give >= 4^6 * k rows.
    assert len(sols) >= 4**6
    assert np.allclose(robot.fk(sols[: 64]), t, atol=1e-9)


def test_scene_with_wide_limits_is_refused_at_load_time() -> None:
    d = exp3_dict()
    d["robot"] = {"joints": [dict(r) for r in _dh_wide(3600)]}
    with pytest.raises(rpp.SceneError, match="720"):
        rpp.Scene.from_dict(d)


# 5. Atomic writes, no overwriting the scene ----------------------------------------------------


def test_cli_refuses_to_write_the_plan_over_its_scene(tmp_path: Path) -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    scene = tmp_path / "s.toml"
    scene.write_text(EXP3.read_text())
    before = scene.read_bytes()
    for flag in ("-o", "--csv"):
        r = subprocess.run([*cli, "plan", str(scene), "--search", "astar", flag, str(scene)], capture_output=True, text=True)
        assert r.returncode == 2
        assert "overwrite the scene" in r.stderr
        assert scene.read_bytes() == before


def _small_files() -> None:
    # A full disk, as seen by the writer: writes past 4 KiB fail with EFBIG (not a signal).
    import resource

    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))


def test_cli_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    old = tmp_path / "plan.json"
    old.write_text("old plan")
    r = subprocess.run(
        [*cli, "plan", str(EXP3), "--search", "astar", "-o", str(old), "-q"],
        capture_output=True,
        text=True,
        preexec_fn=_small_files,
    )
    assert r.returncode == 2, r.stderr
    assert old.read_text() == "old plan"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_cli_writes_the_plan_whole(tmp_path: Path) -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    out = tmp_path / "plan.json"
    r = subprocess.run([*cli, "plan", str(EXP3), "--search", "astar", "-o", str(out), "--csv", str(tmp_path / "t.csv"), "--svg", str(tmp_path / "svg"), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.read_text().startswith("{")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json", "svg", "t.csv"]
    assert (tmp_path / "svg" / "arm.svg").read_text().lstrip().startswith("<svg")


# 6. Silently wrong results ------------------------------------------------------------------


def test_safety_factor_is_bounded() -> None:
    with pytest.raises(rpp.SceneError, match=r"safety_factor.*\[1, 100\].*1e155") as e:
        rpp.Scene.from_toml(str(EXP3), safety_factor=1e155)
    assert e.value.key == "planner.safety_factor"
    rpp.Scene.from_toml(str(EXP3), safety_factor=100)


def test_workspace_step_larger_than_the_box_is_refused() -> None:
    d = exp3_dict()
    d["workspace"]["step"] = 1e7
    with pytest.raises(rpp.SceneError, match="larger than the workspace box") as e:
        rpp.Scene.from_dict(d)
    assert e.value.key == "workspace.step"


def test_ik_of_huge_translations_is_empty_never_nan() -> None:
    robot = rpp.Robot.preset("paper-6dof")
    for x in (1e300, 1e80, 1e12, 100.0):
        assert robot.ik(_rpy_pose(x, 0, 0)).shape == (0, 6)
    sols, counts = robot.ik_batch(np.stack([_rpy_pose(1e80, 0, 0), _rpy_pose(1e300, 1, 0)]))
    assert counts.tolist() == [0, 0]


def test_cli_ik_of_a_huge_pose_prints_no_nan() -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    r = subprocess.run([*cli, "ik", "--pose", "1e300,0,0,0,0,0"], capture_output=True, text=True)
    assert "NaN" not in r.stdout and "nan" not in r.stdout.lower()
    assert r.returncode == 1


def test_ik_solutions_reproduce_their_pose() -> None:
    robot = rpp.Robot.preset("paper-6dof")
    for t in _poses(50):
        sols = robot.ik(t)
        if len(sols):
            assert np.allclose(robot.fk(sols), t, atol=1e-6)


def test_start_next_to_the_target_is_refused_as_start_equal_to_target() -> None:
    d = exp3_dict()
    d["start"]["position"] = list(d["target"]["position"])
    with pytest.raises(rpp.SceneError) as same:
        rpp.Scene.from_dict(d)
    d["start"]["position"] = [d["target"]["position"][0] + 1e-10, *d["target"]["position"][1:]]
    with pytest.raises(rpp.SceneError) as close:
        rpp.Scene.from_dict(d)
    assert same.value.key == close.value.key == "target.position"
    assert "nothing to plan" in str(close.value)


def test_weights_are_bounded() -> None:
    d = exp3_dict()
    d["robot"]["weights"] = [1e308, 1, 1, 1, 1, 1]
    with pytest.raises(rpp.SceneError, match=r"1e308.*bound 1e6") as e:
        rpp.Scene.from_dict(d)
    assert e.value.key == "robot.weights"


def test_posture_step_of_1e12_is_refused() -> None:
    with pytest.raises(rpp.SceneError, match="180°/n") as e:
        rpp.Scene.from_toml(str(EXP3), posture_step_deg=1e12)
    assert e.value.key == "planner.posture_step_deg"


# 7. ik_batch out of memory -----------------------------------------------------------------


def test_ik_batch_out_of_memory_raises_memory_error() -> None:
    code = """
    import numpy as np, resource, rpp
    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
    robot = rpp.Robot.preset("paper-6dof")
    # A broadcast view: 6e6 poses cost no memory, their (N, 8, 6) answer 2.3 GB.
    poses = np.broadcast_to(np.eye(4), (6_000_000, 4, 4))
    try:
        robot.ik_batch(poses)
    except MemoryError as e:
        print("memory error:", e)
    """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "memory error" in r.stdout


# 8. Pickle and copy ---------------------------------------------------------------------------


def test_robot_scene_and_planning_error_pickle_and_copy() -> None:
    import copy
    import pickle

    robot = rpp.Robot.preset("paper-6dof")
    q = [10, 20, 30, 40, 50, 60]
    for r in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot), copy.copy(robot)):
        assert r.name == robot.name
        assert r.dh == robot.dh and r.link_radii == robot.link_radii and r.weights == robot.weights
        assert np.array_equal(r.fk(q), robot.fk(q))

    scene = rpp.Scene.from_toml(str(EXP3), search="astar", seed=5)
    back = pickle.loads(pickle.dumps(scene))
    assert back.to_toml() == scene.to_toml() and back.seed == 5 and back.source == scene.source
    assert np.array_equal(rpp.plan(back).joints, rpp.plan(scene).joints)

    d = exp3_dict()
    d["obstacles"] = [{"kind": "sphere", "center": [0, 0.5, 1.5], "radius": 1.2}]
    with pytest.raises(rpp.PlanningError) as e:
        rpp.plan(rpp.Scene.from_dict(d))
    err = pickle.loads(pickle.dumps(e.value))
    assert isinstance(err, rpp.PlanningError)
    assert err.kind == e.value.kind and err.blocked == e.value.blocked
    assert err.to_json() == e.value.to_json()
    assert str(err) == str(e.value)


def _fail_in_worker(_: int) -> None:
    d = exp3_dict()
    d["obstacles"] = [{"kind": "sphere", "center": [0, 0.5, 1.5], "radius": 1.2}]
    rpp.plan(rpp.Scene.from_dict(d))


def test_a_failure_in_a_spawn_pool_worker_keeps_kind_and_blocked() -> None:
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as pool:
        with pytest.raises(rpp.PlanningError) as e:
            pool.map(_fail_in_worker, [0], chunksize=1)
    assert isinstance(e.value.kind, str) and e.value.kind
    assert isinstance(e.value.blocked, list)


# 9. Messages that point the right way -------------------------------------------------------


def test_from_dict_names_the_key_of_a_nan() -> None:
    d = exp3_dict()
    d["target"]["rpy_deg"] = [43.0, float("nan"), 21.0]
    with pytest.raises(rpp.SceneError, match="finite") as e:
        rpp.Scene.from_dict(d)
    assert e.value.key == "target.rpy_deg[1]"
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(str(EXP3), alpha=float("inf"))
    assert e.value.key == "alpha"


def test_from_dict_takes_numpy_values() -> None:
    d = exp3_dict()
    d["seed"] = np.int64(4)
    d["workspace"]["min"] = np.array([-5.0, -5.0, -5.0])
    d["start"]["position"] = [np.float64(0.0), np.int32(-2), 4.0]
    scene = rpp.Scene.from_dict(d, episodes=np.int64(300))
    assert scene.seed == 4 and scene.start == [0.0, -2.0, 4.0]
    plain = exp3_dict()
    plain["seed"], plain["start"]["position"] = 4, [0.0, -2, 4.0]
    assert scene.to_toml() == rpp.Scene.from_dict(plain, episodes=300).to_toml()


def test_huge_values_are_echoed_in_exponent_form() -> None:
    with pytest.raises(rpp.SceneError) as e:
        rpp.Scene.from_toml(str(EXP3), safety_factor=1e300)
    assert "1e300" in str(e.value) and "0" * 50 not in str(e.value)


# 10. Slow settings: progress beyond Phase 1, a work budget ------------------------------------


def test_progress_reports_phase2_with_astar_and_pruning_with_dyna_q() -> None:
    scene = rpp.Scene.from_toml(str(EXP3), search="astar")
    seen: list[dict] = []
    rpp.plan(scene, progress=seen.append)
    stages = {p["stage"] for p in seen}
    # A* reports no episodes, and prunes lazily (SPEC §8.2), a few states per expansion: no stage.
    assert stages == {"phase2"}, stages
    dyna: list[dict] = []
    try:
        rpp.plan(rpp.Scene.from_toml(str(EXP3), episodes=200), progress=dyna.append)
    except rpp.PlanningError:
        pass  # 200 episodes may not converge; the stages before are what this checks
    assert {"phase1", "prune"} <= {p["stage"] for p in dyna}
    last = [p for p in seen if p["stage"] == "phase2"][-1]
    assert last["done"] == last["total"] > 0
    assert all(0 <= p["done"] <= p["total"] for p in seen)


def test_a_slow_setting_warns_naming_the_key() -> None:
    # posture_step_deg = 10: 46656 orientations per node. A huge singularity_eps makes the target
    # infeasible at once, so the warning is what takes time here, not the plan.
    scene = rpp.Scene.from_toml(
        str(EXP3), search="astar", posture_step_deg=10, prune_unreachable=False, singularity_eps=1e9
    )
    with pytest.warns(UserWarning, match=r"planner\.posture_step_deg.*soft budget"):
        with pytest.raises(rpp.PlanningError):
            rpp.plan(scene)


def test_work_beyond_the_hard_budget_is_refused_naming_the_key() -> None:
    scene = rpp.Scene.from_toml(str(EXP3), search="astar", posture_step_deg=5, **{"workspace.step": 0.5})
    t0 = time.monotonic()
    with pytest.raises(rpp.SceneError, match="hard budget") as e:
        rpp.plan(scene)
    assert e.value.key == "planner.posture_step_deg"
    assert time.monotonic() - t0 < 2.0


def test_a_raising_progress_callback_cancels_global_phase2() -> None:
    # Global Phase 2 searches exp3's first path for about ten seconds; the callback raises at its
    # first report, and the plan must stop at once.
    scene = rpp.Scene.from_toml(str(EXP3), search="astar", phase2="global")

    def progress(p: dict) -> None:
        if p["stage"] == "phase2":
            raise RuntimeError("stop in phase 2")

    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="stop in phase 2"):
        rpp.plan(scene, progress=progress)
    assert time.monotonic() - t0 < 3.0


# 11. Minor ------------------------------------------------------------------------------------


def test_progress_must_be_callable_whatever_the_search() -> None:
    for search in ("astar", "dyna-q"):
        scene = rpp.Scene.from_toml(str(EXP3), search=search, episodes=10)
        with pytest.raises(TypeError, match="progress must be a callable"):
            rpp.plan(scene, progress=5)  # type: ignore[arg-type]


def test_speed_limits_that_overflow_the_times_are_refused() -> None:
    for key in ("max_velocity_deg_s", "max_acceleration_deg_s2"):
        for v in (1e-300, 1e300):
            d = exp3_dict()
            d["robot"][key] = [v] * 6
            with pytest.raises(rpp.SceneError) as e:
                rpp.Scene.from_dict(d)
            assert e.value.key == f"robot.{key}"


def test_cli_closed_stdout_exits_non_zero_with_a_message() -> None:
    cli = _cli()
    if cli is None:
        pytest.skip("RPP_BIN not set")
    r = subprocess.run(
        ["sh", "-c", '"$0" plan "$1" --search astar --json | head -c0', *cli, str(EXP3)],
        capture_output=True,
        text=True,
    )
    # The pipeline's status is head's; run without the pipe to see rpp's.
    proc = subprocess.Popen(
        [*cli, "plan", str(EXP3), "--search", "astar", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) == 2, err
    assert "<stdout>" in err and "broken pipe" in err
    assert "broken pipe" in r.stderr
