//! Benchmarks of the plant (issue 3): one physics step of heavy-lift-light with the light
//! payload's lugs in contact with the slotted wing, and one simulated second of plant stepping
//! (2000 physics steps of 0.5 ms) under a PD + gravity controller at 1 kHz written here (the
//! real controller lives in `heavylift-control`). Target: one simulated second < 10 ms.
//!
//! Run: `cargo bench -p heavylift-sim --bench plant`.

use divan::{black_box, Bencher};
use heavylift_control::base_actuators::BaseActuators;
use heavylift_model::{builtin, gravity_torques, Commands, Data, Hardware, Measurements, Model};
use heavylift_sim::contact::{ContactModel, ContactParams};
use heavylift_sim::environment::Environment;
use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams};
use heavylift_sim::{ActuationParams, Plant, PlantParams};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

fn main() {
    divan::main();
}

/// Lugs up (link-6 y axis vertical), nonsingular wrist.
const Q: [f64; 6] = [0.0, -1.0, 1.1, 1.0, 0.5, std::f64::consts::PI];

/// heavy-lift-light with default plant parameters (Tables 23-24 friction, heavy-lift
/// actuation) and the light payload's lugs 20 µm into the slotted wing's slot ceiling, 2.2 mm
/// towards one slot wall (the front lug touches it).
fn slotted_wing_plant() -> (Model, PlantParams, Plant) {
    let model = builtin("heavy-lift-light").unwrap();
    let params = PlantParams::for_model(&model);
    let p = model.payload_frame.pose_in_last_link;
    let payload_in_endpoint = Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    );
    let mut probe = Plant::new(model.clone(), params.clone(), None, payload_in_endpoint).unwrap();
    probe.set_state(&Q, &[0.0; 6]).unwrap();
    let payload_world = probe.payload_pose();
    let wing = SlottedWingParams {
        rear_chamfer_m: 3.18e-3,
        ..Default::default()
    };
    let lugs = LightPayloadParams::default();
    let mating = payload_world
        * Translation3::new(-0.0022, lugs.lug_top_y() - wing.slot_depth_m - 2e-5, 0.0);
    let contact = ContactModel::new(
        Environment::new().with(wing.build(mating).unwrap()),
        lugs.build().unwrap(),
        ContactParams::default(),
    )
    .unwrap();
    let mut plant = Plant::new(
        model.clone(),
        params.clone(),
        Some(contact),
        payload_in_endpoint,
    )
    .unwrap();
    plant.set_state(&Q, &[0.0; 6]).unwrap();
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    (model, params, plant)
}

/// One physics step (0.5 ms) with the lugs in contact.
#[divan::bench(sample_count = 200, sample_size = 32)]
fn step_heavy_lift_light_in_slotted_wing(bencher: Bencher) {
    let (model, _, mut plant) = slotted_wing_plant();
    let hold = plant.hold_torques();
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.copy_from(&hold);
    cmd.motor_torque[2] += 2.0; // push the lugs up into the slot ceiling
    plant.write(&cmd);
    plant.advance(0.05).unwrap();
    let contacts = plant.last_contact().map(|c| c.contact_count).unwrap_or(0);
    assert!(contacts > 0, "lugs not in contact");
    let state: (Vec<f64>, Vec<f64>) = (plant.q().to_vec(), plant.qd().to_vec());
    let mut i = 0u32;
    bencher.bench_local(|| {
        // Restart from the same contact state now and then so the bench measures contact
        // steps, not a payload drifting away.
        i += 1;
        if i % 256 == 0 {
            plant.set_state(&state.0, &state.1).unwrap();
        }
        black_box(plant.step()).unwrap();
    });
}

/// Joint-space PD + gravity controller at 1 kHz (the bench's stand-in for the real
/// controller): `τ = g(q) + K_p (q_d − q) − K_d q̇` with `K_p = ω²·M_jj`, `K_d = 2ζω·M_jj`
/// (ω = 10 rad/s, ζ = 1), mapped to motor torques through the base actuators and screws.
struct PdGravity {
    model: Model,
    data: Data,
    q_des: [f64; 6],
    kp: [f64; 6],
    kd: [f64; 6],
    tau: [f64; 6],
    base: Option<BaseActuators>,
    shaft: f64,
}

impl PdGravity {
    fn new(model: &Model, params: &PlantParams, q_des: [f64; 6]) -> Self {
        let mut data = Data::new(model);
        heavylift_model::crba(model, &mut data, &q_des).unwrap();
        let (w, zeta) = (10.0, 1.0);
        let mut kp = [0.0; 6];
        let mut kd = [0.0; 6];
        for j in 0..6 {
            kp[j] = w * w * data.effective_inertia[j];
            kd[j] = 2.0 * zeta * w * data.effective_inertia[j];
        }
        let base = match &params.actuation {
            ActuationParams::HeavyLift { base, .. } => Some(BaseActuators::new(*base).unwrap()),
            ActuationParams::Direct => None,
        };
        Self {
            model: model.clone(),
            data,
            q_des,
            kp,
            kd,
            tau: [0.0; 6],
            base,
            shaft: params.actuation.shaft_rad_per_m(),
        }
    }

    /// One control period: measurements in, motor-torque commands out. Allocation-free.
    fn update(&mut self, m: &Measurements, cmd: &mut Commands) {
        let q = m.q.as_slice();
        let g = m.apparent_gravity_base();
        if gravity_torques(&self.model, &mut self.data, q, &g).is_err() {
            cmd.brake = true;
            return;
        }
        for j in 0..6 {
            self.tau[j] = self.data.gravity_torque[j] + self.kp[j] * (self.q_des[j] - q[j])
                - self.kd[j] * m.qd[j];
        }
        for j in 0..6 {
            cmd.motor_torque[j] = self.tau[j];
        }
        if let Some(b) = &self.base {
            match b.forces_from_torques(q[0], q[1], [self.tau[0], self.tau[1]]) {
                Ok(f) => {
                    cmd.motor_torque[0] = f[0] / self.shaft;
                    cmd.motor_torque[1] = f[1] / self.shaft;
                }
                Err(_) => cmd.brake = true,
            }
            cmd.motor_torque[2] = self.tau[2] / self.shaft;
        }
    }
}

/// One simulated second: 1000 controller updates (1 kHz) over 2000 physics steps (0.5 ms),
/// zero-order hold of the commands, the lugs in the slotted wing and the controller holding a
/// pose 1 mm above the lugs' current one (so they press into the slot ceiling).
#[divan::bench(sample_count = 20)]
fn one_simulated_second_pd_gravity_1khz(bencher: Bencher) {
    let (model, params, _) = slotted_wing_plant();
    let mut q_des = Q;
    q_des[2] += 1e-3;
    let mut controller = PdGravity::new(&model, &params, q_des);
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    let steps_per_period = (1e-3 / params.physics_dt_s).round() as usize;
    bencher
        .with_inputs(|| slotted_wing_plant().2)
        .bench_local_values(|mut plant: Plant| {
            for _ in 0..1000 {
                plant.read(&mut m);
                controller.update(&m, &mut cmd);
                plant.write(&cmd);
                for _ in 0..steps_per_period {
                    plant.step().unwrap();
                }
            }
            black_box(plant.q()[0])
        });
}
