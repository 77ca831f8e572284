//! Global Phase 2 (SPEC §8.1): exactness of the lazy search against the exhaustive dynamic programme
//! on the same graph, never worse than greedy on the same Phase-1 path, determinism, plan JSON.

use rpp_core::config::{Phase2Kind, SearchKind};
use rpp_core::plan::Outcome;
use rpp_core::planner::{compare_phase2, plan, plan_with, PlanOptions};
use rpp_core::problem::Problem;
use rpp_core::scene::Scene;
use std::path::PathBuf;

fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenes").join(format!("{name}.toml"))
}

/// A bundled scene's text without its pins of the paper's algorithm (`phase2 = "greedy"`,
/// `motion_check = "sampled"`), so the SPEC §8 defaults apply.
fn unpinned_text(name: &str) -> String {
    std::fs::read_to_string(scene_path(name))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("phase2 =") && !l.starts_with("motion_check ="))
        .collect::<Vec<_>>()
        .join("\n")
}

fn bundled(name: &str) -> Scene {
    let mut s = Scene::from_toml_str(&unpinned_text(name), name).expect("bundled scene loads");
    s.planner.phase2 = Phase2Kind::Global;
    s.planner.search = SearchKind::Astar;
    s
}

/// A small seeded pseudo-random generator (splitmix64), so the scenes need no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[(self.next() % v.len() as u64) as usize]
    }
}

/// A small scene: the paper arm or a UR5e, a short path (so the exhaustive search stays cheap), a
/// coarse posture grid (90° or 180°), a few random spheres off the two ends, A* Phase 1.
fn generated(seed: u64, coarse: bool) -> Scene {
    let mut r = Rng(seed * 7919 + 17);
    let ur = seed % 2 == 1;
    let (step, reach, radius) = if ur { (0.2, 0.6, 0.05) } else { (1.0, 3.0, 0.3) };
    let pstep = if coarse { 180.0 } else { r.pick(&[90.0, 180.0]) };
    let lat = |r: &mut Rng| (r.uniform(-reach, reach) / step).round() * step;
    let start = [lat(&mut r), lat(&mut r), (r.uniform(0.0, reach) / step).round() * step];
    let target = [lat(&mut r), lat(&mut r), (r.uniform(0.0, reach) / step).round() * step];
    let rpy = [r.pick(&[0.0, 90.0, 180.0]), r.pick(&[0.0, 90.0]), r.pick(&[0.0, -90.0, 90.0])];
    let mut spheres = String::new();
    for _ in 0..(r.next() % 3) {
        let c = [r.uniform(-reach, reach), r.uniform(-reach, reach), r.uniform(0.0, reach)];
        let far =
            |p: [f64; 3]| ((c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) + (c[2] - p[2]).powi(2)).sqrt() > 2.0 * step;
        if far(start) && far(target) {
            spheres += &format!("[[obstacles]]\nkind = \"sphere\"\ncenter = {c:?}\nradius = {radius}\n");
        }
    }
    let robot = if ur { "preset = \"ur5e\"" } else { "preset = \"paper-6dof\"" };
    let text = format!(
        "seed = {seed}\n[robot]\n{robot}\n[workspace]\nstep = {step}\nmin = [{lo}, {lo}, 0.0]\nmax = [{hi}, {hi}, {hi}]\n\
         [start]\nposition = {start:?}\n[target]\nposition = {target:?}\nrpy_deg = {rpy:?}\n{spheres}\
         [planner]\nsearch = \"astar\"\nposture_step_deg = {pstep}\n",
        lo = -reach,
        hi = reach,
    );
    Scene::from_toml_str(&text, "generated").unwrap_or_else(|e| panic!("seed {seed}: {e}\n{text}"))
}

/// Lazy and exhaustive agree on the cost bit for bit (or on the failing node); the lazy one checks
/// fewer edges whenever a path exists.
#[test]
fn lazy_search_equals_the_exhaustive_programme_on_generated_scenes() {
    // The exhaustive programme checks every edge: the 50 scenes take about a minute on a
    // loaded 2-core machine (`RPP_GLOBAL_EXACT_SCENES=N` for another count).
    let wanted: usize = std::env::var("RPP_GLOBAL_EXACT_SCENES").ok().and_then(|v| v.parse().ok()).unwrap_or(50);
    let (mut compared, mut with_path) = (0, 0);
    let mut seed = 0;
    while compared < wanted {
        seed += 1;
        assert!(seed < 400, "too few generated scenes reach Phase 2");
        let Ok(problem) = Problem::new(generated(seed, true)) else { continue };
        let Some(c) = compare_phase2(&problem, true) else { continue };
        if c.nodes < 3 {
            continue;
        }
        compared += 1;
        let full = c.exhaustive.clone().expect("exhaustive asked");
        match (&c.lazy, &full) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.to_bits(), b.to_bits(), "seed {seed}: lazy {a} vs exhaustive {b}");
                assert!(c.lazy_checks < c.exhaustive_checks, "seed {seed}: {c:?}");
                with_path += 1;
            }
            (Err(a), Err(b)) => assert_eq!(a, b, "seed {seed}: failing nodes differ"),
            _ => panic!("seed {seed}: lazy {:?} vs exhaustive {:?}", c.lazy, full),
        }
    }
    // Not vacuous: some compared scenes must have a placement whose cost is compared bit for bit.
    assert!(with_path >= 1, "none of {wanted} scenes had a path");
}

fn never_worse(name: &str, c: &rpp_core::planner::Phase2Comparison) -> bool {
    let Ok(g) = c.greedy else { return false };
    let l = match &c.lazy {
        Ok(l) => l,
        // Out of budget: the planner places this path by greedy, so the plan costs the same.
        Err(usize::MAX) => return true,
        Err(d) => panic!("{name}: greedy plans but global fails at node {d}"),
    };
    // Greedy's joints come from the tracker, the graph's from IK: equal to ~1e-15 rad per joint.
    assert!(*l <= g + 1e-9 * (1.0 + g), "{name}: global {l} > greedy {g}");
    true
}

#[test]
fn global_is_never_worse_than_greedy_on_the_same_phase1_path() {
    let mut greedy_planned = 0;
    for name in ["fp", "exp1", "exp2", "exp3"] {
        for mode_rpp in [true, false] {
            let mut s = bundled(name);
            if mode_rpp {
                s.mode = rpp_core::config::Mode::Rpp;
            }
            let problem = Problem::new(s).expect("bundled scene validates");
            if let Some(c) = compare_phase2(&problem, false) {
                greedy_planned += never_worse(name, &c) as usize;
            }
        }
    }
    for seed in 1..=40 {
        let Ok(problem) = Problem::new(generated(1000 + seed, false)) else { continue };
        if let Some(c) = compare_phase2(&problem, false) {
            greedy_planned += never_worse(&format!("gen {seed}"), &c) as usize;
        }
    }
    assert!(greedy_planned >= 20, "greedy planned only {greedy_planned} cases");
}

fn json_without_times(o: &Outcome) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&o.to_json()).unwrap();
    let m = v["metrics"].as_object_mut().unwrap();
    for k in ["phase2_time_s", "total_time_s"] {
        m.remove(k);
    }
    m["phase1"].as_object_mut().unwrap().remove("time_s");
    v
}

#[test]
fn global_plans_are_identical_on_1_2_and_3_threads() {
    for name in ["exp1", "exp2"] {
        let problem = Problem::new(bundled(name)).unwrap();
        let docs: Vec<_> = [1, 2, 3]
            .iter()
            .map(|&t| {
                json_without_times(
                    &plan_with(&problem, PlanOptions { threads: Some(t), ..Default::default() }).unwrap(),
                )
            })
            .collect();
        assert_eq!(docs[0], docs[1], "{name}: 1 vs 2 threads");
        assert_eq!(docs[0], docs[2], "{name}: 1 vs 3 threads");
    }
}

#[test]
fn plan_json_reports_phase2_only_for_global() {
    // Global is the default (SPEC §8.1), except that an unset phase2 with a posture step finer than
    // global accepts means greedy; asked for explicitly, the finer step is refused.
    let default = Scene::from_toml_str(&unpinned_text("exp1"), "exp1").unwrap();
    assert_eq!(default.planner.phase2, Phase2Kind::Global, "global is the default");
    let fine = unpinned_text("exp1").replace("posture_step_deg = 45.0", "posture_step_deg = 15.0") + "\n";
    assert!(fine.contains("posture_step_deg = 15.0"));
    assert_eq!(Scene::from_toml_str(&fine, "exp1").unwrap().planner.phase2, Phase2Kind::Greedy);
    let asked = format!("{fine}phase2 = \"global\"\n");
    let err = Problem::new(Scene::from_toml_str(&asked, "exp1").unwrap()).unwrap_err().to_string();
    assert!(err.contains("planner.posture_step_deg") && err.contains("greedy"), "{err}");
    let problem = Problem::new(bundled("exp1")).unwrap();
    let v = json_without_times(&plan(&problem).unwrap());
    assert_eq!(v["planner"]["phase2"], "global");
    assert_eq!(v["planner"]["posture_weight_deg"], 5.0);
    let p2 = &v["metrics"]["phase2"];
    assert!(p2["vertices"].as_u64().unwrap() > v["nodes"].as_array().unwrap().len() as u64);
    assert!(p2["edges_checked"].as_u64().unwrap() >= v["nodes"].as_array().unwrap().len() as u64 - 1);
    // cost = Σ eq. 11 + weight · ΣM, so at least the eq. 11 motion.
    let cost = p2["cost"].as_f64().unwrap();
    let eq11 = v["metrics"]["weighted_joint_motion_deg"].as_f64().unwrap();
    assert!(cost >= eq11 - 1e-6, "{cost} < {eq11}");

    let mut s = bundled("exp1");
    s.planner.phase2 = Phase2Kind::Greedy;
    let g = json_without_times(&plan(&Problem::new(s).unwrap()).unwrap());
    assert!(g["planner"].get("phase2").is_none() && g["planner"].get("posture_weight_deg").is_none());
    assert!(g["metrics"].get("phase2").is_none());
    // Global moves less than greedy on exp1 (issue 11: 97° vs 113° mean range j1–3).
    assert!(eq11 < g["metrics"]["weighted_joint_motion_deg"].as_f64().unwrap());
}

#[test]
fn scene_keys_parse_and_bad_values_name_the_key() {
    let base = unpinned_text("exp1");
    let s = Scene::from_toml_str(&format!("{base}\nphase2 = \"greedy\"\nposture_weight_deg = 12.5\n"), "x").unwrap();
    assert_eq!((s.planner.phase2, s.planner.posture_weight_deg), (Phase2Kind::Greedy, 12.5));
    let e = Scene::from_toml_str(&format!("{base}\nphase2 = \"best\"\n"), "x").err().expect("unknown variant");
    assert!(e.to_string().contains("phase2"), "{e}");
    let s = Scene::from_toml_str(&format!("{base}\nposture_weight_deg = -1.0\n"), "x").unwrap();
    let e = Problem::new(s).err().expect("negative weight");
    assert!(e.to_string().contains("planner.posture_weight_deg"), "{e}");
    let fine = base.replace("posture_step_deg = 45.0", "posture_step_deg = 15.0");
    let s = Scene::from_toml_str(&format!("{fine}\nphase2 = \"global\"\n"), "x").unwrap();
    let e = Problem::new(s).err().expect("too fine for global");
    assert!(e.to_string().contains("posture_step_deg") && e.to_string().contains("greedy"), "{e}");
}

/// A graph over the size limit is not searched: greedy places the path, the metrics say so, and the
/// nodes are greedy's. The UR5's ±360° joints give every IK solution up to 64 2π-equivalents.
#[test]
fn a_graph_over_the_size_limit_is_placed_by_greedy() {
    let global = Problem::new(bundled("ur5_pedestal")).unwrap();
    assert_eq!(global.scene().planner.phase2, Phase2Kind::Global);
    let g = json_without_times(&plan(&global).unwrap());
    let p2 = &g["metrics"]["phase2"];
    assert_eq!(p2["vertices"], 0, "{p2}");
    assert!(p2["greedy_fallbacks"].as_u64().unwrap() >= 1, "{p2}");
    let eq11 = g["metrics"]["weighted_joint_motion_deg"].as_f64().unwrap();
    assert!(p2["cost"].as_f64().unwrap() >= eq11 - 1e-6, "{p2}");
    let mut s = bundled("ur5_pedestal");
    s.planner.phase2 = Phase2Kind::Greedy;
    let greedy = json_without_times(&plan(&Problem::new(s).unwrap()).unwrap());
    assert_eq!(g["nodes"], greedy["nodes"]);
    assert_eq!(g["trajectory"], greedy["trajectory"]);
}
