//! Helpers shared by the controller tests: synthetic measurements that advance their
//! sequence counter and time like a real sensor bus, and the representative task's start
//! pose.
#![allow(dead_code)]

use heavylift_control::{Controller, ControllerConfig, OperatorInput, Status};
use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{builtin, Model};

pub const DT: f64 = 1e-3;

/// Point A of the representative task: joint 5 at 30°, payload axis horizontal.
pub const Q_A: [f64; 6] = [
    0.0,
    -1.0471975511965976,
    1.05,
    1.0471975511965976,
    0.5235987755982988,
    0.0,
];

/// A controller on `robot` with its built-in configuration, plus matching buffers at `q`.
pub struct Rig {
    pub c: Controller,
    pub m: Measurements,
    pub cmd: Commands,
    pub t: f64,
    pub model: Model,
    /// The measurement's stamp lags the controller clock by this much, s.
    pub stamp_lag: f64,
    /// After each sample the load cells follow the commanded actuator force through a
    /// 10 ms first-order lag (the plant's default actuator lag; with no lag at all a 1 kHz
    /// loop with Table 13's K_P = 2 is unstable), so the force loops see a consistent plant.
    pub ideal_load_cells: bool,
}

impl Rig {
    pub fn new(robot: &str, q: &[f64]) -> Self {
        Self::with_config(robot, q, ControllerConfig::for_robot(robot).unwrap())
    }

    /// The rig's measurements are synthetic and not physically consistent: the joints do
    /// not follow the torques (the supervisor's joint side would rightly read the held arm
    /// as an external force) and readings stay bit-for-bit constant while a velocity says
    /// the arm moves (a frozen sensor). So the supervisor's channel rules are off here
    /// (`supervisor.enabled`; its stops, timing and acknowledge rules still act); they are
    /// tested against the plant (`tests/supervisor.rs`). The rig runs at 1 kHz, so the
    /// configuration's rate is set to that (the timing rules hold a controller run at
    /// another rate than its configured one).
    pub fn with_config(robot: &str, q: &[f64], mut config: ControllerConfig) -> Self {
        config.supervisor.enabled = false;
        config.rate_hz = 1.0 / DT;
        let model = builtin(robot).unwrap();
        let cells = config.actuation.load_cells();
        let mut m = Measurements::new(&model, cells);
        m.q.copy_from_slice(q);
        let cmd = Commands::new(&model);
        let c = Controller::configure(model.clone(), config).unwrap();
        Self {
            c,
            m,
            cmd,
            t: 0.0,
            model,
            stamp_lag: 0.0,
            ideal_load_cells: true,
        }
    }

    pub fn activate(&mut self) {
        self.c.activate(&self.m).unwrap();
    }

    /// One sample: advances time and sequence, then updates.
    pub fn step(&mut self, input: &OperatorInput) -> Status {
        self.t += DT;
        self.m.time_s = self.t - self.stamp_lag;
        self.m.seq += 1;
        let s = *self.c.update(self.t, DT, &self.m, input, &mut self.cmd);
        if self.ideal_load_cells {
            let n = self.m.load_cell_force.len().min(3);
            for k in 0..n {
                let a = 1.0 - (-DT / 0.01f64).exp();
                let f = self.c.telemetry().actuator_force_cmd[k];
                let meas = &mut self.m.load_cell_force[k];
                if meas.is_finite() {
                    *meas += a * (f - *meas);
                }
            }
        }
        s
    }

    pub fn motor(&self) -> Vec<f64> {
        self.cmd.motor_torque.iter().copied().collect()
    }
}
