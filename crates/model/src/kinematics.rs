//! Forward kinematics: the pose of every DH frame, the endpoint, the handle and the payload
//! frame, in the base frame.

use crate::{Data, DimensionError, Model};

/// Compute `data.frames`, `data.endpoint`, `data.handle` and `data.payload_frame` at `q`.
///
/// Allocation-free. Errors only when `q` has the wrong length.
///
/// ```
/// use heavylift_model::{builtin, forward_kinematics, Data};
/// let model = builtin("heavy-lift-light").unwrap();
/// let mut data = Data::new(&model);
/// forward_kinematics(&model, &mut data, &[0.0, -1.2, 1.1, 0.8, 0.5, 0.3]).unwrap();
/// let p = data.endpoint.translation.vector; // endpoint position, base frame, m
/// assert!(p.norm() > 1.0);
/// ```
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DimensionError> {
    let n = model.dof();
    DimensionError::check("q", q.len(), n)?;
    if data.frames.len() != n + 1 {
        return Err(DimensionError {
            what: "data (built for another model)",
            got: data.frames.len(),
            expected: n + 1,
        });
    }
    data.frames[0] = model.base;
    for (i, joint) in model.joints.iter().enumerate() {
        data.frames[i + 1] = data.frames[i] * joint.transform(q[i]);
    }
    let last = data.frames[n];
    data.endpoint = last * model.endpoint.pose_in_last_link;
    data.handle = last * model.handle.pose_in_last_link;
    data.payload_frame = last * model.payload_frame.pose_in_last_link;
    Ok(())
}
