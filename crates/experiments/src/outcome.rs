//! The result of one experiment run: metrics, checks, recorded series and plots.

use std::collections::BTreeMap;

use serde::Serialize;
use serde_json::{json, Value};

/// A metric value: a number (SI units, named in the metric) or a boolean.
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

    /// Record a numeric metric.
    pub fn metric(&mut self, name: impl Into<String>, value: f64) {
        self.metrics.insert(name.into(), MetricValue::Number(value));
    }

    /// Record a boolean metric.
    pub fn flag(&mut self, name: impl Into<String>, value: bool) {
        self.metrics.insert(name.into(), MetricValue::Bool(value));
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

    /// The JSON object of ARCHITECTURE.md section 2.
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
        json!({
            "experiment": self.experiment,
            "metrics": metrics,
            "checks": checks,
            "pass": self.pass(),
            "notes": self.notes,
        })
    }
}
