//! The blade as a part of the rotor (docs/rotor-model.md §3-5, docs/elastic-blade.md §6-9):
//! what every blade model receives ([`BladeIn`]: its azimuth, the pitch controls, the
//! free stream, the induced inflow at its stations and its slice of the column) and
//! returns ([`BladeOut`]: its rates, the disk-normal element forces that force the wake,
//! and its share of the five hub loads). A blade sees neither the rotor nor the wake:
//! the rotor's blade loop fills a `BladeIn` from the column and the inflow model, and sums
//! the `BladeOut`s. The rigid flap-lag blade (`rigid.rs`) and the elastic
//! flap-lag-torsion blade (`elastic.rs`) implement [`Blade`]; both call the same section
//! aerodynamics ([`SectionAero`], `aero.rs`) at the same stations ([`BladeStations`]).
//!
//! Everything is written once over [`Real`], so one blade serves the value right-hand
//! side (`f64`) and the tangent one (a `Dual`), with the same operations in the same
//! order.

use super::airfoil::Airfoil;
use super::body::{BodyOut, HubMotion};
use super::Aerodynamics;
use floquet_shared::dual::Real;

/// What the rotor hands one blade. `D` is `f64`, or a `Dual` for the tangent
/// right-hand side.
pub(crate) struct BladeIn<'a, D = f64> {
    /// q − 1: which blade (dissimilar blades differ in their structure).
    pub index: usize,
    /// (sin ψ_q, cos ψ_q) of the blade's azimuth.
    pub azimuth: (f64, f64),
    /// The pitch controls (θ0, θ1c, θ1s).
    pub pitch: (D, D, D),
    /// The free stream through the disk, λ_f = μ tan α_s.
    pub lambda_f: D,
    /// The free stream in the disk plane, μ.
    pub advance_ratio: f64,
    /// The induced inflow λ_i at each station (undeformed position, rotor-model §6.1).
    pub inflow: &'a [D],
    /// The blade's states (its slice of the column).
    pub x: &'a [D],
    /// The hub's motion, on a moving support (docs/rotor-body.md).
    pub hub: Option<&'a HubMotion<D>>,
}

/// What one blade returns: its rates, the disk-normal element forces w_k F_Z that force
/// the wake, and its contribution to the five rotor loads (C_T, C_H, C_Y, C_l, C_m).
pub(crate) struct BladeOut<'a, D = f64> {
    pub dx: &'a mut [D],
    pub fz: &'a mut [D],
    pub loads: &'a mut [D; 5],
    /// On a moving support: the blade's hub loads and how they and its accelerations
    /// depend on the body's accelerations (its rates in `dx` are those at b̈ = 0).
    pub body: Option<BodyOut<'a, D>>,
}

/// A blade model: its equations of motion from its inputs.
pub(crate) trait Blade {
    /// The blade's right-hand side, in `f64` or with directional derivatives.
    fn rates<D: Real>(&self, input: BladeIn<'_, D>, out: BladeOut<'_, D>);
}

/// The blade's aerodynamic stations: Gauss or midpoint points of the span beyond the
/// hinge (rotor-model §5).
#[derive(Clone, Debug)]
pub(crate) struct BladeStations {
    /// Station radius r_k (from the rotor axis).
    pub radius: Vec<f64>,
    /// Distance from the hinge ρ_k = r_k − e.
    pub from_hinge: Vec<f64>,
    /// Quadrature weight w_k.
    pub weight: Vec<f64>,
    /// (sin 2τ_k, cos 2τ_k) of each station's twist τ_k = θ_tw (r_k − 0.75).
    pub twice_twist: Vec<(f64, f64)>,
}

/// The section aerodynamics every station of a blade calls (rotor-model §4).
#[derive(Clone, Debug)]
pub(crate) struct SectionAero {
    pub model: Aerodynamics,
    /// a, the lift-curve slope per radian.
    pub lift_slope: f64,
    /// C_d0, the profile drag of the linear models.
    pub profile_drag: f64,
    pub airfoil: Airfoil,
    /// 1 / b̂: ONERA's reduced frequency is ω = U/b̂.
    pub inv_semichord: f64,
}

impl SectionAero {
    /// Whether the section carries the five ONERA states per station.
    pub fn onera(&self) -> bool {
        self.model == Aerodynamics::Onera
    }
}

/// What both blade models share: the section aerodynamics, the stations, and the blade's
/// aerodynamic scales.
#[derive(Clone, Debug)]
pub(crate) struct BladeAero {
    pub section: SectionAero,
    pub stations: BladeStations,
    /// θ_tw, the linear twist per radius.
    pub twist: f64,
    /// γ, the Lock number.
    pub lock_number: f64,
    /// σ/Q, one blade's share of the solidity (its loads in rotor coefficients).
    pub solidity_share: f64,
}
