//! Payload contact geometry: primitives fixed in the payload frame, sampled into contact points.
//!
//! # Why sample points (and not parry's shape–shape `contact`)
//! parry's `query::contact` returns **one** deepest point per shape pair. For a lug face lying
//! on a slot wall or a payload pressed flat on a wing that single point jumps between corners
//! from step to step: no stable contact torque (which the thesis's payload levelling and
//! yaw-alignment rely on, sections 3.3.1 and 3.3.4) and no stable identity on which to keep a
//! friction anchor. It also needs the concave slot/hole split into convex pieces, and for
//! penetrating support-map pairs (cylinder–box, cone–…) it runs EPA, which allocates
//! (`EPA::new()` builds `Vec`s and a `BinaryHeap` in parry 0.17). Instead each payload
//! primitive is covered with fixed sample points (faces, edges and corners of boxes, rings of
//! cylinders, the centre of spheres with their radius) and each point is tested against the
//! environment's exact signed distance ([`crate::environment`]). This gives a multi-point
//! manifold with persistent per-point identities (so friction anchors persist), exact
//! concave geometry, mm-clearance accuracy set by the sampling, and an allocation-free query.
//!
//! Limitation (documented, accepted): an environment *convex edge* pressing into the middle of
//! a payload face between sample points is felt only through the neighbouring samples. For the
//! slot/hole geometries this is benign because the lip of a slot or hole is always straddled
//! by samples that push on the adjacent wall; choose the spacing below the smallest feature
//! that must be resolved.
//!
//! Stiffness is **per sample point** (weight 1 by default): a face of `n` points pressed flat
//! is `n` times as stiff as one point. [`crate::contact::ContactOutput::normal_stiffness_n_per_m`]
//! reports the total over the active points.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{ensure, ensure_positive, ConfigError};

/// Which faces of a box carry sample points (bit set).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct BoxFaces(pub u8);

impl BoxFaces {
    /// Face with outward normal +x.
    pub const POS_X: u8 = 1;
    /// −x.
    pub const NEG_X: u8 = 2;
    /// +y.
    pub const POS_Y: u8 = 4;
    /// −y.
    pub const NEG_Y: u8 = 8;
    /// +z.
    pub const POS_Z: u8 = 16;
    /// −z.
    pub const NEG_Z: u8 = 32;
    /// All six faces.
    pub const ALL: BoxFaces = BoxFaces(63);
    /// All but −y (a lug standing on the payload body on its −y face).
    pub const ALL_BUT_NEG_Y: BoxFaces = BoxFaces(63 & !8);

    fn has(&self, bit: u8) -> bool {
        self.0 & bit != 0
    }
}

/// Which parts of a cylinder (axis local `y`) carry sample points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CylinderParts {
    /// Lateral surface.
    pub side: bool,
    /// Cap at `+half_height`.
    pub top: bool,
    /// Cap at `−half_height`.
    pub bottom: bool,
    /// Only the part of the lateral surface whose angle lies in `[from, to]` \[rad\] is
    /// sampled; the angle is a right-handed rotation about local `+y` starting at `+x`
    /// (so `π/2` is `−z`). `None` = whole circumference.
    pub arc: Option<[f64; 2]>,
}

impl Default for CylinderParts {
    fn default() -> Self {
        Self {
            side: true,
            top: true,
            bottom: true,
            arc: None,
        }
    }
}

/// Sampling density.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingParams {
    /// Largest distance between neighbouring samples along an edge or face grid \[m\], `> 0`;
    /// default 0.0127 (half an inch).
    pub max_spacing_m: f64,
    /// Points per full circle on cylinders, `>= 6`; default 16 (the chord midpoint then lies
    /// `r(1 − cos(π/16)) = 1.9 %·r` inside the true circle).
    pub circle_points: usize,
}

impl Default for SamplingParams {
    fn default() -> Self {
        Self {
            max_spacing_m: 0.0127,
            circle_points: 16,
        }
    }
}

impl SamplingParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.max_spacing_m, "sampling.max_spacing_m")?;
        ensure(
            self.circle_points >= 6 && self.circle_points <= 4096,
            "sampling.circle_points",
            "must be in 6..=4096",
        )
    }
}

/// A payload primitive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PrimitiveShape {
    /// Box with half extents \[m\].
    Box {
        /// Half extents.
        half_extents: Vector3<f64>,
        /// Sampled faces.
        faces: BoxFaces,
    },
    /// Cylinder along local `y`.
    Cylinder {
        /// Half height \[m\].
        half_height: f64,
        /// Radius \[m\].
        radius: f64,
        /// Sampled parts.
        parts: CylinderParts,
    },
    /// Sphere: one sample at the centre carrying the radius (exact sphere contact).
    Sphere {
        /// Radius \[m\].
        radius: f64,
    },
}

/// One primitive posed in the payload frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadPrimitive {
    /// Name index for plots (free use).
    pub label: &'static str,
    /// The shape.
    pub shape: PrimitiveShape,
    /// Pose payload ← primitive.
    pub pose: Isometry3<f64>,
}

/// A contact sample point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplePoint {
    /// Position in the payload frame \[m\] (centre for spheres).
    pub position_payload: Point3<f64>,
    /// Radius \[m\] (0 for surface points).
    pub radius: f64,
    /// Stiffness/damping weight (dimensionless, > 0); 1 by default.
    pub weight: f64,
    /// Index of the primitive this point belongs to.
    pub primitive: u16,
}

/// The payload's contact geometry: primitives and their sample points (built once).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PayloadGeometry {
    primitives: Vec<PayloadPrimitive>,
    points: Vec<SamplePoint>,
    /// `[start, end)` of each primitive's points.
    ranges: Vec<(u32, u32)>,
    /// Bounding box of each primitive's samples (centre and half extents, payload frame,
    /// inflated by the sample radii).
    bounds: Vec<(Point3<f64>, Vector3<f64>)>,
}

impl PayloadGeometry {
    /// Empty geometry.
    pub fn new() -> Self {
        Self::default()
    }

    /// The primitives.
    pub fn primitives(&self) -> &[PayloadPrimitive] {
        &self.primitives
    }

    /// All sample points (grouped by primitive).
    pub fn points(&self) -> &[SamplePoint] {
        &self.points
    }

    /// Point index range of primitive `i`.
    pub fn range(&self, i: usize) -> Option<(usize, usize)> {
        self.ranges.get(i).map(|&(a, b)| (a as usize, b as usize))
    }

    /// Bounding sphere of primitive `i`'s samples (centre in the payload frame, radius).
    pub fn bound(&self, i: usize) -> Option<(Point3<f64>, f64)> {
        self.bounds.get(i).map(|(c, h)| (*c, h.norm()))
    }

    /// Axis-aligned (payload frame) bounding box of primitive `i`'s samples: centre and half
    /// extents, inflated by the sample radii.
    pub fn bound_box(&self, i: usize) -> Option<(Point3<f64>, Vector3<f64>)> {
        self.bounds.get(i).copied()
    }

    fn recompute_bounds(&mut self) {
        self.bounds.clear();
        for &(a, b) in &self.ranges {
            let pts = &self.points[a as usize..b as usize];
            let mut lo = Vector3::repeat(f64::INFINITY);
            let mut hi = Vector3::repeat(f64::NEG_INFINITY);
            for p in pts {
                let r = Vector3::repeat(p.radius);
                lo = lo.inf(&(p.position_payload.coords - r));
                hi = hi.sup(&(p.position_payload.coords + r));
            }
            if pts.is_empty() {
                lo = Vector3::zeros();
                hi = Vector3::zeros();
            }
            self.bounds
                .push((Point3::from(0.5 * (lo + hi)), 0.5 * (hi - lo)));
        }
    }

    /// Adds a box primitive sampled on `faces`.
    pub fn add_box(
        &mut self,
        label: &'static str,
        half_extents: Vector3<f64>,
        pose: Isometry3<f64>,
        faces: BoxFaces,
        sampling: &SamplingParams,
    ) -> Result<usize, ConfigError> {
        sampling.validate()?;
        ensure(
            half_extents.iter().all(|x| x.is_finite() && *x > 0.0),
            "payload.box.half_extents",
            "must be finite and > 0",
        )?;
        let mut pts: Vec<Point3<f64>> = Vec::new();
        let h = half_extents;
        let n = |len: f64| ((len / sampling.max_spacing_m - 1e-9).ceil() as usize).max(1);
        let grid = |a: f64, na: usize, i: usize| -a + 2.0 * a * i as f64 / na as f64;
        for axis in 0..3 {
            for (sign, bit) in [(1.0, [1u8, 4, 16][axis]), (-1.0, [2u8, 8, 32][axis])] {
                if !faces.has(bit) {
                    continue;
                }
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                let (nu, nv) = (n(2.0 * h[u]), n(2.0 * h[v]));
                for i in 0..=nu {
                    for j in 0..=nv {
                        let mut p = Vector3::zeros();
                        p[axis] = sign * h[axis];
                        p[u] = grid(h[u], nu, i);
                        p[v] = grid(h[v], nv, j);
                        pts.push(Point3::from(p));
                    }
                }
            }
        }
        self.push_primitive(
            label,
            PrimitiveShape::Box {
                half_extents,
                faces,
            },
            pose,
            &pts,
            0.0,
        )
    }

    /// Adds a cylinder (axis local `y`) sampled on `parts`.
    pub fn add_cylinder(
        &mut self,
        label: &'static str,
        half_height: f64,
        radius: f64,
        pose: Isometry3<f64>,
        parts: CylinderParts,
        sampling: &SamplingParams,
    ) -> Result<usize, ConfigError> {
        sampling.validate()?;
        ensure_positive(half_height, "payload.cylinder.half_height")?;
        ensure_positive(radius, "payload.cylinder.radius")?;
        let mut pts = Vec::new();
        let m = sampling.circle_points;
        let tau = 2.0 * std::f64::consts::PI;
        let in_arc = |a: f64| match parts.arc {
            None => true,
            Some([from, to]) => {
                let x = (a - from).rem_euclid(tau);
                x <= (to - from).rem_euclid(tau) + 1e-12
            }
        };
        let ring = |pts: &mut Vec<Point3<f64>>, r: f64, y: f64, count: usize, arc: bool| {
            for k in 0..count {
                let a = tau * k as f64 / count as f64;
                if arc && !in_arc(a) {
                    continue;
                }
                // Angle measured about +y: x = r cos a, z = −r sin a.
                pts.push(Point3::new(r * a.cos(), y, -r * a.sin()));
            }
        };
        if parts.side {
            let ny = ((2.0 * half_height / sampling.max_spacing_m - 1e-9).ceil() as usize).max(1);
            for i in 0..=ny {
                let y = -half_height + 2.0 * half_height * i as f64 / ny as f64;
                ring(&mut pts, radius, y, m, true);
            }
        }
        for (enabled, y) in [(parts.top, half_height), (parts.bottom, -half_height)] {
            if !enabled {
                continue;
            }
            let nr = ((radius / sampling.max_spacing_m - 1e-9).ceil() as usize).max(1);
            pts.push(Point3::new(0.0, y, 0.0));
            for i in 1..=nr {
                let r = radius * i as f64 / nr as f64;
                let count = ((m as f64 * i as f64 / nr as f64).ceil() as usize).max(6);
                ring(&mut pts, r, y, count, false);
            }
        }
        self.push_primitive(
            label,
            PrimitiveShape::Cylinder {
                half_height,
                radius,
                parts,
            },
            pose,
            &pts,
            0.0,
        )
    }

    /// Adds a sphere (one sample at the centre with the radius: exact sphere contact).
    pub fn add_sphere(
        &mut self,
        label: &'static str,
        radius: f64,
        pose: Isometry3<f64>,
    ) -> Result<usize, ConfigError> {
        ensure_positive(radius, "payload.sphere.radius")?;
        self.push_primitive(
            label,
            PrimitiveShape::Sphere { radius },
            pose,
            &[Point3::origin()],
            radius,
        )
    }

    fn push_primitive(
        &mut self,
        label: &'static str,
        shape: PrimitiveShape,
        pose: Isometry3<f64>,
        local_points: &[Point3<f64>],
        radius: f64,
    ) -> Result<usize, ConfigError> {
        ensure(
            pose.translation.vector.iter().all(|x| x.is_finite())
                && pose.rotation.coords.iter().all(|x| x.is_finite()),
            "payload.primitive.pose",
            "must be finite",
        )?;
        if self.primitives.len() >= u16::MAX as usize {
            return Err(ConfigError::Capacity {
                what: "payload primitives",
                requested: self.primitives.len() + 1,
                capacity: u16::MAX as usize - 1,
            });
        }
        let idx = self.primitives.len();
        let start = self.points.len();
        // Deduplicate shared edge/corner samples (exact to 1e-12 m).
        let mut unique: Vec<Point3<f64>> = Vec::with_capacity(local_points.len());
        for p in local_points {
            if !unique.iter().any(|q| (q - p).norm() < 1e-12) {
                unique.push(*p);
            }
        }
        for p in &unique {
            self.points.push(SamplePoint {
                position_payload: pose * p,
                radius,
                weight: 1.0,
                primitive: idx as u16,
            });
        }
        let end = self.points.len();
        if end > u32::MAX as usize {
            return Err(ConfigError::Capacity {
                what: "payload sample points",
                requested: end,
                capacity: u32::MAX as usize,
            });
        }
        self.primitives
            .push(PayloadPrimitive { label, shape, pose });
        self.ranges.push((start as u32, end as u32));
        self.recompute_bounds();
        Ok(idx)
    }

    /// Sets the weight of every sample point of primitive `i` (e.g. `1/n` so that a face
    /// pressed flat has the stiffness of one point). `weight` must be finite and > 0.
    pub fn set_primitive_weight(&mut self, i: usize, weight: f64) -> Result<(), ConfigError> {
        ensure_positive(weight, "payload.weight")?;
        let (a, b) = self.range(i).ok_or(ConfigError::InvalidParameter {
            name: "payload.primitive",
            reason: format!("no primitive {i}"),
        })?;
        for p in &mut self.points[a..b] {
            p.weight = weight;
        }
        Ok(())
    }

    /// The same geometry expressed in another payload frame: `new_from_old` maps old payload
    /// coordinates into the new frame (e.g. to put the origin at the sensor).
    pub fn transformed(&self, new_from_old: &Isometry3<f64>) -> Self {
        let mut g = self.clone();
        for p in &mut g.primitives {
            p.pose = new_from_old * p.pose;
        }
        for s in &mut g.points {
            s.position_payload = new_from_old * s.position_payload;
        }
        g.recompute_bounds();
        g
    }

    /// Checks that there is at least one point and all points are finite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure(
            !self.points.is_empty(),
            "payload.points",
            "payload has no sample points",
        )?;
        ensure(
            self.points.iter().all(|p| {
                p.position_payload.iter().all(|x| x.is_finite())
                    && p.weight.is_finite()
                    && p.weight > 0.0
            }),
            "payload.points",
            "sample points must be finite with weight > 0",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_sampling_covers_faces_without_duplicates() {
        let mut g = PayloadGeometry::new();
        let s = SamplingParams {
            max_spacing_m: 0.5,
            circle_points: 16,
        };
        g.add_box(
            "b",
            Vector3::new(0.5, 0.5, 0.5),
            Isometry3::identity(),
            BoxFaces::ALL,
            &s,
        )
        .unwrap();
        // A cube with 2 intervals per edge: 3×3×3 lattice minus the centre = 26 points.
        assert_eq!(g.points().len(), 26);
        let mut g = PayloadGeometry::new();
        g.add_box(
            "b",
            Vector3::new(0.5, 0.5, 0.5),
            Isometry3::identity(),
            BoxFaces(BoxFaces::NEG_Y),
            &s,
        )
        .unwrap();
        assert_eq!(g.points().len(), 9);
        assert!(g.points().iter().all(|p| p.position_payload.y == -0.5));
    }

    #[test]
    fn cylinder_arc_sampling() {
        let mut g = PayloadGeometry::new();
        let s = SamplingParams {
            max_spacing_m: 1.0,
            circle_points: 8,
        };
        g.add_cylinder(
            "c",
            0.5,
            0.2,
            Isometry3::identity(),
            CylinderParts {
                side: true,
                top: false,
                bottom: false,
                arc: Some([0.0, std::f64::consts::PI]),
            },
            &s,
        )
        .unwrap();
        // 2 rings × 5 points (0, 45, 90, 135, 180 degrees); z <= 0 on all.
        assert_eq!(g.points().len(), 10);
        assert!(g.points().iter().all(|p| p.position_payload.z <= 1e-12));
    }
}
