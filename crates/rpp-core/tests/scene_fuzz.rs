//! Issue 19: the scene loader on mutated bundled scenes (a few seconds of property testing, the CI
//! side of `fuzz/`): keys deleted, values replaced by extreme numbers, NaN and infinities, strings,
//! huge arrays and tables, and raw text edits. Loading (`Scene::from_toml_str`, then
//! `Problem::new` and the work budget) never panics, and every error names a key, or for text that
//! is not TOML, the line and column.

use proptest::prelude::*;
use rpp_core::planner::work_budget;
use rpp_core::scene::Scene;
use rpp_core::{Problem, RppError};

const SCENES: [&str; 4] = [
    include_str!("../../../scenes/exp1.toml"),
    include_str!("../../../scenes/exp2.toml"),
    include_str!("../../../scenes/exp3.toml"),
    include_str!("../../../scenes/fp.toml"),
];

/// Every path of the document to a value (tables by key, arrays by index), depth first.
fn paths(v: &toml::Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                prefix.push(k.clone());
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(format!("#{i}"));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

/// The value at `path` and its parent container, to replace (`Some`) or delete (`None`).
fn apply(root: &mut toml::Value, path: &[String], new: Option<toml::Value>) {
    let (last, parents) = path.split_last().expect("non-empty path");
    let mut cur = root;
    for p in parents {
        cur = match (cur, p.strip_prefix('#')) {
            (toml::Value::Table(t), None) => t.get_mut(p).expect("path exists"),
            (toml::Value::Array(a), Some(i)) => &mut a[i.parse::<usize>().unwrap()],
            _ => unreachable!("paths follow the document"),
        };
    }
    match (cur, last.strip_prefix('#'), new) {
        (toml::Value::Table(t), None, Some(v)) => {
            t.insert(last.clone(), v);
        }
        (toml::Value::Table(t), None, None) => {
            t.remove(last);
        }
        (toml::Value::Array(a), Some(i), Some(v)) => a[i.parse::<usize>().unwrap()] = v,
        (toml::Value::Array(a), Some(i), None) => {
            a.remove(i.parse::<usize>().unwrap());
        }
        _ => unreachable!("paths follow the document"),
    }
}

fn extreme() -> impl Strategy<Value = toml::Value> {
    prop_oneof![
        Just(toml::Value::Float(f64::NAN)),
        Just(toml::Value::Float(f64::INFINITY)),
        Just(toml::Value::Float(f64::NEG_INFINITY)),
        Just(toml::Value::Float(1e308)),
        Just(toml::Value::Float(-1e308)),
        Just(toml::Value::Float(5e-324)),
        Just(toml::Value::Float(-0.0)),
        Just(toml::Value::Float(1e-300)),
        Just(toml::Value::Integer(i64::MAX)),
        Just(toml::Value::Integer(i64::MIN)),
        Just(toml::Value::Integer(0)),
        Just(toml::Value::Integer(-1)),
        Just(toml::Value::String("nan".into())),
        Just(toml::Value::String("inf".into())),
        Just(toml::Value::String(String::new())),
        Just(toml::Value::Boolean(true)),
        Just(toml::Value::Table(toml::Table::new())),
        Just(toml::Value::Array(vec![])),
        (0usize..3, -1e6f64..1e6).prop_map(|(n, x)| toml::Value::Array(vec![toml::Value::Float(x); n])),
        // Huge arrays: of numbers, and of spheres.
        Just(toml::Value::Array(vec![toml::Value::Float(1.0); 100_000])),
        Just(toml::Value::Array(vec![toml::Value::Array(vec![toml::Value::Float(0.0); 3]); 20_000])),
        any::<f64>().prop_map(toml::Value::Float),
        any::<i64>().prop_map(toml::Value::Integer),
        "[a-z_.]{0,12}".prop_map(toml::Value::String),
    ]
}

/// Loads text as the CLI does; panics only if the loader panicked or an error names nothing.
fn load(text: &str) {
    let outcome = Scene::from_toml_str(text, "mutant.toml").and_then(Problem::new);
    match outcome {
        Ok(problem) => {
            let _ = work_budget(&problem);
        }
        Err(RppError::Scene { key: Some(key), message, .. }) => {
            assert!(!key.is_empty() && !message.is_empty())
        }
        Err(RppError::Scene { key: None, message, .. }) => {
            assert!(message.contains("line") || message.contains('`'), "names no key, value or line: {message}")
        }
        Err(e) => panic!("not a scene error: {e}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_values_load_or_name_the_key(
        scene in 0usize..4,
        picks in proptest::collection::vec((any::<prop::sample::Index>(), proptest::option::weighted(0.8, extreme())), 1..4),
    ) {
        let mut doc = toml::Value::Table(toml::from_str(SCENES[scene]).unwrap());
        for (at, new) in picks {
            let mut all = Vec::new();
            paths(&doc, &mut Vec::new(), &mut all);
            if all.is_empty() {
                break;
            }
            apply(&mut doc, &all[at.index(all.len())], new);
        }
        // Not every mutant serialises (NaN keys are fine; a table under an array of values is not).
        if let Ok(text) = toml::to_string(&doc) {
            load(&text);
        }
    }

    #[test]
    fn edited_text_loads_or_names_the_key_or_the_line(
        scene in 0usize..4,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..8, "[ -~\n]{0,6}"), 1..4),
    ) {
        let mut text = SCENES[scene].to_string();
        for (at, len, insert) in edits {
            let mut i = at.index(text.len() + 1);
            while !text.is_char_boundary(i) {
                i -= 1;
            }
            let mut j = (i + len).min(text.len());
            while !text.is_char_boundary(j) {
                j -= 1;
            }
            text.replace_range(i..j, &insert);
        }
        load(&text);
    }
}
