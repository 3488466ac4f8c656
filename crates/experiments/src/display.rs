//! How a metric is shown to a person: significant digits, integers for counts, yes/no for
//! flags, a dash for a value that was not measured, and the few display units a table may
//! use instead of the SI unit a metric is recorded in (mm for m, deg for rad, % for a
//! fraction).
//!
//! Written here rather than taken from a crate: the rule is five lines (round to
//! significant digits, drop trailing zeros, switch to exponent form outside 10⁻³..10⁵), and
//! the unit conversions are the project's own list.

use crate::MetricValue;

/// Significant digits of a number in the report's and CLI's tables.
pub const SIGNIFICANT_DIGITS: usize = 4;

/// `x` with `digits` significant digits, trailing zeros dropped (`8`, `0.0238`, `494.1`,
/// `1.23e-5`), `—` when not finite (a quantity that was not measured, e.g. the time of an
/// insertion that did not finish).
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = digits.max(1);
    let mag = x.abs().log10().floor() as i32;
    if !(-3..5).contains(&mag) {
        let s = format!("{:.*e}", digits - 1, x);
        // Drop trailing zeros of the mantissa: 1.200e-5 -> 1.2e-5.
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        };
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    let s = format!("{x:.decimals$}");
    let s = trim_zeros(&s);
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// A metric value for a table: flags as `yes`/`no`, counts and indices as integers, numbers
/// with [`SIGNIFICANT_DIGITS`].
pub fn value(v: &MetricValue, unit: &str) -> String {
    match v {
        MetricValue::Bool(b) => if *b { "yes" } else { "no" }.into(),
        MetricValue::Number(x) if (unit == "count" || unit == "index") && x.is_finite() => {
            format!("{}", x.round() as i64)
        }
        MetricValue::Number(x) => sig(*x, SIGNIFICANT_DIGITS),
    }
}

/// A value with its unit (`23.78 mm`, `yes`, `8`, `—`); `1` and `count`/`index`/`bool` are
/// not printed.
pub fn with_unit(v: &MetricValue, unit: &str) -> String {
    let s = value(v, unit);
    match (v, unit) {
        (MetricValue::Bool(_), _) => s,
        (MetricValue::Number(x), _) if !x.is_finite() => s,
        (_, "1" | "count" | "index" | "bool" | "") => s,
        (_, "%") => format!("{s} %"),
        _ => format!("{s} {unit}"),
    }
}

/// The factor from a metric's unit to a display unit (`m` → `mm`: 1000), when the report
/// knows the conversion.
pub fn conversion(from: &str, to: &str) -> Option<f64> {
    if from == to {
        return Some(1.0);
    }
    Some(match (from, to) {
        ("m", "mm") => 1e3,
        ("m", "cm") => 1e2,
        ("m²", "cm²") => 1e4,
        ("m²", "mm²") => 1e6,
        ("m/s", "mm/s") => 1e3,
        ("s", "ms") => 1e3,
        ("rad", "deg") => 180.0 / std::f64::consts::PI,
        ("rad/s", "deg/s") => 180.0 / std::f64::consts::PI,
        ("1", "%") => 100.0,
        _ => return None,
    })
}

/// `v` (in `unit`) converted to `display` when that is known, with the unit it ends in.
pub fn convert(v: MetricValue, unit: &'static str, display: Option<&str>) -> (MetricValue, String) {
    match (v, display) {
        (MetricValue::Number(x), Some(d)) => match conversion(unit, d) {
            Some(k) => (MetricValue::Number(x * k), d.to_string()),
            None => (v, unit.to_string()),
        },
        _ => (v, unit.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_drop_trailing_zeros_and_switch_to_exponents_at_the_ends() {
        assert_eq!(sig(8.0, 4), "8");
        assert_eq!(sig(0.023784145, 4), "0.02378");
        assert_eq!(sig(494.0951, 4), "494.1");
        assert_eq!(sig(1200.0, 4), "1200");
        assert_eq!(sig(-0.0000004, 4), "-4e-7");
        assert_eq!(sig(6.1618e-7, 3), "6.16e-7");
        assert_eq!(sig(123456.0, 4), "1.235e5");
        assert_eq!(sig(-0.00004, 2), "-4e-5");
        assert_eq!(sig(-0.00001, 1), "-1e-5");
        assert_eq!(sig(-1e-9, 4), "-1e-9");
        assert_eq!(sig(f64::NAN, 4), "—");
        assert_eq!(sig(0.0, 4), "0");
        assert_eq!(sig(-0.00049, 1), "-5e-4");
        assert_eq!(sig(0.00123, 3), "0.00123");
    }

    #[test]
    fn counts_flags_and_units_print_as_a_person_reads_them() {
        assert_eq!(value(&MetricValue::Number(8.0), "count"), "8");
        assert_eq!(value(&MetricValue::Bool(true), "bool"), "yes");
        assert_eq!(with_unit(&MetricValue::Number(0.5), "1"), "0.5");
        assert_eq!(with_unit(&MetricValue::Number(92.93), "%"), "92.93 %");
        assert_eq!(with_unit(&MetricValue::Number(f64::NAN), "s"), "—");
        let (v, u) = convert(MetricValue::Number(0.0237841), "m", Some("mm"));
        assert_eq!(
            (with_unit(&v, &u), u.as_str()),
            ("23.78 mm".to_string(), "mm")
        );
        let (v, u) = convert(MetricValue::Number(2.0), "N", Some("mm"));
        assert_eq!((v, u.as_str()), (MetricValue::Number(2.0), "N"));
    }
}
