//! `heavylift._native`: the compiled part of the `heavylift` Python module (pyo3).
//!
//! The pure-Python package `heavylift` (python/heavylift/__init__.py) re-exports what is here
//! and adds what is easier in Python (the `set={...}` dict, the series loader). Everything
//! here is a thin call into the Rust crates: [`Model`] wraps `heavylift_model`'s algorithms
//! on numpy arrays, [`run_json`] and [`sweep_json`] run `heavylift_experiments` exactly as
//! `heavylift run --json` and `heavylift sweep --json` do and return the same JSON text.
//!
//! Conventions (as in the Rust API): SI units; joint vectors in N·m for revolute and N for
//! prismatic joints; poses are 4 × 4 homogeneous transforms of a frame in the robot's base
//! frame; Jacobians are 6 × n with rows (vx, vy, vz, wx, wy, wz) of the endpoint origin.
//! Bad input (wrong length, non-finite values, unknown names) raises `ValueError`, never a
//! crash; the long runs release the GIL.

use heavylift_model::{
    crba, forward_dynamics, forward_kinematics, gravity_torques, jacobians, rnea,
    singularity_measure, Data, Pose,
};
use nalgebra::{DMatrix, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A bad name or `set` key/value is the caller's `ValueError`; a failed run a `RuntimeError`.
fn run_error(e: heavylift_experiments::RunError) -> PyErr {
    match e {
        heavylift_experiments::RunError::Failed(_) => PyRuntimeError::new_err(e.to_string()),
        other => value_error(other),
    }
}

/// A robot model and its workspace: `Model("heavy-lift-light")` (a built-in name) or
/// `Model("path/to/robot.toml")`.
#[pyclass(name = "Model", module = "heavylift")]
struct Model {
    model: heavylift_model::Model,
    data: Data,
}

fn pose_array(p: &Pose) -> Array2<f64> {
    let m = p.to_homogeneous();
    Array2::from_shape_fn((4, 4), |(r, c)| m[(r, c)])
}

fn matrix_array(m: &DMatrix<f64>) -> Array2<f64> {
    Array2::from_shape_fn(m.shape(), |(r, c)| m[(r, c)])
}

impl Model {
    /// `v` checked: `n` finite values.
    fn vector(&self, what: &str, v: &[f64]) -> PyResult<()> {
        let n = self.model.dof();
        if v.len() != n {
            return Err(value_error(format!(
                "{what}: {} values, the robot `{}` has {n} joints",
                v.len(),
                self.model.name
            )));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(value_error(format!("{what}[{i}] = {} is not finite", v[i])));
        }
        Ok(())
    }

    /// The apparent gravity in the base frame, m/s²: `gravity` or the robot file's.
    fn gravity_or_default(&self, gravity: Option<[f64; 3]>) -> PyResult<Vector3<f64>> {
        match gravity {
            None => Ok(self.model.gravity),
            Some(g) if g.iter().all(|x| x.is_finite()) => Ok(Vector3::from(g)),
            Some(g) => Err(value_error(format!("gravity {g:?} is not finite"))),
        }
    }
}

#[pymethods]
impl Model {
    #[new]
    fn new(robot: &str) -> PyResult<Self> {
        let model = heavylift_experiments::registry::load_robot(robot).map_err(value_error)?;
        let data = Data::new(&model);
        Ok(Self { model, data })
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Number of joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The robot file's apparent gravity in the base frame, m/s² (3,).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.model.gravity.as_slice())
    }

    /// Forward kinematics: the 4 × 4 pose in the base frame of `frame` ("endpoint": the
    /// payload contact sensor, default; "handle": the user handle; "payload").
    #[pyo3(signature = (q, frame = "endpoint"))]
    fn fk<'py>(
        &mut self,
        py: Python<'py>,
        q: Vec<f64>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.vector("q", &q)?;
        forward_kinematics(&self.model, &mut self.data, &q).map_err(value_error)?;
        let p = match frame {
            "endpoint" => &self.data.endpoint,
            "handle" => &self.data.handle,
            "payload" => &self.data.payload_frame,
            other => {
                return Err(value_error(format!(
                    "frame `{other}`: one of endpoint, handle, payload"
                )))
            }
        };
        Ok(pose_array(p).into_pyarray(py))
    }

    /// The pose of every DH frame in the base frame, (n + 1) × 4 × 4 (index 0: DH frame 0).
    fn frames<'py>(&mut self, py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.vector("q", &q)?;
        forward_kinematics(&self.model, &mut self.data, &q).map_err(value_error)?;
        let f = &self.data.frames;
        let a = Array3::from_shape_fn((f.len(), 4, 4), |(i, r, c)| f[i].to_homogeneous()[(r, c)]);
        Ok(a.into_pyarray(py))
    }

    /// The endpoint's geometric Jacobian, 6 × n, rows (vx, vy, vz, wx, wy, wz) of the endpoint
    /// origin expressed in `frame` ("base", default, eq. 2.3; or "endpoint", eq. 2.13).
    #[pyo3(signature = (q, frame = "base"))]
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: Vec<f64>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.vector("q", &q)?;
        jacobians(&self.model, &mut self.data, &q).map_err(value_error)?;
        let j = match frame {
            "base" => &self.data.jacobian_base,
            "endpoint" => &self.data.jacobian_endpoint,
            other => {
                return Err(value_error(format!(
                    "frame `{other}`: one of base, endpoint"
                )))
            }
        };
        Ok(matrix_array(j).into_pyarray(py))
    }

    /// The singularity measure at `q`: |det| of the task rows of the base Jacobian,
    /// translational rows divided by the robot's characteristic length (dimensionless; 0 at a
    /// singularity). Compare with `singularity_threshold`.
    fn singularity(&mut self, q: Vec<f64>) -> PyResult<f64> {
        self.vector("q", &q)?;
        jacobians(&self.model, &mut self.data, &q).map_err(value_error)?;
        Ok(singularity_measure(&self.model, &mut self.data))
    }

    /// The robot file's singularity threshold (dimensionless).
    #[getter]
    fn singularity_threshold(&self) -> f64 {
        self.model.singularity_threshold
    }

    /// Inverse dynamics (recursive Newton-Euler): the joint torques τ (n,) that give `qdd` at
    /// (`q`, `qd`) under `gravity` (base frame, m/s²; default the robot file's).
    #[pyo3(signature = (q, qd, qdd, gravity = None))]
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        qdd: Vec<f64>,
        gravity: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.vector("q", &q)?;
        self.vector("qd", &qd)?;
        self.vector("qdd", &qdd)?;
        let g = self.gravity_or_default(gravity)?;
        rnea(&self.model, &mut self.data, &q, &qd, &qdd, &g).map_err(value_error)?;
        Ok(PyArray1::from_slice(py, self.data.tau.as_slice()))
    }

    /// The gravity torques g(q) (n,): the joint torques that hold the arm still under
    /// `gravity` (base frame, m/s²; default the robot file's).
    #[pyo3(signature = (q, gravity = None))]
    fn gravity_torques<'py>(
        &mut self,
        py: Python<'py>,
        q: Vec<f64>,
        gravity: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.vector("q", &q)?;
        let g = self.gravity_or_default(gravity)?;
        gravity_torques(&self.model, &mut self.data, &q, &g).map_err(value_error)?;
        Ok(PyArray1::from_slice(
            py,
            self.data.gravity_torque.as_slice(),
        ))
    }

    /// The joint-space mass matrix M(q), n × n (composite rigid body algorithm).
    fn crba<'py>(&mut self, py: Python<'py>, q: Vec<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.vector("q", &q)?;
        crba(&self.model, &mut self.data, &q).map_err(value_error)?;
        Ok(matrix_array(&self.data.mass_matrix).into_pyarray(py))
    }

    /// Forward dynamics: the joint accelerations q̈ (n,) for torques `tau` at (`q`, `qd`)
    /// under `gravity` (base frame, m/s²; default the robot file's).
    #[pyo3(signature = (q, qd, tau, gravity = None))]
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: Vec<f64>,
        qd: Vec<f64>,
        tau: Vec<f64>,
        gravity: Option<[f64; 3]>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.vector("q", &q)?;
        self.vector("qd", &qd)?;
        self.vector("tau", &tau)?;
        let g = self.gravity_or_default(gravity)?;
        forward_dynamics(&self.model, &mut self.data, &q, &qd, &tau, &g).map_err(value_error)?;
        Ok(PyArray1::from_slice(py, self.data.qdd.as_slice()))
    }

    fn __repr__(&self) -> String {
        format!("Model('{}', dof={})", self.model.name, self.model.dof())
    }
}

/// Every experiment: (name, thesis section, title).
#[pyfunction]
fn experiments() -> Vec<(String, String, String)> {
    heavylift_experiments::registry()
        .iter()
        .map(|e| {
            (
                e.name.to_string(),
                e.section.to_string(),
                e.title.to_string(),
            )
        })
        .collect()
}

/// An experiment's full TOML (every parameter `set` accepts, and the thesis's values).
#[pyfunction]
fn show(name: &str) -> PyResult<String> {
    Ok(heavylift_experiments::find(name)
        .map_err(run_error)?
        .toml
        .to_string())
}

/// One recorded series: (name, columns, rows × columns values).
type SeriesOut = (String, Vec<String>, Vec<Vec<f64>>);

/// Run experiment `name` with `overrides` (`key=value`, as `--set`); write its folder to
/// `out` when given. Returns `heavylift run --json`'s JSON text and the recorded series.
#[pyfunction]
#[pyo3(signature = (name, overrides, out = None))]
fn run_json(
    py: Python<'_>,
    name: &str,
    overrides: Vec<String>,
    out: Option<std::path::PathBuf>,
) -> PyResult<(String, Vec<SeriesOut>)> {
    heavylift_experiments::find(name).map_err(run_error)?;
    let name = name.to_string();
    py.allow_threads(move || {
        let (config, outcome) =
            heavylift_experiments::run_experiment(&name, &overrides).map_err(run_error)?;
        if let Some(dir) = &out {
            heavylift_experiments::output::write_outcome(dir, &outcome, &config)
                .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", dir.display())))?;
        }
        let json = serde_json::to_string(&outcome.to_json())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let series = outcome
            .series
            .into_iter()
            .map(|s| (s.name, s.columns, s.rows))
            .collect();
        Ok((json, series))
    })
}

/// A sweep of `name` over its `[envelope]`: `trials` randomised trials from `seed` on
/// `jobs` threads, with `overrides` applied. Returns `heavylift sweep --json`'s JSON text.
#[pyfunction]
#[pyo3(signature = (name, trials, seed, jobs, overrides))]
fn sweep_json(
    py: Python<'_>,
    name: &str,
    trials: usize,
    seed: u64,
    jobs: usize,
    overrides: Vec<String>,
) -> PyResult<String> {
    heavylift_experiments::sweep::entry(name).map_err(value_error)?;
    if trials == 0 || jobs == 0 {
        return Err(value_error("trials and jobs must be at least 1"));
    }
    let opts = heavylift_experiments::sweep::SweepOptions {
        experiment: name.to_string(),
        trials,
        seed,
        jobs,
        shard: None,
        set: overrides,
    };
    py.allow_threads(move || {
        let result = heavylift_experiments::sweep::run_sweep(&opts, &|_| {}).map_err(run_error)?;
        serde_json::to_string(&result.to_json()).map_err(|e| PyRuntimeError::new_err(e.to_string()))
    })
}

/// The names of the experiments `sweep` accepts (those with an `[envelope]`).
#[pyfunction]
fn sweepable() -> Vec<String> {
    heavylift_experiments::sweep::entries()
        .iter()
        .map(|e| e.name.to_string())
        .collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Model>()?;
    m.add_function(wrap_pyfunction!(experiments, m)?)?;
    m.add_function(wrap_pyfunction!(show, m)?)?;
    m.add_function(wrap_pyfunction!(run_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_json, m)?)?;
    m.add_function(wrap_pyfunction!(sweepable, m)?)?;
    Ok(())
}
