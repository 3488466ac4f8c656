//! Contact-based slot localisation (thesis 5.1: "use the position of the manipulator and
//! force feedback from the contact force sensor to map the environment, and identify the
//! position and orientation of the insertion geometry").
//!
//! While the operator slides a two-lug payload on the underside of a slotted wing, each
//! contact sample (the payload's pose from the encoders, the contact wrench from the
//! payload's force sensor) says where the environment is. This estimator turns those samples
//! into the slot's pose, with an uncertainty, relative to a *prior* frame (where the drawing
//! or a camera says the slot is; the slot's mating frame convention of
//! `heavylift_sim::scenes`: x across the slot, y into the wing, z along the slot).
//!
//! # What one sample says
//! The wrench is split between the two lugs, the only parts that touch the wing (the payload
//! body stays clear by design). With the lugs at `z_f`, `z_r` along the payload and the
//! wrench about the payload origin (prior axes), the across-slot force `F_x` and the moment
//! about the wing normal `M_y` give each lug's lateral force (`F_x = f_f + f_r`,
//! `M_y = z_f·f_f + z_r·f_r`); the normal force `F_y` and the moment about the across axis
//! `M_x` give each lug's normal force in the same way (`M_x` corrected for the along-slot
//! friction acting at the lug tops). Then per lug:
//! * pressed on the wing inside the friction cone (`|f_lat| ≤ μ_max·N + margin`): the lug's
//!   top — its highest corner in the prior frame — lies on the wing's underside: a **plane
//!   point** `(x, z, h)`;
//! * a lateral force outside the friction cone: only a slot wall (or its lip) pushes that
//!   way, on the side opposite the force: the lug's extreme corner on that side is on the
//!   wall: a **wall point** `(x, z, side)`.
//!
//! Several contacts at once (both lugs, both faces) are what the split resolves; a sample that
//! fits neither case (too little force, a lug whose share is ambiguous) is not used.
//!
//! # The estimate
//! * the slot's centreline: `x = c + tan(ψ)·z` with the walls at `x = c ∓ W/2 + tan(ψ)·z`
//!   (the slot width `W` from the drawing): linear least squares in `(c, tan ψ)` over the wall
//!   points, with a weak prior on `ψ` (`yaw_prior_sigma_rad`) so that one lug's contacts alone
//!   give a position without a wild angle;
//! * the underside: `h = h₀ + a·x + b·z` over the plane points, with weak priors on the two
//!   slopes (a narrow spread of points across the slot cannot tell a tilt).
//!
//! Each comes with its 1σ uncertainty from the residuals (variance floored by
//! `min_sigma_m`) through `(AᵀA)⁻¹`, plus `min_sigma_m` as a systematic error (neighbouring
//! samples are not independent: they share the contact and the kinematic errors) — on the
//! yaw over the lever of the wall points' spread along the slot. Reported:
//! the centreline's offset at the prior's `z = 0`, the yaw ψ, the underside's height at the
//! prior origin, and the counts of points that made them. The slot's position along its own
//! length is not observable from a uniform slot and is not estimated.
//!
//! Not real-time (it keeps the points; a few thousand samples cost microseconds each): it runs
//! beside the controller, like the friction refit. Written by hand: two small linear least
//! squares problems need no library beyond nalgebra.

use nalgebra::{Isometry3, Matrix2, Matrix3, Point3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// One lug, payload frame (`heavylift_sim::scenes::LightPayloadParams`: lugs along +Y).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LugGeometry {
    /// Centre of the lug's top face, payload frame, m.
    pub top_center_payload: [f64; 3],
    /// Width across the slot (payload X), m. > 0.
    pub width_m: f64,
    /// Length along the slot (payload Z), m. > 0.
    pub length_m: f64,
}

/// Settings of the [`SlotLocaliser`]. Units per field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlotLocaliserParams {
    /// Slot width from the drawing, m. > 0. Default 0.0508 (the simulated wing, 2 in).
    pub slot_width_m: f64,
    /// Least per-lug force that makes a point, N. > 0. Default 20.
    pub min_force_n: f64,
    /// Largest friction coefficient between lug and wing (the friction cone that tells a
    /// sliding contact from a wall). > 0. Default 0.45 (steel on steel 0.31 with margin).
    pub friction_max: f64,
    /// Lateral force beyond the friction cone that makes a wall point, N. ≥ 0. Default 15
    /// (above the sensor's noise and residual bias).
    pub wall_margin_n: f64,
    /// A wall point counts only when its lug's top (highest corner) is at least this far
    /// above the underside (the lug has risen into the slot; a lug caught on a lip or a chamfer while
    /// still below the surface is not against a wall), m. ≥ 0. Default 0.004.
    pub in_slot_min_m: f64,
    /// Plane points count for the underside within this band above the 10th percentile of
    /// their heights (the slot's bottom is a slot depth higher), m. > 0. Default 0.01.
    pub plane_band_m: f64,
    /// Smallest 1σ of one point's residual, m. > 0. Default 0.001 (neighbouring samples
    /// share their errors: the residual scatter alone would be too optimistic).
    pub min_sigma_m: f64,
    /// 1σ of the prior on the slot's yaw (about 0), rad. > 0. Default 0.1 (≈ 6°).
    pub yaw_prior_sigma_rad: f64,
    /// 1σ of the priors on the underside's slopes (about 0), 1. > 0. Default 0.05.
    pub tilt_prior_sigma: f64,
}

impl Default for SlotLocaliserParams {
    fn default() -> Self {
        Self {
            slot_width_m: 0.0508,
            min_force_n: 20.0,
            friction_max: 0.45,
            wall_margin_n: 15.0,
            in_slot_min_m: 0.004,
            plane_band_m: 0.01,
            min_sigma_m: 0.001,
            yaw_prior_sigma_rad: 0.1,
            tilt_prior_sigma: 0.05,
        }
    }
}

impl SlotLocaliserParams {
    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("slot_width_m", self.slot_width_m),
            ("min_force_n", self.min_force_n),
            ("friction_max", self.friction_max),
            ("min_sigma_m", self.min_sigma_m),
            ("plane_band_m", self.plane_band_m),
            ("yaw_prior_sigma_rad", self.yaw_prior_sigma_rad),
            ("tilt_prior_sigma", self.tilt_prior_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} = {v} must be finite and > 0"));
            }
        }
        for (n, v) in [
            ("wall_margin_n", self.wall_margin_n),
            ("in_slot_min_m", self.in_slot_min_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} = {v} must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// One contact sample, everything in the prior frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlotContact {
    /// The payload's pose in the prior frame (from the encoders).
    pub payload_in_prior: Isometry3<f64>,
    /// Contact force of the wing on the payload, prior axes, N.
    pub force: Vector3<f64>,
    /// Contact torque about the payload origin, prior axes, N·m.
    pub torque: Vector3<f64>,
}

/// Which wall a point is on (prior x: left = −, right = +).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Wall {
    /// The wall at `x = c − W/2`.
    Left,
    /// The wall at `x = c + W/2`.
    Right,
}

/// The estimate (prior frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlotEstimate {
    /// Across-slot offset of the slot's centreline at the prior's `z = 0`, m.
    pub offset_m: f64,
    /// 1σ of `offset_m`, m.
    pub offset_sigma_m: f64,
    /// Yaw of the slot about the wing normal (its direction `(sin ψ, 0, cos ψ)`), rad.
    pub yaw_rad: f64,
    /// 1σ of `yaw_rad`, rad.
    pub yaw_sigma_rad: f64,
    /// Height of the underside at the prior origin (NaN without plane points), m.
    pub height_m: f64,
    /// 1σ of `height_m` (NaN without plane points), m.
    pub height_sigma_m: f64,
    /// Wall points used (left, right).
    pub wall_points: [usize; 2],
    /// Plane points used.
    pub plane_points: usize,
}

/// The slot-localisation estimator (module doc).
#[derive(Clone, Debug)]
pub struct SlotLocaliser {
    lugs: [LugGeometry; 2],
    params: SlotLocaliserParams,
    /// (x, z, wall, height of the lug's top), prior frame.
    walls: Vec<(f64, f64, Wall, f64)>,
    plane: Vec<(f64, f64, f64)>,
    rejected: usize,
}

impl SlotLocaliser {
    /// An estimator for a payload with these two lugs (front, rear). Errors name a bad field
    /// (or lugs at the same z, whose forces cannot be split).
    pub fn new(lugs: [LugGeometry; 2], params: SlotLocaliserParams) -> Result<Self, String> {
        params.validate()?;
        for (i, l) in lugs.iter().enumerate() {
            let sizes = l.width_m.is_finite()
                && l.width_m > 0.0
                && l.length_m.is_finite()
                && l.length_m > 0.0;
            if !sizes || !l.top_center_payload.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "lug {i}: width, length and top centre must be finite, sizes > 0"
                ));
            }
        }
        if (lugs[0].top_center_payload[2] - lugs[1].top_center_payload[2]).abs() < 1e-3 {
            return Err("the two lugs must be apart along payload Z".into());
        }
        Ok(Self {
            lugs,
            params,
            walls: Vec::new(),
            plane: Vec::new(),
            rejected: 0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &SlotLocaliserParams {
        &self.params
    }

    /// Samples that made no point (too little force, not finite).
    pub fn rejected(&self) -> usize {
        self.rejected
    }

    /// The wall candidates so far `(x, z, wall, h)`, prior frame, m (`h`: the height of the
    /// lug's top, its highest corner, which [`Self::estimate`] compares with the underside).
    pub fn wall_points(&self) -> &[(f64, f64, Wall, f64)] {
        &self.walls
    }

    /// The plane points so far `(x, z, h)`, prior frame, m.
    pub fn plane_points(&self) -> &[(f64, f64, f64)] {
        &self.plane
    }

    /// Classifies one sample (module doc). Returns how many points it made (0-2).
    pub fn push(&mut self, s: &SlotContact) -> usize {
        let finite = s.force.iter().chain(s.torque.iter()).all(|v| v.is_finite())
            && s.payload_in_prior
                .translation
                .vector
                .iter()
                .all(|v| v.is_finite());
        if !finite {
            self.rejected += 1;
            return 0;
        }
        let o = s.payload_in_prior.translation.vector;
        let r = s.payload_in_prior.rotation.to_rotation_matrix();
        let rm = r.matrix();
        let tops: [Vector3<f64>; 2] = [0, 1].map(|k| {
            (s.payload_in_prior * Point3::from(Vector3::from(self.lugs[k].top_center_payload)))
                .coords
        });
        let rel = [tops[0] - o, tops[1] - o];
        let (zf, zr) = (rel[0].z, rel[1].z);
        let det = zr - zf;
        if det.abs() < 1e-3 {
            self.rejected += 1;
            return 0;
        }
        let f = s.force;
        let m = s.torque;
        // Lateral split: F_x = f_f + f_r, M_y = z_f f_f + z_r f_r − x̄ F_z.
        let xbar = 0.5 * (rel[0].x + rel[1].x);
        let my = m.y + xbar * f.z;
        let lat = [(zr * f.x - my) / det, (my - zf * f.x) / det];
        // Normal split: F_y = n_f + n_r, M_x = ȳ F_z − (z_f n_f + z_r n_r).
        let ybar = 0.5 * (rel[0].y + rel[1].y);
        let mx = ybar * f.z - m.x;
        let nrm = [(zr * f.y - mx) / det, (mx - zf * f.y) / det];
        let p = &self.params;
        let mut made = 0;
        for k in 0..2 {
            // The wing pushes the payload down (−y): compression is −n.
            let n = (-nrm[k]).max(0.0);
            let l = lat[k];
            let half_w = 0.5 * self.lugs[k].width_m;
            let half_l = 0.5 * self.lugs[k].length_m;
            // Lug axes in the prior frame.
            let ax = Vector3::new(rm[(0, 0)], rm[(1, 0)], rm[(2, 0)]);
            let az = Vector3::new(rm[(0, 2)], rm[(1, 2)], rm[(2, 2)]);
            if l.abs() > p.friction_max * n + p.wall_margin_n && l.abs() >= p.min_force_n {
                // Wall on the side opposite the force: the lug's extreme corner there.
                let side = if l > 0.0 { -1.0 } else { 1.0 };
                let corner = tops[k]
                    + ax * (side * half_w * ax.x.signum())
                    + az * (side * half_l * if az.x == 0.0 { 0.0 } else { az.x.signum() });
                let wall = if side < 0.0 { Wall::Left } else { Wall::Right };
                let h = tops[k].y + half_w * ax.y.abs() + half_l * az.y.abs();
                self.walls.push((corner.x, corner.z, wall, h));
                made += 1;
            } else if n >= p.min_force_n && l.abs() <= p.friction_max * n + p.wall_margin_n {
                // The top's highest corner lies on the underside.
                let h = tops[k].y + half_w * ax.y.abs() + half_l * az.y.abs();
                self.plane.push((tops[k].x, tops[k].z, h));
                made += 1;
            }
        }
        if made == 0 {
            self.rejected += 1;
        }
        made
    }

    /// The underside `h = h₀ + a·x + b·z` and the 1σ of `h₀`; `None` without plane points.
    fn fit_plane(&self) -> Option<(Vector3<f64>, f64)> {
        if self.plane.is_empty() {
            return None;
        }
        let p = &self.params;
        // The underside is the lowest surface the lug tops touch (a lug in the slot pressed
        // on its bottom is higher by the slot depth): the points within `plane_band_m` of the
        // 10th percentile of the heights.
        let mut hs: Vec<f64> = self.plane.iter().map(|v| v.2).collect();
        hs.sort_by(f64::total_cmp);
        let low = hs[hs.len() / 10] + p.plane_band_m;
        let pts: Vec<&(f64, f64, f64)> = self.plane.iter().filter(|v| v.2 <= low).collect();
        let mut m3 = Matrix3::zeros();
        let mut v3 = Vector3::zeros();
        for (x, z, h) in &pts {
            let a = Vector3::new(1.0, *x, *z);
            m3 += a * a.transpose();
            v3 += a * *h;
        }
        let wt = (p.min_sigma_m / p.tilt_prior_sigma).powi(2);
        m3[(1, 1)] += wt;
        m3[(2, 2)] += wt;
        let i3 = m3.try_inverse()?;
        let s3 = i3 * v3;
        let ss: f64 = pts
            .iter()
            .map(|(x, z, h)| (h - s3[0] - s3[1] * x - s3[2] * z).powi(2))
            .sum();
        let dof = (pts.len() as f64 - 3.0).max(1.0);
        let var = (ss / dof).max(p.min_sigma_m.powi(2));
        Some((s3, (i3[(0, 0)] * var).sqrt()))
    }

    /// The estimate from the points so far; `None` without a wall point (of a lug risen into
    /// the slot, once the underside is known).
    pub fn estimate(&self) -> Option<SlotEstimate> {
        let p = &self.params;
        let plane = self.fit_plane();
        // A wall point counts when its lug has risen into the slot: its top at least
        // `in_slot_min_m` above the underside (when the underside is known).
        let walls: Vec<&(f64, f64, Wall, f64)> = self
            .walls
            .iter()
            .filter(|(x, z, _, h)| match plane {
                Some((c, _)) => h - (c[0] + c[1] * x + c[2] * z) >= p.in_slot_min_m,
                None => true,
            })
            .collect();
        if walls.is_empty() {
            return None;
        }
        // Walls: x − s·W/2 = c + t·z, t = tan ψ; prior t ~ N(0, σ_ψ).
        let half = 0.5 * p.slot_width_m;
        let rows: Vec<(f64, f64, f64)> = walls
            .iter()
            .map(|(x, z, w, _)| {
                let s = if *w == Wall::Left { -1.0 } else { 1.0 };
                (1.0, *z, x - s * half)
            })
            .collect();
        let mut ata = Matrix2::zeros();
        let mut atb = Vector2::zeros();
        for (a0, a1, b) in &rows {
            let a = Vector2::new(*a0, *a1);
            ata += a * a.transpose();
            atb += a * *b;
        }
        // The prior enters in units of the residual floor.
        let wp = (p.min_sigma_m / p.yaw_prior_sigma_rad).powi(2);
        ata[(1, 1)] += wp;
        let inv = ata.try_inverse()?;
        let sol = inv * atb;
        let ss: f64 = rows
            .iter()
            .map(|(a0, a1, b)| (b - a0 * sol[0] - a1 * sol[1]).powi(2))
            .sum();
        let dof = (rows.len() as f64 - 2.0).max(1.0);
        let var = (ss / dof).max(p.min_sigma_m.powi(2));
        let cov = inv * var;
        // Neighbouring samples share their errors (the same contact, the same kinematic and
        // geometric errors): the floor also enters as a systematic error of the offset, and
        // of the yaw over the lever of the walls' z spread.
        let (zmin, zmax) = walls
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
                (a.min(w.1), b.max(w.1))
            });
        let lever = (zmax - zmin).max(p.min_sigma_m / p.yaw_prior_sigma_rad);
        let zbar = walls.iter().map(|w| w.1).sum::<f64>() / walls.len() as f64;
        let var_t_sys = (p.min_sigma_m / lever).powi(2);
        // The systematic yaw error carried from the points' centroid to z = 0.
        let var_c = cov[(0, 0)] + p.min_sigma_m.powi(2) + var_t_sys * zbar * zbar;
        let var_t = cov[(1, 1)] + var_t_sys;
        let left = walls.iter().filter(|w| w.2 == Wall::Left).count();
        let (height_m, height_sigma_m) = plane.map_or((f64::NAN, f64::NAN), |(c, sd)| (c[0], sd));
        let t = sol[1];
        Some(SlotEstimate {
            offset_m: sol[0],
            offset_sigma_m: var_c.sqrt(),
            yaw_rad: t.atan(),
            // d(atan t)/dt = 1/(1 + t²).
            yaw_sigma_rad: var_t.sqrt() / (1.0 + t * t),
            height_m,
            height_sigma_m,
            wall_points: [left, walls.len() - left],
            plane_points: self.plane.len(),
        })
    }
}

/// The true slot of `mating_in_prior` (the slot's mating frame in the prior frame) in the
/// estimate's terms: (offset of the centreline at the prior's z = 0, m; yaw, rad; height of
/// the underside at the prior origin, m). For tests and experiments that know the truth.
pub fn slot_truth(mating_in_prior: &Isometry3<f64>) -> (f64, f64, f64) {
    let t = mating_in_prior.translation.vector;
    let r = mating_in_prior.rotation;
    let dir = r * Vector3::z();
    let normal = r * Vector3::y();
    // Centreline t + s·dir, at z = 0 (the slot runs along the prior's z).
    let s = if dir.z.abs() > 1e-9 {
        -t.z / dir.z
    } else {
        0.0
    };
    let offset = t.x + s * dir.x;
    let yaw = dir.x.atan2(dir.z);
    // Underside plane n·(p − t) = 0 at p = (0, h, 0).
    let height = if normal.y.abs() > 1e-9 {
        (normal.x * t.x + normal.y * t.y + normal.z * t.z) / normal.y
    } else {
        f64::NAN
    };
    (offset, yaw, height)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    const LUGS: [LugGeometry; 2] = [
        LugGeometry {
            top_center_payload: [0.0, 0.2667, 0.68],
            width_m: 0.04719,
            length_m: 0.0762,
        },
        LugGeometry {
            top_center_payload: [0.0, 0.2667, -0.68],
            width_m: 0.04606,
            length_m: 0.0762,
        },
    ];

    /// Synthetic contacts from a known slot (mating frame in the prior frame): the payload
    /// aligned with the slot, its lugs at `lug_x` (slot frame) pushed up with `n` N each;
    /// a lug whose side is against a wall (|lug_x| at the clearance) gets a wall force.
    fn sample(
        slot: &Isometry3<f64>,
        lug_x: [f64; 2],
        payload_y: f64,
        lateral: [f64; 2],
        normal: [f64; 2],
    ) -> SlotContact {
        // Payload frame in the slot frame: aligned, origin below the lug tops.
        let top_y = LUGS[0].top_center_payload[1];
        // Both lugs' x from one payload pose: x = xc + yaw·z is ignored (aligned payload):
        // use the mean.
        let xc = 0.5 * (lug_x[0] + lug_x[1]);
        let payload_in_slot = Isometry3::translation(xc, payload_y - top_y, 0.0);
        let payload_in_prior = slot * payload_in_slot;
        // Forces in the slot frame on each lug, at the lug tops.
        let mut f = Vector3::zeros();
        let mut m = Vector3::zeros();
        for k in 0..2 {
            let fk = Vector3::new(lateral[k], -normal[k], 0.0);
            let rk = Vector3::from(LUGS[k].top_center_payload);
            f += fk;
            m += rk.cross(&fk);
        }
        let rot = payload_in_prior.rotation;
        SlotContact {
            payload_in_prior,
            force: rot * f,
            torque: rot * m,
        }
    }

    fn slot(x: f64, yaw_deg: f64, y: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw_deg.to_radians()),
        )
    }

    #[test]
    fn noise_free_contacts_give_the_slot_exactly() {
        let truth = slot(0.012, 1.5, -0.004);
        let mut est = SlotLocaliser::new(LUGS, SlotLocaliserParams::default()).unwrap();
        let w = 0.0508;
        // Both lugs pressed on the underside beside the slot (plane points) ...
        for dx in [0.06, 0.07, 0.08] {
            assert_eq!(
                est.push(&sample(&truth, [dx, dx], 0.0, [0.0, 0.0], [100.0, 100.0])),
                2
            );
        }
        // ... then in the slot against its right wall (force −x) and its left wall (+x).
        let fw = 0.5 * (w - LUGS[0].width_m);
        let rw = 0.5 * (w - LUGS[1].width_m);
        est.push(&sample(&truth, [fw, fw], 0.02, [-80.0, 0.0], [10.0, 0.0]));
        est.push(&sample(&truth, [rw, rw], 0.02, [0.0, -80.0], [0.0, 10.0]));
        est.push(&sample(&truth, [-fw, -fw], 0.02, [80.0, 0.0], [10.0, 0.0]));
        est.push(&sample(&truth, [-rw, -rw], 0.02, [0.0, 80.0], [0.0, 10.0]));
        let e = est.estimate().unwrap();
        let (off, yaw, h) = slot_truth(&truth);
        assert_eq!(e.wall_points, [2, 2]);
        assert_eq!(e.plane_points, 6);
        assert!((e.offset_m - off).abs() < 1e-4, "{e:?} vs {off}");
        assert!((e.yaw_rad - yaw).abs() < 0.002, "{} vs {yaw}", e.yaw_rad);
        assert!((e.height_m - h).abs() < 1e-4, "{} vs {h}", e.height_m);
    }

    #[test]
    fn noisy_contacts_are_within_their_uncertainty_and_the_goal() {
        // 50 seeded slots; noisy poses and forces; both lugs against one wall each.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pos = Normal::new(0.0, 0.0005).unwrap();
        let force = Normal::new(0.0, 3.0).unwrap();
        let mut within = 0;
        let mut worst: (f64, f64) = (0.0, 0.0);
        for _ in 0..50 {
            let truth = slot(
                rng.gen_range(-0.02..0.02),
                rng.gen_range(-2.0..2.0),
                rng.gen_range(-0.01..0.01),
            );
            let mut est = SlotLocaliser::new(LUGS, SlotLocaliserParams::default()).unwrap();
            let fw = 0.5 * (0.0508 - LUGS[0].width_m);
            let rw = 0.5 * (0.0508 - LUGS[1].width_m);
            for i in 0..200 {
                let side = if i % 2 == 0 { 1.0 } else { -1.0 };
                let lx = [
                    side * fw + pos.sample(&mut rng),
                    side * rw + pos.sample(&mut rng),
                ];
                let lat = [
                    -side * 60.0 + force.sample(&mut rng),
                    -side * 60.0 + force.sample(&mut rng),
                ];
                let mut s = sample(&truth, lx, 0.02, lat, [5.0, 5.0]);
                s.force += Vector3::new(force.sample(&mut rng), force.sample(&mut rng), 0.0);
                est.push(&s);
            }
            let e = est.estimate().unwrap();
            let (off, yaw, _) = slot_truth(&truth);
            let (de, dy) = ((e.offset_m - off).abs(), (e.yaw_rad - yaw).abs());
            worst = (worst.0.max(de), worst.1.max(dy));
            if de <= 3.0 * e.offset_sigma_m && dy <= 3.0 * e.yaw_sigma_rad {
                within += 1;
            }
        }
        assert!(worst.0 < 0.005, "offset {worst:?}");
        assert!(worst.1 < 1f64.to_radians(), "yaw {worst:?}");
        assert!(within >= 45, "{within}/50 within 3σ");
    }

    #[test]
    fn sliding_friction_is_not_a_wall_and_bad_input_is_refused() {
        let truth = slot(0.0, 0.0, 0.0);
        let mut est = SlotLocaliser::new(LUGS, SlotLocaliserParams::default()).unwrap();
        // 100 N pressed, 30 N of sliding friction (μ 0.3): plane points, no wall.
        est.push(&sample(
            &truth,
            [0.1, 0.1],
            0.0,
            [30.0, 30.0],
            [100.0, 100.0],
        ));
        assert!(est.wall_points().is_empty());
        assert_eq!(est.plane_points().len(), 2);
        assert!(est.estimate().is_none());
        let mut bad = sample(&truth, [0.1, 0.1], 0.0, [0.0, 0.0], [100.0, 100.0]);
        bad.force.x = f64::NAN;
        assert_eq!(est.push(&bad), 0);
        assert_eq!(est.rejected(), 1);
        let p = SlotLocaliserParams {
            slot_width_m: 0.0,
            ..SlotLocaliserParams::default()
        };
        assert!(SlotLocaliser::new(LUGS, p).is_err());
        let mut same = LUGS;
        same[1].top_center_payload[2] = same[0].top_center_payload[2];
        assert!(SlotLocaliser::new(same, SlotLocaliserParams::default()).is_err());
    }
}
