//! The scene loader on arbitrary text: `Scene::from_toml_str` (parse and per-key checks), then
//! `Problem::new` (validation as a whole, lattice and collision world) and the work budget. Any
//! outcome but a panic, a hang or a huge allocation is fine; an error must say something.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rpp_core::planner::work_budget;
use rpp_core::scene::Scene;
use rpp_core::Problem;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let scene = match Scene::from_toml_str(text, "fuzz.toml") {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    // The document written back must load again.
    let again = Scene::from_toml_str(&scene.to_toml(), "again.toml");
    match Problem::new(scene) {
        Ok(problem) => {
            let _ = work_budget(&problem);
            assert!(again.is_ok(), "a valid scene's to_toml does not load: {:?}", again.err());
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
});
