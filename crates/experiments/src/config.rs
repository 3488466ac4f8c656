//! Experiment configuration: the embedded TOML, `--set key=value` overrides by dotted path,
//! and typed deserialisation with errors that name the key.

use serde::de::DeserializeOwned;
use toml::{Table, Value};

/// A problem with an experiment's configuration or an override.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// `--set` named a key the experiment does not have.
    #[error(
        "unknown parameter `{key}`{hint} (see `heavylift show {experiment}` for the parameters)"
    )]
    UnknownKey {
        /// The dotted key.
        key: String,
        /// `; did you mean `x`?` when a parameter's path is close, else empty.
        hint: String,
        /// The experiment.
        experiment: String,
    },
    /// `--set` gave a value that does not parse as the parameter's type.
    #[error("bad value for `{key}`: `{value}` is not a valid {expected}")]
    BadValue {
        /// The dotted key.
        key: String,
        /// The value given.
        value: String,
        /// The type expected.
        expected: String,
    },
    /// `--set` was not of the form `key=value`.
    #[error("override `{0}` is not of the form key=value")]
    Malformed(String),
    /// The (possibly overridden) configuration does not fit the experiment's schema, or fails
    /// validation.
    #[error("parameter `{key}`: {problem}")]
    Invalid {
        /// The dotted key (or `(experiment)`).
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// The embedded TOML does not parse (a bug, caught by tests).
    #[error("experiment file does not parse: {0}")]
    Parse(String),
}

/// An experiment's configuration: the TOML table after overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentConfig {
    /// Experiment name.
    pub name: String,
    /// The table.
    pub table: Table,
}

impl ExperimentConfig {
    /// Parse an experiment's TOML.
    pub fn parse(name: &str, text: &str) -> Result<Self, ConfigError> {
        let table: Table = text
            .parse()
            .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))?;
        Ok(Self {
            name: name.to_string(),
            table,
        })
    }

    /// Apply one `key=value` override.
    pub fn set(&mut self, assignment: &str) -> Result<(), ConfigError> {
        let (key, value) = assignment
            .split_once('=')
            .ok_or_else(|| ConfigError::Malformed(assignment.to_string()))?;
        apply_override(&mut self.table, key.trim(), value.trim(), &self.name)
    }

    /// The TOML text of the configuration (for `show` and for recording).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(&self.table).unwrap_or_default()
    }

    /// Deserialise the table (without the `thesis` and `headline` sections and the
    /// descriptive keys) into the experiment's parameter type.
    pub fn typed<P: DeserializeOwned>(&self) -> Result<P, ConfigError> {
        let mut t = self.table.clone();
        for k in [
            "name",
            "section",
            "title",
            "description",
            "thesis",
            "headline",
            "figures",
        ] {
            t.remove(k);
        }
        // `plant.gripper` is read by [`Self::gripper`], not by the experiment's own schema.
        if let Some(Value::Table(plant)) = t.get_mut("plant") {
            plant.remove("gripper");
            if plant.is_empty() {
                t.remove("plant");
            }
        }
        P::deserialize(Value::Table(t)).map_err(|e| ConfigError::Invalid {
            key: "(experiment)".into(),
            problem: e.to_string().trim().replace('\n', " "),
        })
    }

    /// The `plant.gripper` parameter: how the plant's link 6 holds the payload, `"rigid"`
    /// (the payload merged into link 6; the default when absent) or `"compliant"` (a separate
    /// body on Table 15's gripper spring-damper, [`heavylift_sim::gripper`]). A heavy-lift
    /// experiment's TOML lists it under `[plant]`, so `--set plant.gripper=compliant` works.
    pub fn gripper(&self) -> Result<heavylift_sim::Gripper, ConfigError> {
        let bad = |value: String| ConfigError::BadValue {
            key: "plant.gripper".into(),
            value,
            expected: "gripper (`rigid` or `compliant`)".into(),
        };
        match self.table.get("plant").and_then(|p| p.get("gripper")) {
            None => Ok(heavylift_sim::Gripper::Rigid),
            Some(Value::String(s)) => s.parse().map_err(|_| bad(s.clone())),
            Some(other) => Err(bad(other.to_string())),
        }
    }

    /// The `seed` parameter (0 when absent).
    pub fn seed(&self) -> u64 {
        self.table
            .get("seed")
            .and_then(Value::as_integer)
            .map(|v| v as u64)
            .unwrap_or(0)
    }
}

/// The most simulation steps a run may take (see [`ExperimentConfig::check_step_budget`]):
/// about 100 times the longest default run, hours of wall time.
pub const MAX_STEPS: f64 = 5e7;

/// The largest magnitude a numeric override may have. No parameter of these experiments is
/// near it in SI units (stiffnesses are 1e4-1e9 N/m); larger values only overflow the
/// arithmetic into infinities, so they are refused with a message instead.
pub const MAX_OVERRIDE_MAGNITUDE: f64 = 1e15;

impl ExperimentConfig {
    /// Refuse a configuration whose smallest time step (`*dt_s`, `*period_s`) divides the
    /// simulated time into more than [`MAX_STEPS`] steps, so `--set timing.physics_dt_s=1e-9`
    /// is an error that names the key rather than a run that never ends. The simulated time
    /// is bounded above by the sum of every other time parameter (`*_s`) of the experiment.
    pub fn check_step_budget(&self) -> Result<(), ConfigError> {
        fn walk(v: &Value, path: &str, steps: &mut Vec<(String, f64)>, total: &mut f64) {
            match v {
                Value::Table(t) => {
                    for (k, x) in t {
                        if path.is_empty() && k == "thesis" {
                            continue;
                        }
                        let p = if path.is_empty() {
                            k.clone()
                        } else {
                            format!("{path}.{k}")
                        };
                        walk(x, &p, steps, total);
                    }
                }
                Value::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        walk(x, &format!("{path}.{i}"), steps, total);
                    }
                }
                Value::Float(_) | Value::Integer(_) => {
                    let x = v
                        .as_float()
                        .or(v.as_integer().map(|i| i as f64))
                        .unwrap_or(0.0);
                    let leaf = path.rsplit('.').next().unwrap_or("");
                    if leaf.ends_with("dt_s") || leaf.ends_with("period_s") {
                        steps.push((path.to_string(), x));
                    } else if leaf.ends_with("_s") && x.is_finite() && x > 0.0 {
                        *total += x;
                    }
                }
                _ => {}
            }
        }
        let (mut steps, mut total) = (Vec::new(), 0.0);
        walk(
            &Value::Table(self.table.clone()),
            "",
            &mut steps,
            &mut total,
        );
        for (key, dt) in steps {
            if dt > 0.0 && total / dt > MAX_STEPS {
                return Err(ConfigError::Invalid {
                    key,
                    problem: format!(
                        "{dt:e} s would divide up to {total:.0} s of simulated time into {:.1e} steps \
                         (more than {MAX_STEPS:e}: the run would not finish); use a larger step",
                        total / dt
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Set `key` (dotted path) in `table` to `raw`, parsed as the type of the existing value.
pub fn apply_override(
    table: &mut Table,
    key: &str,
    raw: &str,
    experiment: &str,
) -> Result<(), ConfigError> {
    let paths = leaf_paths(table);
    let unknown = || ConfigError::UnknownKey {
        key: key.to_string(),
        hint: crate::registry::did_you_mean(key, paths.iter().map(String::as_str))
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default(),
        experiment: experiment.to_string(),
    };
    if key.is_empty()
        || key == "thesis"
        || key.starts_with("thesis.")
        || key == "headline"
        || key.starts_with("headline.")
    {
        return Err(unknown());
    }
    // Walk the dotted path: a name selects a table field, a number an array element
    // (`steps.2.force_n` is field `force_n` of the third `[[steps]]` entry).
    let mut parts = key.split('.');
    let first = parts.next().ok_or_else(unknown)?;
    let mut slot: &mut Value = table.get_mut(first).ok_or_else(unknown)?;
    for part in parts {
        slot = match slot {
            Value::Table(t) => t.get_mut(part),
            Value::Array(a) => part.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
            _ => None,
        }
        .ok_or_else(unknown)?;
    }
    let bad = |expected: &str| ConfigError::BadValue {
        key: key.to_string(),
        value: raw.to_string(),
        expected: expected.to_string(),
    };
    let new = match slot {
        Value::Float(_) => {
            let v: f64 = raw.parse().map_err(|_| bad("number"))?;
            if !v.is_finite() {
                return Err(bad("finite number"));
            }
            if v.abs() > MAX_OVERRIDE_MAGNITUDE {
                return Err(bad("number of magnitude at most 1e15"));
            }
            Value::Float(v)
        }
        Value::Integer(_) => match raw.parse::<i64>() {
            Ok(v) if (v as f64).abs() <= MAX_OVERRIDE_MAGNITUDE => Value::Integer(v),
            Ok(_) => return Err(bad("integer of magnitude at most 1e15")),
            Err(_) => return Err(bad("integer")),
        },
        Value::Boolean(_) => Value::Boolean(raw.parse().map_err(|_| bad("boolean (true/false)"))?),
        Value::String(_) => Value::String(raw.trim_matches('"').to_string()),
        Value::Array(existing) => {
            let parsed: Value = format!("v = {raw}")
                .parse::<Table>()
                .ok()
                .and_then(|mut t| t.remove("v"))
                .ok_or_else(|| bad("array, e.g. [1.0, 2.0]"))?;
            match (&parsed, existing.first()) {
                (Value::Array(a), Some(first)) if a.iter().all(|x| same_kind(x, first)) => parsed,
                (Value::Array(_), None) => parsed,
                _ => return Err(bad("array of the same element type")),
            }
        }
        Value::Table(_) => return Err(bad("value (this key is a table: set one of its fields)")),
        Value::Datetime(_) => return Err(bad("datetime")),
    };
    *slot = new;
    Ok(())
}

/// Every overridable dotted path of `table` (leaves, array elements by index), for "did you
/// mean".
fn leaf_paths(table: &Table) -> Vec<String> {
    fn walk(v: &Value, path: String, out: &mut Vec<String>) {
        match v {
            Value::Table(t) => {
                for (k, x) in t {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    walk(x, p, out);
                }
            }
            Value::Array(a) if a.iter().any(|x| x.is_table()) => {
                for (i, x) in a.iter().enumerate() {
                    walk(x, format!("{path}.{i}"), out);
                }
            }
            _ => out.push(path),
        }
    }
    let mut out = Vec::new();
    for (k, v) in table {
        if k != "thesis" && k != "headline" {
            walk(v, k.clone(), &mut out);
        }
    }
    out
}

fn same_kind(a: &Value, b: &Value) -> bool {
    matches!(
        (a, b),
        (Value::Float(_), Value::Float(_))
            | (Value::Float(_), Value::Integer(_))
            | (Value::Integer(_), Value::Float(_))
            | (Value::Integer(_), Value::Integer(_))
            | (Value::Boolean(_), Value::Boolean(_))
            | (Value::String(_), Value::String(_))
            | (Value::Array(_), Value::Array(_))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: &str = "name = \"x\"\nseed = 1\ngain = 2.0\non = true\nv = [1.0, 2.0]\n[plant]\nstiffness = 3.0\n[thesis]\na = 1.0\n";

    #[test]
    fn overrides_by_dotted_path() {
        let mut c = ExperimentConfig::parse("x", T).unwrap();
        c.set("plant.stiffness=5e3").unwrap();
        c.set("gain = 4").unwrap();
        c.set("on=false").unwrap();
        c.set("seed=9").unwrap();
        c.set("v=[3.0, 4.5]").unwrap();
        assert_eq!(c.table["plant"]["stiffness"].as_float(), Some(5e3));
        assert_eq!(c.table["gain"].as_float(), Some(4.0));
        assert_eq!(c.seed(), 9);
    }

    #[test]
    fn array_of_tables_entries_are_reached_by_index() {
        let text = "name = \"x\"\n[[steps]]\nforce_n = 1.0\nwatch = \"time\"\n[[steps]]\nforce_n = 2.0\nwatch = \"drop\"\n";
        let mut c = ExperimentConfig::parse("x", text).unwrap();
        c.set("steps.1.force_n=5.5").unwrap();
        c.set("steps.0.watch=drop").unwrap();
        assert_eq!(c.table["steps"][1]["force_n"].as_float(), Some(5.5));
        assert_eq!(c.table["steps"][0]["force_n"].as_float(), Some(1.0));
        assert_eq!(c.table["steps"][0]["watch"].as_str(), Some("drop"));
        for bad in [
            "steps.2.force_n=1",
            "steps.x.force_n=1",
            "steps.1.nope=1",
            "steps.-1.force_n=1",
        ] {
            let e = c.set(bad).unwrap_err();
            assert!(matches!(e, ConfigError::UnknownKey { .. }), "{bad}: {e}");
            assert!(
                e.to_string().contains(bad.split('=').next().unwrap()),
                "{e}"
            );
        }
        let e = c.set("steps.1.force_n=abc").unwrap_err();
        assert!(matches!(e, ConfigError::BadValue { .. }), "{e}");
        // A whole entry is a table: set one of its fields.
        assert!(matches!(
            c.set("steps.1=3").unwrap_err(),
            ConfigError::BadValue { .. }
        ));
    }

    #[test]
    fn errors_name_the_key() {
        let mut c = ExperimentConfig::parse("x", T).unwrap();
        let e = c.set("plant.stifness=1").unwrap_err();
        assert!(e.to_string().contains("plant.stifness"), "{e}");
        let e = c.set("gain=abc").unwrap_err();
        assert!(
            e.to_string().contains("gain") && e.to_string().contains("abc"),
            "{e}"
        );
        let e = c.set("gain=inf").unwrap_err();
        assert!(e.to_string().contains("finite"));
        assert!(matches!(
            c.set("seed=1.5").unwrap_err(),
            ConfigError::BadValue { .. }
        ));
        assert!(matches!(
            c.set("nokey").unwrap_err(),
            ConfigError::Malformed(_)
        ));
        assert!(matches!(
            c.set("thesis.a=2").unwrap_err(),
            ConfigError::UnknownKey { .. }
        ));
        assert!(matches!(
            c.set("plant=2").unwrap_err(),
            ConfigError::BadValue { .. }
        ));
        assert!(matches!(
            c.set("v=[true]").unwrap_err(),
            ConfigError::BadValue { .. }
        ));
    }

    /// `plant.gripper` parses to the plant's gripper, stays out of the experiment's schema
    /// (a `deny_unknown_fields` struct without it deserialises), and a bad value names the
    /// key; absent means rigid.
    #[test]
    fn plant_gripper_is_read_and_kept_out_of_the_schema() {
        use heavylift_sim::Gripper;
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct P {
            seed: u64,
        }
        let mut c =
            ExperimentConfig::parse("x", "seed = 1\n[plant]\ngripper = \"rigid\"\n").unwrap();
        assert_eq!(c.gripper().unwrap(), Gripper::Rigid);
        c.set("plant.gripper=compliant").unwrap();
        assert_eq!(c.gripper().unwrap(), Gripper::compliant());
        assert_eq!(c.typed::<P>().unwrap().seed, 1);
        c.set("plant.gripper=floppy").unwrap();
        match c.gripper() {
            Err(ConfigError::BadValue { key, .. }) => assert_eq!(key, "plant.gripper"),
            other => panic!("expected a bad value, got {other:?}"),
        }
        let absent = ExperimentConfig::parse("x", "seed = 1\n").unwrap();
        assert_eq!(absent.gripper().unwrap(), Gripper::Rigid);
    }
}
