//! Contact wrench estimate from the payload force sensor: removal of the payload's weight
//! (and optionally its inertial force) and sensor taring (thesis 2.1.2 and 2.3: "the contact
//! force can be approximated by subtracting the weight of the payload from the force
//! measurements, and neglecting the inertial forces").
//!
//! Sign convention: the sensor reports the wrench the payload side exerts on the robot
//! side, in sensor axes, torque about the sensor origin. For a payload of mass `m` with its
//! centre of mass at `r_c` (sensor frame), held in an apparent gravity field `g_app`
//! (base frame; gravity minus the base's translational acceleration, 2.2.2 — about
//! (0, 0, −9.81) m/s² on a still floor), accelerating at `a_c` relative to the base, and
//! touched by the environment with a wrench `W_env` (about the sensor origin):
//!
//! ```text
//! reading = W_load + W_env + bias
//! W_load  = ( m·ã ,  r_c × m·ã ),   ã = R_B/Sᵀ·(g_app − a_c)     (a_c = 0 unless inertial)
//! W_env   = reading − W_load − bias
//! ```
//!
//! `R_B/S` maps sensor axes to base axes (the sensor's orientation from forward
//! kinematics). The angular-inertia terms of the payload (`I·α + ω × I·ω`) are neglected,
//! as in the thesis (slow motion in contact).
//!
//! Taring ([`ContactEstimator::start_tare`]) averages `reading − W_load` over
//! `tare_samples` samples with the payload free of contact and stores it as the bias. The
//! weight model stays orientation dependent, so a tare taken in one pose remains valid in
//! every other pose (a raw-reading tare would not be). While taring, the output contact
//! wrench is zero (no motion from the contact sensor during zeroing) and flagged.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::util::{check_nonneg, check_vec_finite, vec_finite};
#[cfg(test)]
use crate::wrench;
use crate::{ParamError, Wrench};

/// The controller's model of the payload carried by the contact sensor (may differ from
/// the plant's: a modelling error is a parameter of the experiments).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PayloadParams {
    /// Payload mass, kg. Range ≥ 0. Default 156.0 (Table 22, light payload).
    pub mass_kg: f64,
    /// Payload centre of mass in the contact sensor frame, m. Finite. Default
    /// (0, 0.2667, 0): Table 22's link-6 value, the sensor being at the end of link 6 with
    /// link-6 axes (3.3).
    pub com_in_sensor_m: [f64; 3],
}

impl Default for PayloadParams {
    fn default() -> Self {
        Self {
            mass_kg: 156.0,
            com_in_sensor_m: [0.0, 0.2667, 0.0],
        }
    }
}

impl PayloadParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_nonneg("mass_kg", self.mass_kg)?;
        check_vec_finite("com_in_sensor_m", &self.com_in_sensor_m)?;
        Ok(())
    }
}

/// Parameters of the contact estimator.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactEstimatorParams {
    /// Payload model. Default: light payload.
    pub payload: PayloadParams,
    /// Also remove the payload's inertial force `−m·a_c`. Default false (3.3 neglects it).
    pub include_inertial: bool,
    /// Samples averaged by a tare. Range ≥ 1. Default 100 (0.1 s at 1 kHz; thesis silent).
    pub tare_samples: u32,
}

impl Default for ContactEstimatorParams {
    fn default() -> Self {
        Self {
            payload: PayloadParams::default(),
            include_inertial: false,
            tare_samples: 100,
        }
    }
}

impl ContactEstimatorParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.payload.validate().map_err(|e| e.within("payload"))?;
        if self.tare_samples == 0 {
            return Err(ParamError::new("tare_samples", "must be ≥ 1"));
        }
        Ok(())
    }
}

/// Output of one contact-estimate step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOutput {
    /// Estimated wrench of the environment on the payload, sensor axes, torque about the
    /// sensor origin. Zero while taring or when `!valid`.
    pub contact_sensor: Wrench,
    /// The predicted payload load `W_load` removed from the reading (sensor frame).
    pub payload_load_sensor: Wrench,
    /// A tare is in progress.
    pub taring: bool,
    /// False when an input was not finite (output zero, tare progress unchanged).
    pub valid: bool,
}

/// Removes the payload load and the bias from the contact sensor's reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactEstimator {
    params: ContactEstimatorParams,
    bias: Wrench,
    acc: Wrench,
    acc_n: u32,
    taring: bool,
}

impl ContactEstimator {
    /// Builds an estimator with zero bias.
    pub fn new(params: ContactEstimatorParams) -> Result<Self, ParamError> {
        params
            .validate()
            .map_err(|e| e.within("contact_estimate"))?;
        Ok(Self {
            params,
            bias: Wrench::zero(),
            acc: Wrench::zero(),
            acc_n: 0,
            taring: false,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &ContactEstimatorParams {
        &self.params
    }

    /// Changes the payload model live (e.g. after picking up or releasing a payload). The
    /// bias is kept; re-tare if the sensor offset may have changed.
    pub fn set_payload(&mut self, payload: PayloadParams) -> Result<(), ParamError> {
        payload.validate().map_err(|e| e.within("payload"))?;
        self.params.payload = payload;
        Ok(())
    }

    /// Starts averaging a new bias over `tare_samples` samples (payload free of contact).
    pub fn start_tare(&mut self) {
        self.acc = Wrench::zero();
        self.acc_n = 0;
        self.taring = true;
    }

    /// Whether a tare is in progress.
    pub fn taring(&self) -> bool {
        self.taring
    }

    /// The current bias (sensor frame).
    pub fn bias(&self) -> Wrench {
        self.bias
    }

    /// Sets the bias directly (non-finite → zero); cancels a tare in progress.
    pub fn set_bias(&mut self, bias: Wrench) {
        self.bias = if bias.is_finite() {
            bias
        } else {
            Wrench::zero()
        };
        self.taring = false;
    }

    /// The load of the payload model on the sensor, sensor frame: weight in the apparent
    /// gravity `apparent_gravity_base` (m/s², base frame) plus, when enabled, the inertial
    /// force of the COM acceleration `com_accel_base` (m/s², relative to the base, base
    /// frame). `rotation_base_sensor` maps sensor axes to base axes.
    pub fn payload_load(
        &self,
        rotation_base_sensor: &Rotation3<f64>,
        apparent_gravity_base: &Vector3<f64>,
        com_accel_base: &Vector3<f64>,
    ) -> Wrench {
        let p = &self.params.payload;
        let a_base = if self.params.include_inertial {
            apparent_gravity_base - com_accel_base
        } else {
            *apparent_gravity_base
        };
        let f = rotation_base_sensor.inverse() * (a_base * p.mass_kg);
        Wrench {
            force: f,
            torque: Vector3::from(p.com_in_sensor_m).cross(&f),
        }
    }

    /// One step: the environment's wrench on the payload from the raw `reading_sensor`.
    /// Allocation-free, panic-free.
    pub fn update(
        &mut self,
        reading_sensor: &Wrench,
        rotation_base_sensor: &Rotation3<f64>,
        apparent_gravity_base: &Vector3<f64>,
        com_accel_base: &Vector3<f64>,
    ) -> ContactOutput {
        let rot_ok = rotation_base_sensor.matrix().iter().all(|x| x.is_finite());
        let acc_ok = !self.params.include_inertial || vec_finite(com_accel_base);
        if !(reading_sensor.is_finite() && rot_ok && vec_finite(apparent_gravity_base) && acc_ok) {
            return ContactOutput {
                taring: self.taring,
                ..ContactOutput::default()
            };
        }
        let load = self.payload_load(rotation_base_sensor, apparent_gravity_base, com_accel_base);
        let unloaded = Wrench {
            force: reading_sensor.force - load.force,
            torque: reading_sensor.torque - load.torque,
        };
        if self.taring {
            self.acc.force += unloaded.force;
            self.acc.torque += unloaded.torque;
            self.acc_n += 1;
            if self.acc_n >= self.params.tare_samples {
                let n = f64::from(self.acc_n);
                self.bias = Wrench {
                    force: self.acc.force / n,
                    torque: self.acc.torque / n,
                };
                self.taring = false;
            }
            return ContactOutput {
                contact_sensor: Wrench::zero(),
                payload_load_sensor: load,
                taring: true,
                valid: true,
            };
        }
        ContactOutput {
            contact_sensor: Wrench {
                force: unloaded.force - self.bias.force,
                torque: unloaded.torque - self.bias.torque,
            },
            payload_load_sensor: load,
            taring: false,
            valid: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

    fn poses() -> Vec<Rotation3<f64>> {
        [
            [0.0, 0.0, 0.0],
            [0.3, -0.2, 1.0],
            [core::f64::consts::FRAC_PI_2, 0.0, 0.0],
            [0.0, core::f64::consts::PI, 0.4],
            [-1.2, 0.7, -2.5],
            [2.0, -1.0, 0.1],
        ]
        .iter()
        .map(|r| Rotation3::from_euler_angles(r[0], r[1], r[2]))
        .collect()
    }

    /// What the sensor reads: model load + environment + offset (the plant's view).
    fn reading(
        est: &ContactEstimator,
        rot: &Rotation3<f64>,
        g: &Vector3<f64>,
        a: &Vector3<f64>,
        env: &Wrench,
        bias: &Wrench,
    ) -> Wrench {
        let l = est.payload_load(rot, g, a);
        wrench(
            l.force + env.force + bias.force,
            l.torque + env.torque + bias.torque,
        )
    }

    #[test]
    fn weight_matches_hand_calculation() {
        let est = ContactEstimator::new(ContactEstimatorParams::default()).unwrap();
        // Aligned sensor: F = 156·(0, 0, −9.81) = (0, 0, −1530.36) N;
        // τ = (0, 0.2667, 0) × F = (0.2667·(−1530.36), 0, 0) = (−408.147, 0, 0) N·m.
        let l = est.payload_load(&Rotation3::identity(), &G, &Vector3::zeros());
        assert!((l.force - Vector3::new(0.0, 0.0, -1530.36)).norm() < 1e-9);
        assert!((l.torque - Vector3::new(-408.147012, 0.0, 0.0)).norm() < 1e-6);
        // Sensor upside down (rolled 180°): the weight reads +z in sensor axes.
        let l = est.payload_load(
            &Rotation3::from_euler_angles(core::f64::consts::PI, 0.0, 0.0),
            &G,
            &Vector3::zeros(),
        );
        assert!((l.force.z - 1530.36).abs() < 1e-9 && l.force.xy().norm() < 1e-9);
    }

    #[test]
    fn no_contact_reads_zero_in_every_pose() {
        let mut est = ContactEstimator::new(ContactEstimatorParams::default()).unwrap();
        // A tilted, accelerating ship deck: apparent gravity off vertical.
        let g_ship = Vector3::new(0.8, -0.5, -9.6);
        for rot in poses() {
            let r = reading(
                &est,
                &rot,
                &g_ship,
                &Vector3::zeros(),
                &Wrench::zero(),
                &Wrench::zero(),
            );
            let o = est.update(&r, &rot, &g_ship, &Vector3::zeros());
            assert!(o.valid);
            assert!(o.contact_sensor.force.norm() < 1e-9 && o.contact_sensor.torque.norm() < 1e-9);
        }
    }

    #[test]
    fn contact_recovered_after_weight_removal_at_several_orientations() {
        let mut est = ContactEstimator::new(ContactEstimatorParams::default()).unwrap();
        let env = wrench(
            Vector3::new(120.0, -40.0, 500.0),
            Vector3::new(30.0, 5.0, -12.0),
        );
        for rot in poses() {
            let r = reading(&est, &rot, &G, &Vector3::zeros(), &env, &Wrench::zero());
            let o = est.update(&r, &rot, &G, &Vector3::zeros());
            assert!((o.contact_sensor.force - env.force).norm() < 1e-9);
            assert!((o.contact_sensor.torque - env.torque).norm() < 1e-9);
        }
    }

    #[test]
    fn tare_in_one_pose_holds_in_all_poses() {
        let mut est = ContactEstimator::new(ContactEstimatorParams {
            tare_samples: 10,
            ..Default::default()
        })
        .unwrap();
        let offset = wrench(Vector3::new(7.0, -3.0, 12.0), Vector3::new(0.4, -0.2, 0.9));
        let rot0 = poses()[1];
        // Untared: the offset shows up as a fake contact.
        let r = reading(&est, &rot0, &G, &Vector3::zeros(), &Wrench::zero(), &offset);
        assert!(
            est.update(&r, &rot0, &G, &Vector3::zeros())
                .contact_sensor
                .force
                .norm()
                > 10.0
        );
        est.start_tare();
        for i in 0..10 {
            let o = est.update(&r, &rot0, &G, &Vector3::zeros());
            assert!(o.taring);
            assert_eq!(o.contact_sensor, Wrench::zero());
            assert_eq!(est.taring(), i < 9);
        }
        assert!((est.bias().force - offset.force).norm() < 1e-9);
        let env = wrench(Vector3::new(0.0, 0.0, 250.0), Vector3::new(10.0, 0.0, 0.0));
        for rot in poses() {
            let r = reading(&est, &rot, &G, &Vector3::zeros(), &env, &offset);
            let o = est.update(&r, &rot, &G, &Vector3::zeros());
            assert!(!o.taring);
            assert!((o.contact_sensor.force - env.force).norm() < 1e-9);
            assert!((o.contact_sensor.torque - env.torque).norm() < 1e-9);
        }
    }

    #[test]
    fn inertial_force_removal() {
        let mut est = ContactEstimator::new(ContactEstimatorParams {
            include_inertial: true,
            ..Default::default()
        })
        .unwrap();
        let a = Vector3::new(0.5, 0.0, 1.0);
        let rot = poses()[4];
        // Sensor reads m·(g − a) when the COM accelerates by a: nothing left as contact.
        let f_base = (G - a) * 156.0;
        let f = rot.inverse() * f_base;
        let r = wrench(f, Vector3::new(0.0, 0.2667, 0.0).cross(&f));
        let o = est.update(&r, &rot, &G, &a);
        assert!(o.contact_sensor.force.norm() < 1e-9 && o.contact_sensor.torque.norm() < 1e-9);
        // Without the inertial option the same reading shows m·a as a fake contact.
        let mut est2 = ContactEstimator::new(ContactEstimatorParams::default()).unwrap();
        let o = est2.update(&r, &rot, &G, &a);
        assert!((o.contact_sensor.force.norm() - 156.0 * a.norm()).abs() < 1e-9);
    }

    #[test]
    fn payload_can_be_changed_and_bad_inputs_are_safe() {
        let mut est = ContactEstimator::new(ContactEstimatorParams::default()).unwrap();
        est.set_payload(PayloadParams {
            mass_kg: 0.0,
            com_in_sensor_m: [0.0; 3],
        })
        .unwrap();
        let r = wrench(Vector3::new(1.0, 2.0, 3.0), Vector3::zeros());
        let o = est.update(&r, &Rotation3::identity(), &G, &Vector3::zeros());
        assert_eq!(o.contact_sensor, r);
        assert!(est
            .set_payload(PayloadParams {
                mass_kg: -1.0,
                ..Default::default()
            })
            .is_err());
        est.start_tare();
        let bad = wrench(Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros());
        let o = est.update(&bad, &Rotation3::identity(), &G, &Vector3::zeros());
        assert!(!o.valid && o.taring);
        assert_eq!(o.contact_sensor, Wrench::zero());
        let o = est.update(
            &r,
            &Rotation3::identity(),
            &Vector3::new(0.0, f64::INFINITY, 0.0),
            &Vector3::zeros(),
        );
        assert!(!o.valid);
        assert_eq!(est.acc_n, 0, "bad samples never enter the tare");
        est.set_bias(bad);
        assert_eq!(est.bias(), Wrench::zero());
        assert_eq!(
            ContactEstimatorParams {
                tare_samples: 0,
                ..Default::default()
            }
            .validate()
            .unwrap_err()
            .param,
            "tare_samples"
        );
    }
}
