//! End-to-end tests of the `rpp` binary: kinematics, collision, planning on the bundled scenes,
//! broken inputs and the figures.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

fn rpp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rpp")).args(args).output().expect("rpp runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally")
}

fn json(o: &Output) -> Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", stdout(o)))
}

fn scene(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(name).display().to_string()
}

/// A fresh directory under the system temp dir, unique per test and process.
fn temp_dir(tag: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d =
        std::env::temp_dir().join(format!("rpp-cli-{}-{}-{tag}", std::process::id(), N.fetch_add(1, Ordering::SeqCst)));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_scene(tag: &str, text: &str) -> String {
    let p = temp_dir(tag).join(format!("{tag}.toml"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn fk_json(q: &str) -> (Vec<f64>, Vec<f64>) {
    let o = rpp(&["fk", "--robot", "paper-6dof", "--joints-deg", q, "--json"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v = json(&o);
    (floats(&v["position"]), floats(&v["rpy_deg"]))
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// Angles equal modulo 360°.
fn close_deg(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| ((x - y + 540.0).rem_euclid(360.0) - 180.0).abs() <= tol)
}

/// A minimal valid scene (paper arm, default box) with the given extra TOML appended.
const BASE_SCENE: &str = "name = \"t\"\n[start]\nposition = [0.0, -2.0, 4.0]\n[target]\nposition = [-1.0, 3.0, -2.0]\nrpy_deg = [0.0, 45.0, 0.0]\n";

#[test]
fn fk_of_zero_is_the_papers_home_position() {
    let (p, _) = fk_json("0,0,0,0,0,0");
    assert!(close(&p, &[-6.0, 0.06, -1.14], 1e-9), "{p:?}");
    let o = rpp(&["fk", "--joints-deg", "0,0,0,0,0,0"]);
    assert_eq!(code(&o), 0);
    assert!(stdout(&o).contains("-6.000000") && stdout(&o).contains("-1.140000"), "{}", stdout(&o));
}

#[test]
fn negative_values_work_as_typed() {
    // Joint 1 turns the whole arm about the world z axis: -90° maps (x, y) to (-y·(-1), x·(-1)).
    let (p, _) = fk_json("-90,0,0,0,0,0");
    assert!(close(&p, &[0.06, 6.0, -1.14], 1e-9), "{p:?}");
    let spaced = rpp(&["fk", "--joints-deg", "-30,20,-45,10,-60,5", "--json"]);
    let joined = rpp(&["fk", "--joints-deg=-30,20,-45,10,-60,5", "--json"]);
    assert_eq!(code(&spaced), 0, "{}", stderr(&spaced));
    assert_eq!(stdout(&spaced), stdout(&joined));
    let o = rpp(&["ik", "--pose", "-1,3,-2,0,45,0", "--json"]);
    assert!(code(&o) == 0 || code(&o) == 1, "{}", stderr(&o));
    assert!(json(&o)["solutions"].is_array());
}

#[test]
fn every_ik_solution_reproduces_the_pose_through_fk() {
    let q = [20.0, -35.0, 50.0, -40.0, 60.0, 15.0];
    let qs = q.map(|v| v.to_string()).join(",");
    let (p, r) = fk_json(&qs);
    let pose = format!("{},{},{},{},{},{}", p[0], p[1], p[2], r[0], r[1], r[2]);
    let o = rpp(&["ik", "--pose", &pose, "--json"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let sols = json(&o)["solutions"].as_array().unwrap().clone();
    assert!(!sols.is_empty() && sols.len() <= 16, "{} solutions", sols.len());
    assert!(sols.iter().any(|s| close_deg(&floats(s), &q, 1e-6)), "the configuration itself is a solution");
    for s in &sols {
        let s = floats(s);
        assert_eq!(s.len(), 6);
        let (p2, r2) = fk_json(&s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(","));
        assert!(close(&p2, &p, 1e-6), "{s:?}: position {p2:?} vs {p:?}");
        assert!(close_deg(&r2, &r, 1e-5), "{s:?}: rpy {r2:?} vs {r:?}");
    }
}

#[test]
fn ik_out_of_reach_is_no_result() {
    let o = rpp(&["ik", "--pose", "50,0,0,0,0,0", "--json"]);
    assert_eq!(code(&o), 1);
    assert_eq!(json(&o)["solutions"].as_array().unwrap().len(), 0);
}

#[test]
fn bad_numbers_and_unknown_presets_exit_2_naming_the_problem() {
    for (args, needles) in [
        (vec!["fk", "--joints-deg", "0,0,0,0,0"], vec!["--joints-deg", "expected 6", "got 5"]),
        (vec!["fk", "--joints-deg", "0,0,abc,0,0,0"], vec!["--joints-deg", "`abc`"]),
        (vec!["fk", "--joints-deg", "0,0,NaN,0,0,0"], vec!["--joints-deg", "finite"]),
        (vec!["ik", "--pose", "1,2,3,0,0"], vec!["--pose", "expected 6"]),
        (vec!["ik", "--pose", "1,2,3,0,inf,0"], vec!["--pose", "finite"]),
        (vec!["fk", "--robot", "nope", "--joints-deg", "0,0,0,0,0,0"], vec!["nope", "paper-6dof"]),
        (vec!["ik", "--robot", "nope", "--pose", "1,2,3,0,0,0"], vec!["unknown robot preset `nope`"]),
        (vec!["plan", &scene("exp3.toml"), "--search", "bfs"], vec!["--search", "bfs", "astar"]),
        (vec!["plan", &scene("exp3.toml"), "--threads", "0"], vec!["--threads"]),
    ] {
        let o = rpp(&args);
        assert_eq!(code(&o), 2, "{args:?}: {}", stderr(&o));
        for n in needles {
            assert!(stderr(&o).contains(n), "{args:?}: `{n}` not in {}", stderr(&o));
        }
    }
}

#[test]
fn collide_reports_contact_and_clearance_per_link() {
    // A ball at the end-effector point of q = 0 (outside the box is allowed for obstacles).
    let s = write_scene(
        "collide",
        &format!("{BASE_SCENE}[[obstacles]]\nkind = \"sphere\"\ncenter = [-6.0, 0.06, -1.14]\nradius = 0.3\n"),
    );
    let hit = rpp(&["collide", &s, "--joints-deg", "0,0,0,0,0,0", "--json"]);
    assert_eq!(code(&hit), 0, "{}", stderr(&hit));
    let v = json(&hit);
    assert_eq!(v["collides"], Value::Bool(true));
    let links = v["links"].as_array().unwrap();
    assert!(links.len() >= 5, "every capsule is listed");
    let mut min = f64::INFINITY;
    for l in links {
        assert!(l["link"].as_u64().is_some_and(|k| (1..=6).contains(&k)));
        assert!(l["label"].as_str().unwrap().contains("->"));
        assert_eq!(l["obstacle"].as_u64(), Some(0));
        min = min.min(l["clearance_m"].as_f64().unwrap());
    }
    assert_eq!(v["min_clearance_m"].as_f64().unwrap(), min);
    // The capsule ending at the ball's centre overlaps it by its own radius plus the ball's.
    assert!(min <= -0.3, "min clearance {min}");
    // Turned half round about the base axis, the arm is about 12 m away from the ball.
    let free = json(&rpp(&["collide", &s, "--joints-deg", "180,0,0,0,0,0", "--json"]));
    assert_eq!(free["collides"], Value::Bool(false));
    assert!(free["min_clearance_m"].as_f64().unwrap() > 5.0, "{free}");
    let text = rpp(&["collide", &s, "--joints-deg", "0,0,0,0,0,0"]);
    assert!(stdout(&text).contains("collides: yes"), "{}", stdout(&text));
}

#[test]
fn plan_writes_json_csv_and_figures() {
    let dir = temp_dir("plan");
    let (json_path, csv_path, svg_dir) = (dir.join("plan.json"), dir.join("traj.csv"), dir.join("figs"));
    let o = rpp(&[
        "plan",
        &scene("exp3.toml"),
        "--search",
        "astar",
        "-o",
        json_path.to_str().unwrap(),
        "--csv",
        csv_path.to_str().unwrap(),
        "--svg",
        svg_dir.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let summary = stdout(&o);
    assert!(summary.contains("path length") && summary.contains("mean range joints 1-3"), "{summary}");
    assert!(!summary.contains("\"format\""), "the JSON is not printed without --json");
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(&json_path).unwrap()).unwrap();
    assert_eq!(plan["status"], "ok");
    assert_eq!(plan["format"], "rpp-plan/1");
    assert_eq!(plan["planner"]["search"], "astar");
    let nodes = plan["nodes"].as_array().unwrap();
    assert_eq!(floats(&nodes[0]["position"]), vec![0.0, -2.0, 4.0]);
    assert_eq!(floats(&nodes[nodes.len() - 1]["position"]), vec![0.0, 3.0, -2.0]);
    // Table 2 lists every node: one summary row per node.
    assert_eq!(
        summary.lines().filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit())).count(),
        nodes.len()
    );

    let csv = std::fs::read_to_string(&csv_path).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    let traj = plan["trajectory"].as_array().unwrap();
    assert_eq!(rows.len(), traj.len() + 1, "header + one row per sample");
    assert!(rows[0].starts_with("sample,segment,j1_deg"));
    // The end-effector columns come from FK: the first row is at the start, the last at the target.
    let xyz = |row: &str| row.split(',').skip(8).take(3).map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
    assert!(close(&xyz(rows[1]), &[0.0, -2.0, 4.0], 1e-6), "{}", rows[1]);
    assert!(close(&xyz(rows[rows.len() - 1]), &[0.0, 3.0, -2.0], 1e-6), "{}", rows[rows.len() - 1]);

    for (name, must) in [
        ("learning.svg", "no learning curve"),
        ("path3d.svg", "x (m)"),
        ("joints.svg", "joint angle (deg)"),
        ("arm.svg", "base"),
    ] {
        let svg = std::fs::read_to_string(svg_dir.join(name)).unwrap();
        let t = svg.trim();
        assert!(t.starts_with("<svg") && t.ends_with("</svg>"), "{name}");
        assert_eq!(t.matches("<svg").count(), 1, "{name}");
        assert_eq!(t.matches("<text").count(), t.matches("</text>").count(), "{name}");
        assert!(t.contains(must), "{name} lacks `{must}`");
    }
    // SPEC §8.6 figures: velocity and acceleration over time, each joint's limit named and drawn
    // (a dashed line is many short segments at y = ±limit, far more elements than the 6 curves).
    for (name, key, must) in [
        ("velocity.svg", "max_velocity_deg_s", "joint velocity (deg/s)"),
        ("acceleration.svg", "max_acceleration_deg_s2", "joint acceleration (deg/s²)"),
    ] {
        let svg = std::fs::read_to_string(svg_dir.join(name)).unwrap();
        let t = svg.trim();
        assert!(t.starts_with("<svg") && t.ends_with("</svg>"), "{name}");
        assert!(t.contains(must) && t.contains("time (s)"), "{name} lacks its axes");
        for (j, limit) in floats(&plan["robot"][key]).iter().enumerate() {
            let label = format!("joint {}, limit ±{limit} ", j + 1);
            assert!(t.contains(&label), "{name} lacks `{label}`");
        }
        assert!(t.matches("<polyline").count() + t.matches("<line").count() > 6 + 12, "{name}: limit lines");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn plan_json_on_stdout_and_quiet() {
    let o = rpp(&["plan", &scene("exp1.toml"), "--search", "astar", "--json", "--quiet", "--seed", "7"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v = json(&o);
    assert_eq!(v["status"], "ok");
    assert_eq!(v["planner"]["seed"], 7);
    assert!(stderr(&o).is_empty(), "quiet: {}", stderr(&o));
    // Not quiet: with --json the summary moves to stderr; stderr is no terminal here, so no bar.
    let o = rpp(&["plan", &scene("exp1.toml"), "--search", "astar", "--json"]);
    assert_eq!(json(&o)["status"], "ok");
    let e = stderr(&o);
    assert!(e.contains("path length"), "{e}");
    assert!(!e.contains('\r') && !e.contains('\u{1b}'), "no progress bar off a terminal: {e:?}");
}

#[test]
fn planning_failure_exits_1_and_still_writes_the_failed_plan() {
    // (5, 5, 5) is 8.7 m from the base; the arm reaches about 6.5 m.
    let s = write_scene(
        "unreachable",
        "[start]\nposition = [0.0, -2.0, 4.0]\n[target]\nposition = [5.0, 5.0, 5.0]\nrpy_deg = [0.0, 0.0, 0.0]\n\
         [planner]\nsearch = \"astar\"\n",
    );
    let out = Path::new(&s).with_extension("json");
    let o = rpp(&["plan", &s, "-o", out.to_str().unwrap()]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("planning failed"), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["status"], "failed");
    assert_eq!(v["error"]["kind"], "target_infeasible");
}

#[test]
fn broken_scenes_exit_2_naming_file_and_key() {
    let missing = temp_dir("missing").join("nope.toml").display().to_string();
    let cases = [
        ("bad-toml", "[start\nposition = 1".to_string(), vec!["not valid TOML"]),
        ("unknown-key", format!("{BASE_SCENE}[planner]\nepisodez = 3\n"), vec!["episodez"]),
        ("nan", format!("{BASE_SCENE}[planner]\nalpha = nan\n"), vec!["planner.alpha", "finite"]),
        (
            "outside",
            "[start]\nposition = [0.0, -2.0, 4.0]\n[target]\nposition = [0.0, 3.0, 9.0]\nrpy_deg = [0.0, 0.0, 0.0]\n"
                .to_string(),
            vec!["target.position", "outside"],
        ),
    ];
    let mut paths = vec![(missing.clone(), vec!["nope.toml".to_string()])];
    for (tag, text, needles) in cases {
        let p = write_scene(tag, &text);
        let mut n: Vec<String> = needles.iter().map(|s| s.to_string()).collect();
        n.push(format!("{tag}.toml"));
        paths.push((p, n));
    }
    for (path, needles) in paths {
        for cmd in ["plan", "check"] {
            let o = rpp(&[cmd, &path]);
            assert_eq!(code(&o), 2, "{cmd} {path}: {}", stderr(&o));
            for n in &needles {
                assert!(stderr(&o).contains(n.as_str()), "{cmd} {path}: `{n}` not in {}", stderr(&o));
            }
        }
        let o = rpp(&["collide", &path, "--joints-deg", "0,0,0,0,0,0"]);
        assert_eq!(code(&o), 2, "collide {path}");
    }
}

#[test]
fn check_reports_the_lattice_without_planning() {
    let o = rpp(&["check", &scene("exp3.toml"), "--json"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let v = json(&o);
    let dims = floats(&v["lattice_dims"]);
    assert_eq!(dims, vec![11.0, 11.0, 11.0], "[-5, 5] with step 1");
    assert_eq!(v["lattice_states"].as_f64().unwrap(), 1331.0);
    // exp3's seven spheres sit on lattice points.
    assert!(v["blocked_by_obstacles"].as_u64().unwrap() >= 7);
    assert_eq!(floats(&v["target"]["position"]), vec![0.0, 3.0, -2.0]);
    let t = &v["target"];
    let chain = ["ik_solutions", "within_limits", "non_singular", "collision_free"].map(|k| t[k].as_u64().unwrap());
    assert!(chain.windows(2).all(|w| w[0] >= w[1]), "each filter keeps a subset: {chain:?}");
    let text = rpp(&["check", &scene("exp3.toml")]);
    assert!(stdout(&text).contains("11 x 11 x 11 = 1331 states"), "{}", stdout(&text));
}

#[test]
fn help_explains_every_flag() {
    let top = stdout(&rpp(&["--help"]));
    for c in ["fk", "ik", "collide", "plan", "check"] {
        assert!(top.contains(c), "{c} in --help");
    }
    for (cmd, flags) in [
        ("fk", vec!["--robot", "--joints-deg", "--json"]),
        ("ik", vec!["--robot", "--pose", "--json"]),
        ("collide", vec!["--joints-deg", "--json", "SCENE.toml"]),
        (
            "plan",
            vec![
                "--output",
                "--json",
                "--csv",
                "--svg",
                "--seed",
                "--search",
                "--threads",
                "--quiet",
                "dyna-q",
                "astar",
            ],
        ),
        ("check", vec!["--json", "SCENE.toml"]),
    ] {
        let o = rpp(&[cmd, "--help"]);
        assert_eq!(code(&o), 0);
        let h = stdout(&o);
        for f in flags {
            assert!(h.contains(f), "{cmd} --help lacks {f}");
        }
    }
}

#[test]
fn a_closed_pipe_exits_2_with_a_message() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_rpp"))
        .args(["plan", &scene("exp3.toml"), "--search", "astar", "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Close the reading end before the plan is printed.
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    // Issue 19: a lost output is not a success.
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(stderr(&o).contains("<stdout>") && stderr(&o).contains("broken pipe"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
}

#[test]
fn a_negative_seed_says_what_a_seed_is() {
    let s = scene("exp3.toml");
    for o in [rpp(&["plan", &s, "--seed", "-1"]), rpp(&["plan", &s, "--seed=-1"])] {
        assert_eq!(code(&o), 2);
        let e = stderr(&o);
        assert!(e.contains("non-negative integer") && !e.contains("-- -1"), "{e}");
    }
}

#[test]
fn slow_settings_warn_on_stderr_and_hopeless_ones_are_refused() {
    let s = scene("exp3.toml");
    // A huge singularity_eps fails the plan at once; the warning comes before planning.
    let o = rpp(&[
        "plan",
        &s,
        "--search",
        "astar",
        "-q",
        "--set",
        "planner.posture_step_deg=10",
        "--set",
        "planner.prune_unreachable=false",
        "--set",
        "planner.singularity_eps=1e9",
    ]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: ") && stderr(&o).contains("soft budget"), "{}", stderr(&o));
    assert!(stderr(&o).contains("planner.posture_step_deg"), "{}", stderr(&o));
    let o =
        rpp(&["plan", &s, "--search", "astar", "--set", "planner.posture_step_deg=5", "--set", "workspace.step=0.5"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("`planner.posture_step_deg`") && e.contains("hard budget of 2.0e9"), "{e}");
}

#[test]
fn paper_command_prints_all_four_experiments_beside_the_paper() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes").display().to_string();
    let o = rpp(&["paper", "--scenes", &dir, "--search", "astar"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    for col in ["FP (fp)", "RPP 1 (exp1)", "RPP 2 (exp2)", "RPP 3 (exp3)"] {
        assert!(text.contains(col), "{col} missing:\n{text}");
    }
    // The paper's printed lengths and exp3's mean range appear in the paper columns.
    for fig in ["11.08", "10.45", "10.76", "132.8", "97.5"] {
        assert!(text.contains(fig), "{fig} missing:\n{text}");
    }
    // Every rpp column planned (no "failed" cell).
    assert!(!text.contains("failed"), "{text}");
    let o = rpp(&["paper", "--scenes", "no/such/dir"]);
    assert_eq!(code(&o), 2);
    assert!(stderr(&o).contains("fp.toml"), "{}", stderr(&o));
}

#[test]
fn set_overrides_any_scene_key_as_the_file_spells_it() {
    let exp3 = scene("exp3.toml");
    let o = rpp(&["plan", &exp3, "--json", "--quiet", "--set", "planner.search=astar", "--set", "posture_step_deg=90"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let doc = json(&o);
    assert_eq!(doc["planner"]["search"], "astar");
    assert_eq!(doc["planner"]["posture_step_deg"], 90.0);
    // The same settings written into the file give the same plan (timings aside).
    let text = std::fs::read_to_string(&exp3).unwrap().replace("posture_step_deg = 45.0", "posture_step_deg = 90.0");
    assert!(text.contains("posture_step_deg = 90.0"));
    let path = write_scene("set-file", &text);
    let f = rpp(&["plan", &path, "--json", "--quiet", "--search", "astar"]);
    let strip = |mut v: Value| {
        for k in ["phase2_time_s", "total_time_s"] {
            v["metrics"][k] = Value::Null;
        }
        v["metrics"]["phase1"]["time_s"] = Value::Null;
        v["scene"] = Value::Null;
        v
    };
    assert_eq!(strip(doc), strip(json(&f)));
    // Unknown keys and bad values are named as the file would name them.
    let bad = rpp(&["plan", &exp3, "--quiet", "--set", "planner.nonsense=1"]);
    assert_eq!(code(&bad), 2);
    assert!(stderr(&bad).contains("planner.nonsense"), "{}", stderr(&bad));
    let bad = rpp(&["plan", &exp3, "--quiet", "--set", "workspace.step=-1"]);
    assert_eq!(code(&bad), 2);
    assert!(stderr(&bad).contains("workspace.step"), "{}", stderr(&bad));
    let bad = rpp(&["plan", &exp3, "--quiet", "--set", "episodes"]);
    assert_eq!(code(&bad), 2);
    assert!(stderr(&bad).contains("KEY=VALUE"), "{}", stderr(&bad));
}

#[test]
fn batch_plans_every_scene_as_plan_alone_and_reports_the_bad_one() {
    let dir = temp_dir("batch");
    let bad = write_scene("batch-bad", "name = \"bad\"\n[start]\nposition = [0, 0, 0]\n");
    // exp3 with max_alternations = 0 fails (it needs reruns): a failed plan is a result, not an error.
    let failing = write_scene(
        "batch-fail",
        &std::fs::read_to_string(scene("exp3.toml")).unwrap().replace("[planner]", "[planner]\nmax_alternations = 0"),
    );
    let mut args = vec!["batch".to_string()];
    for s in ["exp1.toml", "exp2.toml", "fp.toml"] {
        args.push(scene(s));
    }
    args.extend([failing.clone(), bad.clone(), "-o".into(), dir.display().to_string(), "--quiet".into()]);
    args.extend(["--set".into(), "planner.search=astar".into()]);
    for jobs in ["1", "2"] {
        let mut a = args.clone();
        a.extend(["--jobs".into(), jobs.into()]);
        let o = rpp(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(code(&o), 2, "a scene did not load: {}", stderr(&o));
        assert!(stderr(&o).contains("target"), "{}", stderr(&o));
        let strip = |mut v: Value| {
            for k in ["phase2_time_s", "total_time_s"] {
                v["metrics"][k] = Value::Null;
            }
            v["metrics"]["phase1"]["time_s"] = Value::Null;
            v
        };
        for s in ["exp1", "exp2", "fp"] {
            let alone = rpp(&["plan", &scene(&format!("{s}.toml")), "--json", "--quiet", "--search", "astar"]);
            let batch: Value =
                serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{s}.json"))).unwrap()).unwrap();
            assert_eq!(strip(json(&alone)), strip(batch), "{s} with {jobs} job(s)");
        }
        let fail_stem = Path::new(&failing).file_stem().unwrap().to_string_lossy().into_owned();
        let failed: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{fail_stem}.json"))).unwrap()).unwrap();
        assert_eq!(failed["status"], "failed");
        let rows: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        let statuses: Vec<&str> = rows.as_array().unwrap().iter().map(|r| r["status"].as_str().unwrap()).collect();
        assert_eq!(statuses, ["ok", "ok", "ok", "failed", "invalid"]);
        assert_eq!(rows[3]["error_kind"], "max_alternations");
        let csv = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        assert_eq!(csv.lines().count(), 6, "{csv}");
    }
}
