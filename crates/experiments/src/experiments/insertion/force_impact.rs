//! `force-impact` (thesis 3.3.1, Figures 25-29): from level, the user pushes the payload up
//! into the flat wing with 100 N at 3 s (k_U = 5); both lugs hit, the payload levels, and
//! the contact force settles at k_U × 100 N = 500 N. Repeated for 0, 20, 50 and 100 % of
//! the joint 4-6 friction left uncompensated (Figure 29).

use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams};
use heavylift_sim::ContactParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::geometry::{attitude_deg, tilt_deg};
use super::params::{
    in_range, invalid, ramp, ContactWeightParams, ControllerParams, FrictionParams, PoseParams,
    SensorParams, TimingParams,
};
use super::plots;
use super::setup::{run_scene, RunRecord, SceneParams, Wing};
use crate::metrics;
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The embedded TOML (repository `experiments/force-impact.toml`).
pub const TOML: &str = include_str!("../../../../../experiments/force-impact.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "force-impact",
    section: "3.3.1",
    title:
        "Force impact: a 100 N push lifts the payload into the flat wing; contact settles at 500 N",
    toml: TOML,
    run,
};

/// The user's push.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushParams {
    /// Start of the upward push, s. Range [0, duration). Default 3.0 (3.3.1).
    pub start_s: f64,
    /// Upward (payload +Y) handle force, N. Range (0, 1000]. Default 100 (3.3.1).
    pub force_n: f64,
    /// Linear ramp of the force from 0, s. Range [0, 5]. Default 0.2.
    pub ramp_s: f64,
}

/// How the metrics are read from the run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricParams {
    /// The steady contact force is the mean over the last `steady_window_s` of the run, s.
    /// Range (0, duration). Default 1.0.
    pub steady_window_s: f64,
    /// Settling band around k_U·F_push, % of it. Range (0, 100]. Default 5 (the check).
    pub settle_band_pct: f64,
    /// A lug is "in contact" while it has an active contact point; the payload has lost
    /// contact when the normal force falls below this, N. Range [0, 100]. Default 10.
    pub contact_threshold_n: f64,
    /// Largest accepted |steady − k_U·F_push| / (k_U·F_push), %. Default 5 (issue 6).
    pub max_error_pct: f64,
    /// Window after the second lug's first contact for `contact_force_after_impact_n`, s.
    /// Range (0, 10]. Default 0.5.
    pub after_impact_window_s: f64,
}

/// Figure 29's comparison.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComparisonParams {
    /// Fractions of the joint 4-6 friction left uncompensated, each in [0, 1]; metrics are
    /// suffixed `.fricN` with N = 100·fraction. Default [0, 0.2, 0.5, 1.0].
    pub uncompensated_fractions: Vec<f64>,
}

/// Every parameter of `force-impact`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceImpactParams {
    /// Seed of the sensor noise (inert while the noise levels are 0). Default 1.
    pub seed: u64,
    /// How the plant's link 6 holds the payload: `plant.gripper` of the TOML, read by
    /// [`crate::ExperimentConfig::gripper`] (not part of this schema).
    #[serde(skip)]
    pub gripper: heavylift_sim::Gripper,
    /// Robot (built-in name or path). Default `heavy-lift-light`.
    pub robot: String,
    /// Timing.
    pub timing: TimingParams,
    /// Reference pose and start offset.
    pub pose: PoseParams,
    /// Joint friction of the main run.
    pub friction: FrictionParams,
    /// Controller.
    pub controller: ControllerParams,
    /// Sensors.
    pub sensors: SensorParams,
    /// Contact.
    pub contact: ContactParams,
    /// Payload.
    pub payload: LightPayloadParams,
    /// Contact weights of the lug samples.
    pub contact_weights: ContactWeightParams,
    /// Wing.
    pub wing: FlatWingParams,
    /// The push.
    pub push: PushParams,
    /// Metric settings.
    pub metrics: MetricParams,
    /// Figure 29.
    pub comparison: ComparisonParams,
}

impl Default for ForceImpactParams {
    fn default() -> Self {
        Self {
            seed: 1,
            gripper: heavylift_sim::Gripper::Rigid,
            robot: "heavy-lift-light".into(),
            timing: TimingParams {
                duration_s: 25.0,
                ..TimingParams::default()
            },
            pose: PoseParams {
                q_ref: super::default_q_ref(),
                offset_m: [0.0, -0.035, 0.0],
                misalignment_deg: [0.0; 3],
            },
            friction: FrictionParams::default(),
            controller: ControllerParams::default(),
            sensors: SensorParams::default(),
            contact: ContactParams::default(),
            payload: super::default_payload(),
            contact_weights: ContactWeightParams::default(),
            wing: FlatWingParams::default(),
            push: PushParams {
                start_s: 3.0,
                force_n: 100.0,
                ramp_s: 0.2,
            },
            metrics: MetricParams {
                steady_window_s: 1.0,
                settle_band_pct: 5.0,
                contact_threshold_n: 10.0,
                max_error_pct: 5.0,
                after_impact_window_s: 0.5,
            },
            comparison: ComparisonParams {
                uncompensated_fractions: vec![0.0, 0.2, 0.5, 1.0],
            },
        }
    }
}

impl ForceImpactParams {
    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate()?;
        self.friction.validate()?;
        self.controller.validate()?;
        self.sensors.validate()?;
        self.contact_weights.validate()?;
        self.contact
            .validate()
            .map_err(|e| invalid("contact", e.to_string()))?;
        self.payload
            .validate()
            .map_err(|e| invalid("payload", e.to_string()))?;
        self.wing
            .validate()
            .map_err(|e| invalid("wing", e.to_string()))?;
        let d = self.timing.duration_s;
        in_range("push.start_s", self.push.start_s, 0.0, d)?;
        in_range("push.force_n", self.push.force_n, 1e-9, 1000.0)?;
        in_range("push.ramp_s", self.push.ramp_s, 0.0, 5.0)?;
        in_range(
            "metrics.steady_window_s",
            self.metrics.steady_window_s,
            1e-3,
            d,
        )?;
        in_range(
            "metrics.settle_band_pct",
            self.metrics.settle_band_pct,
            1e-9,
            100.0,
        )?;
        in_range(
            "metrics.contact_threshold_n",
            self.metrics.contact_threshold_n,
            0.0,
            100.0,
        )?;
        in_range(
            "metrics.max_error_pct",
            self.metrics.max_error_pct,
            1e-9,
            100.0,
        )?;
        if self.comparison.uncompensated_fractions.is_empty() {
            return Err(invalid("comparison.uncompensated_fractions", "is empty"));
        }
        for (i, f) in self.comparison.uncompensated_fractions.iter().enumerate() {
            in_range(
                &format!("comparison.uncompensated_fractions[{i}]"),
                *f,
                0.0,
                1.0,
            )?;
        }
        Ok(())
    }

    /// The scene of one run with `friction` (the operator station steps the same scene).
    pub fn scene(&self, friction: FrictionParams) -> SceneParams<'_> {
        SceneParams {
            robot: &self.robot,
            seed: self.seed,
            timing: self.timing,
            pose: &self.pose,
            friction,
            controller: self.controller,
            sensors: self.sensors,
            contact: self.contact,
            payload: self.payload,
            lug_point_weight: self.contact_weights.lug_point_weight,
            wing: Wing::Flat(self.wing),
            gripper: self.gripper,
            mismatch: Default::default(),
        }
    }

    /// The handle force at `t` (handle axes).
    pub fn user_force(&self, t: f64) -> Vector3<f64> {
        Vector3::y() * self.push.force_n * ramp(t, self.push.start_s, self.push.ramp_s)
    }

    /// The contact force the law settles at: k_U·F_push (3.3.1: 500 N).
    pub fn target_force_n(&self) -> f64 {
        self.controller.user_gain * self.push.force_n
    }
}

/// Metrics of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ImpactMetrics {
    /// Mean normal contact force over the steady window, N.
    pub steady_force_n: f64,
    /// Largest normal contact force, N.
    pub peak_force_n: f64,
    /// First contact of the front lug, s (NaN if never).
    pub front_contact_s: f64,
    /// First contact of the rear lug, s.
    pub rear_contact_s: f64,
    /// Time from the first lug contact to the force staying within the band, s.
    pub settling_time_s: f64,
    /// Absolute time at which the force enters the band for good, s.
    pub settled_at_s: f64,
    /// Contact lost (normal force below the threshold, or a lug without any contact point)
    /// at some sample after settling (see [`impact_metrics`]; true if a lug never touched).
    pub lost_contact_after_settling: bool,
    /// Largest payload tilt against the wing before the first contact, deg.
    pub max_tilt_free_deg: f64,
    /// Payload pitch (about payload X, the lug-to-lug levelling of 3.3.1) against the wing
    /// at the end, deg.
    pub final_pitch_deg: f64,
    /// Payload roll (about payload Z: joint 6's deflection under the contact load, Figure
    /// 26B) against the wing at the end, deg.
    pub final_roll_deg: f64,
    /// Largest penetration, m.
    pub max_penetration_m: f64,
    /// Mean normal force over `metrics.after_impact_window_s` after the second lug's first
    /// contact, N (Figure 29: larger with more uncompensated friction).
    pub after_impact_force_n: f64,
    /// The jam watchdog latched an event.
    pub watchdog: bool,
}

/// Normal force of the wing on the payload (pushing down, −payload Y), N.
fn normal_force(s: &super::setup::Sample) -> f64 {
    -s.contact_force_endpoint.y
}

/// Reads the metrics of a run. Contact loss is watched from the settling time or, when the
/// force never settles, from when it first reaches the band after the impact transient.
pub fn impact_metrics(p: &ForceImpactParams, r: &RunRecord) -> ImpactMetrics {
    let s = &r.samples;
    let t: Vec<f64> = s.iter().map(|x| x.t).collect();
    let f: Vec<f64> = s.iter().map(normal_force).collect();
    let end = t.last().copied().unwrap_or(0.0);
    let steady: Vec<f64> = s
        .iter()
        .filter(|x| x.t > end - p.metrics.steady_window_s)
        .map(normal_force)
        .collect();
    let first = |i: usize| {
        s.iter()
            .find(|x| x.contacts_per_primitive[i] > 0)
            .map(|x| x.t)
            .unwrap_or(f64::NAN)
    };
    let (front, rear) = (first(0), first(1));
    let first_contact = front.min(rear);
    let target = p.target_force_n();
    let band = target * p.metrics.settle_band_pct / 100.0;
    let settled_at = metrics::settling_time(&t, &f, target, band);
    // Contact is watched from the settling time (the force within the band for good) or,
    // when it never settles, from the first time after the impact (the second lug's first
    // contact plus `after_impact_window_s`, which the damper spikes of the impact pass
    // through) that the force reaches the band, or from that instant if it never does.
    let second = front.max(rear);
    let after_impact = second + p.metrics.after_impact_window_s;
    let watch_from = if settled_at.is_finite() {
        settled_at
    } else {
        t.iter()
            .zip(&f)
            .find(|(ti, v)| **ti >= after_impact && (**v - target).abs() <= band)
            .map(|(ti, _)| *ti)
            .unwrap_or(after_impact)
    };
    let lost = !watch_from.is_finite()
        || s.iter().filter(|x| x.t >= watch_from).any(|x| {
            normal_force(x) < p.metrics.contact_threshold_n
                || x.contacts_per_primitive[0] == 0
                || x.contacts_per_primitive[1] == 0
        });
    let free: Vec<f64> = s
        .iter()
        .filter(|x| first_contact.is_nan() || x.t < first_contact)
        .map(tilt_deg)
        .collect();
    let after: Vec<f64> = s
        .iter()
        .filter(|x| x.t >= second && x.t <= second + p.metrics.after_impact_window_s)
        .map(normal_force)
        .collect();
    ImpactMetrics {
        after_impact_force_n: metrics::mean(&after),
        watchdog: r.watchdog_event.is_some(),
        steady_force_n: metrics::mean(&steady),
        peak_force_n: metrics::max(&f),
        front_contact_s: front,
        rear_contact_s: rear,
        settling_time_s: settled_at - first_contact,
        settled_at_s: settled_at,
        lost_contact_after_settling: lost,
        max_tilt_free_deg: metrics::max(&free),
        final_pitch_deg: s.last().map(|x| attitude_deg(x)[0]).unwrap_or(f64::NAN),
        final_roll_deg: s.last().map(|x| attitude_deg(x)[2]).unwrap_or(f64::NAN),
        max_penetration_m: metrics::max(&s.iter().map(|x| x.max_depth_m).collect::<Vec<_>>()),
    }
}

fn suffix(fraction: f64) -> String {
    format!("fric{}", (100.0 * fraction).round() as i64)
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let mut p: ForceImpactParams = config.typed()?;
    p.gripper = config.gripper()?;
    p.validate()?;
    let fractions = p.comparison.uncompensated_fractions.clone();
    let runs_total = 1 + fractions
        .iter()
        .filter(|f| **f != p.friction.uncompensated_fraction)
        .count();
    let span = 1.0 / runs_total as f64;
    let user = |t: f64| p.user_force(t);
    let main = run_scene(&p.scene(p.friction), &user, (0.0, span))?;
    let m = impact_metrics(&p, &main);
    let target = p.target_force_n();

    let mut out = Outcome::new("force-impact");
    out.metric("steady_contact_force_n", m.steady_force_n, "N");
    out.metric("expected_contact_force_n", target, "N");
    out.metric(
        "contact_force_error_pct",
        100.0 * (m.steady_force_n - target).abs() / target,
        "%",
    );
    out.metric("settling_time_s", m.settling_time_s, "s");
    out.metric("settled_at_s", m.settled_at_s, "s");
    out.flag("lost_contact_after_settling", m.lost_contact_after_settling);
    out.metric("peak_contact_force_n", m.peak_force_n, "N");
    out.metric("front_lug_contact_time_s", m.front_contact_s, "s");
    out.metric("rear_lug_contact_time_s", m.rear_contact_s, "s");
    out.metric(
        "lug_contact_gap_s",
        (m.front_contact_s - m.rear_contact_s).abs(),
        "s",
    );
    out.metric("max_tilt_before_contact_deg", m.max_tilt_free_deg, "deg");
    out.metric("final_pitch_deg", m.final_pitch_deg, "deg");
    out.metric("final_roll_deg", m.final_roll_deg, "deg");
    out.metric("max_penetration_m", m.max_penetration_m, "m");
    out.metric("contact_force_after_impact_n", m.after_impact_force_n, "N");
    out.flag("watchdog_tripped", m.watchdog);

    let mut compare: Vec<(f64, RunRecord)> = Vec::new();
    let mut done = 1usize;
    for &fr in &fractions {
        let rec = if fr == p.friction.uncompensated_fraction {
            main.clone()
        } else {
            let friction = FrictionParams {
                uncompensated_fraction: fr,
                ..p.friction
            };
            let r = run_scene(&p.scene(friction), &user, (done as f64 * span, span))?;
            done += 1;
            r
        };
        let mi = impact_metrics(&p, &rec);
        let sfx = suffix(fr);
        out.metric(
            format!("steady_contact_force_n.{sfx}"),
            mi.steady_force_n,
            "N",
        );
        out.metric(format!("peak_contact_force_n.{sfx}"), mi.peak_force_n, "N");
        out.metric(
            format!("lug_contact_gap_s.{sfx}"),
            (mi.front_contact_s - mi.rear_contact_s).abs(),
            "s",
        );
        out.metric(
            format!("max_tilt_before_contact_deg.{sfx}"),
            mi.max_tilt_free_deg,
            "deg",
        );
        out.flag(
            format!("lost_contact_after_settling.{sfx}"),
            mi.lost_contact_after_settling,
        );
        out.metric(
            format!("contact_force_after_impact_n.{sfx}"),
            mi.after_impact_force_n,
            "N",
        );
        out.metric(format!("settling_time_s.{sfx}"), mi.settling_time_s, "s");
        out.flag(format!("watchdog_tripped.{sfx}"), mi.watchdog);
        if let Some(e) = &rec.watchdog_event {
            out.notes.push(format!("{sfx}: jam watchdog event {e}"));
        }
        if let Some(e) = &rec.fault {
            out.notes.push(format!("{sfx}: controller fault {e}"));
        }
        compare.push((fr, rec));
    }

    out.check("contact_force_error_pct", "<", p.metrics.max_error_pct);
    out.check_flag("lost_contact_after_settling", false);
    if let Some(e) = &main.fault {
        out.notes.push(format!("controller fault latched: {e}"));
    }
    if let Some(e) = &main.watchdog_event {
        out.notes.push(format!("jam watchdog event: {e}"));
    }
    out.notes.push(format!(
        "joint 4-6 friction left uncompensated: {:.0} % ({}); contact force = the plant's true \
         normal force of the wing on the payload; expected k_U·F = {target:.0} N (the dead band \
         of {} N on both sensors shifts the equilibrium to k_U·(F − w) + w = {:.1} N)",
        100.0 * p.friction.uncompensated_fraction,
        match p.friction.method {
            super::params::FrictionMethod::PlantScaled => "plant friction scaled, no feed-forward",
            super::params::FrictionMethod::Feedforward =>
                "full plant friction, feed-forward gain 1 − fraction",
        },
        p.controller.force_deadband_n,
        p.controller.user_gain * (p.push.force_n - p.controller.force_deadband_n)
            + p.controller.force_deadband_n
    ));

    let series = plots::series_of(&main, "force_impact", p.timing.record_every());
    out.plots = plots::force_impact_plots(&main, &compare, target, p.push.start_s);
    out.series.push(series);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_toml_matches_the_parameter_type_and_defaults() {
        let c = ExperimentConfig::parse("force-impact", TOML).unwrap();
        let p: ForceImpactParams = c.typed().unwrap();
        p.validate().unwrap();
        assert_eq!(p, ForceImpactParams::default());
        crate::thesis::thesis_section(&c).unwrap();
    }

    #[test]
    fn validation_names_the_key_and_the_push_is_smooth() {
        let mut p = ForceImpactParams::default();
        p.comparison.uncompensated_fractions = vec![0.2, 1.5];
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("comparison.uncompensated_fractions[1]"));
        let p = ForceImpactParams::default();
        assert_eq!(p.user_force(3.0), Vector3::zeros());
        assert!((p.user_force(3.1).y - 50.0).abs() < 1e-9);
        assert_eq!(p.user_force(9.0), Vector3::new(0.0, 100.0, 0.0));
        assert_eq!(p.target_force_n(), 500.0);
        assert_eq!(suffix(0.2), "fric20");
        assert_eq!(suffix(1.0), "fric100");
    }
}

#[cfg(test)]
mod run_tests {
    use super::*;

    /// A short run of the closed loop: deterministic to the bit, both lugs touch, the
    /// contact force rises towards (and not beyond) its equilibrium, no fault.
    #[test]
    fn a_short_run_is_deterministic_and_makes_contact() {
        let mut c = ExperimentConfig::parse("force-impact", TOML).unwrap();
        for o in [
            "timing.duration_s=7.0",
            "timing.physics_dt_s=5e-4",
            "comparison.uncompensated_fractions=[0.2]",
        ] {
            c.set(o).unwrap();
        }
        let a = run(&c).unwrap();
        let b = run(&c).unwrap();
        // The JSON is bit-identical: no wall-clock time in the metrics.
        assert_eq!(a.to_json().to_string(), b.to_json().to_string());
        assert_eq!(a.series, b.series);
        let m = |k: &str| a.metrics[k].as_f64().unwrap();
        assert!(m("front_lug_contact_time_s") > 3.0 && m("rear_lug_contact_time_s") > 3.0);
        assert!(m("front_lug_contact_time_s") < 6.0 && m("rear_lug_contact_time_s") < 6.0);
        let f = m("steady_contact_force_n");
        assert!(f > 100.0 && f < 500.0, "{f}");
        assert_eq!(
            a.metrics["watchdog_tripped"],
            crate::MetricValue::Bool(false)
        );
        assert!(
            a.notes.iter().all(|n| !n.contains("fault")),
            "{:?}",
            a.notes
        );
    }
}

#[cfg(test)]
mod metric_tests {
    use super::*;
    use crate::experiments::insertion::setup::{Sample, SceneGeometry};
    use nalgebra::Isometry3;

    fn record(force: impl Fn(f64) -> (f64, [u16; 3])) -> RunRecord {
        let samples = (0..20000)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let (f, contacts) = force(t);
                let mut s = Sample::at(t, Isometry3::identity());
                s.contact_force_endpoint = Vector3::new(0.0, -f, 0.0);
                s.contacts_per_primitive = [contacts[0], contacts[1], contacts[2], 0];
                s
            })
            .collect();
        RunRecord {
            samples,
            geometry: SceneGeometry {
                mating_world: Isometry3::identity(),
                payload_in_endpoint: Isometry3::identity(),
                payload: super::super::default_payload(),
                wing: super::super::setup::Wing::Flat(FlatWingParams::default()),
                q0: vec![0.0; 6],
                endpoint0: Vector3::zeros(),
            },
            fault: None,
            watchdog_event: None,
            max_contacts: 0,
        }
    }

    /// First contact at 4 s with a 900 N damper spike, then a first-order approach to
    /// 500 N with a 2 s time constant.
    fn approach(t: f64) -> f64 {
        if t < 4.0 {
            0.0
        } else if t < 4.01 {
            900.0
        } else {
            500.0 - 300.0 * (-(t - 4.0) / 2.0).exp()
        }
    }

    #[test]
    fn settling_and_contact_loss_are_read_from_the_force() {
        let p = ForceImpactParams::default();
        let touching = [4u16, 4, 0];
        let r = record(|t| (approach(t), if t < 4.0 { [0; 3] } else { touching }));
        let m = impact_metrics(&p, &r);
        // 300·e^(−u/2) ≤ 25 N from u = 2·ln 12 = 4.97 s after the contact.
        assert!(
            (m.settling_time_s - 2.0 * 12f64.ln()).abs() < 2e-3,
            "{}",
            m.settling_time_s
        );
        assert!(!m.lost_contact_after_settling);
        assert_eq!(m.front_contact_s, 4.0);
        assert!((m.peak_force_n - 900.0).abs() < 1e-9);
        // Losing the rear lug for 10 ms after settling is a contact loss.
        let r = record(|t| {
            let mut c = if t < 4.0 { [0; 3] } else { touching };
            if (15.0..15.01).contains(&t) {
                c[1] = 0;
            }
            (approach(t), c)
        });
        assert!(impact_metrics(&p, &r).lost_contact_after_settling);
        // A lug that never touches is a loss too.
        let r = record(|t| (approach(t), if t < 4.0 { [0; 3] } else { [4, 0, 0] }));
        assert!(impact_metrics(&p, &r).lost_contact_after_settling);
    }
}
