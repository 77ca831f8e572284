//! The layering of ARCHITECTURE.md, kept by CI: every module of `rpp-core` has a rank in the
//! pipeline, and no module names (`crate::…`) one of its own rank or above. A new module must be
//! given its rank here (the test fails until it is), which is the moment to decide where it lives.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Module → rank, lowest first. A module may use only modules of a lower rank.
const LAYERS: &[(&str, u32)] = &[
    // Ground floor: no arrow leaves these.
    ("error", 0),
    ("config", 0),
    ("pose", 0),
    // Integer floor, ceil and round without libm calls.
    ("rounding", 0),
    // Time-optimal path parameterisation (TOTG, SPEC §8.6); joint vectors only, knows no robot.
    ("timing", 1),
    // The arm: DH model, presets, FK, IK, Jacobian.
    ("robot", 1),
    ("batch", 2),
    ("collision", 2),
    ("motion", 3),
    ("moveit", 3),
    ("lattice", 4),
    ("search", 5),
    // Exact least-cost search over a layered graph (global Phase 2, SPEC §8.1); generic.
    ("ladder", 5),
    ("posture", 6),
    // The plan document (JSON), built by the planner.
    ("plan", 7),
    ("scene", 8),
    ("problem", 9),
    ("planner", 10),
    ("paper", 11),
    // Random scenes (SPEC §8.7, `rpp generate`): drawn, loaded, and kept when the planner's own
    // classifier finds the start and the target reachable.
    ("generate", 11),
];

/// The top-level module a source file belongs to (`robot/kinematics/ik.rs` → `robot`).
fn module_of(src: &Path, file: &Path) -> String {
    let rel = file.strip_prefix(src).expect("under src");
    let first = rel.components().next().expect("non-empty").as_os_str().to_string_lossy().into_owned();
    first.trim_end_matches(".rs").to_string()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source tree") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The modules named as `crate::NAME` in code (comments, doc links included, are skipped: they
/// are not dependencies).
fn crate_references(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let name: String = after.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            let before = rest[..i].chars().last();
            // `rpp_core::` or `$crate::` are not this crate's paths.
            if !name.is_empty() && !matches!(before, Some(c) if c.is_ascii_alphanumeric() || c == '_' || c == '$') {
                out.push(name);
            }
            rest = after;
        }
    }
    out
}

#[test]
fn no_module_imports_one_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let ranks: BTreeMap<&str, u32> = LAYERS.iter().copied().collect();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut violations = Vec::new();
    for file in &files {
        let module = module_of(&src, file);
        if module == "lib" {
            continue;
        }
        let Some(&rank) = ranks.get(module.as_str()) else {
            violations.push(format!("{}: module `{module}` has no rank in LAYERS", file.display()));
            continue;
        };
        let text = std::fs::read_to_string(file).expect("readable");
        for name in crate_references(&text) {
            if name == module {
                continue;
            }
            match ranks.get(name.as_str()) {
                Some(&r) if r < rank => {}
                Some(&r) => violations.push(format!(
                    "{}: `{module}` (rank {rank}) uses `crate::{name}` (rank {r}), which is not below it",
                    file.display()
                )),
                // Re-exports of lib.rs (`crate::Result`, `crate::Robot`...) and macros.
                None if name.chars().next().is_some_and(|c| c.is_ascii_uppercase()) => {}
                None => violations.push(format!("{}: `crate::{name}` is not a module in LAYERS", file.display())),
            }
        }
    }
    assert!(violations.is_empty(), "layering violations:\n{}", violations.join("\n"));
}

#[test]
fn the_scanner_finds_references_and_skips_comments() {
    let text = "use crate::robot::Robot;\n// crate::planner in a comment\nlet x = crate::plan::clean(1.0); // crate::scene\nuse rpp_core::scene;";
    assert_eq!(crate_references(text), vec!["robot".to_string(), "plan".to_string()]);
}
