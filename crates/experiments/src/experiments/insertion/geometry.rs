//! Geometric state of the two lugs against the slot (the success criterion of 3.3.3 and
//! 3.3.4 is geometric only: lug positions against the slot, never time or force).
//!
//! All coordinates are in the wing's mating frame (origin on the underside at the slot
//! centre line, +y up into the wing, x across the slot, z along it).

use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams};
use nalgebra::{Point3, Vector3};

use super::params::SuccessParams;
use super::setup::Sample;

/// Which lug.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lug {
    /// The front lug (payload +Z).
    Front,
    /// The rear lug (payload −Z).
    Rear,
}

/// Where one lug is relative to the slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LugState {
    /// Smallest height of the lug's four top corners above the wing underside, m (the
    /// insertion depth; negative below the surface).
    pub depth_m: f64,
    /// Smallest `slot_width/2 − |x|` over the top corners and the lug's section at the
    /// wing surface, m (negative: a corner is outside the walls).
    pub wall_margin_m: f64,
    /// Centre of the lug top, mating frame, m.
    pub top_center: Vector3<f64>,
    /// Inside the slot between the walls (within the tolerance plus the sample's contact
    /// penetration), to full depth, within the wing's length.
    pub inserted: bool,
}

/// The lug's box in the payload frame: (centre, half extents).
fn lug_box(p: &LightPayloadParams, lug: Lug) -> (Vector3<f64>, Vector3<f64>) {
    let (w, z) = match lug {
        Lug::Front => (p.front_lug_width_m, 0.5 * p.lug_spacing_m),
        Lug::Rear => (p.rear_lug_width_m, -0.5 * p.lug_spacing_m),
    };
    (
        Vector3::new(0.0, p.body_radius_m + 0.5 * p.lug_height_m, z),
        Vector3::new(0.5 * w, 0.5 * p.lug_height_m, 0.5 * p.lug_length_m),
    )
}

/// The state of `lug` at sample `s`.
pub fn lug_state(
    s: &Sample,
    payload: &LightPayloadParams,
    slot: &SlottedWingParams,
    lug: Lug,
    tol: &SuccessParams,
) -> LugState {
    let (c, h) = lug_box(payload, lug);
    let to_m = |v: Vector3<f64>| (s.payload_in_task * Point3::from(v)).coords;
    let half = 0.5 * slot.slot_width_m;
    let mut depth = f64::INFINITY;
    let mut margin = f64::INFINITY;
    let mut within_length = true;
    for sx in [-1.0, 1.0] {
        for sz in [-1.0, 1.0] {
            let top = to_m(c + Vector3::new(sx * h.x, h.y, sz * h.z));
            let bottom = to_m(c + Vector3::new(sx * h.x, -h.y, sz * h.z));
            depth = depth.min(top.y);
            margin = margin.min(half - top.x.abs());
            within_length &= top.z.abs() <= 0.5 * slot.length_m;
            // The vertical edge's crossing of the wing surface (y = 0), when it crosses.
            if top.y > 0.0 && bottom.y < 0.0 {
                let u = -bottom.y / (top.y - bottom.y);
                let x = bottom.x + u * (top.x - bottom.x);
                margin = margin.min(half - x.abs());
            }
        }
    }
    let top_center = to_m(c + Vector3::new(0.0, h.y, 0.0));
    // A penalty contact lets a pressed corner sink into the wall by the contact's
    // penetration: a corner outside the wall line by less than the sample's deepest contact
    // is touching the wall, not outside it.
    let inserted = within_length
        && margin >= -(tol.wall_tolerance_m + s.max_depth_m.max(0.0))
        && depth >= slot.slot_depth_m - tol.depth_tolerance_m;
    LugState {
        depth_m: depth,
        wall_margin_m: margin,
        top_center,
        inserted,
    }
}

/// Pitch (about the mating x axis, nose up positive), yaw (about y) and roll (about z) of
/// the payload in the mating frame, deg (small-angle reading of the payload axes).
pub fn attitude_deg(s: &Sample) -> [f64; 3] {
    let r = s.payload_in_task.rotation;
    let z = r * Vector3::z();
    let x = r * Vector3::x();
    [
        z.y.clamp(-1.0, 1.0).asin().to_degrees(),
        z.x.atan2(z.z).to_degrees(),
        x.y.clamp(-1.0, 1.0).asin().to_degrees(),
    ]
}

/// Angle between the payload +Y axis and the wing normal, deg.
pub fn tilt_deg(s: &Sample) -> f64 {
    let y = s.payload_in_task.rotation * Vector3::y();
    y.y.clamp(-1.0, 1.0).acos().to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    fn sample(pose: Isometry3<f64>) -> Sample {
        Sample::at(0.0, pose)
    }

    #[test]
    fn aligned_payload_raised_by_the_slot_depth_is_inserted_and_not_before() {
        let p = LightPayloadParams::default();
        let w = SlottedWingParams::default();
        let tol = SuccessParams::default();
        let top = p.lug_top_y();
        // Lug tops at the slot bottom: inserted, depth = slot depth.
        let s = sample(Isometry3::translation(0.0, w.slot_depth_m - top, 0.0));
        for lug in [Lug::Front, Lug::Rear] {
            let st = lug_state(&s, &p, &w, lug, &tol);
            assert!((st.depth_m - w.slot_depth_m).abs() < 1e-12);
            assert!(st.inserted, "{lug:?} {st:?}");
        }
        // 3 mm short of full depth (more than the 2 mm tolerance): not inserted.
        let s = sample(Isometry3::translation(
            0.0,
            w.slot_depth_m - 0.003 - top,
            0.0,
        ));
        assert!(!lug_state(&s, &p, &w, Lug::Front, &tol).inserted);
        // Shifted across by more than the front clearance (1.805 mm per side) + tolerance.
        let s = sample(Isometry3::translation(0.0025, w.slot_depth_m - top, 0.0));
        let f = lug_state(&s, &p, &w, Lug::Front, &tol);
        assert!(!f.inserted, "{f:?}");
        assert!((f.wall_margin_m - (0.5 * (0.0508 - p.front_lug_width_m) - 0.0025)).abs() < 1e-12);
        // The rear lug has 2.37 mm per side: still inside.
        assert!(lug_state(&s, &p, &w, Lug::Rear, &tol).inserted);
    }

    #[test]
    fn yawed_payload_has_its_corners_outside() {
        let p = LightPayloadParams::default();
        let w = SlottedWingParams::default();
        let tol = SuccessParams::default();
        // 3° of yaw moves the lug centres ±35.6 mm across: far outside the walls.
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, w.slot_depth_m - p.lug_top_y(), 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 3f64.to_radians()),
        );
        let s = sample(pose);
        let f = lug_state(&s, &p, &w, Lug::Front, &tol);
        let (sn, cs) = 3f64.to_radians().sin_cos();
        // Worst corner: x = +w/2, z = spacing/2 + length/2.
        let expect = 0.5 * w.slot_width_m
            - (0.5 * p.front_lug_width_m * cs
                + (0.5 * p.lug_spacing_m + 0.5 * p.lug_length_m) * sn);
        assert!(!f.inserted);
        assert!(
            (f.wall_margin_m - expect).abs() < 1e-12,
            "{} vs {expect}",
            f.wall_margin_m
        );
        let a = attitude_deg(&s);
        assert!(
            (a[1] - 3.0).abs() < 1e-9 && a[0].abs() < 1e-9 && a[2].abs() < 1e-9,
            "{a:?}"
        );
        assert!((tilt_deg(&s)).abs() < 1e-6);
    }
}
