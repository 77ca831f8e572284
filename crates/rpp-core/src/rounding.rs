//! `floor`, `ceil` and `round` to an integer without libm. On baseline x86-64 (no SSE4.1
//! `roundsd`) `f64::floor` and its kin are calls into a software routine; the planner takes them
//! per joint of every IK solution it admits (2π-equivalents) and per candidate it files, so they
//! showed up in profiles. Each function here equals `x.op() as i64` for every `x`, NaN and
//! infinities included (the cast saturates; NaN gives 0); the tests compare them on any bits.

/// `x.floor() as i64`: truncation toward zero (`as`, saturating) is one above the floor exactly
/// when it lands above `x`.
#[inline(always)]
pub(crate) fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t.saturating_sub(1)
    } else {
        t
    }
}

/// `x.ceil() as i64`: truncation is one below the ceiling exactly when it lands below `x`.
#[inline(always)]
pub(crate) fn ceil_to_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

/// `x.round() as i64` (halves away from zero). `x - trunc(x)` is exact (the fraction of a float
/// needs no more bits than the float), so comparing it with ±½ decides the rounding exactly;
/// beyond 2^52 every float is an integer and the fraction is 0 (or, past the saturation of the
/// cast, of the sign that saturates further).
#[inline(always)]
pub(crate) fn round_to_i64(x: f64) -> i64 {
    let t = x as i64;
    let frac = x - t as f64;
    if frac >= 0.5 {
        t.saturating_add(1)
    } else if frac <= -0.5 {
        t.saturating_sub(1)
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check(v: f64) -> Result<(), TestCaseError> {
        prop_assert_eq!(floor_to_i64(v), v.floor() as i64, "floor {:e}", v);
        prop_assert_eq!(ceil_to_i64(v), v.ceil() as i64, "ceil {:e}", v);
        prop_assert_eq!(round_to_i64(v), v.round() as i64, "round {:e}", v);
        Ok(())
    }

    proptest! {
        #[test]
        fn equal_to_std_on_any_bits(bits in any::<u64>()) {
            check(f64::from_bits(bits))?;
        }

        #[test]
        fn equal_to_std_at_integers_and_halves(k in -(1i64 << 54)..(1i64 << 54), ulps in -4i64..=4, scale in 0usize..4) {
            // Integers, halves and their neighbours, where truncation, floor and rounding part,
            // at small and at large magnitudes.
            let base = [k as f64, k as f64 + 0.5, (k % 4096) as f64 + 0.5, (k % 4096) as f64][scale];
            check(f64::from_bits(base.to_bits().wrapping_add(ulps as u64)))?;
        }
    }

    #[test]
    fn equal_to_std_at_the_edges() {
        let edges = [
            0.0,
            -0.0,
            0.49999999999999994,
            -0.49999999999999994,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            4503599627370495.5,
            -4503599627370495.5,
            4503599627370497.0,
            9.223372036854775e18,
            9.223372036854776e18,
            -9.223372036854776e18,
            -9.223372036854778e18,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ];
        for v in edges {
            check(v).unwrap();
        }
    }
}
