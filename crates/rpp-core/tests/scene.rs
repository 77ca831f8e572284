//! Scene loading (SPEC §6): strict, and errors name the key and the file.

use rpp_core::config::{Mode, SearchKind};
use rpp_core::error::RppError;
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;

const BASE: &str = r#"
name = "t"
[start]
position = [0.0, -2.0, 4.0]
[target]
position = [0.0, 3.0, -2.0]
rpy_deg = [43.0, 8.0, 21.0]
[[obstacles]]
kind = "spheres"
radius = 0.3
centers = [[0, 2, 0], [0, 2, 2]]
"#;

/// The scene error of `text`, from parsing it or from validating it as a whole (`Problem::new`).
fn err(text: &str) -> (Option<String>, String, String) {
    match Scene::from_toml_str(text, "bad.toml").and_then(Problem::new) {
        Err(RppError::Scene { source_name, key, message }) => (key, message, source_name),
        Err(e) => panic!("expected a scene error, got {e}"),
        Ok(_) => panic!("expected a scene error for:\n{text}"),
    }
}

#[test]
fn bundled_scenes_load() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let p = Problem::from_toml_file(dir.join("exp3.toml")).unwrap();
    let s = p.scene();
    assert_eq!(s.name, "exp3");
    assert_eq!(s.obstacles.len(), 7);
    assert_eq!(s.target_rpy_deg, [43.0, 8.0, 21.0]);
    let p = Problem::from_toml_file(dir.join("exp1.toml")).unwrap();
    assert_eq!(p.scene().obstacles.len(), 14);
    let p = Problem::from_toml_file(dir.join("fp.toml")).unwrap();
    assert_eq!(p.scene().mode, Mode::Fp);
}

#[test]
fn defaults_follow_the_spec() {
    let p = Problem::new(Scene::from_toml_str(BASE, "x.toml").unwrap()).unwrap();
    let s = p.scene();
    assert_eq!(s.mode, Mode::Rpp);
    assert_eq!(s.seed, 1);
    assert_eq!(s.planner.search, SearchKind::DynaQ);
    assert_eq!(s.planner.episodes, 10_000);
    assert_eq!(s.planner.planning_steps, 80);
    assert_eq!(s.planner.gamma(), 0.9);
    assert_eq!(s.planner.posture_divisions(), 4);
    let p = Problem::new(Scene::from_toml_str(&format!("{BASE}\n[planner]\nreward = \"length\"\n"), "x.toml").unwrap())
        .unwrap();
    assert_eq!(p.scene().planner.gamma(), 1.0, "reward length defaults to no discount");
}

#[test]
fn unknown_key_is_named() {
    let (key, msg, src) = err(&format!("{BASE}\n[planner]\nepisodez = 3\n"));
    assert_eq!(src, "bad.toml");
    assert_eq!(key.as_deref(), Some("planner.episodez"), "{msg}");
    assert!(msg.contains("episodez"), "{msg}");
}

#[test]
fn wrong_type_is_named() {
    let (key, msg, _) = err(&format!("{BASE}\n[planner]\nepisodes = \"many\"\n"));
    assert_eq!(key.as_deref(), Some("planner.episodes"), "{msg}");
}

#[test]
fn non_finite_is_named() {
    let (key, _, _) = err(&BASE.replace("[43.0, 8.0, 21.0]", "[nan, 8.0, 21.0]"));
    assert_eq!(key.as_deref(), Some("target.rpy_deg[0]"));
    let (key, _, _) = err(&format!("{BASE}\n[planner]\nalpha = inf\n"));
    assert_eq!(key.as_deref(), Some("planner.alpha"));
}

#[test]
fn target_outside_box_or_inside_obstacle() {
    let (key, msg, _) = err(&BASE.replace("[0.0, 3.0, -2.0]", "[0.0, 9.0, -2.0]"));
    assert_eq!(key.as_deref(), Some("target.position"), "{msg}");
    assert!(msg.contains("outside"), "{msg}");
    let (key, msg, _) = err(&BASE.replace("[0.0, 3.0, -2.0]", "[0.0, 2.0, 2.0]"));
    assert_eq!(key.as_deref(), Some("target.position"));
    assert!(msg.contains("obstacle"), "{msg}");
    // SPEC §8.2: a start off the lattice is valid now (it is joined to an anchor).
    let off = BASE.replace("[0.0, -2.0, 4.0]", "[0.5, -2.0, 4.0]");
    let p = rpp_core::Problem::new(rpp_core::Scene::from_toml_str(&off, "off.toml").unwrap()).unwrap();
    assert_eq!(p.start_state(), None);
}

#[test]
fn bad_values_are_rejected() {
    for (extra, key) in [
        ("[planner]\nposture_step_deg = 50.0\n", "planner.posture_step_deg"),
        ("[planner]\nsafety_factor = 0.5\n", "planner.safety_factor"),
        ("[planner]\ngamma = 1.5\n", "planner.gamma"),
        ("[planner]\nsearch = \"bfs\"\n", "planner.search"),
        ("[robot]\npreset = \"nope\"\n", "robot.preset"),
        ("[workspace]\nstep = 0.0\n", "workspace.step"),
    ] {
        let (k, msg, _) = err(&format!("{BASE}\n{extra}"));
        assert_eq!(k.as_deref(), Some(key), "{extra}: {msg}");
    }
}

#[test]
fn bad_toml_and_missing_file() {
    let (key, msg, _) = err("name = \n");
    assert!(key.is_none());
    assert!(msg.contains("TOML"), "{msg}");
    match Scene::from_toml_file("no/such/scene.toml") {
        Err(RppError::Io { path, .. }) => assert!(path.contains("scene.toml")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn json_schema_matches_toml() {
    let json = r#"{"name": "j", "start": {"position": [0, -2, 4]}, "target": {"position": [0, 3, -2], "rpy_deg": [43, 8, 21]},
                   "obstacles": [{"kind": "sphere", "center": [0, 2, 0], "radius": 0.3}], "planner": {"search": "astar"}}"#;
    let p = Problem::new(Scene::from_json_str(json, "<dict>").unwrap()).unwrap();
    let s = p.scene();
    assert_eq!(s.planner.search, SearchKind::Astar);
    assert_eq!(s.obstacles.len(), 1);
    match Scene::from_json_str(
        r#"{"start": {"position": [0,0,0]}, "target": {"position": [1,0,0], "rpy_deg": [0,0,0]}, "bogus": 1}"#,
        "<dict>",
    ) {
        Err(RppError::Scene { message, .. }) => assert!(message.contains("bogus")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn overrides_use_the_file_spellings_and_are_validated() {
    use rpp_core::scene::Overrides;
    let base = Scene::from_toml_str(BASE, "x.toml").unwrap();
    let o = Overrides::from_json(serde_json::json!({"seed": 7, "search": "astar", "episodes": 5}), "x.toml").unwrap();
    let p = Problem::new(base.with_overrides(&o).unwrap()).unwrap();
    let s = p.scene();
    assert_eq!((s.seed, s.planner.search, s.planner.episodes), (7, SearchKind::Astar, 5));
    match Overrides::from_json(serde_json::json!({"search": "bfs"}), "x.toml").and_then(|o| s.with_overrides(&o)) {
        Err(RppError::Scene { key, .. }) => assert_eq!(key.as_deref(), Some("planner.search")),
        other => panic!("{other:?}"),
    }
    let mut bad = Overrides::new();
    bad.set("episodes", toml::Value::Integer(0));
    match p.with_overrides(&bad) {
        Err(RppError::Scene { key, .. }) => assert_eq!(key.as_deref(), Some("planner.episodes")),
        other => panic!("{other:?}"),
    }
}
