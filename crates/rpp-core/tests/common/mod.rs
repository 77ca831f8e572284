//! Helpers shared by the integration tests (each test file that needs them says `mod common;`).

use proptest::prelude::*;
use rpp_core::Robot;

/// Configurations drawn uniformly within each joint's limits.
pub fn limits_strategy(r: &Robot) -> impl Strategy<Value = [f64; 6]> {
    let j = *r.joints();
    (
        j[0].min..=j[0].max,
        j[1].min..=j[1].max,
        j[2].min..=j[2].max,
        j[3].min..=j[3].max,
        j[4].min..=j[4].max,
        j[5].min..=j[5].max,
    )
        .prop_map(|(a, b, c, d, e, f)| [a, b, c, d, e, f])
}
