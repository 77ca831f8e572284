//! The figures the paper reports for its four experiments (§4.3, Table 2, Fig. 8), so results can be
//! printed beside them. Data only: nothing here is used to plan.

/// The start of every experiment (§4.1).
pub const START: [f64; 3] = [0.0, -2.0, 4.0];
/// Target point 1 (experiments FP, 1 and 2).
pub const TARGET_1: [f64; 3] = [-1.0, 3.0, -2.0];
/// Target point 2 (experiment 3).
pub const TARGET_2: [f64; 3] = [0.0, 3.0, -2.0];
/// Radius of the paper's spherical obstacles, metres.
pub const OBSTACLE_RADIUS: f64 = 0.3;
/// Centres of obstacle set 1 (experiments FP, 1 and 2), §4.1.
pub const OBSTACLE_SET_1: [[f64; 3]; 14] = [
    [0., 2., -5.],
    [0., 2., -4.],
    [0., 2., -3.],
    [0., 2., -2.],
    [0., 2., -1.],
    [0., 2., 0.],
    [0., 2., 1.],
    [0., 2., 2.],
    [0., 2., 3.],
    [0., 3., -5.],
    [0., 3., -4.],
    [0., 3., -3.],
    [0., 3., -2.],
    [0., 3., -1.],
];
/// Centres of obstacle set 2 (experiment 3), §4.1, in the paper's order.
pub const OBSTACLE_SET_2: [[f64; 3]; 7] =
    [[0., 2., 0.], [0., 2., 2.], [0., 2., 1.], [0., 1., -1.], [0., 2., -1.], [0., 1., 1.], [0., 1., 2.]];

/// One column of Table 2 with the §4.3 figures of the same experiment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperResult {
    /// The bundled scene that reproduces it (`scenes/<name>.toml`).
    pub scene: &'static str,
    /// The column's name in Table 2.
    pub column: &'static str,
    /// Node positions P(1)…P(8), start first, metres.
    pub positions: &'static [[f64; 3]],
    /// RPY(1)…RPY(8) as printed, degrees. In the RPP columns the list runs in planning order
    /// (RPY(1) is the target's given orientation) while `positions` run start first; see
    /// [`PaperResult::rpy_at_node`].
    pub rpy_deg: &'static [[f64; 3]],
    /// Path length, metres.
    pub length_m: f64,
    /// Motion range of joints 1–6 (Fig. 8), degrees.
    pub joint_range_deg: [f64; 6],
    /// Mean range of joints 1–3, degrees (as printed, or computed from the ranges when not printed).
    pub mean_range_joints_1_3_deg: f64,
    /// Wall time reported, seconds (not reported for FP).
    pub time_s: Option<f64>,
    /// Complete Phase-1 → Phase-2 passes reported ("three alternations between two complete phases"
    /// for experiment 3, one for the others): our `metrics.phase1.runs`, i.e. reruns + 1.
    pub phase1_runs: Option<usize>,
}

const P_FP: [[f64; 3]; 8] = [
    [0., -2., 4.],
    [0., -1., 4.],
    [-1., 0., 3.],
    [0., 1., 2.],
    [-1., 2., 1.],
    [-1., 3., 0.],
    [-2., 4., -1.],
    [-1., 3., -2.],
];
const P_RPP1: [[f64; 3]; 8] = [
    [0., -2., 4.],
    [-1., -2., 3.],
    [-2., -1., 2.],
    [-3., 0., 1.],
    [-4., 1., 0.],
    [-3., 2., -1.],
    [-2., 2., -1.],
    [-1., 3., -2.],
];
const P_RPP2: [[f64; 3]; 8] = [
    [0., -2., 4.],
    [0., -1., 3.],
    [-1., -1., 2.],
    [-1., 0., 1.],
    [-2., 1., 0.],
    [-1., 2., -1.],
    [-2., 3., -2.],
    [-1., 3., -2.],
];
const P_RPP3: [[f64; 3]; 8] = [
    [0., -2., 4.],
    [-1., -2., 3.],
    [-2., -1., 2.],
    [-1., 0., 1.],
    [-2., 1., 0.],
    [-1., 2., -1.],
    [0., 3., -1.],
    [0., 3., -2.],
];
const R_FP: [[f64; 3]; 8] = [
    [0., 0., 0.],
    [-45., 0., 0.],
    [-45., 0., 0.],
    [0., 45., 0.],
    [0., 45., 0.],
    [0., 45., 0.],
    [0., 45., 0.],
    [0., 45., 0.],
];
const R_RPP1: [[f64; 3]; 8] = [[0., 45., 0.]; 8];
const R_RPP2: [[f64; 3]; 8] = [[0., 90., 0.]; 8];
const R_RPP3: [[f64; 3]; 8] = [
    [43., 8., 21.],
    [0., 0., 0.],
    [90., 0., 0.],
    [180., 0., 0.],
    [-45., 0., 0.],
    [-45., 0., 0.],
    [-45., 0., 0.],
    [-45., 0., 0.],
];

/// Table 2's four columns: FP, RPP 1, RPP 2, RPP 3.
pub const TABLE_2: [PaperResult; 4] = [
    PaperResult {
        scene: "fp",
        column: "FP",
        positions: &P_FP,
        rpy_deg: &R_FP,
        length_m: 11.08,
        joint_range_deg: [171.6, 91.4, 135.3, 104.9, 208.9, 157.5],
        mean_range_joints_1_3_deg: 132.8,
        time_s: None,
        phase1_runs: None,
    },
    PaperResult {
        scene: "exp1",
        column: "RPP 1",
        positions: &P_RPP1,
        rpy_deg: &R_RPP1,
        length_m: 11.08,
        joint_range_deg: [142.9, 89.6, 59.9, 101.7, 164.5, 142.3],
        mean_range_joints_1_3_deg: 97.5,
        time_s: Some(1840.0),
        phase1_runs: Some(1),
    },
    PaperResult {
        scene: "exp2",
        column: "RPP 2",
        positions: &P_RPP2,
        rpy_deg: &R_RPP2,
        length_m: 10.45,
        joint_range_deg: [132.7, 113.3, 81.2, 88.4, 132.8, 0.0],
        mean_range_joints_1_3_deg: 109.1,
        time_s: Some(1810.0),
        phase1_runs: Some(1),
    },
    PaperResult {
        scene: "exp3",
        column: "RPP 3",
        positions: &P_RPP3,
        rpy_deg: &R_RPP3,
        length_m: 10.76,
        joint_range_deg: [111.3, 113.8, 283.6, 259.5, 45.1, 341.2],
        mean_range_joints_1_3_deg: 169.6,
        time_s: Some(4426.0),
        phase1_runs: Some(3),
    },
];

impl PaperResult {
    /// The printed orientation of node `i` of `positions` (start first): the RPP columns list RPY
    /// from the target back, which only this reading makes consistent (their RPY(1) is the target's).
    pub fn rpy_at_node(&self, i: usize) -> Option<[f64; 3]> {
        let n = self.rpy_deg.len();
        if i >= n {
            return None;
        }
        Some(if self.column.starts_with("RPP") { self.rpy_deg[n - 1 - i] } else { self.rpy_deg[i] })
    }
}

/// The paper's figures for a bundled scene name, if it is one of the four.
pub fn paper_result(scene: &str) -> Option<&'static PaperResult> {
    TABLE_2.iter().find(|r| r.scene == scene)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_lengths_match_positions() {
        // The printed lengths are the sums of the node distances (a check on the transcription).
        for r in &TABLE_2 {
            let len: f64 =
                r.positions.windows(2).map(|w| (0..3).map(|k| (w[1][k] - w[0][k]).powi(2)).sum::<f64>().sqrt()).sum();
            assert!((len - r.length_m).abs() < 0.02, "{}: {len} vs {}", r.column, r.length_m);
        }
    }
}
