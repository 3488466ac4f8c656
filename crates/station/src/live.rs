//! Live parameter changes (`POST /api/params`, the page's sliders and switches).
//!
//! A live parameter is named by the same dotted key as `heavylift run --set` (the
//! experiment's own TOML keys: `controller.user_gain`, `contact_gain`, ...), plus the
//! controller's friction-compensation switches `compensation.observers` and
//! `compensation.feedforward` where the experiment has no key for them. A change goes
//! through exactly what `--set` goes through: [`heavylift_experiments::apply_override`] on
//! the scenario's configuration (an unknown key or a value of the wrong type is refused
//! with `--set`'s error), then the experiment's parameter type and its `validate()` (a value
//! out of range is refused with the experiment's error, which names the key). Only then is
//! the new controller tuning built with the experiment's own mapping
//! (`insertion::setup::controller_config`, `adept_insertion::rig::controller_config`) and
//! applied by [`heavylift_control::Controller::retune`], which makes it bumpless (rate-limited
//! gains, friction-compensation steps carried over as decaying transfer torque).
//! A request is all or nothing.

use heavylift_control::{ControllerConfig, LiveTuning};
use heavylift_experiments::experiments::{adept_insertion, insertion};
use heavylift_experiments::{apply_override, ConfigError, ExperimentConfig};
use heavylift_model::Model;
use serde::Serialize;
use toml::{Table, Value};

use crate::scenario::ScenarioName;
use crate::StationError;

/// The kind of value of a live parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LiveKind {
    /// A number.
    Number,
    /// Three numbers (one per endpoint axis; the slider sets all three).
    Vector3,
    /// On / off.
    Switch,
}

/// A live parameter, for the page.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LiveParam {
    /// The dotted key.
    pub key: &'static str,
    /// Label.
    pub label: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Kind.
    pub kind: LiveKind,
    /// Slider range (the experiment's validation range; the slider is logarithmic when
    /// `log` is set).
    pub min: f64,
    /// Slider range.
    pub max: f64,
    /// Logarithmic slider.
    pub log: bool,
}

const fn num(
    key: &'static str,
    label: &'static str,
    unit: &'static str,
    min: f64,
    max: f64,
    log: bool,
) -> LiveParam {
    LiveParam {
        key,
        label,
        unit,
        kind: LiveKind::Number,
        min,
        max,
        log,
    }
}

const fn vec3(key: &'static str, label: &'static str, unit: &'static str, max: f64) -> LiveParam {
    LiveParam {
        key,
        label,
        unit,
        kind: LiveKind::Vector3,
        min: max * 1e-3,
        max,
        log: true,
    }
}

const fn switch(key: &'static str, label: &'static str) -> LiveParam {
    LiveParam {
        key,
        label,
        unit: "",
        kind: LiveKind::Switch,
        min: 0.0,
        max: 1.0,
        log: false,
    }
}

const OBSERVERS: LiveParam = switch(
    "compensation.observers",
    "Friedland-Park friction observers (position mode)",
);

const HEAVY: &[LiveParam] = &[
    vec3(
        "controller.translational_admittance",
        "translational admittance K_At",
        "m/(s·N)",
        1e-3,
    ),
    vec3(
        "controller.rotational_admittance",
        "rotational admittance K_Ar",
        "rad/(s·N·m)",
        1e-3,
    ),
    num(
        "controller.user_gain",
        "user gain k_U",
        "",
        0.0,
        20.0,
        false,
    ),
    num(
        "controller.force_deadband_n",
        "force dead band",
        "N",
        0.0,
        50.0,
        false,
    ),
    num(
        "controller.torque_deadband_nm",
        "torque dead band",
        "N·m",
        0.0,
        50.0,
        false,
    ),
    switch(
        "compensation.feedforward",
        "feed-forward friction model (insertion mode)",
    ),
    OBSERVERS,
];

const TRANSPORT: &[LiveParam] = &[
    OBSERVERS,
    switch(
        "compensation.feedforward",
        "feed-forward friction model (insertion mode)",
    ),
];

const ADEPT: &[LiveParam] = &[
    num(
        "controller.user_admittance_m_s_n",
        "user admittance",
        "m/(s·N)",
        1e-4,
        0.1,
        true,
    ),
    num(
        "controller.rotational_user_admittance",
        "rotational user admittance",
        "rad/(s·N·m)",
        1e-4,
        1.0,
        true,
    ),
    num(
        "contact_gain",
        "contact gain k_contact",
        "",
        0.01,
        1.0,
        true,
    ),
    num(
        "controller.force_deadband_n",
        "force dead band",
        "N",
        0.0,
        5.0,
        false,
    ),
    switch(
        "controller.feedforward",
        "feed-forward friction model (joints 1-3)",
    ),
    OBSERVERS,
];

/// The live parameters of a scenario.
pub fn live_params(s: ScenarioName) -> &'static [LiveParam] {
    match s {
        ScenarioName::FreeTransport => TRANSPORT,
        ScenarioName::ForceImpact
        | ScenarioName::AlignedInsertion
        | ScenarioName::MisalignedInsertion => HEAVY,
        ScenarioName::AdeptTwoLug => ADEPT,
    }
}

/// The live state of a session: the configuration the controller tuning was built from.
#[derive(Clone, Debug)]
pub(crate) struct Live {
    scenario: ScenarioName,
    /// The experiment's configuration after the scenario's overrides and every live change.
    config: ExperimentConfig,
    /// The compensation switches without an experiment key.
    compensation: Table,
    /// The model the controller tuning is built for.
    model: Model,
}

/// A JSON value as the raw text `--set` would get.
fn raw(key: &str, v: &serde_json::Value) -> Result<String, StationError> {
    Ok(match v {
        serde_json::Value::Bool(b) => b.to_string(),
        serde_json::Value::Number(n) => n.to_string(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(a) => {
            let items: Result<Vec<String>, StationError> = a.iter().map(|x| raw(key, x)).collect();
            format!("[{}]", items?.join(", "))
        }
        other => {
            return Err(StationError::invalid(
                key,
                format!("`{other}` is not a number, a switch or a list of numbers"),
            ))
        }
    })
}

impl Live {
    pub fn new(
        scenario: ScenarioName,
        config: ExperimentConfig,
        c: &ControllerConfig,
        model: Model,
    ) -> Self {
        let mut compensation = Table::new();
        compensation.insert("observers".into(), Value::Boolean(c.compensation.observers));
        compensation.insert(
            "feedforward".into(),
            Value::Boolean(c.compensation.feedforward),
        );
        Self {
            scenario,
            config,
            compensation,
            model,
        }
    }

    /// The current value of every live parameter (JSON, for the page and the state).
    pub fn values(&self) -> serde_json::Map<String, serde_json::Value> {
        let mut out = serde_json::Map::new();
        for p in live_params(self.scenario) {
            let v = if let Some(k) = p.key.strip_prefix("compensation.") {
                self.compensation.get(k)
            } else {
                lookup(&self.config.table, p.key)
            };
            if let Some(v) = v {
                out.insert(
                    p.key.to_string(),
                    serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
                );
            }
        }
        out
    }

    /// Applies `changes` (all or nothing): returns the new tuning, the base tuning `base`
    /// being the controller's live tuning when the scenario was built.
    pub fn apply(
        &mut self,
        changes: &serde_json::Map<String, serde_json::Value>,
        base: &LiveTuning,
    ) -> Result<LiveTuning, StationError> {
        let mut config = self.config.clone();
        let mut comp = self.compensation.clone();
        let allowed = live_params(self.scenario);
        for (key, value) in changes {
            let text = raw(key, value)?;
            if let Some(k) = key.strip_prefix("compensation.") {
                if !comp.contains_key(k) {
                    return Err(ConfigError::UnknownKey {
                        key: key.clone(),
                        hint: heavylift_experiments::registry::did_you_mean(
                            k,
                            comp.keys().map(String::as_str),
                        )
                        .map(|s| format!("; did you mean `compensation.{s}`?"))
                        .unwrap_or_default(),
                        experiment: config.name.clone(),
                    }
                    .into());
                }
                apply_override(&mut comp, k, &text, &config.name).map_err(|e| match e {
                    ConfigError::BadValue {
                        value, expected, ..
                    } => ConfigError::BadValue {
                        key: key.clone(),
                        value,
                        expected,
                    },
                    other => other,
                })?;
                continue;
            }
            // `--set`'s own errors for unknown keys and bad values.
            let name = config.name.clone();
            apply_override(&mut config.table, key, &text, &name)?;
            if !allowed.iter().any(|p| p.key == key) {
                return Err(StationError::invalid(
                    key,
                    format!(
                        "cannot be changed while the scenario runs; restart it with the value \
                         (POST /api/scenario with \"set\": [\"{key}={text}\"]). Live parameters: {}",
                        allowed.iter().map(|p| p.key).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        }
        let mut t = self.tuning(&config, base)?;
        let flag = |k: &str| comp.get(k).and_then(Value::as_bool);
        t.observers = flag("observers").unwrap_or(t.observers);
        if self.scenario != ScenarioName::AdeptTwoLug {
            t.feedforward = flag("feedforward").unwrap_or(t.feedforward);
        }
        self.config = config;
        self.compensation = comp;
        Ok(t)
    }

    /// The controller tuning of `config`, through the experiment's parameter type, its
    /// validation and its controller mapping.
    fn tuning(
        &self,
        config: &ExperimentConfig,
        base: &LiveTuning,
    ) -> Result<LiveTuning, StationError> {
        let mut t = *base;
        let from = |c: ControllerConfig, t: &mut LiveTuning| {
            t.admittance = c.admittance;
            t.handle_deadband = c.handle_deadband;
            t.contact_deadband = c.contact_deadband;
        };
        match self.scenario {
            ScenarioName::FreeTransport => {
                let p: heavylift_experiments::experiments::representative_task::Params =
                    config.typed()?;
                p.validate(&self.model)?;
            }
            ScenarioName::ForceImpact => {
                let p: insertion::force_impact::ForceImpactParams = config.typed()?;
                p.validate()?;
                from(
                    insertion::setup::controller_config(&p.scene(p.friction), &self.model)?,
                    &mut t,
                );
            }
            ScenarioName::AlignedInsertion | ScenarioName::MisalignedInsertion => {
                let p: insertion::slot::SlotParams = config.typed()?;
                p.validate()?;
                from(
                    insertion::setup::controller_config(&p.scene(&p.pose), &self.model)?,
                    &mut t,
                );
            }
            ScenarioName::AdeptTwoLug => {
                let p: adept_insertion::two_lug::InsertionParams = config.typed()?;
                p.validate()?;
                let c = adept_insertion::rig::controller_config(&p.controller, p.contact_gain);
                t.feedforward = c.compensation.feedforward;
                from(c, &mut t);
            }
        }
        Ok(t)
    }
}

/// The value at a dotted key.
fn lookup<'a>(t: &'a Table, key: &str) -> Option<&'a Value> {
    let mut parts = key.split('.');
    let mut v = t.get(parts.next()?)?;
    for p in parts {
        v = v.as_table()?.get(p)?;
    }
    Some(v)
}
