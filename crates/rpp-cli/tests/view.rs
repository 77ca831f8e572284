//! `rpp view` and `rpp plan --html` without a working Python viewer: exit 2, a message saying what
//! to install, and no output file. (With the viewer installed they are tested from Python, in
//! `tests/test_viz.py`, which also opens the page in a browser.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn rpp(args: &[&str], python: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rpp")).args(args).env("RPP_PYTHON", python).output().expect("rpp runs")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rpp-view-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn exp3() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/exp3.toml").display().to_string()
}

#[test]
fn without_an_interpreter_view_and_plan_html_exit_2_naming_the_extra() {
    let d = temp_dir("no-python");
    let (plan, html) = (d.join("p.json"), d.join("v.html"));
    let (plan, html) = (plan.to_str().unwrap(), html.to_str().unwrap());
    let o = rpp(&["plan", &exp3(), "--search", "astar", "-q", "-o", plan, "--html", html], "/nonexistent/python");
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(Path::new(plan).exists(), "the plan JSON is written before the viewer runs");
    let o = rpp(&["view", plan, "-o", html], "/nonexistent/python");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("pip install \"rpp[viz]\"") && err.contains("/nonexistent/python"), "{err}");
    assert!(!Path::new(html).exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn view_refuses_to_overwrite_its_input() {
    let d = temp_dir("same");
    let plan = d.join("p.json");
    std::fs::write(&plan, "{}").unwrap();
    let p = plan.to_str().unwrap();
    let o = rpp(&["view", p, "-o", p], "python3");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overwrite the plan file"));
    assert_eq!(std::fs::read_to_string(&plan).unwrap(), "{}");
    let scene = exp3();
    let o = rpp(&["plan", &scene, "-q", "-o", p, "--html", p], "python3");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overwrite the plan JSON (-o)"));
    let _ = std::fs::remove_dir_all(&d);
}
