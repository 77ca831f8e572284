//! Issue 19, items 10 and 11: progress and cancellation beyond Phase 1, the work budget, bounded
//! speed limits. Each test failed (or did not compile) before the fix.

use rpp_core::config::{Phase2Kind, SearchKind};
use rpp_core::planner::{
    estimate_work, plan_with, work_budget, PlanOptions, PlanProgress, Stage, HARD_WORK_UNITS, SOFT_WORK_UNITS,
};
use rpp_core::problem::Problem;
use rpp_core::scene::{Overrides, Scene};
use rpp_core::RppError;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

fn exp3(set: &[(&str, toml::Value)]) -> Result<Problem, RppError> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes/exp3.toml");
    let mut o = Overrides::new();
    o.set("planner.search", "astar".into());
    for (k, v) in set {
        o.set(k, v.clone());
    }
    Problem::new(Scene::from_toml_file(path)?.with_overrides(&o)?)
}

#[test]
fn phase2_reports_progress_with_astar() {
    // A* prunes lazily (SPEC §8.2: only the states it looks at, a few per expansion), so it has no
    // pruning stage to report; Dyna-Q's eager pruning does (next test).
    let problem = exp3(&[]).unwrap();
    let mut seen: Vec<PlanProgress> = Vec::new();
    let mut record = |p: PlanProgress| seen.push(p);
    plan_with(&problem, PlanOptions { progress: Some(&mut record), ..PlanOptions::default() }).unwrap();
    let of = |s: Stage| seen.iter().filter(|p| p.stage == s).copied().collect::<Vec<_>>();
    let phase2 = of(Stage::Phase2);
    assert!(phase2.len() >= 2, "{phase2:?}");
    // Every Phase-2 pass (one per alternation) ends at its total, counts never go down within a pass.
    for w in phase2.windows(2) {
        assert!(w[1].run > w[0].run || w[1].done >= w[0].done, "{w:?}");
    }
    assert!(phase2.iter().filter(|p| p.done == p.total).count() >= 1);
    assert!(of(Stage::Phase1).is_empty(), "A* reports no episodes");
}

#[test]
fn dyna_q_progress_counts_episodes_in_done() {
    let problem = exp3(&[("planner.search", "dyna-q".into()), ("planner.episodes", 300.into())]).unwrap();
    let mut seen: Vec<PlanProgress> = Vec::new();
    let mut record = |p: PlanProgress| seen.push(p);
    let _ = plan_with(&problem, PlanOptions { progress: Some(&mut record), ..PlanOptions::default() }).unwrap();
    let p1: Vec<_> = seen.iter().filter(|p| p.stage == Stage::Phase1).collect();
    assert!(!p1.is_empty() && p1.iter().all(|p| p.done == p.episode && p.total == 300));
    let prune: Vec<_> = seen.iter().filter(|p| p.stage == Stage::Prune).collect();
    assert_eq!(prune.first().map(|p| p.done), Some(0));
    assert!(prune.iter().all(|p| p.total == problem.lattice().len() && p.done <= p.total));
    assert!(prune.iter().any(|p| p.done == p.total), "pruning reports its end");
}

/// Sets `cancel` after `after` on another thread; returns how long the plan took to stop after it.
///
/// The plan gets a pool of its own (`threads: Some(2)`), so that the latency measured is this
/// plan's: on the process's shared pool, a worker waiting inside this plan's parallel loop can
/// steal a job of another test running at the same time and finish it first. (The bounds assume
/// a machine not loaded beyond its cores: under four busy loops on two cores the greedy test's
/// ~0.1 s between polls measured 1.5 s.)
fn cancelled_after(problem: &Problem, after: Duration) -> Duration {
    let cancel = AtomicBool::new(false);
    let mut set_at = None;
    std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let options = PlanOptions { threads: Some(2), cancel: Some(&cancel), ..PlanOptions::default() };
            let r = plan_with(problem, options);
            (r, Instant::now())
        });
        std::thread::sleep(after);
        cancel.store(true, Ordering::Relaxed);
        set_at = Some(Instant::now());
        let (r, done) = worker.join().unwrap();
        assert!(matches!(r, Err(RppError::Cancelled)), "{:?}", r.map(|_| ()));
        done.saturating_duration_since(set_at.unwrap())
    })
}

#[test]
fn cancel_stops_global_phase2() {
    // Global Phase 2 with certified motion searches exp3's paths for seconds, alternation after
    // alternation (each fails between its samples, SPEC §8.5); it must stop at once. The cancel
    // comes well before the end, however fast the search gets (1.5 s for the whole plan here).
    let problem = exp3(&[
        ("planner.phase2", "global".into()),
        ("planner.motion_check", "certified".into()),
        ("planner.max_alternations", 100.into()),
    ])
    .unwrap();
    assert_eq!(problem.scene().planner.phase2, Phase2Kind::Global);
    let took = cancelled_after(&problem, Duration::from_millis(300));
    assert!(took < Duration::from_millis(1000), "took {took:?} after the cancel");
}

#[test]
fn cancel_stops_greedy_phase2_on_a_fine_posture_grid() {
    // 373,248 orientations per node: greedy Phase 2 of exp3 runs for about 10 s (a 10° grid,
    // 46,656, used to take minutes and now takes about 1 s).
    let problem =
        exp3(&[("planner.posture_step_deg", 5.0.into()), ("planner.prune_unreachable", false.into())]).unwrap();
    let took = cancelled_after(&problem, Duration::from_millis(1500));
    assert!(took < Duration::from_millis(1000), "took {took:?} after the cancel");
}

#[test]
fn cancel_stops_pruning() {
    // 373,248 orientations per lattice state: pruning alone runs for minutes.
    let problem = exp3(&[("planner.posture_step_deg", 5.0.into())]).unwrap();
    let took = cancelled_after(&problem, Duration::from_millis(4000));
    assert!(took < Duration::from_millis(1000), "took {took:?} after the cancel");
}

#[test]
fn the_paper_settings_are_within_the_soft_budget() {
    for (name, set) in [
        ("defaults", vec![]),
        ("posture 20", vec![("planner.posture_step_deg", 20.0.into())]),
        ("global", vec![("planner.phase2", "global".into())]),
    ] {
        let problem = exp3(&set).unwrap();
        let e = estimate_work(&problem);
        assert!(e.total() < SOFT_WORK_UNITS, "{name}: {e:?}");
        assert!(work_budget(&problem).unwrap().is_empty(), "{name}");
    }
}

#[test]
fn slow_settings_warn_naming_the_key() {
    for (key, value) in [
        ("planner.posture_step_deg", toml::Value::from(10.0)),
        ("planner.posture_step_deg", 5.0.into()),
        ("planner.motion_step_m", 1e-4.into()),
        ("planner.max_joint_step_deg", 1e-2.into()),
    ] {
        let problem = exp3(&[(key, value.clone())]).unwrap();
        let warnings = work_budget(&problem).unwrap();
        assert_eq!(warnings.len(), 1, "{key} = {value}");
        assert_eq!(warnings[0].key, key, "{}", warnings[0].message);
        assert!(warnings[0].message.contains("soft budget"), "{}", warnings[0].message);
    }
}

#[test]
fn work_beyond_the_hard_budget_is_refused_naming_the_key_the_estimate_and_the_bound() {
    for (set, key) in [
        (vec![("planner.posture_step_deg", 5.0.into()), ("workspace.step", 0.5.into())], "planner.posture_step_deg"),
        (
            vec![("planner.motion_step_m", 1e-6.into()), ("planner.posture_step_deg", 20.0.into())],
            "planner.motion_step_m",
        ),
    ] {
        let problem = exp3(&set).unwrap();
        assert!(estimate_work(&problem).total() > HARD_WORK_UNITS);
        let e = work_budget(&problem).unwrap_err();
        let RppError::Scene { key: Some(k), message, .. } = &e else { panic!("{e:?}") };
        assert_eq!(k, key);
        assert!(
            message.contains("hard budget") && message.contains("2.0e9") && message.contains("work units"),
            "{message}"
        );
        // The planner refuses it too, before any work.
        let t0 = Instant::now();
        assert!(matches!(plan_with(&problem, PlanOptions::default()), Err(RppError::Scene { .. })));
        assert!(t0.elapsed() < Duration::from_secs(1));
    }
}

#[test]
fn speed_limits_that_overflow_the_timing_are_refused() {
    for (key, v) in [
        ("robot.max_velocity_deg_s", 1e-300),
        ("robot.max_velocity_deg_s", 1e300),
        ("robot.max_acceleration_deg_s2", 1e-300),
        ("robot.max_acceleration_deg_s2", 1e300),
    ] {
        let arr = toml::Value::Array(vec![toml::Value::from(v); 6]);
        let e = exp3(&[(key, arr)]).unwrap_err();
        let RppError::Scene { key: Some(k), .. } = &e else { panic!("{e:?}") };
        assert_eq!(k, key, "{e}");
    }
    // Everyday limits still load and plan with finite times.
    let problem = exp3(&[("robot.max_velocity_deg_s", toml::Value::Array(vec![toml::Value::from(1e6); 6]))]).unwrap();
    let rpp_core::plan::Outcome::Planned(plan) = plan_with(&problem, PlanOptions::default()).unwrap() else {
        panic!("exp3 with A* plans")
    };
    assert!(plan.metrics.duration_s.is_some_and(f64::is_finite));
    assert!(!plan.to_json().contains("null,\n      null"), "no null limits in the JSON");
    let _ = SearchKind::Astar;
}

#[test]
fn cancel_stops_plan_many() {
    // Four plans of 10^6 Dyna-Q episodes each (minutes in all): the cancel stops the ones under way
    // and starts none of the rest.
    let long = exp3(&[
        ("planner.search", "dyna-q".into()),
        ("planner.episodes", 1_000_000.into()),
        ("planner.early_stop", false.into()),
    ])
    .unwrap();
    let problems = vec![long.clone(), long.clone(), long.clone(), long];
    let cancel = AtomicBool::new(false);
    std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let r = rpp_core::planner::plan_many_with(&problems, Some(2), None, Some(&cancel));
            (r, Instant::now())
        });
        std::thread::sleep(Duration::from_millis(500));
        cancel.store(true, Ordering::Relaxed);
        let set_at = Instant::now();
        let (r, done) = worker.join().unwrap();
        assert!(matches!(r, Err(RppError::Cancelled)), "{:?}", r.map(|_| ()));
        let took = done.saturating_duration_since(set_at);
        assert!(took < Duration::from_millis(1000), "took {took:?} after the cancel");
    });
    // Without a cancel the call is plan_many: a quick problem plans.
    let quick = exp3(&[]).unwrap();
    let out = rpp_core::planner::plan_many_with(std::slice::from_ref(&quick), Some(1), None, None).unwrap();
    assert!(out[0].clone().into_result().is_ok());
}
