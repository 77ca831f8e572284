"""rpp.viz (issue 18): the animated 3D viewer, its meshes, the missing-extra error, `rpp view`, and
the written HTML opened in a real headless browser (Debian's chromium driven by Selenium).

The browser tests skip only when no chromium/chromedriver is installed; `scripts/test-all.sh`
installs both and sets RPP_REQUIRE_BROWSER=1, which turns that skip into a failure.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rpp
import rpp.viz as viz

EXP3 = Path(__file__).resolve().parent.parent / "scenes" / "exp3.toml"


@pytest.fixture(scope="module")
def exp3() -> tuple[rpp.Scene, rpp.Plan, dict]:
    scene = rpp.Scene.from_toml(EXP3, search="astar")
    plan = rpp.plan(scene)
    return scene, plan, json.loads(plan.to_json())


@pytest.fixture(scope="module")
def failed() -> rpp.PlanningError:
    # The target inside a big sphere: the planner blocks it (Phase 2 finds no free configuration).
    with pytest.raises(rpp.PlanningError) as e:
        rpp.plan(rpp.Scene.from_toml(EXP3, search="astar", max_alternations=1, **{"robot.link_radius": 1.6}))
    return e.value


# ----------------------------------------------------------------------------- without the extra


def test_missing_plotly_names_the_extra(monkeypatch: pytest.MonkeyPatch, exp3) -> None:
    for name in [m for m in sys.modules if m == "plotly" or m.startswith("plotly.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "plotly", None)  # `import plotly` now raises ImportError
    with pytest.raises(ImportError, match=r'pip install "rpp\[viz\]"'):
        viz.figure(exp3[1])
    with pytest.raises(ImportError, match=r"rpp\[viz\]"):
        viz.to_html(exp3[1], "never-written.html")
    assert not Path("never-written.html").exists()


# -------------------------------------------------------------------------------- core geometry


def test_capsules_come_from_the_core_and_the_document_rebuilds_the_arm(exp3) -> None:
    scene, plan, doc = exp3
    q = plan.trajectory
    caps = scene.robot.capsules(q, "full", 1.0)
    k = len(caps["label"])
    assert caps["a"].shape == caps["b"].shape == (len(q), k, 3) and 1 <= k <= 7
    assert list(caps["radius"]) == [scene.robot.link_radii[i - 1] for i in caps["link"]]
    one = scene.robot.capsules(q[-1])
    assert np.array_equal(one["a"], caps["a"][-1]) and np.array_equal(one["b"], caps["b"][-1])
    # The last capsule ends at the flange origin O6, which FK places (no tool on this arm).
    assert np.allclose(one["b"][-1], scene.robot.frames(q[-1])[6, :3, 3])
    rebuilt = viz._robot(doc, None)
    again = rebuilt.capsules(q, doc["robot"]["collision_model"], doc["robot"]["safety_factor"])
    assert np.array_equal(again["a"], caps["a"]) and again["label"] == caps["label"]
    assert len(scene.robot.capsules(q[-1], "paper")["label"]) <= k
    with pytest.raises(ValueError, match="collision_model"):
        scene.robot.capsules(q[-1], "fancy")


def test_capsule_mesh_lies_on_the_capsule_surface() -> None:
    a = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [0.5, 0.5, 0.5]])
    b = np.array([[1.0, 0.0, 0.0], [1.0, 2.0, 1.0], [0.5, 0.5, 0.5]])  # the last one is a sphere
    r = np.array([0.3, 0.5, 0.2])
    verts, faces = viz._capsule_mesh(a, b, r)
    per = len(verts) // 3
    for c in range(3):
        v = verts[c * per : (c + 1) * per]
        d = b[c] - a[c]
        t = np.clip(((v - a[c]) @ d) / max(d @ d, 1e-300), 0, 1)
        dist = np.linalg.norm(v - (a[c] + t[:, None] * d), axis=1)
        assert np.allclose(dist, r[c], atol=1e-12)
    assert faces.min() == 0 and faces.max() == len(verts) - 1
    # Batched ends: one more leading axis, the same faces.
    v2, f2 = viz._capsule_mesh(np.stack([a, a + 1]), np.stack([b, b + 1]), r)
    assert v2.shape == (2, *verts.shape) and np.array_equal(f2, faces) and np.allclose(v2[1], verts + 1)


def test_every_obstacle_kind_is_drawn_where_it_is() -> None:
    s = np.sqrt(0.5)
    obstacles = [
        {"kind": "sphere", "center": [1, 2, 3], "radius": 0.5},
        {"kind": "box", "center": [0, 0, 0], "half_extents": [1, 2, 3]},
        {"kind": "box", "name": "turned", "center": [0, 0, 1], "half_extents": [1, 2, 3], "quat_xyzw": [0, 0, s, s]},
        {"kind": "cylinder", "center": [0, 0, 0], "radius": 0.5, "length": 2, "quat_xyzw": [s, 0, 0, s]},
        {"kind": "capsule", "a": [0, 0, 0], "b": [0, 0, 2], "radius": 0.25},
    ]
    meshes = [viz._obstacle_mesh(o) for o in obstacles]
    v = [m[0] for m in meshes]
    assert np.allclose(np.linalg.norm(v[0] - [1, 2, 3], axis=1), 0.5)
    assert np.allclose(np.abs(v[1]).max(axis=0), [1, 2, 3])
    assert np.allclose(np.abs(v[2] - [0, 0, 1]).max(axis=0), [2, 1, 3])  # 90° about z swaps x and y
    assert np.allclose(np.abs(v[3]).max(axis=0), [0.5, 1, 0.5])  # 90° about x: the axis along y
    assert np.allclose(v[4].min(axis=0), [-0.25, -0.25, -0.25]) and np.allclose(v[4].max(axis=0), [0.25, 0.25, 2.25])
    assert viz._obstacle_mesh({"kind": "torus"}) is None


# ------------------------------------------------------------------------------------ the figure


def test_frames_are_timed_and_end_at_the_target(exp3) -> None:
    scene, plan, doc = exp3
    idx, labels, ms = viz._frame_samples(doc, viz.MAX_FRAMES)
    assert idx[0] == 0 and idx[-1] == len(plan.trajectory) - 1 and np.all(np.diff(idx) >= 0)
    t = plan.times
    assert ms == round(1000 * t[-1] / (len(idx) - 1)) and labels[-1] == f"t = {t[-1]:.2f} s"
    untimed = {**doc, "trajectory": [{k: v for k, v in s.items() if k != "t_s"} for s in doc["trajectory"]]}
    idx2, labels2, ms2 = viz._frame_samples(untimed, 10)
    assert idx2[0] == 0 and idx2[-1] == len(plan.trajectory) - 1 and len(idx2) <= 10
    assert ms2 == viz.UNTIMED_FRAME_MS and labels2[0] == "sample 0"
    fig = viz.figure(plan)
    tool = next(tr for tr in fig.data if tr.name == "tool")
    last = fig.frames[-1].data[list(fig.frames[-1].traces).index(list(fig.data).index(tool))]
    assert np.allclose([last.x[0], last.y[0], last.z[0]], doc["target"]["position"], atol=1e-6)
    assert {tr.name for tr in fig.data} >= {"start", "target", "nodes", "tool path", "arm (capsules)", "tool"}
    assert sum(tr.legendgroup == "obstacles" for tr in fig.data) == len(doc["obstacles"])


def test_a_failed_plan_shows_its_blocked_nodes(failed: rpp.PlanningError) -> None:
    fig = viz.figure(failed)
    blocked = next(tr for tr in fig.data if tr.name == "blocked nodes")
    assert len(blocked.x) == len(failed.blocked) >= 1
    assert "planning failed" in fig.layout.title.text and not fig.frames


def test_show_opens_the_figure(exp3, monkeypatch: pytest.MonkeyPatch) -> None:
    import plotly.graph_objects as go

    shown = []
    monkeypatch.setattr(go.Figure, "show", lambda self, *a, **k: shown.append(self))
    fig = viz.show(exp3[1], scene=exp3[0], max_frames=5)
    assert shown == [fig] and len(fig.frames) == 5


def test_to_html_is_one_self_contained_file_written_atomically(exp3, tmp_path: Path) -> None:
    out = viz.to_html(exp3[1], tmp_path / "v.html")
    html = out.read_text()
    assert out == tmp_path / "v.html" and [p.name for p in tmp_path.iterdir()] == ["v.html"]
    assert "<script src=" not in html and "Plotly.newPlot" in html and 'id="rpp-viewer"' in html
    # A failure while writing leaves the old file whole and no temporary file behind.
    with pytest.raises(TypeError):
        viz.to_html(object(), out)
    assert out.read_text() == html and len(list(tmp_path.iterdir())) == 1


def test_python_m_rpp_viz(exp3, tmp_path: Path) -> None:
    plan_json = tmp_path / "p.json"
    plan_json.write_text(exp3[1].to_json())
    r = subprocess.run(
        [sys.executable, "-m", "rpp.viz", str(plan_json), str(tmp_path / "o.html")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "o.html").stat().st_size > 1_000_000
    r = subprocess.run(
        [sys.executable, "-m", "rpp.viz", str(tmp_path / "missing.json"), str(tmp_path / "x.html")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "missing.json" in r.stderr


# ---------------------------------------------------------------------------------------- the CLI


def _cli() -> str:
    if not os.environ.get("RPP_BIN"):
        pytest.skip("RPP_BIN not set (scripts/test-all.sh sets it)")
    return os.environ["RPP_BIN"]


def test_rpp_view_and_plan_html(exp3, tmp_path: Path) -> None:
    cli = _cli()
    env = {**os.environ, "RPP_PYTHON": sys.executable}
    plan_json = tmp_path / "p.json"
    plan_json.write_text(exp3[1].to_json())
    r = subprocess.run(
        [cli, "view", str(plan_json), "-o", str(tmp_path / "v.html")], env=env, capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
    assert "Plotly.newPlot" in (tmp_path / "v.html").read_text()
    # The output may not replace the input.
    r = subprocess.run([cli, "view", str(plan_json), "-o", str(plan_json)], env=env, capture_output=True, text=True)
    assert r.returncode == 2 and "overwrite the plan file" in r.stderr
    scene = tmp_path / "s.toml"
    scene.write_text(EXP3.read_text())
    r = subprocess.run(
        [cli, "plan", str(scene), "--search", "astar", "-q", "--html", str(scene)],
        env=env,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "overwrite the scene" in r.stderr and scene.read_text() == EXP3.read_text()
    r = subprocess.run(
        [cli, "plan", str(scene), "--search", "astar", "-q", "--html", str(tmp_path / "p.html")],
        env=env,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "Plotly.newPlot" in (tmp_path / "p.html").read_text()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.html", "p.json", "s.toml", "v.html"]  # no temporary left


def test_rpp_view_says_what_to_install(exp3, tmp_path: Path) -> None:
    cli = _cli()
    plan_json = tmp_path / "p.json"
    plan_json.write_text(exp3[1].to_json())
    # An interpreter whose plotly cannot be imported.
    fake = tmp_path / "python-without-plotly"
    fake.write_text(
        f"#!{sys.executable}\n"
        "import runpy, sys\n"
        "sys.modules['plotly'] = None\n"
        "sys.argv = ['rpp.viz', *sys.argv[3:]]\n"
        "runpy.run_module('rpp.viz', run_name='__main__', alter_sys=True)\n"
    )
    fake.chmod(0o755)
    for python in (str(fake), str(tmp_path / "no-such-python")):
        env = {**os.environ, "RPP_PYTHON": python}
        r = subprocess.run(
            [cli, "view", str(plan_json), "-o", str(tmp_path / "v.html")], env=env, capture_output=True, text=True
        )
        assert r.returncode == 2, r.stderr
        assert 'pip install "rpp[viz]"' in r.stderr
        assert not (tmp_path / "v.html").exists()


# ------------------------------------------------------------------------------------ the browser


def _browser_paths() -> tuple[str, str] | None:
    chrome = next((p for p in (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")) if p), None)
    driver = shutil.which("chromedriver")
    return (chrome, driver) if chrome and driver else None


@pytest.fixture(scope="module")
def browser():
    paths = _browser_paths()
    if paths is None:
        reason = "no browser: chromium and chromedriver are not installed (scripts/test-all.sh installs Debian's chromium and chromium-driver)"
        if os.environ.get("RPP_REQUIRE_BROWSER") == "1":
            pytest.fail(reason)
        pytest.skip(reason)
    webdriver = pytest.importorskip(
        "selenium.webdriver", reason="selenium is not installed (scripts/test-all.sh installs it)"
    )
    opts = webdriver.ChromeOptions()
    opts.binary_location = paths[0]
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-dev-shm-usage",
        "--window-size=1200,900",
        # WebGL without a GPU: ANGLE on SwiftShader (software), which recent Chromium needs asked for.
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
    ):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=opts, service=webdriver.ChromeService(executable_path=paths[1]))
    try:
        yield driver
    finally:
        driver.quit()


def _wait(driver, script: str, timeout: float = 30.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = driver.execute_script(script)
        if v:
            return v
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for: {script}")


def _pixel_stats(driver, png: bytes) -> dict:
    """Mean and standard deviation of the grey levels of the middle of a PNG (x 25-75 %, y 15-75 %:
    the 3D scene, not the legend, title or slider), decoded by the browser itself."""
    url = "data:image/png;base64," + base64.b64encode(png).decode()
    return driver.execute_async_script(
        """
        const [url, done] = arguments;
        const img = new Image();
        img.onload = () => {
          const c = document.createElement('canvas');
          c.width = img.width; c.height = img.height;
          const g = c.getContext('2d', {willReadFrequently: true}); g.drawImage(img, 0, 0);
          const [x0, y0] = [Math.floor(0.25 * c.width), Math.floor(0.15 * c.height)];
          const d = g.getImageData(x0, y0, Math.floor(0.5 * c.width), Math.floor(0.6 * c.height)).data;
          let s = 0, s2 = 0, n = d.length / 4;
          for (let i = 0; i < d.length; i += 4) { const v = (d[i] + d[i+1] + d[i+2]) / 3; s += v; s2 += v * v; }
          const mean = s / n;
          done({mean: mean, std: Math.sqrt(Math.max(0, s2 / n - mean * mean)), width: c.width, height: c.height});
        };
        img.onerror = () => done(null);
        img.src = url;
        """,
        url,
    )


def _tool_point(driver) -> list[float]:
    return driver.execute_script(
        "const gd = document.getElementById('rpp-viewer');"
        # The drawn (full) trace: plotly.js keeps the figure's base64 arrays decoded there.
        "const t = gd._fullData.find(d => d.name === 'tool');"
        "return [t.x[0], t.y[0], t.z[0]];"
    )


def test_the_page_loads_draws_and_scrubs_to_the_target(browser, exp3, tmp_path: Path) -> None:
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By

    scene, plan, doc = exp3
    page = viz.to_html(plan, tmp_path / "exp3.html")
    t0 = time.monotonic()
    browser.get(page.resolve().as_uri())
    _wait(
        browser,
        "const gd = document.getElementById('rpp-viewer'); return !!(gd && gd._fullLayout && gd.querySelector('canvas'));",
    )
    time.sleep(1.0)  # the first WebGL frame
    load_s = time.monotonic() - t0
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    assert not errors, errors

    # Not blank: the plot area's pixels vary (a blank or failed WebGL canvas is one flat colour).
    plot = browser.find_element(By.ID, "rpp-viewer")
    before_png = plot.screenshot_as_png
    stats = _pixel_stats(browser, before_png)
    assert stats and stats["width"] > 300 and stats["std"] > 8.0, stats
    start_tool = _tool_point(browser)
    assert np.allclose(start_tool, plan.tool_path(scene)[0], atol=1e-5)

    # Scrub: drag the slider's grip to the far end of its rail, as a user would.
    grip = browser.find_element(By.CSS_SELECTOR, ".slider-grip-rect")
    rail = browser.find_element(By.CSS_SELECTOR, ".slider-rail-rect")
    dx = rail.location["x"] + rail.size["width"] - 1 - (grip.location["x"] + grip.size["width"] / 2)
    drag = ActionChains(browser).click_and_hold(grip)
    for _ in range(4):  # in steps, each given time to redraw, and no farther than the rail's end
        drag = drag.move_by_offset(dx / 4, 0).pause(0.3)
    drag.pause(0.5).release().perform()
    n_frames = len(browser.execute_script("return document.getElementById('rpp-viewer')._transitionData._frames;"))
    _wait(browser, f"return document.getElementById('rpp-viewer').layout.sliders[0].active === {n_frames - 1};", 15)
    time.sleep(1.0)
    end_tool = _tool_point(browser)
    assert np.allclose(end_tool, doc["target"]["position"], atol=1e-5), end_tool
    after_png = plot.screenshot_as_png
    assert after_png != before_png
    assert not [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]
    print(f"exp3.html: {page.stat().st_size / 1e6:.2f} MB, {n_frames} frames, loaded in {load_s:.1f} s")
