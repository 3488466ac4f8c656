//! The result of one experiment run: metrics, checks, recorded series and plots.

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::{json, Value};

/// The units a metric may declare ([`Outcome::metric`]), each with what it means. SI where
/// the thesis allows; `in·lbf` and its inverse only for the thesis's Table 2 friction
/// parameters, which the thesis states in those units. `bool` is the unit of every flag.
pub const UNITS: &[(&str, &str)] = &[
    ("m", "metre"),
    ("m²", "square metre"),
    ("m/s", "metre per second"),
    ("m/s²", "metre per second squared"),
    ("rad", "radian"),
    ("rad/s", "radian per second"),
    ("deg", "degree (angles the thesis states in degrees)"),
    ("s", "second"),
    (
        "1/s",
        "per second (a rate of change of a dimensionless quantity)",
    ),
    ("Hz", "hertz"),
    ("kg", "kilogram"),
    ("N", "newton"),
    ("N·m", "newton metre"),
    ("N/m", "newton per metre (stiffness)"),
    ("N·s/m", "newton second per metre (damping)"),
    (
        "m/(s·N)",
        "metre per second per newton (a translational admittance, 2.15)",
    ),
    (
        "N·m·s/rad",
        "newton metre second per radian (rotary damping)",
    ),
    ("s/rad", "second per radian"),
    ("in·lbf", "inch pound-force (thesis Table 2)"),
    ("1/(in·lbf)", "per inch pound-force (thesis Table 2)"),
    ("%", "percent"),
    ("1", "dimensionless ratio, fraction or coefficient"),
    ("count", "a number of things (printed as an integer)"),
    (
        "index",
        "a 1-based identifier, e.g. of a joint or actuator (printed as an integer)",
    ),
    ("bool", "a flag (true/false); only flags have it"),
];

/// Whether `unit` is one of [`UNITS`].
pub fn is_known_unit(unit: &str) -> bool {
    UNITS.iter().any(|(u, _)| *u == unit)
}

/// The unit a metric's name implies by the naming convention (a `_m`, `_n`, `_nm`, `_s`,
/// `_pct`, `_deg`, `_rad_s`, `_n_per_m`, ... token, the last one in the name winning), or
/// `None` when the name carries no unit token. A test checks that every metric's declared
/// unit agrees with its name.
pub fn unit_implied_by_name(name: &str) -> Option<&'static str> {
    // Longest tokens first so `n_per_m` wins over `m` at the same end position.
    const TOKENS: &[(&str, &str)] = &[
        ("n_s_per_m", "N·s/m"),
        ("n_per_m", "N/m"),
        ("m_s2", "m/s²"),
        ("rad_s", "rad/s"),
        ("m_s", "m/s"),
        ("per_s", "1/s"),
        ("m2", "m²"),
        ("nm", "N·m"),
        ("pct", "%"),
        ("deg", "deg"),
        ("rad", "rad"),
        ("hz", "Hz"),
        ("kg", "kg"),
        ("n", "N"),
        ("m", "m"),
        ("s", "s"),
    ];
    let lower = name.to_ascii_lowercase();
    let words: Vec<&str> = lower
        .split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|w| !w.is_empty())
        .collect();
    let mut best: Option<(usize, usize, &'static str)> = None; // (end word, length, unit)
    for (token, unit) in TOKENS {
        let parts: Vec<&str> = token.split('_').collect();
        for start in 0..words.len() {
            let end = start + parts.len();
            if end <= words.len() && words[start..end] == parts[..] {
                let better = match best {
                    None => true,
                    Some((e, l, _)) => end > e || (end == e && parts.len() > l),
                };
                if better {
                    best = Some((end, parts.len(), unit));
                }
            }
        }
    }
    best.map(|(_, _, u)| u)
}

/// A metric value: a number (its unit in [`Outcome::units`]) or a boolean.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum MetricValue {
    /// A number.
    Number(f64),
    /// A flag.
    Bool(bool),
}

impl MetricValue {
    /// The number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            MetricValue::Number(v) => Some(*v),
            MetricValue::Bool(_) => None,
        }
    }

    fn to_json(self) -> Value {
        match self {
            MetricValue::Number(v) if v.is_finite() => json!(v),
            MetricValue::Number(_) => Value::Null,
            MetricValue::Bool(b) => json!(b),
        }
    }
}

/// A pass/fail check of a metric against a limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// What is checked, e.g. `max_tracking_error_m.compensated < 0.025`.
    pub name: String,
    /// The measured value.
    pub value: MetricValue,
    /// The limit (a number, or a boolean for flag checks).
    pub limit: MetricValue,
    /// The comparison: `<`, `<=`, `>`, `>=`, `==`.
    pub op: &'static str,
    /// Whether it passed.
    pub pass: bool,
}

/// A recorded time series: one CSV file, one column per signal.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// File stem (`tracking` → `tracking.csv`).
    pub name: String,
    /// Column headers, with units and frames (`t_s`, `endpoint_x_base_m`, ...).
    pub columns: Vec<String>,
    /// Rows of values, each as long as `columns`.
    pub rows: Vec<Vec<f64>>,
}

impl Series {
    /// A new empty series with the given columns.
    pub fn new(name: &str, columns: &[&str]) -> Self {
        Self {
            name: name.into(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Append a row (ignored if of the wrong length, which a test catches).
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        if row.len() == self.columns.len() {
            self.rows.push(row.to_vec());
        }
    }

    /// One column by header.
    pub fn column(&self, header: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == header)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// The CSV text (header line, then rows; full precision, deterministic).
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let line: Vec<String> = r.iter().map(|v| format!("{v:e}")).collect();
            s.push_str(&line.join(","));
            s.push('\n');
        }
        s
    }
}

/// A rendered plot.
#[derive(Debug, Clone, PartialEq)]
pub struct Plot {
    /// File name (`tracking_error.svg`).
    pub file: String,
    /// Caption (which thesis figure it mirrors).
    pub caption: String,
    /// SVG text.
    pub svg: String,
}

/// Everything one run produces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Outcome {
    /// Experiment name.
    pub experiment: String,
    /// Metrics by dotted name.
    pub metrics: BTreeMap<String, MetricValue>,
    /// The unit of every metric, by the same names (one of [`UNITS`]; `bool` for flags).
    pub units: BTreeMap<String, &'static str>,
    /// Checks.
    pub checks: Vec<Check>,
    /// Recorded series (written by `--out`).
    pub series: Vec<Series>,
    /// Plots (written by `--out`).
    pub plots: Vec<Plot>,
    /// Notes for the reader (approximations, why a number differs from the thesis).
    pub notes: Vec<String>,
}

impl Outcome {
    /// An empty outcome for `experiment`.
    pub fn new(experiment: &str) -> Self {
        Self {
            experiment: experiment.into(),
            ..Default::default()
        }
    }

    /// Record a numeric metric with its unit, one of [`UNITS`] (`"m"`, `"N"`, `"N·m"`, `"s"`,
    /// `"%"`, `"1"` for a ratio, `"count"`, ...). The unit must agree with a unit token in the
    /// name (`_m`, `_n`, `_pct`, ...); [`Outcome::unit_problems`] lists any that do not.
    pub fn metric(&mut self, name: impl Into<String>, value: f64, unit: &'static str) {
        let name = name.into();
        self.units.insert(name.clone(), unit);
        self.metrics.insert(name, MetricValue::Number(value));
    }

    /// Record a boolean metric (its unit is `bool`).
    pub fn flag(&mut self, name: impl Into<String>, value: bool) {
        let name = name.into();
        self.units.insert(name.clone(), "bool");
        self.metrics.insert(name, MetricValue::Bool(value));
    }

    /// The unit of a metric (`None` when no such metric was recorded).
    pub fn unit(&self, metric: &str) -> Option<&'static str> {
        self.units.get(metric).copied()
    }

    /// Every metric whose unit is unknown, missing, or contradicts its name, with why; empty
    /// for a well-formed outcome (tests assert it for every experiment they run).
    pub fn unit_problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        for (name, value) in &self.metrics {
            let Some(unit) = self.unit(name) else {
                problems.push(format!("{name}: no unit"));
                continue;
            };
            if !is_known_unit(unit) {
                problems.push(format!("{name}: unknown unit `{unit}`"));
            }
            match value {
                MetricValue::Bool(_) if unit != "bool" => {
                    problems.push(format!("{name}: a flag with unit `{unit}`"));
                }
                MetricValue::Number(_) if unit == "bool" => {
                    problems.push(format!("{name}: a number with unit `bool`"));
                }
                MetricValue::Number(_) => {
                    if let Some(implied) = unit_implied_by_name(name) {
                        if implied != unit {
                            problems.push(format!(
                                "{name}: unit `{unit}` but the name says `{implied}`"
                            ));
                        }
                    }
                }
                MetricValue::Bool(_) => {}
            }
        }
        problems
    }

    /// Check a recorded numeric metric against a limit with `op` (`<`, `<=`, `>`, `>=`).
    /// A missing or non-finite metric fails.
    pub fn check(&mut self, metric: &str, op: &'static str, limit: f64) {
        let value = self
            .metrics
            .get(metric)
            .copied()
            .unwrap_or(MetricValue::Number(f64::NAN));
        let v = value.as_f64().unwrap_or(f64::NAN);
        let pass = v.is_finite()
            && match op {
                "<" => v < limit,
                "<=" => v <= limit,
                ">" => v > limit,
                ">=" => v >= limit,
                "==" => v == limit,
                _ => false,
            };
        self.checks.push(Check {
            name: format!("{metric} {op} {limit}"),
            value,
            limit: MetricValue::Number(limit),
            op,
            pass,
        });
    }

    /// Check a boolean metric equals `expected`.
    pub fn check_flag(&mut self, metric: &str, expected: bool) {
        let value = self.metrics.get(metric).copied();
        let pass = matches!(value, Some(MetricValue::Bool(b)) if b == expected);
        self.checks.push(Check {
            name: format!("{metric} == {expected}"),
            value: value.unwrap_or(MetricValue::Bool(!expected)),
            limit: MetricValue::Bool(expected),
            op: "==",
            pass,
        });
    }

    /// A check on a derived condition that is not a single metric.
    pub fn check_custom(
        &mut self,
        name: &str,
        value: f64,
        op: &'static str,
        limit: f64,
        pass: bool,
    ) {
        self.checks.push(Check {
            name: name.into(),
            value: MetricValue::Number(value),
            limit: MetricValue::Number(limit),
            op,
            pass,
        });
    }

    /// `true` when every check passed.
    pub fn pass(&self) -> bool {
        self.checks.iter().all(|c| c.pass)
    }

    /// The JSON object of docs/conventions.md section 1.
    pub fn to_json(&self) -> Value {
        let metrics: serde_json::Map<String, Value> = self
            .metrics
            .iter()
            .map(|(k, v)| (k.clone(), v.to_json()))
            .collect();
        let checks: Vec<Value> = self
            .checks
            .iter()
            .map(|c| json!({"name": c.name, "value": c.value.to_json(), "limit": c.limit.to_json(), "op": c.op, "pass": c.pass}))
            .collect();
        let units: serde_json::Map<String, Value> = self
            .units
            .iter()
            .filter(|(k, _)| self.metrics.contains_key(*k))
            .map(|(k, u)| (k.clone(), json!(u)))
            .collect();
        json!({
            "experiment": self.experiment,
            "metrics": metrics,
            "units": units,
            "checks": checks,
            "pass": self.pass(),
            "notes": self.notes,
        })
    }
}
