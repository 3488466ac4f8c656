//! Builders of the thesis's environment and payload geometries.
//!
//! The figures that held the dimensions (Figs. 8, 16, 47, 48 and Appendix F) are lost in the
//! text; every dimension here is a documented choice that reproduces every tolerance the text
//! states (Table 1, Table 5, sections 3.1, 4.2.4, 4.4.2, 4.4.5). Round inch values are used
//! where the thesis is silent (the hardware was American).
//!
//! # The mating frame (every environment builder)
//! Each environment solid is built in a *mating frame* placed in the world by the caller's
//! `pose_world` (world ← mating): origin on the mating surface at the slot/hole centre,
//! **+y = insertion direction** (into the material), **x = across the slot** (the tight
//! tolerance, payload X), **z = along the slot** (payload Z). Material is at `y ≥ 0`.
//! For the wing (payload below pushing up) +y is world up; for the Adept rail and hole (payload
//! above pushing down) +y is world down.
//!
//! # The payload frame (every payload builder)
//! Lugs and pegs point along payload **+Y** (thesis section 2.1.1: payload Y vertical, Z the
//! long axis, X horizontal across it), so a payload aligned for insertion has the *same*
//! orientation as the mating frame: `payload_pose = mating_pose · Translation(x, y, z)`.
//! `front` is +Z. Re-express in another payload frame (e.g. origin at the force sensor) with
//! [`PayloadGeometry::transformed`].

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::environment::{ConvexShape, Environment, SlidingMountParams, Solid};
use crate::error::{ensure, ensure_non_negative, ensure_positive, ConfigError};
use crate::payload::{BoxFaces, CylinderParts, PayloadGeometry, SamplingParams};

/// Extension of cuts beyond the block faces they open onto \[m\] (so that no cut face
/// coincides with a block face).
const CUT_EXTENSION_M: f64 = 0.01;

/// The flat underside of a wing (thesis 3.3.1 force impact, 3.3.2 spirals): a horizontal
/// plate, the payload below pushes up into it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlatWingParams {
    /// Extent across (mating x) \[m\], `> 0`; default 1.0 (chosen).
    pub chord_m: f64,
    /// Extent along (mating z) \[m\], `> 0`; default 2.0 (the "2 meter long simulated wing",
    /// section 3.1).
    pub length_m: f64,
    /// Thickness \[m\], `> 0`; default 0.1016 (4 in, chosen).
    pub thickness_m: f64,
}

impl Default for FlatWingParams {
    fn default() -> Self {
        Self {
            chord_m: 1.0,
            length_m: 2.0,
            thickness_m: 0.1016,
        }
    }
}

impl FlatWingParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.chord_m, "flat_wing.chord_m")?;
        ensure_positive(self.length_m, "flat_wing.length_m")?;
        ensure_positive(self.thickness_m, "flat_wing.thickness_m")
    }

    /// The plate (mating frame: underside at y = 0, material y ∈ [0, thickness]).
    pub fn build(&self, pose_world: Isometry3<f64>) -> Result<Solid, ConfigError> {
        self.validate()?;
        Ok(Solid::new(
            "flat-wing",
            ConvexShape::cuboid(
                0.5 * self.chord_m,
                0.5 * self.thickness_m,
                0.5 * self.length_m,
            ),
            Isometry3::translation(0.0, 0.5 * self.thickness_m, 0.0),
            pose_world,
        ))
    }
}

/// The 2 m wing with a slot along its length (thesis section 3.1, Fig. 16, Table 1).
///
/// One slot of uniform width runs the full length (the simulation had "no constraints in the
/// payload Z direction"); the two lugs get their different X clearances (3.61 mm front,
/// 4.74 mm rear) from different lug widths ([`LightPayloadParams`]). The optional rear
/// chamfer (Table 1, actual payload: 3.18 mm; simulation: 0 mm) is a 45° chamfer of both slot
/// lips over a z-interval around the rear lug's insertion point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SlottedWingParams {
    /// Extent across the slot \[m\], `> slot_width`; default 1.0 (chosen).
    pub chord_m: f64,
    /// Length along the slot \[m\], `> 0`; default 2.0 (section 3.1).
    pub length_m: f64,
    /// Thickness \[m\], `> slot_depth`; default 0.1016 (4 in, chosen).
    pub thickness_m: f64,
    /// Slot width \[m\], `> 0`; default 0.0508 (2 in, chosen; the lug widths are derived from it
    /// and the Table 1 clearances).
    pub slot_width_m: f64,
    /// Slot depth \[m\], `> 0`; default 0.0381 (1.5 in, chosen; less than the lug height so the
    /// lugs bottom out before the payload body reaches the wing).
    pub slot_depth_m: f64,
    /// 45° chamfer leg of the rear insertion point \[m\], `[0, slot_depth)`; default 0 (the
    /// simulation of Table 1 has none; the actual payload has 0.00318).
    pub rear_chamfer_m: f64,
    /// Centre (mating z) of the chamfered stretch \[m\]; default −0.68 (the rear lug when the
    /// payload centre is at z = 0, lugs 1.36 m apart).
    pub rear_chamfer_center_z_m: f64,
    /// Length of the chamfered stretch \[m\], `> 0`; default 0.19939 (= rear lug length 76.2 mm +
    /// the actual rear lug Z tolerance 123.19 mm of Table 1).
    pub rear_chamfer_length_m: f64,
}

impl Default for SlottedWingParams {
    fn default() -> Self {
        Self {
            chord_m: 1.0,
            length_m: 2.0,
            thickness_m: 0.1016,
            slot_width_m: 0.0508,
            slot_depth_m: 0.0381,
            rear_chamfer_m: 0.0,
            rear_chamfer_center_z_m: -0.68,
            rear_chamfer_length_m: 0.19939,
        }
    }
}

impl SlottedWingParams {
    /// Checks every field and their relations.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.chord_m, "slotted_wing.chord_m")?;
        ensure_positive(self.length_m, "slotted_wing.length_m")?;
        ensure_positive(self.thickness_m, "slotted_wing.thickness_m")?;
        ensure_positive(self.slot_width_m, "slotted_wing.slot_width_m")?;
        ensure_positive(self.slot_depth_m, "slotted_wing.slot_depth_m")?;
        ensure(
            self.slot_width_m + 2.0 * self.rear_chamfer_m < self.chord_m,
            "slotted_wing.slot_width_m",
            "slot (with chamfers) must be narrower than the chord",
        )?;
        ensure(
            self.slot_depth_m < self.thickness_m,
            "slotted_wing.slot_depth_m",
            "must be less than the thickness",
        )?;
        ensure_non_negative(self.rear_chamfer_m, "slotted_wing.rear_chamfer_m")?;
        ensure(
            self.rear_chamfer_m < self.slot_depth_m,
            "slotted_wing.rear_chamfer_m",
            "must be less than the slot depth",
        )?;
        ensure(
            self.rear_chamfer_center_z_m.is_finite(),
            "slotted_wing.rear_chamfer_center_z_m",
            "must be finite",
        )?;
        ensure_positive(
            self.rear_chamfer_length_m,
            "slotted_wing.rear_chamfer_length_m",
        )
    }

    /// The slotted wing (mating frame: underside y = 0, slot centred on x = 0 along z).
    pub fn build(&self, pose_world: Isometry3<f64>) -> Result<Solid, ConfigError> {
        self.validate()?;
        let e = CUT_EXTENSION_M;
        let mut s = Solid::new(
            "slotted-wing",
            ConvexShape::cuboid(
                0.5 * self.chord_m,
                0.5 * self.thickness_m,
                0.5 * self.length_m,
            ),
            Isometry3::translation(0.0, 0.5 * self.thickness_m, 0.0),
            pose_world,
        )
        .with_cut(
            ConvexShape::cuboid(
                0.5 * self.slot_width_m,
                0.5 * (self.slot_depth_m + e),
                0.5 * self.length_m + e,
            ),
            Isometry3::translation(0.0, 0.5 * (self.slot_depth_m - e), 0.0),
        );
        if self.rear_chamfer_m > 0.0 {
            s = add_lip_chamfers(
                s,
                self.slot_width_m,
                self.rear_chamfer_m,
                self.rear_chamfer_center_z_m,
                self.rear_chamfer_length_m,
            );
        }
        Ok(s)
    }
}

/// 45° chamfers (leg `leg`) of both lips of a slot of width `width` (lips at x = ±width/2,
/// y = 0) over z ∈ [zc − len/2, zc + len/2]: boxes rotated 45° about z, centred on the lips,
/// half side `leg/√2`, so that their intersection with the material is the chamfer triangle.
fn add_lip_chamfers(mut s: Solid, width: f64, leg: f64, zc: f64, len: f64) -> Solid {
    let h = leg / std::f64::consts::SQRT_2;
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_4);
    for sign in [-1.0, 1.0] {
        s = s.with_cut(
            ConvexShape::cuboid(h, h, 0.5 * len),
            Isometry3::from_parts(Translation3::new(sign * 0.5 * width, 0.0, zc), rot),
        );
    }
    s
}

/// The simplified two-lug light payload of the simulations (thesis section 3.1, Fig. 16).
///
/// Payload frame: origin on the body axis midway between the lugs (the thesis's payload frame
/// is at the payload's centre of mass height, section 2.1.1), +Y towards the lugs, +Z to the
/// front lug. The lug widths default to `slot 50.8 mm − clearance` with the Table 1 X
/// clearances: front 50.8 − 3.61 = 47.19 mm, rear 50.8 − 4.74 = 46.06 mm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightPayloadParams {
    /// Distance between lug centres \[m\], `> lug_length`; default 1.36 (Table 15, "1.36m b/w
    /// lugs").
    pub lug_spacing_m: f64,
    /// Front lug width (payload X) \[m\], `> 0`; default 0.04719 (Table 1: 3.61 mm clearance in
    /// the 50.8 mm slot).
    pub front_lug_width_m: f64,
    /// Rear lug width \[m\], `> 0`; default 0.04606 (Table 1: 4.74 mm clearance).
    pub rear_lug_width_m: f64,
    /// Lug length along Z \[m\], `> 0`; default 0.0762 (3 in, chosen).
    pub lug_length_m: f64,
    /// Lug height above the body \[m\], `> 0`; default 0.0762 (3 in, chosen: twice the slot
    /// depth, so the body stays 38 mm clear of the wing even at the 3° misalignments of
    /// section 3.3.4).
    pub lug_height_m: f64,
    /// Body (cylinder along Z) radius \[m\], `> 0`; default 0.1905 (15 in diameter, chosen).
    pub body_radius_m: f64,
    /// Body length \[m\], `> 0`; default 1.8 (chosen, shorter than the 2 m wing).
    pub body_length_m: f64,
    /// Whether the body's upper half carries sample points; default true.
    pub include_body: bool,
    /// Lug sampling; default 25.4 mm spacing, i.e. 3 × 4 × 4 samples (the top edge rows
    /// always lie inside the 38.1 mm slot once a lug has entered it, so the wall is felt at
    /// every insertion depth; halve it for finer contact at ~3× the cost).
    pub lug_sampling: SamplingParams,
    /// Body sampling; default 0.1 m spacing, 16 points per circle (upper half sampled).
    pub body_sampling: SamplingParams,
}

impl Default for LightPayloadParams {
    fn default() -> Self {
        Self {
            lug_spacing_m: 1.36,
            front_lug_width_m: 0.0508 - 0.00361,
            rear_lug_width_m: 0.0508 - 0.00474,
            lug_length_m: 0.0762,
            lug_height_m: 0.0762,
            body_radius_m: 0.1905,
            body_length_m: 1.8,
            include_body: true,
            lug_sampling: SamplingParams {
                max_spacing_m: 0.0254,
                circle_points: 16,
            },
            body_sampling: SamplingParams {
                max_spacing_m: 0.1,
                circle_points: 16,
            },
        }
    }
}

impl LightPayloadParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.front_lug_width_m, "light_payload.front_lug_width_m")?;
        ensure_positive(self.rear_lug_width_m, "light_payload.rear_lug_width_m")?;
        ensure_positive(self.lug_length_m, "light_payload.lug_length_m")?;
        ensure_positive(self.lug_height_m, "light_payload.lug_height_m")?;
        ensure_positive(self.body_radius_m, "light_payload.body_radius_m")?;
        ensure_positive(self.body_length_m, "light_payload.body_length_m")?;
        ensure(
            self.lug_spacing_m.is_finite() && self.lug_spacing_m > self.lug_length_m,
            "light_payload.lug_spacing_m",
            "must be finite and > lug_length_m",
        )?;
        self.lug_sampling.validate()?;
        self.body_sampling.validate()
    }

    /// Y of the lug tops in the payload frame \[m\].
    pub fn lug_top_y(&self) -> f64 {
        self.body_radius_m + self.lug_height_m
    }

    /// The payload geometry. Primitive 0 is the front lug, 1 the rear lug, 2 the body.
    pub fn build(&self) -> Result<PayloadGeometry, ConfigError> {
        self.validate()?;
        let mut g = PayloadGeometry::new();
        let y = self.body_radius_m + 0.5 * self.lug_height_m;
        for (label, w, z) in [
            (
                "front-lug",
                self.front_lug_width_m,
                0.5 * self.lug_spacing_m,
            ),
            ("rear-lug", self.rear_lug_width_m, -0.5 * self.lug_spacing_m),
        ] {
            g.add_box(
                label,
                Vector3::new(0.5 * w, 0.5 * self.lug_height_m, 0.5 * self.lug_length_m),
                Isometry3::translation(0.0, y, z),
                BoxFaces::ALL_BUT_NEG_Y,
                &self.lug_sampling,
            )?;
        }
        if self.include_body {
            add_body(
                &mut g,
                self.body_radius_m,
                self.body_length_m,
                &self.body_sampling,
            )?;
        }
        Ok(g)
    }
}

/// Body: a cylinder along payload Z whose upper half (+Y side) is sampled.
fn add_body(
    g: &mut PayloadGeometry,
    radius: f64,
    length: f64,
    sampling: &SamplingParams,
) -> Result<usize, ConfigError> {
    // Local cylinder axis y → payload z: rotation of +90° about x (local −z → payload +y,
    // so the arc [0, π] from +x through local −z is the payload's upper half).
    let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
    g.add_cylinder(
        "body",
        0.5 * length,
        radius,
        Isometry3::from_parts(Translation3::identity(), rot),
        CylinderParts {
            side: true,
            top: false,
            bottom: false,
            arc: Some([0.0, std::f64::consts::PI]),
        },
        sampling,
    )
}

/// The AdeptOne single peg and its chamfered hole (thesis sections 4.2.4, 4.4.5.1, Fig. 47).
///
/// "A hole with a 0.3mm clearance and 3mm 45° chamfer": the clearance is read as diametral
/// (hole Ø = peg Ø + 0.3 mm) and the chamfer as 3 mm legs (radially and axially) at 45°.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PegHoleParams {
    /// Peg diameter \[m\], `> 0`; default 0.0254 (1 in, chosen).
    pub peg_diameter_m: f64,
    /// Peg length from its root (payload frame origin) to its tip \[m\], `> 0`; default 0.04
    /// (chosen, longer than the hole depth).
    pub peg_length_m: f64,
    /// Diametral clearance \[m\], `> 0`; default 0.0003 (section 4.2.4 / 4.4.5.1).
    pub diametral_clearance_m: f64,
    /// 45° chamfer leg \[m\], `>= 0`; default 0.003 (section 4.4.5.1).
    pub chamfer_m: f64,
    /// Hole depth below the surface (bottom closed) \[m\], `> chamfer`; default 0.025 (chosen).
    pub hole_depth_m: f64,
    /// Half size of the square block around the hole \[m\], `> hole radius + chamfer`; default
    /// 0.05 (chosen).
    pub block_half_size_m: f64,
    /// Block thickness \[m\], `> hole_depth`; default 0.04 (chosen).
    pub block_thickness_m: f64,
    /// Peg sampling; default 5 mm spacing, 16 points per circle (the polygon error of 16
    /// points is below 4 µm against the 0.15 mm radial clearance).
    pub sampling: SamplingParams,
}

impl Default for PegHoleParams {
    fn default() -> Self {
        Self {
            peg_diameter_m: 0.0254,
            peg_length_m: 0.04,
            diametral_clearance_m: 0.0003,
            chamfer_m: 0.003,
            hole_depth_m: 0.025,
            block_half_size_m: 0.05,
            block_thickness_m: 0.04,
            sampling: SamplingParams {
                max_spacing_m: 0.005,
                circle_points: 16,
            },
        }
    }
}

impl PegHoleParams {
    /// Hole radius \[m\].
    pub fn hole_radius_m(&self) -> f64 {
        0.5 * (self.peg_diameter_m + self.diametral_clearance_m)
    }

    /// Checks every field and their relations.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.peg_diameter_m, "peg_hole.peg_diameter_m")?;
        ensure_positive(self.peg_length_m, "peg_hole.peg_length_m")?;
        ensure_positive(self.diametral_clearance_m, "peg_hole.diametral_clearance_m")?;
        ensure_non_negative(self.chamfer_m, "peg_hole.chamfer_m")?;
        ensure(
            self.hole_depth_m.is_finite() && self.hole_depth_m > self.chamfer_m,
            "peg_hole.hole_depth_m",
            "must be finite and > chamfer_m",
        )?;
        ensure(
            self.block_half_size_m.is_finite()
                && self.block_half_size_m > self.hole_radius_m() + self.chamfer_m,
            "peg_hole.block_half_size_m",
            "must exceed hole radius + chamfer",
        )?;
        ensure(
            self.block_thickness_m.is_finite() && self.block_thickness_m > self.hole_depth_m,
            "peg_hole.block_thickness_m",
            "must exceed hole_depth_m",
        )?;
        self.sampling.validate()
    }

    /// The block with the chamfered hole (mating frame: surface y = 0, hole axis = y).
    pub fn build_hole(&self, pose_world: Isometry3<f64>) -> Result<Solid, ConfigError> {
        self.validate()?;
        let e = CUT_EXTENSION_M;
        let r = self.hole_radius_m();
        let mut s = Solid::new(
            "chamfered-hole",
            ConvexShape::cuboid(
                self.block_half_size_m,
                0.5 * self.block_thickness_m,
                self.block_half_size_m,
            ),
            Isometry3::translation(0.0, 0.5 * self.block_thickness_m, 0.0),
            pose_world,
        )
        .with_cut(
            ConvexShape::cylinder(0.5 * (self.hole_depth_m + e), r),
            Isometry3::translation(0.0, 0.5 * (self.hole_depth_m - e), 0.0),
        );
        if self.chamfer_m > 0.0 {
            // 45° cone, apex (radius 0) at y = chamfer + r, base at y = −e (radius r + chamfer
            // + e): its radius at y = chamfer is r, at y = 0 it is r + chamfer.
            let apex = self.chamfer_m + r;
            s = s.with_cut(
                ConvexShape::cone(0.5 * (apex + e), apex + e),
                Isometry3::translation(0.0, 0.5 * (apex - e), 0.0),
            );
        }
        Ok(s)
    }

    /// The peg (payload frame: root at the origin, tip at `y = peg_length`).
    pub fn build_peg(&self) -> Result<PayloadGeometry, ConfigError> {
        self.validate()?;
        let mut g = PayloadGeometry::new();
        g.add_cylinder(
            "peg",
            0.5 * self.peg_length_m,
            0.5 * self.peg_diameter_m,
            Isometry3::translation(0.0, 0.5 * self.peg_length_m, 0.0),
            CylinderParts {
                side: true,
                top: true,
                bottom: false,
                arc: None,
            },
            &self.sampling,
        )?;
        Ok(g)
    }
}

/// The AdeptOne two-lug mock-up and its rail (thesis section 4.2.4, Table 5, Fig. 48, 71).
///
/// Table 5 (laboratory): X clearance 1.36 mm at each lug (the text says 1.28 mm; the table is
/// used), Z tolerance 10.64 mm front and 34.59 mm rear, 2.0 mm chamfer (X) at the rear
/// insertion point. The rail is a bar with two rectangular pockets ("a slotted rail with two
/// holes"): pocket X width = lug width + 1.36 mm, pocket Z length = lug length + Z tolerance,
/// the rear pocket's two X-facing lips chamfered 2 mm × 45°. Pockets are placed so that both
/// lugs reach the front walls of their pockets together ("fully forward", Fig. 71 step 6) when
/// the payload frame coincides with the mating frame shifted by `−lug_top_y` along y; the Z
/// tolerance is the forward travel of section 4.4.5.1 step 4.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TwoLugRailParams {
    /// Lug centre distance \[m\]; default 0.68 (half of 1.36 m: a "half-scale mockup").
    pub lug_spacing_m: f64,
    /// Lug width (X) \[m\]; default 0.02404 (pocket 25.4 mm − 1.36 mm).
    pub lug_width_m: f64,
    /// Lug length (Z) \[m\]; default 0.0254 (chosen).
    pub lug_length_m: f64,
    /// Lug height below the body \[m\]; default 0.0254 (chosen, > pocket depth).
    pub lug_height_m: f64,
    /// Body (cylinder along Z) radius \[m\]; default 0.0254 (chosen).
    pub body_radius_m: f64,
    /// Body length \[m\]; default 0.76 (chosen).
    pub body_length_m: f64,
    /// X clearance of each lug in its pocket \[m\], `> 0`; default 0.00136 (Table 5).
    pub x_clearance_m: f64,
    /// Z tolerance of the front pocket \[m\], `> 0`; default 0.01064 (Table 5).
    pub front_z_tolerance_m: f64,
    /// Z tolerance of the rear pocket \[m\], `> 0`; default 0.03459 (Table 5).
    pub rear_z_tolerance_m: f64,
    /// Rear chamfer leg (45°) \[m\], `>= 0`; default 0.002 (Table 5).
    pub rear_chamfer_m: f64,
    /// Pocket depth \[m\], `(chamfer, lug_height)`; default 0.01905 (0.75 in, chosen).
    pub pocket_depth_m: f64,
    /// Rail width (X) \[m\]; default 0.0762 (chosen).
    pub rail_width_m: f64,
    /// Rail height \[m\], `> pocket_depth`; default 0.0381 (chosen).
    pub rail_height_m: f64,
    /// Rail length (Z) \[m\]; default 0.88 (chosen).
    pub rail_length_m: f64,
    /// Lug sampling; default 4 mm spacing.
    pub lug_sampling: SamplingParams,
    /// Whether the body carries sample points (lower half); default true.
    pub include_body: bool,
}

impl Default for TwoLugRailParams {
    fn default() -> Self {
        Self {
            lug_spacing_m: 0.68,
            lug_width_m: 0.0254 - 0.00136,
            lug_length_m: 0.0254,
            lug_height_m: 0.0254,
            body_radius_m: 0.0254,
            body_length_m: 0.76,
            x_clearance_m: 0.00136,
            front_z_tolerance_m: 0.01064,
            rear_z_tolerance_m: 0.03459,
            rear_chamfer_m: 0.002,
            pocket_depth_m: 0.01905,
            rail_width_m: 0.0762,
            rail_height_m: 0.0381,
            rail_length_m: 0.88,
            lug_sampling: SamplingParams {
                max_spacing_m: 0.004,
                circle_points: 16,
            },
            include_body: true,
        }
    }
}

impl TwoLugRailParams {
    /// Checks every field and their relations.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (x, n) in [
            (self.lug_width_m, "two_lug.lug_width_m"),
            (self.lug_length_m, "two_lug.lug_length_m"),
            (self.lug_height_m, "two_lug.lug_height_m"),
            (self.body_radius_m, "two_lug.body_radius_m"),
            (self.body_length_m, "two_lug.body_length_m"),
            (self.x_clearance_m, "two_lug.x_clearance_m"),
            (self.front_z_tolerance_m, "two_lug.front_z_tolerance_m"),
            (self.rear_z_tolerance_m, "two_lug.rear_z_tolerance_m"),
            (self.pocket_depth_m, "two_lug.pocket_depth_m"),
            (self.rail_width_m, "two_lug.rail_width_m"),
            (self.rail_height_m, "two_lug.rail_height_m"),
            (self.rail_length_m, "two_lug.rail_length_m"),
        ] {
            ensure_positive(x, n)?;
        }
        ensure_non_negative(self.rear_chamfer_m, "two_lug.rear_chamfer_m")?;
        ensure(
            self.lug_spacing_m.is_finite()
                && self.lug_spacing_m > self.lug_length_m + self.rear_z_tolerance_m,
            "two_lug.lug_spacing_m",
            "pockets would overlap",
        )?;
        ensure(
            self.pocket_depth_m > self.rear_chamfer_m && self.pocket_depth_m < self.lug_height_m,
            "two_lug.pocket_depth_m",
            "must be in (rear_chamfer, lug_height)",
        )?;
        ensure(
            self.rail_height_m > self.pocket_depth_m,
            "two_lug.rail_height_m",
            "must exceed pocket depth",
        )?;
        ensure(
            self.rail_width_m > self.pocket_width_m() + 2.0 * self.rear_chamfer_m,
            "two_lug.rail_width_m",
            "must exceed pocket width + chamfers",
        )?;
        ensure(
            self.rail_length_m > self.lug_spacing_m + self.lug_length_m + self.rear_z_tolerance_m,
            "two_lug.rail_length_m",
            "too short for the pockets",
        )?;
        self.lug_sampling.validate()
    }

    /// Pocket X width \[m\].
    pub fn pocket_width_m(&self) -> f64 {
        self.lug_width_m + self.x_clearance_m
    }

    /// Y of the lug tips in the payload frame \[m\].
    pub fn lug_top_y(&self) -> f64 {
        self.body_radius_m + self.lug_height_m
    }

    /// The rail (mating frame: top surface y = 0, pockets centred on x = 0).
    pub fn build_rail(&self, pose_world: Isometry3<f64>) -> Result<Solid, ConfigError> {
        self.validate()?;
        let e = CUT_EXTENSION_M;
        let mut s = Solid::new(
            "two-lug-rail",
            ConvexShape::cuboid(
                0.5 * self.rail_width_m,
                0.5 * self.rail_height_m,
                0.5 * self.rail_length_m,
            ),
            Isometry3::translation(0.0, 0.5 * self.rail_height_m, 0.0),
            pose_world,
        );
        let half = 0.5 * self.lug_spacing_m;
        for (z_lug, tol, chamfer) in [
            (half, self.front_z_tolerance_m, 0.0),
            (-half, self.rear_z_tolerance_m, self.rear_chamfer_m),
        ] {
            let len = self.lug_length_m + tol;
            let front_wall = z_lug + 0.5 * self.lug_length_m;
            let zc = front_wall - 0.5 * len;
            s = s.with_cut(
                ConvexShape::cuboid(
                    0.5 * self.pocket_width_m(),
                    0.5 * (self.pocket_depth_m + e),
                    0.5 * len,
                ),
                Isometry3::translation(0.0, 0.5 * (self.pocket_depth_m - e), zc),
            );
            if chamfer > 0.0 {
                s = add_lip_chamfers(s, self.pocket_width_m(), chamfer, zc, len);
            }
        }
        Ok(s)
    }

    /// The mock-up (payload frame: body axis at the origin, lugs along +Y, front lug at +Z).
    /// Primitive 0 front lug, 1 rear lug, 2 body.
    pub fn build_payload(&self) -> Result<PayloadGeometry, ConfigError> {
        self.validate()?;
        let mut g = PayloadGeometry::new();
        let y = self.body_radius_m + 0.5 * self.lug_height_m;
        for (label, z) in [
            ("front-lug", 0.5 * self.lug_spacing_m),
            ("rear-lug", -0.5 * self.lug_spacing_m),
        ] {
            g.add_box(
                label,
                Vector3::new(
                    0.5 * self.lug_width_m,
                    0.5 * self.lug_height_m,
                    0.5 * self.lug_length_m,
                ),
                Isometry3::translation(0.0, y, z),
                BoxFaces::ALL_BUT_NEG_Y,
                &self.lug_sampling,
            )?;
        }
        if self.include_body {
            add_body(
                &mut g,
                self.body_radius_m,
                self.body_length_m,
                &SamplingParams {
                    max_spacing_m: 0.05,
                    circle_points: 16,
                },
            )?;
        }
        Ok(g)
    }
}

/// Rigid wall with a concave corner (thesis section 4.4.5.2, Fig. 68-69).
///
/// Frame (world ← corner via `pose_world`): the corner edge is the local z axis; wall A's face
/// is the plane x = 0 (material x ∈ [0, t], y ∈ [−length_a, t]); wall B's face is y = 0
/// (material y ∈ [0, t], x ∈ [−length_b, t]); free space is x < 0, y < 0; both walls span
/// z ∈ [−height/2, height/2].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CornerWallParams {
    /// Wall thickness \[m\], `> 0`; default 0.05 (chosen).
    pub thickness_m: f64,
    /// Wall height \[m\], `> 0`; default 0.2 (chosen).
    pub height_m: f64,
    /// Length of wall A along −y from the corner \[m\], `> 0`; default 0.4 (chosen; Fig. 69
    /// spans about 0.25 m of travel).
    pub length_a_m: f64,
    /// Length of wall B along −x \[m\], `> 0`; default 0.4 (chosen).
    pub length_b_m: f64,
}

impl Default for CornerWallParams {
    fn default() -> Self {
        Self {
            thickness_m: 0.05,
            height_m: 0.2,
            length_a_m: 0.4,
            length_b_m: 0.4,
        }
    }
}

impl CornerWallParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.thickness_m, "corner.thickness_m")?;
        ensure_positive(self.height_m, "corner.height_m")?;
        ensure_positive(self.length_a_m, "corner.length_a_m")?;
        ensure_positive(self.length_b_m, "corner.length_b_m")
    }

    /// The two walls as an environment of two solids.
    pub fn build(&self, pose_world: Isometry3<f64>) -> Result<Environment, ConfigError> {
        self.validate()?;
        let t = self.thickness_m;
        let h = 0.5 * self.height_m;
        let a = Solid::new(
            "corner-wall-a",
            ConvexShape::cuboid(0.5 * t, 0.5 * (self.length_a_m + t), h),
            Isometry3::translation(0.5 * t, 0.5 * (t - self.length_a_m), 0.0),
            pose_world,
        );
        let b = Solid::new(
            "corner-wall-b",
            ConvexShape::cuboid(0.5 * (self.length_b_m + t), 0.5 * t, h),
            Isometry3::translation(0.5 * (t - self.length_b_m), 0.5 * t, 0.0),
            pose_world,
        );
        Ok(Environment::new().with(a).with(b))
    }
}

/// A rigid wall on a mount that yields above ~100 N (thesis section 4.4.2: the 100 N contact
/// force "was sufficient to slightly tip the workpiece that the rigid body is mounted to").
///
/// Frame: the wall face is the plane x = 0 of `pose_world`, material x ∈ [0, thickness]; the
/// mount axis is set to the pose's +x (the push direction) whatever `mount.axis_world` says.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TippingWallParams {
    /// Thickness \[m\], `> 0`; default 0.05 (chosen).
    pub thickness_m: f64,
    /// Width along y \[m\], `> 0`; default 0.3 (chosen).
    pub width_m: f64,
    /// Height along z \[m\], `> 0`; default 0.2 (chosen).
    pub height_m: f64,
    /// The yielding mount (see [`SlidingMountParams`]).
    pub mount: SlidingMountParams,
}

impl Default for TippingWallParams {
    fn default() -> Self {
        Self {
            thickness_m: 0.05,
            width_m: 0.3,
            height_m: 0.2,
            mount: SlidingMountParams::default(),
        }
    }
}

impl TippingWallParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure_positive(self.thickness_m, "tipping_wall.thickness_m")?;
        ensure_positive(self.width_m, "tipping_wall.width_m")?;
        ensure_positive(self.height_m, "tipping_wall.height_m")?;
        self.mount.validate()
    }

    /// The mounted wall.
    pub fn build(&self, pose_world: Isometry3<f64>) -> Result<Solid, ConfigError> {
        self.validate()?;
        let axis = pose_world.rotation * Vector3::x();
        let mount = SlidingMountParams {
            axis_world: [axis.x, axis.y, axis.z],
            ..self.mount
        };
        Ok(Solid::new(
            "tipping-wall",
            ConvexShape::cuboid(
                0.5 * self.thickness_m,
                0.5 * self.width_m,
                0.5 * self.height_m,
            ),
            Isometry3::translation(0.5 * self.thickness_m, 0.0, 0.0),
            pose_world,
        )
        .with_mount(mount))
    }
}
