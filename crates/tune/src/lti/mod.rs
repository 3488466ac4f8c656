//! Linear time-invariant systems: the small part of a control toolbox that Appendix A needs.
//!
//! No well-kept Rust crate covers transfer functions, state space, composition and
//! frequency-domain analysis together with f64 robustness for stiff mechanical models
//! (`control-sys` handles transfer functions but not balancing or the bandwidth/dominance
//! analyses used here), so the core is written here on top of nalgebra and tested against
//! closed forms:
//!
//! | file | what |
//! |---|---|
//! | `poly.rs` | [`Polynomial`] arithmetic and roots (balanced companion eigenvalues) |
//! | `eig.rs` | [`eigenvalues`] with Parlett–Reinsch balancing and an iteration cap |
//! | `tf.rs` | [`TransferFunction`]: response, poles/zeros, series/parallel/feedback |
//! | `ss.rs` | [`StateSpace`] (SISO): response, poles, composition, conversion to TF |
//! | `analysis.rs` | [`bandwidth`], [`dominant_poles`], [`bode`] |
//! | `discrete.rs` | [`zoh`], [`DiscreteSystem`], loop [`margins`] and [`critical_gain`] (continuous or sampled) |
//!
//! Frequencies are in rad/s unless a name says `_hz`.

pub mod analysis;
pub mod discrete;
pub mod eig;
pub mod poly;
pub mod ss;
pub mod tf;

pub use analysis::{
    bandwidth, bode, dominant_poles, second_order_bandwidth, to_values, BandwidthOptions, BodeData,
    ComplexValue, DominantKind, DominantOptions, DominantPoles, FrequencyGrid,
};
pub use discrete::{
    critical_gain, dominant_mode_hz, margins, zoh, DiscreteSystem, MarginOptions, Margins, OpenLoop,
};
pub use eig::eigenvalues;
pub use poly::Polynomial;
pub use ss::StateSpace;
pub use tf::TransferFunction;

use nalgebra::Complex;

use crate::error::TuneError;

/// A SISO system that can be evaluated on the imaginary axis.
pub trait FrequencyResponse {
    /// `G(jω)` for ω in rad/s.
    fn response(&self, omega: f64) -> Complex<f64>;
    /// `G(0)`; an error if there is a pole at the origin.
    fn dc_gain(&self) -> Result<f64, TuneError>;
}
