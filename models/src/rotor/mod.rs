//! Isolated Q-bladed rotor: rigid flap-lag blades with root springs (spec §3), sectional
//! velocities with reversed flow (§4), ONERA dynamic stall or quasi-steady aerodynamics
//! (§5), Peters-He / Pitt-Peters / dynamic-uniform / frozen inflow (§6), hub loads and
//! propulsive trim (§7). The model is written down in docs/rotor-model.md (and the elastic
//! blade in docs/elastic-blade.md).
//!
//! In parts: the parameters and their ranges (`params`), the blade (`blade`: the interface
//! every blade model implements; `rigid`, `elastic`), the section aerodynamics (`aero`,
//! `airfoil`), the wake (`wake`, `gain_solve`), and here the assembly: the inflow models and
//! the blade loop that turns a column into the blades' inputs and sums their outputs.
//!
//! State layout (§2.1): blade-major — per blade β, β′, (ζ, ζ′,) then 5 ONERA states per
//! element — followed by the wake states. Controls c = [θ0, θ1c, θ1s, αs] (rad).

// The paper's lift slope is 6.28 per rad, a measured value, not 2π.
#![allow(clippy::approx_constant)]

mod aero;
pub mod airfoil;
mod blade;
pub mod body;
pub mod elastic;
pub mod gain_solve;
mod rigid;
pub mod wake;

use crate::{check, ParamError};
use airfoil::Airfoil;
use blade::{Blade, BladeAero, BladeIn, BladeOut, BladeStations, SectionAero};
use body::{BodyOut, BodyParams, HubMotion, HUB_COMPONENTS};
use elastic::{ElasticBlade, ElasticParams, ElasticRotorBlade};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use floquet_shared::columns::CHUNK_WIDTH;
use floquet_shared::dual::{Dual, Real};
use floquet_shared::permutation::BladeShift;
use floquet_shared::system::PeriodicSystem;
use gain_solve::GainSolver;
use rigid::{RigidBlade, RigidStructure};
use std::f64::consts::PI;
use wake::PetersHe;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BladeModel {
    /// Rigid flapping blade with a root spring.
    Flap,
    /// Rigid flap-lag blade with root springs.
    FlapLag,
    /// Elastic flap-lag-torsion hingeless blade (`elastic`, [`ElasticParams`]).
    Elastic,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aerodynamics {
    Onera,
    QsLinear,
    QsLinearPi,
    QsStatic,
    Classical,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inflow {
    PetersHe,
    PittPeters,
    DynamicUniform,
    Frozen,
}

/// Each choice's case-file name, the one home of the spellings the case loader accepts
/// and the reports print.
macro_rules! named_choices {
    ($($t:ident { $($v:ident => $n:literal),+ $(,)? })+) => {$(
        impl $t {
            /// Every choice, in the order the case format documents them.
            pub const ALL: &'static [$t] = &[$($t::$v),+];
            /// The case file's spelling (`rotor.…` key values).
            pub fn name(self) -> &'static str {
                match self { $($t::$v => $n),+ }
            }
        }
    )+};
}

named_choices! {
    BladeModel { Flap => "flap", FlapLag => "flap-lag", Elastic => "elastic" }
    Aerodynamics {
        Onera => "onera",
        QsLinear => "qs-linear",
        QsLinearPi => "qs-linear-pi",
        QsStatic => "qs-static",
        Classical => "classical",
    }
    Inflow {
        PetersHe => "peters-he",
        PittPeters => "pitt-peters",
        DynamicUniform => "dynamic-uniform",
        Frozen => "frozen",
    }
}

/// The Peters-He mean inflow λm (spec 6.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeanInflow {
    /// λm = √3 α₁⁰.
    Sqrt3,
    /// λm = (2/√3) [(Lᶜ)⁻¹ α]₀₁, which reproduces momentum theory in steady flow;
    /// L depends on X and X on λm, so it is solved by fixed-point iteration.
    Momentum,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kinematics {
    Exact,
    SmallAngle,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stations {
    Gauss,
    Midpoint,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TrimForm {
    Exact,
    SmallAngle,
}

/// What the shooting solves for (`[trim] mode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrimMode {
    /// The propulsive trim of §7: the controls are unknowns.
    Propulsive,
    /// Controls fixed at (θ0, θ1c, θ1s, αs) (rad): the periodic orbit only.
    Fixed([f64; 4]),
    /// The collective is the unknown, trimmed to the thrust coefficient `target`; the
    /// cyclics and the shaft tilt stay at `fixed` (a tail rotor; `fixed[0]` is the
    /// collective's start).
    Thrust { target: f64, fixed: [f64; 4] },
}

/// `[[blade_override]]`: one blade's own dampers and frequencies (dissimilar blades).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BladeOverride {
    /// 1-based; blade 1 is at azimuth ψ.
    pub index: usize,
    pub flap_damping: Option<f64>,
    pub lag_damping: Option<f64>,
    pub flap_frequency: Option<f64>,
    pub lag_frequency: Option<f64>,
}

/// Everything a rotor case sets (defaults: the paper's baseline and the spec's choices).
#[derive(Clone, Debug, PartialEq)]
pub struct RotorParams {
    pub blades: usize,
    pub elements: usize,
    pub stations: Stations,
    pub blade_model: BladeModel,
    pub aerodynamics: Aerodynamics,
    pub inflow: Inflow,
    pub wake_harmonics: usize,
    pub mean_inflow: MeanInflow,
    /// Frozen inflow: the constant λ_i, or None for momentum theory from C_w.
    pub frozen_inflow: Option<f64>,
    pub kinematics: Kinematics,
    pub hinge_offset: f64,
    pub advance_ratio: f64,
    pub weight_coefficient: f64,
    pub flat_plate_area: f64,
    pub lock_number: f64,
    pub flap_frequency: f64,
    pub lag_frequency: f64,
    pub solidity: f64,
    pub lift_slope: f64,
    pub profile_drag: f64,
    /// Linear twist θtw (rad), about r = 0.75.
    pub twist: f64,
    pub trim_form: TrimForm,
    pub trim_mode: TrimMode,
    /// η_β, η_ζ: the rigid blade's hinge dampers per I_b Ω.
    pub flap_damping: f64,
    pub lag_damping: f64,
    /// A moving support (docs/rotor-body.md); None = the fixed hub.
    pub body: Option<BodyParams>,
    /// The free stream's component through the disk beyond μ tan α_s (per ΩR, positive
    /// down through it): a rotorcraft's rotor on a shaft tilted in the body's X-Z plane
    /// (docs/rotorcraft.md §2); zero for an isolated rotor.
    pub axial_inflow: f64,
    /// Blades whose dampers or frequencies differ from `[blade]`'s.
    pub blade_overrides: Vec<BladeOverride>,
    /// The elastic blade (read with `blade_model = Elastic` only).
    pub elastic: ElasticParams,
    /// How the Peters-He gain systems are solved (not a case key: the two agree to
    /// round-off; `PerColumn` is the reference the tests compare with).
    pub wake_solve: WakeSolve,
}

/// The Peters-He gain solve y = L(X)⁻¹ α of a block of columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WakeSolve {
    /// One factorization per block at its first column's X, refined per column
    /// (`gain_solve`).
    Block,
    /// One factorization per column.
    PerColumn,
}

impl Default for RotorParams {
    fn default() -> Self {
        RotorParams {
            blades: 4,
            elements: 10,
            stations: Stations::Gauss,
            blade_model: BladeModel::FlapLag,
            aerodynamics: Aerodynamics::Onera,
            inflow: Inflow::PetersHe,
            wake_harmonics: 19,
            mean_inflow: MeanInflow::Sqrt3,
            frozen_inflow: None,
            kinematics: Kinematics::Exact,
            hinge_offset: 0.0,
            advance_ratio: 0.3,
            weight_coefficient: 0.00375,
            flat_plate_area: 0.01,
            lock_number: 5.0,
            flap_frequency: 1.15,
            lag_frequency: 1.14,
            solidity: 0.05,
            lift_slope: 6.28,
            profile_drag: 0.0079,
            twist: 0.0,
            trim_form: TrimForm::Exact,
            trim_mode: TrimMode::Propulsive,
            flap_damping: 0.0,
            lag_damping: 0.0,
            body: None,
            axial_inflow: 0.0,
            blade_overrides: Vec::new(),
            elastic: ElasticParams::default(),
            wake_solve: WakeSolve::Block,
        }
    }
}

/// Gauss-Legendre nodes and weights on [−1, 1] (Newton on Pₙ; exact to round-off).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, z);
            for k in 2..=n {
                let kf = k as f64;
                let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
                p0 = p1;
                p1 = p2;
            }
            let p = if n == 0 {
                1.0
            } else if n == 1 {
                z
            } else {
                p1
            };
            let pm1 = if n == 1 { 1.0 } else { p0 };
            dp = n as f64 * (z * p - pm1) / (z * z - 1.0);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

/// The rotor's blade model (every blade alike; one per rotor, so the size difference of
/// the variants does not matter).
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)]
enum RotorBlade {
    Rigid(RigidBlade),
    Elastic(ElasticRotorBlade),
}

impl RotorBlade {
    fn aero(&self) -> &BladeAero {
        match self {
            RotorBlade::Rigid(b) => &b.aero,
            RotorBlade::Elastic(b) => &b.aero,
        }
    }

    /// The elastic beam, for an elastic blade.
    fn elastic(&self) -> Option<&ElasticBlade> {
        match self {
            RotorBlade::Rigid(_) => None,
            RotorBlade::Elastic(b) => Some(&b.beam),
        }
    }

    #[inline(always)]
    fn rates<D: Real>(&self, input: BladeIn<'_, D>, out: BladeOut<'_, D>) {
        match self {
            RotorBlade::Rigid(b) => b.rates(input, out),
            RotorBlade::Elastic(b) => b.rates(input, out),
        }
    }
}

/// The rotor as a [`PeriodicSystem`].
#[derive(Clone, Debug)]
pub struct Rotor {
    params: RotorParams,
    /// The blade model, its stations and its section aerodynamics.
    blade: RotorBlade,
    /// States per blade and its parts: structural (`structural_states`) then 5 ONERA per
    /// element.
    blade_states: usize,
    structural_states: usize,
    /// √ of the elastic blade's vacuum stiffness per coordinate (mode identification).
    stiffness_weights: Vec<f64>,
    /// The inflow model's states after the blades' (Peters-He, Pitt-Peters: 3,
    /// dynamic uniform: 1, frozen: 0).
    wake_state_count: usize,
    peters_he: Option<PetersHe>,
    /// φ of every Peters-He state at every station (E × Nw).
    phi: Mat<f64>,
    shift: BladeShift,
    /// The support's states after the wake's (2 per degree of freedom; 0 = fixed hub).
    body_states: usize,
    /// Whether some blade's structure differs from the others' (no fast theory).
    dissimilar: bool,
    /// Whether the hub moves with a rotorcraft's body whose states are not the rotor's
    /// (`crate::rotorcraft`): the blades then compute their hub loads and slopes.
    external_support: bool,
}

/// Scratch for one block width.
pub struct RotorWorkspace {
    /// Inflow basis at the current azimuth, (Q·E) × Nw.
    s: Mat<f64>,
    s_t: f64,
    lam: Mat<f64>,
    fz: Mat<f64>,
    tau: Mat<f64>,
    /// (sin mψ, cos mψ) of one blade, m ≤ Mh.
    trig: Vec<(f64, f64)>,
    /// λ_f = μ tan α_s of every column, and the α_s it was formed from (a column's controls
    /// are constant through an integration: the tangent, and a frozen inflow, are formed
    /// once).
    lambda_f: Vec<f64>,
    alpha_s: Vec<f64>,
    /// (ψ_q, sin ψ_q, cos ψ_q) of every blade at the current azimuth.
    azimuth: Vec<(f64, f64, f64)>,
    /// Peters-He: skew X, mean-flow parameters (V_T, V) and gain solutions of every column.
    skew: Vec<f64>,
    flow: Vec<(f64, f64)>,
    yc: Mat<f64>,
    ys: Mat<f64>,
    /// The block gain solves (cosine, sine) at this width, and at width 1 for the
    /// momentum mean inflow's fixed point.
    gain_c: Option<GainSolver>,
    gain_s: Option<GainSolver>,
    gain_c1: Option<GainSolver>,
    gain_s1: Option<GainSolver>,
    /// The tangent right-hand side's one blade (states, rates) and stations (inflow,
    /// element forces) with their directional derivatives, and the skew's.
    t_x: Vec<Lanes>,
    t_dx: Vec<Lanes>,
    t_inflow: Vec<Lanes>,
    t_fz: Vec<Lanes>,
    skew_dot: Vec<f64>,
    /// On a moving support, per blade and structural coordinate: d(q̈)/d(b̈) (value and
    /// tangent right-hand sides), and the body's states and rates on [`Lanes`].
    body_slope: Vec<[f64; HUB_COMPONENTS]>,
    t_body_slope: Vec<[Lanes; HUB_COMPONENTS]>,
    t_body_x: Vec<Lanes>,
    t_body_dx: Vec<Lanes>,
}

/// A number with the directional derivatives of one tangent chunk.
type Lanes = Dual<CHUNK_WIDTH>;

/// The tangent right-hand side's blade loop: every blade on [`Lanes`], writing the rates,
/// the element forces (into `ws.fz`) and the loads of the point and its directions. Compiled
/// for the SIMD extensions below and chosen at run time (a [`Lanes`] is one AVX-512
/// register of derivatives); Rust never contracts a·b + c into a fused multiply-add, so
/// every version gives the same bits.
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tangent_blades(
    rotor: &Rotor,
    x: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
    lambda_f: Lanes,
    mut dx: MatMut<'_, f64>,
    mut h: MatMut<'_, f64>,
    ws: &mut RotorWorkspace,
    hub: Option<&HubMotion<Lanes>>,
    body_loads: &mut [Lanes; 6],
    body_slope: &mut [[Lanes; 6]; HUB_COMPONENTS],
) {
    let (q, e) = (rotor.params.blades, rotor.params.elements);
    let pitch = (
        rotor.control_lanes(c, 0),
        rotor.control_lanes(c, 1),
        rotor.control_lanes(c, 2),
    );
    let mut loads = [Lanes::c(0.0); 5];
    let nc = rotor.coordinates();
    for b in 0..q {
        let o = b * rotor.blade_states;
        for (i, v) in ws.t_x.iter_mut().enumerate() {
            *v = Lanes::from_row(x, o + i);
        }
        for (k, v) in ws.t_inflow.iter_mut().enumerate() {
            *v = Lanes::from_row(ws.lam.as_ref(), b * e + k);
        }
        let (_, sp, cp) = ws.azimuth[b];
        let input = BladeIn {
            index: b,
            azimuth: (sp, cp),
            pitch,
            lambda_f,
            advance_ratio: rotor.params.advance_ratio,
            inflow: &ws.t_inflow,
            x: &ws.t_x,
            hub,
        };
        let body = hub.map(|_| BodyOut {
            accel_slope: &mut ws.t_body_slope[b * nc..(b + 1) * nc],
            loads: &mut *body_loads,
            load_slope: &mut *body_slope,
        });
        let out = BladeOut {
            dx: &mut ws.t_dx,
            fz: &mut ws.t_fz,
            loads: &mut loads,
            body,
        };
        rotor.blade.rates(input, out);
        for (i, v) in ws.t_dx.iter().enumerate() {
            v.write_row(&mut dx, o + i);
        }
        let mut fz = ws.fz.as_mut();
        for (k, v) in ws.t_fz.iter().enumerate() {
            v.write_row(&mut fz, b * e + k);
        }
    }
    for (i, v) in loads.into_iter().enumerate() {
        v.write_row(&mut h, i);
    }
}

/// Instantaneous rotor loads (C_T, C_H, C_Y, C_l, C_m).
pub const LOAD_NAMES: [&str; 5] = [
    "thrust_coefficient",
    "drag_coefficient",
    "side_force_coefficient",
    "roll_moment_coefficient",
    "pitch_moment_coefficient",
];

impl RotorParams {
    /// Largest Peters-He harmonic Mh (the wake order grows as Mh²).
    pub const MAX_WAKE_HARMONICS: usize = 40;
    /// The ranges of the whole-number parameters (the case loader reads them here too).
    pub const BLADES: (usize, usize) = (1, 64);
    pub const ELEMENTS: (usize, usize) = (1, 200);
    pub const WAKE_HARMONICS: (usize, usize) = (0, Self::MAX_WAKE_HARMONICS);

    /// Checks every parameter against its physical range (each error names the case key),
    /// in the order a case file lists them.
    pub fn validate(&self) -> Result<(), ParamError> {
        let p = self;
        let count = |key, v, (lo, hi)| check::count(key, v, lo, hi);
        count("rotor.blades", p.blades, Self::BLADES)?;
        count("rotor.elements", p.elements, Self::ELEMENTS)?;
        count(
            "rotor.wake_harmonics",
            p.wake_harmonics,
            Self::WAKE_HARMONICS,
        )?;
        if let Some(v) = p.frozen_inflow {
            check::within("rotor.frozen_inflow", v, -1.0, false, 1.0, "λ_i")?;
        }
        let elastic = p.blade_model == BladeModel::Elastic;
        if elastic {
            p.elastic.validate()?;
        }
        if !elastic
            && p.aerodynamics == Aerodynamics::Classical
            && p.kinematics == Kinematics::Exact
        {
            return Err(check::err(
                "rotor.kinematics",
                "classical aerodynamics implies \"small-angle\" kinematics",
            ));
        }
        check::nonneg("rotor.hinge_offset", p.hinge_offset)?;
        if p.hinge_offset >= 0.5 {
            return Err(check::err(
                "rotor.hinge_offset",
                format!(
                    "expected 0 ≤ e < 0.5 (fraction of R), found {}",
                    p.hinge_offset
                ),
            ));
        }
        check::nonneg("flight.advance_ratio", p.advance_ratio)?;
        if p.advance_ratio >= 1.0 {
            return Err(check::err(
                "flight.advance_ratio",
                format!("expected 0 ≤ μ < 1, found {}", p.advance_ratio),
            ));
        }
        check::within(
            "flight.weight_coefficient",
            p.weight_coefficient,
            0.0,
            true,
            0.1,
            "C_w",
        )?;
        check::within(
            "flight.flat_plate_area",
            p.flat_plate_area,
            0.0,
            false,
            1.0,
            "f/(πR²)",
        )?;
        check::within("blade.lock_number", p.lock_number, 0.0, false, 100.0, "γ")?;
        if p.lock_number == 0.0 && !matches!(p.trim_mode, TrimMode::Fixed(_)) {
            return Err(check::err(
                "blade.lock_number",
                "lock_number = 0 is a rotor in vacuum, which cannot be trimmed: give [trim] \
                 mode = \"none\" and the [controls]",
            ));
        }
        check::within(
            "blade.flap_frequency",
            p.flap_frequency,
            0.0,
            true,
            20.0,
            "P_β",
        )?;
        check::within(
            "blade.lag_frequency",
            p.lag_frequency,
            0.0,
            true,
            20.0,
            "ω_ζ",
        )?;
        check::positive("blade.solidity", p.solidity)?;
        if p.solidity >= 1.0 {
            return Err(check::err(
                "blade.solidity",
                format!("expected 0 < σ < 1, found {}", p.solidity),
            ));
        }
        check::within(
            "blade.lift_slope",
            p.lift_slope,
            0.0,
            true,
            10.0,
            "a (per rad)",
        )?;
        check::within(
            "blade.profile_drag",
            p.profile_drag,
            0.0,
            false,
            1.0,
            "c_d0",
        )?;
        check::within("blade.twist", p.twist, -1.0, false, 1.0, "twist (rad)")?;
        self.validate_support(elastic)?;
        if elastic {
            // The elastic blade's frequencies follow from its stiffnesses.
            return Ok(());
        }
        self.check_root_springs("blade", p.flap_frequency, p.lag_frequency)?;
        for o in &p.blade_overrides {
            let key = format!("blade_override.{}", o.index);
            self.check_root_springs(
                &key,
                o.flap_frequency.unwrap_or(p.flap_frequency),
                o.lag_frequency.unwrap_or(p.lag_frequency),
            )?;
        }
        Ok(())
    }

    /// Root springs must not be negative: P_β² ≥ 1 + ε_S, ω_ζ² ≥ ε_S (`section` names the
    /// keys: `blade` or one `blade_override`).
    fn check_root_springs(&self, section: &str, flap: f64, lag: f64) -> Result<(), ParamError> {
        let eps_s = 1.5 * self.hinge_offset / (1.0 - self.hinge_offset);
        if flap.powi(2) < 1.0 + eps_s {
            return Err(check::err(
                &format!("{section}.flap_frequency"),
                format!(
                    "expected a rotating flap frequency ≥ √(1 + 1.5e/(1−e)) = {:.4} per rev (a \
                     hinged blade's centrifugal stiffness alone gives that), found {flap}",
                    (1.0 + eps_s).sqrt(),
                ),
            ));
        }
        if self.blade_model == BladeModel::FlapLag && lag.powi(2) < eps_s {
            return Err(check::err(
                &format!("{section}.lag_frequency"),
                format!(
                    "expected a rotating lag frequency ≥ √(1.5e/(1−e)) = {:.4} per rev, found {lag}",
                    eps_s.sqrt(),
                ),
            ));
        }
        Ok(())
    }

    /// The dampers, the support, the dissimilar blades and the fixed controls.
    fn validate_support(&self, elastic: bool) -> Result<(), ParamError> {
        let p = self;
        let damping = |key: &str, v: f64| check::within(key, v, 0.0, false, 10.0, "η");
        damping("blade.flap_damping", p.flap_damping)?;
        damping("blade.lag_damping", p.lag_damping)?;
        if elastic && (p.flap_damping != 0.0 || p.lag_damping != 0.0) {
            let key = if p.flap_damping != 0.0 {
                "blade.flap_damping"
            } else {
                "blade.lag_damping"
            };
            return Err(check::err(
                key,
                "is the rigid blade's hinge damper; the elastic blade takes elastic.modal_damping",
            ));
        }
        let mut seen = Vec::new();
        for o in &p.blade_overrides {
            let key = format!("blade_override.{}", o.index);
            if o.index < 1 || o.index > p.blades {
                return Err(check::err(
                    "blade_override.index",
                    format!(
                        "expected a blade from 1 to {} (rotor.blades), found {}",
                        p.blades, o.index
                    ),
                ));
            }
            if seen.contains(&o.index) {
                return Err(check::err(
                    "blade_override.index",
                    format!("blade {} is overridden twice", o.index),
                ));
            }
            seen.push(o.index);
            if elastic {
                return Err(check::err(
                    "blade_override",
                    "overrides the rigid blade's dampers and frequencies; it does not apply to \
                     blade_model = \"elastic\"",
                ));
            }
            for (name, v) in [
                ("flap_damping", o.flap_damping),
                ("lag_damping", o.lag_damping),
            ] {
                if let Some(v) = v {
                    damping(&format!("{key}.{name}"), v)?;
                }
            }
            for (name, v) in [
                ("flap_frequency", o.flap_frequency),
                ("lag_frequency", o.lag_frequency),
            ] {
                if let Some(v) = v {
                    check::within(&format!("{key}.{name}"), v, 0.0, true, 20.0, "ν")?;
                }
            }
        }
        if let TrimMode::Thrust { target, .. } = p.trim_mode {
            check::within("flight.thrust_coefficient", target, -0.1, false, 0.1, "C_T")?;
        }
        if let TrimMode::Fixed(c) | TrimMode::Thrust { fixed: c, .. } = p.trim_mode {
            check_controls(c)?;
        }
        if let Some(b) = &p.body {
            check::within("body.height", b.height, -10.0, false, 10.0, "h/R")?;
            for d in &b.dofs {
                d.validate()?;
            }
        }
        Ok(())
    }
}

/// Four controls (θ0, θ1c, θ1s, α_s; rad), each within ±1 rad, named by its key
/// (`controls.collective`, ...).
pub(crate) fn check_controls(c: [f64; 4]) -> Result<(), ParamError> {
    for (name, v) in CONTROL_NAMES.iter().zip(c) {
        check::within(
            &format!("controls.{name}"),
            v,
            -1.0,
            false,
            1.0,
            "angle (rad)",
        )?;
    }
    Ok(())
}

/// The rotor's controls, in the order of the control vector.
pub const CONTROL_NAMES: [&str; 4] = [
    "collective",
    "lateral_cyclic",
    "longitudinal_cyclic",
    "shaft_tilt",
];

impl Rotor {
    /// Builds the model from validated parameters ([`RotorParams::validate`]).
    pub fn try_new(p: RotorParams) -> Result<Rotor, ParamError> {
        p.validate()?;
        Ok(Rotor::build(p, false))
    }

    /// One rotor of a rotorcraft (`crate::rotorcraft`): the body's states are the
    /// rotorcraft's, and with `on_support` the blades return their hub loads and slopes.
    pub(crate) fn for_rotorcraft(p: RotorParams, on_support: bool) -> Result<Rotor, ParamError> {
        p.validate()?;
        let mut r = Rotor::build(p, on_support);
        r.external_support = on_support;
        Ok(r)
    }

    /// Builds the model; panics with the parameter's error when one is out of range (use
    /// [`Rotor::try_new`] for parameters from users).
    pub fn new(p: RotorParams) -> Rotor {
        Rotor::try_new(p).unwrap_or_else(|e| panic!("invalid rotor parameters: {e}"))
    }

    /// `external_support`: the hub moves with a rotorcraft's body (the blades need their
    /// support terms though `p.body` is None).
    fn build(p: RotorParams, external_support: bool) -> Rotor {
        let e = p.hinge_offset;
        let len = 1.0 - e;
        let (from_hinge, weight): (Vec<f64>, Vec<f64>) = match p.stations {
            Stations::Gauss => {
                let (g, gw) = gauss_legendre(p.elements);
                (
                    g.iter().map(|x| 0.5 * len * (x + 1.0)).collect(),
                    gw.iter().map(|x| 0.5 * len * x).collect(),
                )
            }
            Stations::Midpoint => (
                (0..p.elements)
                    .map(|k| len * (k as f64 + 0.5) / p.elements as f64)
                    .collect(),
                vec![len / p.elements as f64; p.elements],
            ),
        };
        let radius: Vec<f64> = from_hinge.iter().map(|x| e + x).collect();
        let centrifugal_offset = 1.5 * e / (1.0 - e);
        let lag = p.blade_model == BladeModel::FlapLag;
        let onera = p.aerodynamics == Aerodynamics::Onera;
        let aero = BladeAero {
            section: SectionAero {
                model: p.aerodynamics,
                lift_slope: p.lift_slope,
                profile_drag: p.profile_drag,
                airfoil: Airfoil::new(p.lift_slope, p.profile_drag),
                inv_semichord: 2.0 * p.blades as f64 / (p.solidity * PI),
            },
            stations: BladeStations {
                twice_twist: radius
                    .iter()
                    .map(|rk| (2.0 * p.twist * (rk - 0.75)).sin_cos())
                    .collect(),
                radius,
                from_hinge,
                weight,
            },
            twist: p.twist,
            lock_number: p.lock_number,
            solidity_share: p.solidity / p.blades as f64,
        };
        let r = &aero.stations.radius;
        let blade = if p.blade_model == BladeModel::Elastic {
            let el = &p.elastic;
            let most = el.flap_modes.max(el.lag_modes).max(el.torsion_modes);
            let points = elastic::quadrature_points(most);
            let mut beam = ElasticBlade::new(el, e, r, points);
            if p.body.is_some() || external_support {
                beam.add_support_tensors(points);
            }
            RotorBlade::Elastic(ElasticRotorBlade { aero, beam })
        } else {
            let structure = (1..=p.blades)
                .map(|q| {
                    let o = p
                        .blade_overrides
                        .iter()
                        .find(|o| o.index == q)
                        .copied()
                        .unwrap_or_default();
                    let flap = o.flap_frequency.unwrap_or(p.flap_frequency);
                    let lag = o.lag_frequency.unwrap_or(p.lag_frequency);
                    RigidStructure {
                        flap_spring: flap.powi(2) - 1.0 - centrifugal_offset,
                        lag_spring: lag.powi(2) - centrifugal_offset,
                        flap_damping: o.flap_damping.unwrap_or(p.flap_damping),
                        lag_damping: o.lag_damping.unwrap_or(p.lag_damping),
                    }
                })
                .collect();
            RotorBlade::Rigid(RigidBlade {
                aero,
                hinge_offset: e,
                centrifugal_offset,
                structure,
                first_moment: 0.5 * (1.0 - e),
                inertia: (1.0 - e).powi(2) / 3.0,
                lag,
                small_angle: p.kinematics == Kinematics::SmallAngle
                    || p.aerodynamics == Aerodynamics::Classical,
            })
        };
        let r = &blade.aero().stations.radius;
        let structural_states = match blade.elastic() {
            Some(el) => 2 * el.coordinates(),
            None if lag => 4,
            None => 2,
        };
        let blade_states = structural_states + if onera { 5 * p.elements } else { 0 };
        let peters_he = (p.inflow == Inflow::PetersHe).then(|| PetersHe::new(p.wake_harmonics));
        let wake_state_count = match p.inflow {
            Inflow::PetersHe => peters_he.as_ref().map_or(0, |x| x.len()),
            Inflow::PittPeters => 3,
            Inflow::DynamicUniform => 1,
            Inflow::Frozen => 0,
        };
        let phi = match &peters_he {
            Some(ph) => Mat::from_fn(p.elements, wake_state_count, |k, s| {
                wake::phi(ph.states[s].m, ph.states[s].n, r[k])
            }),
            None => Mat::zeros(p.elements, wake_state_count),
        };
        let body_states = p.body.as_ref().map_or(0, |b| 2 * b.dofs.len());
        let n = p.blades * blade_states + wake_state_count + body_states;
        let stiffness_weights = blade.elastic().map_or(Vec::new(), |el| {
            (0..el.coordinates())
                .map(|i| el.stiffness(i).max(1e-12).sqrt())
                .collect()
        });
        // Blades differ when an override changes anything.
        let dissimilar = match &blade {
            RotorBlade::Rigid(b) => b.structure.iter().any(|s| *s != b.structure[0]),
            RotorBlade::Elastic(_) => false,
        };
        Rotor {
            shift: BladeShift::new(p.blades, blade_states, n),
            body_states,
            dissimilar,
            external_support: false,
            blade,
            blade_states,
            structural_states,
            stiffness_weights,
            wake_state_count,
            peters_he,
            phi,
            params: p,
        }
    }

    /// The elastic blade's rotating natural frequencies per rev in vacuum at zero pitch,
    /// labelled "flap 1", "flap 2", "lag 1", "torsion 1", ... in ascending frequency within
    /// each kind (None for a rigid blade).
    pub fn blade_frequencies(&self) -> Option<Vec<(String, f64)>> {
        let el = self.blade.elastic()?;
        let mut count = std::collections::HashMap::new();
        Some(
            el.vacuum_frequencies(0.0)
                .into_iter()
                .map(|(f, kind)| {
                    let k = count.entry(kind).or_insert(0);
                    *k += 1;
                    (format!("{kind} {k}"), f)
                })
                .collect(),
        )
    }

    /// Whether the blades lag (the rigid flap-lag blade).
    fn lag(&self) -> bool {
        self.params.blade_model == BladeModel::FlapLag
    }

    /// Whether the stations carry the five ONERA states.
    fn onera(&self) -> bool {
        self.blade.aero().section.onera()
    }

    pub fn params(&self) -> &RotorParams {
        &self.params
    }

    pub fn states_per_blade(&self) -> usize {
        self.blade_states
    }

    pub fn wake_states(&self) -> usize {
        self.wake_state_count
    }

    pub fn stations(&self) -> (&[f64], &[f64]) {
        (
            &self.blade.aero().stations.radius,
            &self.blade.aero().stations.weight,
        )
    }

    pub fn airfoil(&self) -> &Airfoil {
        &self.blade.aero().section.airfoil
    }

    /// Frozen inflow: the given λ, or momentum theory λ = C_w / (2√(μ² + (λf + λ)²)),
    /// a function of the controls (through λf = μ tan αs) only.
    pub fn frozen_lambda(&self, lambda_f: f64) -> f64 {
        if let Some(l) = self.params.frozen_inflow {
            return l;
        }
        let (mu, cw) = (self.params.advance_ratio, self.params.weight_coefficient);
        let mut l = (cw / 2.0).sqrt();
        for _ in 0..60 {
            let vt = (mu * mu + (lambda_f + l).powi(2)).sqrt();
            let f = 2.0 * l * vt - cw;
            let df = 2.0 * vt + 2.0 * l * (lambda_f + l) / vt;
            let dl = f / df;
            l -= dl;
            if dl.abs() < 1e-16 {
                break;
            }
        }
        l
    }

    /// Fills the inflow basis S(ψ) from this call's blade azimuths: λ_i at (blade q,
    /// station k) = S[(qE + k), :] · wake.
    fn basis(&self, s: &mut Mat<f64>, trig: &mut [(f64, f64)], azimuth: &[(f64, f64, f64)]) {
        let e = self.params.elements;
        for (b, &(psi, sp, cp)) in azimuth.iter().enumerate() {
            if let Some(ph) = &self.peters_he {
                // cos mψ, sin mψ depend on the blade and m only.
                for (m, t) in trig.iter_mut().enumerate() {
                    *t = (m as f64 * psi).sin_cos();
                }
                for k in 0..e {
                    for (c, st) in ph.states.iter().enumerate() {
                        let (sn, cs) = trig[st.m];
                        let f = if st.sine { sn } else { cs };
                        s[(b * e + k, c)] = self.phi[(k, c)] * f;
                    }
                }
                continue;
            }
            for k in 0..e {
                let row = b * e + k;
                match self.params.inflow {
                    Inflow::PittPeters => {
                        let rr = self.blade.aero().stations.radius[k];
                        s[(row, 0)] = 1.0;
                        s[(row, 1)] = rr * sp;
                        s[(row, 2)] = rr * cp;
                    }
                    Inflow::DynamicUniform => s[(row, 0)] = 1.0,
                    Inflow::PetersHe | Inflow::Frozen => {}
                }
            }
        }
    }

    /// Mean inflow, mass-flow parameters and skew for one column (spec 6.6):
    /// (λm, V_T, V, X).
    fn mass_flow<D: Real>(&self, lambda_f: D, lambda_m: D) -> (D, D, D, D) {
        let mu = self.params.advance_ratio;
        let lam = lambda_f + lambda_m;
        let vt = (lam * lam + mu * mu).sqrt().max_c(1e-10);
        let v = (lam * (lam + lambda_m) + mu * mu) / vt;
        let x = (vt + lam).max_c(1e-10).rdiv(mu);
        (lambda_m, vt, v, x)
    }

    /// Dynamic uniform inflow (spec 6.3): λ0′ = (3π/8)(C_T − 2 V_T λ0).
    fn dynamic_uniform_rate<D: Real>(&self, lambda_f: D, l0: D, tau0: D) -> D {
        let sq = self.blade.aero().solidity_share;
        let (_, vt, _, _) = self.mass_flow(lambda_f, l0);
        let ct = tau0 * sq;
        (ct - vt * 2.0 * l0) * 3.0 * PI / 8.0
    }

    /// Pitt-Peters (spec 6.2): M λ′ = f − V L(X)⁻¹ λ for the three states.
    fn pitt_peters_rates<D: Real>(&self, lambda_f: D, l: [D; 3], tau: [D; 3]) -> [D; 3] {
        let sq = self.blade.aero().solidity_share;
        let (_, vt, v, xx) = self.mass_flow(lambda_f, l[0]);
        let k = xx * (15.0 * PI / 64.0);
        // L = [[1/2, 0, −k], [0, 2(1 + X²), 0], [k, 0, 2(1 − X²)]]: the sine row
        // decouples and the 2 × 2 rest has det = (1 − X²) + k² > 0.
        let (d11, d22) = ((xx * xx + 1.0) * 2.0, (xx * xx).rsub(1.0) * 2.0);
        let det = d22 * 0.5 + k * k;
        let y = [
            (d22 * l[0] + k * l[2]) / det,
            l[1] / d11,
            (l[2] * 0.5 - k * l[0]) / det,
        ];
        let m = [8.0 / (3.0 * PI), 16.0 / (45.0 * PI), 16.0 / (45.0 * PI)];
        let vh = [vt, v, v];
        std::array::from_fn(|i| (tau[i] * sq - vh[i] * y[i]) / m[i])
    }

    /// The Peters-He wake equation of state i from its forcing τ_i, the mass-flow
    /// parameters (V_T, V) and its gain solution y_i (spec 6.6).
    fn peters_he_rate<D: Real>(&self, i: usize, tau: D, flow: (D, D), y: D) -> D {
        let ph = self.peters_he.as_ref().expect("Peters-He states");
        let st = &ph.states[i];
        let sq = self.blade.aero().solidity_share;
        let scale = if st.m == 0 { 0.5 * sq } else { sq };
        let tau = tau * scale;
        let vh = if st.m == 0 && st.n == 1 {
            flow.0
        } else {
            flow.1
        };
        (tau * 0.5 - vh * y) / ph.apparent_mass[i]
    }

    /// d/dλ_f of [`Rotor::frozen_lambda`]: zero for a given λ, else the implicit derivative
    /// of momentum theory 2λ V_T − C_w = 0, V_T = √(μ² + (λ_f + λ)²).
    pub fn frozen_lambda_slope(&self, lambda_f: f64) -> f64 {
        if self.params.frozen_inflow.is_some() {
            return 0.0;
        }
        let l = self.frozen_lambda(lambda_f);
        let mu = self.params.advance_ratio;
        let vt = (mu * mu + (lambda_f + l).powi(2)).sqrt();
        let cross = 2.0 * l * (lambda_f + l) / vt;
        -cross / (2.0 * vt + cross)
    }

    /// The Peters-He gain solves of every column of the block (spec 6.4-6.6): y = L(X)⁻¹ α
    /// for the cosine and sine states into `ws.yc`, `ws.ys`, with X and (V_T, V) per
    /// column in `ws.skew`, `ws.flow` (λ_f from `ws.lambda_f`, set by this call's blade loop).
    /// One factorization per block with the √3 mean inflow
    /// (see `gain_solve`); the momentum mean inflow iterates λm = (2/√3) y₁⁰ per column,
    /// with one factorization per column at its first X.
    fn peters_he_block(&self, x: MatRef<'_, f64>, ws: &mut RotorWorkspace) {
        let p = &self.params;
        let ph = self.peters_he.as_ref().expect("Peters-He states");
        let (nc, width) = (ph.cos_count, x.ncols());
        let wake0 = p.blades * self.blade_states;

        let ac = x.subrows(wake0, nc);
        let as_ = x.subrows(wake0 + nc, ph.len() - nc);
        let direct = p.wake_solve == WakeSolve::PerColumn;
        for j in 0..width {
            let lambda_f = ws.lambda_f[j];
            let (_, vt, v, xx) = self.mass_flow(lambda_f, 3f64.sqrt() * x[(wake0, j)]);
            ws.skew[j] = xx;
            ws.flow[j] = (vt, v);
        }
        let solve =
            |g: &mut Option<GainSolver>, st, xs: &[f64], a: MatRef<'_, f64>, y: MatMut<'_, f64>| {
                g.as_mut().expect("Peters-He solver").solve(st, xs, a, y)
            };
        if p.mean_inflow == MeanInflow::Momentum {
            for j in 0..width {
                let lambda_f = ws.lambda_f[j];
                let g1 = ws.gain_c1.as_mut().expect("Peters-He solver");
                let mut lm = 3f64.sqrt() * x[(wake0, j)];
                for it in 0..60 {
                    let (_, vt, v, xx) = self.mass_flow(lambda_f, lm);
                    ws.flow[j] = (vt, v);
                    ws.skew[j] = xx;
                    // One factorization per column, at its first X.
                    if it == 0 || direct {
                        g1.factor(&ph.gain_c, xx);
                    }
                    g1.solve_factored(
                        &ph.gain_c,
                        &[xx],
                        ac.subcols(j, 1),
                        ws.yc.as_mut().subcols_mut(j, 1),
                    );
                    let next = 2.0 / 3f64.sqrt() * ws.yc[(0, j)];
                    let done = (next - lm).abs() <= 1e-15 * lm.abs().max(1e-3);
                    lm = next;
                    if done {
                        break;
                    }
                }
            }
            for j in 0..width {
                solve(
                    &mut ws.gain_s1,
                    &ph.gain_s,
                    &ws.skew[j..j + 1],
                    as_.subcols(j, 1),
                    ws.ys.as_mut().subcols_mut(j, 1),
                );
            }
            return;
        }
        if direct || width == 1 {
            for j in 0..width {
                solve(
                    &mut ws.gain_c1,
                    &ph.gain_c,
                    &ws.skew[j..j + 1],
                    ac.subcols(j, 1),
                    ws.yc.as_mut().subcols_mut(j, 1),
                );
                solve(
                    &mut ws.gain_s1,
                    &ph.gain_s,
                    &ws.skew[j..j + 1],
                    as_.subcols(j, 1),
                    ws.ys.as_mut().subcols_mut(j, 1),
                );
            }
        } else {
            solve(&mut ws.gain_c, &ph.gain_c, &ws.skew, ac, ws.yc.as_mut());
            solve(&mut ws.gain_s, &ph.gain_s, &ws.skew, as_, ws.ys.as_mut());
        }
    }

    /// The Peters-He wake equations of column j from the gain solutions (spec 6.6).
    fn peters_he_column(&self, j: usize, dx: &mut MatMut<'_, f64>, ws: &RotorWorkspace) {
        let ph = self.peters_he.as_ref().expect("Peters-He states");
        let nc = ph.cos_count;
        let wake0 = self.params.blades * self.blade_states;
        for i in 0..ph.len() {
            let y = if i < nc {
                ws.yc[(i, j)]
            } else {
                ws.ys[(i - nc, j)]
            };
            dx[(wake0 + i, j)] = self.peters_he_rate(i, ws.tau[(i, j)], ws.flow[j], y);
        }
    }

    /// Blade azimuths and their sines and cosines at t: the same for every column.
    fn set_azimuths(&self, t: f64, ws: &mut RotorWorkspace) {
        let qf = self.params.blades as f64;
        for (b, az) in ws.azimuth.iter_mut().enumerate() {
            let psi = t + 2.0 * PI * b as f64 / qf;
            let (sp, cp) = psi.sin_cos();
            *az = (psi, sp, cp);
        }
    }

    /// Induced inflow at every station of every blade, all columns: λ_i = S(ψ) X_w.
    fn station_inflow(&self, t: f64, x: MatRef<'_, f64>, ws: &mut RotorWorkspace) {
        if self.wake_state_count == 0 {
            return;
        }
        if ws.s_t.to_bits() != t.to_bits() {
            self.basis(&mut ws.s, &mut ws.trig, &ws.azimuth);
            ws.s_t = t;
        }
        let wake0 = self.params.blades * self.blade_states;
        matmul(
            ws.lam.as_mut().subcols_mut(0, x.ncols()),
            Accum::Replace,
            ws.s.as_ref(),
            x.subrows(wake0, self.wake_state_count),
            1.0,
            Par::Seq,
        );
    }
}

/// Column j of a block as a slice (faer columns are contiguous).
fn column(x: MatRef<'_, f64>, j: usize) -> &[f64] {
    x.col(j).try_as_col_major().expect("contiguous").as_slice()
}

pub(crate) fn column_mut(x: MatMut<'_, f64>, j: usize) -> &mut [f64] {
    x.col_mut(j)
        .try_as_col_major_mut()
        .expect("contiguous")
        .as_slice_mut()
}

/// The right-hand side in its phases, so that a rotorcraft (`crate::rotorcraft`) can run
/// several rotors' blades before one body solve: the block's azimuths and induced inflow,
/// each column's blades (with the hub's motion and the blades' hub loads and slopes when
/// the hub moves), each blade's share of the body's accelerations, the wake.
impl Rotor {
    /// The blade azimuths at t and the induced inflow at every station of the block.
    pub(crate) fn begin_block(&self, t: f64, x: MatRef<'_, f64>, ws: &mut RotorWorkspace) {
        self.set_azimuths(t, ws);
        self.station_inflow(t, x, ws);
    }

    /// Column j's blades: their rates into `dx`, element forces into the workspace, the
    /// five rotor loads into column j of `h`; on a moving hub (`hub`), the blades' summed
    /// hub loads and their slopes per [`HubAccel`](body::HubAccel) component into `body`
    /// and each blade coordinate's acceleration slopes into the workspace.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn blades_column(
        &self,
        j: usize,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut RotorWorkspace,
        hub: Option<&HubMotion<f64>>,
        (body_loads, body_slope): (&mut [f64; 6], &mut [[f64; 6]; HUB_COMPONENTS]),
    ) {
        let p = &self.params;
        let (q, e) = (p.blades, p.elements);
        let mu = p.advance_ratio;
        let xj = column(x, j);
        let dxj = column_mut(dx, j);
        let alpha_s = self.control(c, 3, j);
        let changed = alpha_s.to_bits() != ws.alpha_s[j].to_bits() || !alpha_s.is_finite();
        if changed {
            ws.lambda_f[j] = self.free_stream_inflow(mu * alpha_s.tan());
            ws.alpha_s[j] = alpha_s;
        }
        let lambda_f = ws.lambda_f[j];
        let lam = column_mut(ws.lam.as_mut(), j);
        // Frozen inflow depends on the column's controls only (its momentum-theory
        // Newton iteration runs again only when they change); the other inflows wrote
        // this column in `begin_block`.
        if p.inflow == Inflow::Frozen && changed {
            lam.fill(self.frozen_lambda(lambda_f));
        }
        let fz = column_mut(ws.fz.as_mut(), j);
        let mut loads = [0.0; 5];
        let nc = self.coordinates();
        for b in 0..q {
            let o = b * self.blade_states;
            let (_, sp, cp) = ws.azimuth[b];
            let input = BladeIn {
                index: b,
                azimuth: (sp, cp),
                pitch: (
                    self.control(c, 0, j),
                    self.control(c, 1, j),
                    self.control(c, 2, j),
                ),
                lambda_f,
                advance_ratio: p.advance_ratio,
                inflow: &lam[b * e..(b + 1) * e],
                x: &xj[o..o + self.blade_states],
                hub,
            };
            let body = hub.map(|_| BodyOut {
                accel_slope: &mut ws.body_slope[b * nc..(b + 1) * nc],
                loads: &mut *body_loads,
                load_slope: &mut *body_slope,
            });
            let out = BladeOut {
                dx: &mut dxj[o..o + self.blade_states],
                fz: &mut fz[b * e..(b + 1) * e],
                loads: &mut loads,
                body,
            };
            self.blade.rates(input, out);
        }
        for (i, v) in loads.iter().enumerate() {
            h[(i, j)] = *v;
        }
    }

    /// Adds each blade coordinate's share of the hub's accelerations `acc` (by
    /// [`HubAccel`](body::HubAccel) component; `moved` the components that can be nonzero)
    /// to its acceleration in the column's rates `dxj` (§5).
    pub(crate) fn add_body_share(
        &self,
        dxj: &mut [f64],
        ws: &RotorWorkspace,
        acc: &[f64; HUB_COMPONENTS],
        moved: &[bool; HUB_COMPONENTS],
    ) {
        let nc = self.coordinates();
        for b in 0..self.params.blades {
            for i in 0..nc {
                let row = b * self.blade_states + self.accel_row(i);
                let slope = &ws.body_slope[b * nc + i];
                for k in 0..HUB_COMPONENTS {
                    if moved[k] {
                        dxj[row] += slope[k] * acc[k];
                    }
                }
            }
        }
    }

    /// The tangent version of [`Self::add_body_share`]: every row of the block's point and
    /// directions.
    pub(crate) fn add_body_share_tangent(
        &self,
        dx: &mut MatMut<'_, f64>,
        ws: &RotorWorkspace,
        acc: &[Lanes; HUB_COMPONENTS],
        moved: &[bool; HUB_COMPONENTS],
    ) {
        let nc = self.coordinates();
        for b in 0..self.params.blades {
            for i in 0..nc {
                let row = b * self.blade_states + self.accel_row(i);
                let slope = &ws.t_body_slope[b * nc + i];
                let mut v = Lanes::from_row(dx.as_ref(), row);
                for k in 0..HUB_COMPONENTS {
                    if moved[k] {
                        v += slope[k] * acc[k];
                    }
                }
                v.write_row(dx, row);
            }
        }
    }

    /// The free stream's inflow λ_f through the disk: μ tan α_s, plus the axial free stream
    /// of a rotorcraft's tilted shaft (docs/rotorcraft.md §2; exactly μ tan α_s otherwise).
    fn free_stream_inflow<D: Real>(&self, tilt: D) -> D {
        if self.params.axial_inflow == 0.0 {
            tilt
        } else {
            tilt + D::c(self.params.axial_inflow)
        }
    }

    /// The wake's rates of every column of the block, from the element forces the blade
    /// loop left in the workspace (τ = Sᵀ (w f_Z), then the wake equations per column).
    pub(crate) fn wake_block(
        &self,
        x: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        ws: &mut RotorWorkspace,
    ) {
        let p = &self.params;
        let width = x.ncols();
        let wake0 = p.blades * self.blade_states;
        if self.wake_state_count == 0 {
            return;
        }
        matmul(
            ws.tau.as_mut().subcols_mut(0, width),
            Accum::Replace,
            ws.s.as_ref().transpose(),
            ws.fz.as_ref().subcols(0, width),
            1.0,
            Par::Seq,
        );
        if p.inflow == Inflow::PetersHe {
            self.peters_he_block(x, ws);
        }
        for j in 0..width {
            let lambda_f = ws.lambda_f[j];
            match p.inflow {
                Inflow::DynamicUniform => {
                    dx[(wake0, j)] =
                        self.dynamic_uniform_rate(lambda_f, x[(wake0, j)], ws.tau[(0, j)]);
                }
                Inflow::PittPeters => {
                    let l = std::array::from_fn(|i| x[(wake0 + i, j)]);
                    let tau = std::array::from_fn(|i| ws.tau[(i, j)]);
                    let r = self.pitt_peters_rates(lambda_f, l, tau);
                    for (i, ri) in r.into_iter().enumerate() {
                        dx[(wake0 + i, j)] = ri;
                    }
                }
                Inflow::PetersHe => self.peters_he_column(j, &mut dx, ws),
                Inflow::Frozen => {}
            }
        }
    }

    /// The mean induced inflow λ₀ of a column as (row of the rotor's state vector, factor):
    /// √3 α₁⁰ (Peters-He), λ₀ (Pitt-Peters, dynamic uniform); None for a frozen inflow,
    /// which has no state (a rotorcraft's inflow interference, docs/rotorcraft.md §4).
    pub(crate) fn mean_inflow_state(&self) -> Option<(usize, f64)> {
        let wake0 = self.params.blades * self.blade_states;
        match self.params.inflow {
            Inflow::PetersHe => Some((wake0, 3f64.sqrt())),
            Inflow::PittPeters | Inflow::DynamicUniform => Some((wake0, 1.0)),
            Inflow::Frozen => None,
        }
    }

    /// Adds `v[j]` to the induced inflow at every station of column j (the block after
    /// `begin_block`; a rotorcraft's interference).
    pub(crate) fn add_station_inflow(&self, v: &[f64], ws: &mut RotorWorkspace) {
        for (j, &vj) in v.iter().enumerate() {
            if vj != 0.0 {
                for l in column_mut(ws.lam.as_mut(), j) {
                    *l += vj;
                }
            }
        }
    }

    /// The tangent block's azimuths, induced inflow (and a frozen inflow's tangent) and
    /// λ_f with its directions.
    pub(crate) fn tangent_begin(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        ws: &mut RotorWorkspace,
    ) -> Lanes {
        let p = &self.params;
        let (q, e) = (p.blades, p.elements);
        self.set_azimuths(t, ws);
        self.station_inflow(t, x, ws);
        let lambda_f = self.free_stream_inflow(self.control_lanes(c, 3).tan() * p.advance_ratio);
        if p.inflow == Inflow::Frozen {
            let (l0, slope) = (
                self.frozen_lambda(lambda_f.re),
                self.frozen_lambda_slope(lambda_f.re),
            );
            let mut lam = ws.lam.as_mut();
            let frozen = Lanes::new(l0, lambda_f.eps.map(|d| slope * d));
            for row in 0..q * e {
                frozen.write_row(&mut lam, row);
            }
        }
        lambda_f
    }

    /// The tangent block's wake rates from the element forces of `tangent_blades`.
    pub(crate) fn tangent_wake(
        &self,
        x: MatRef<'_, f64>,
        lambda_f: Lanes,
        mut dx: MatMut<'_, f64>,
        ws: &mut RotorWorkspace,
    ) {
        let p = &self.params;
        let wake0 = p.blades * self.blade_states;
        if self.wake_state_count == 0 {
            return;
        }
        matmul(
            ws.tau.as_mut(),
            Accum::Replace,
            ws.s.as_ref().transpose(),
            ws.fz.as_ref(),
            1.0,
            Par::Seq,
        );
        let tau = ws.tau.as_ref();
        match p.inflow {
            Inflow::DynamicUniform => {
                let r = self.dynamic_uniform_rate(
                    lambda_f,
                    Lanes::from_row(x, wake0),
                    Lanes::from_row(tau, 0),
                );
                r.write_row(&mut dx, wake0);
            }
            Inflow::PittPeters => {
                let l = std::array::from_fn(|i| Lanes::from_row(x, wake0 + i));
                let tv = std::array::from_fn(|i| Lanes::from_row(tau, i));
                for (i, r) in self
                    .pitt_peters_rates(lambda_f, l, tv)
                    .into_iter()
                    .enumerate()
                {
                    r.write_row(&mut dx, wake0 + i);
                }
            }
            Inflow::PetersHe => {
                let ph = self.peters_he.as_ref().expect("Peters-He states");
                let nc = ph.cos_count;
                let lm = Lanes::from_row(x, wake0) * 3f64.sqrt();
                let (_, vt, v, xx) = self.mass_flow(lambda_f, lm);
                ws.skew_dot.copy_from_slice(&xx.eps);
                let xs = x.subrows(wake0, self.wake_state_count);
                ws.gain_c.as_mut().expect("Peters-He solver").solve_tangent(
                    &ph.gain_c,
                    xx.re,
                    &ws.skew_dot,
                    xs.subrows(0, nc),
                    ws.yc.as_mut(),
                );
                ws.gain_s.as_mut().expect("Peters-He solver").solve_tangent(
                    &ph.gain_s,
                    xx.re,
                    &ws.skew_dot,
                    xs.subrows(nc, ph.len() - nc),
                    ws.ys.as_mut(),
                );
                for i in 0..ph.len() {
                    let y = if i < nc {
                        Lanes::from_row(ws.yc.as_ref(), i)
                    } else {
                        Lanes::from_row(ws.ys.as_ref(), i - nc)
                    };
                    let r = self.peters_he_rate(i, Lanes::from_row(tau, i), (vt, v), y);
                    r.write_row(&mut dx, wake0 + i);
                }
            }
            Inflow::Frozen => {}
        }
    }

    /// Whether the blades compute their hub loads and slopes (a moving hub).
    fn on_support(&self) -> bool {
        self.body_states > 0 || self.external_support
    }
}

/// The moving support's part of the assembly (docs/rotor-body.md §5).
impl Rotor {
    /// The body coordinate with the mode's largest amplitude weighted by the square root of
    /// its mass (blades included: the kinetic-energy scale), "body x", ..., and its ratio
    /// to the largest blade displacement `blade` weighted by √(I_b/(m_b R²)).
    fn body_mode(&self, v: &[faer::c64], blade: f64) -> Option<(String, f64)> {
        let bp = self.params.body.as_ref()?;
        let (q, e) = (self.params.blades as f64, self.params.hinge_offset);
        // A blade's mass and ∫r² dm (per m_b, m_b R²) and the mass of its displacement
        // coordinates: the rigid blade is m_b from e to 1 and moves by angles (I_b / m_b R²);
        // the elastic beam from the clamp is (1 − e) m_b with m_b = mR, its modal masses ℓ.
        let (blade_mass, r2, blade_weight) = match self.blade.elastic() {
            Some(el) => (el.length, (1.0 - e.powi(3)) / 3.0, el.length.sqrt()),
            None => (
                1.0,
                e * e + e * (1.0 - e) + (1.0 - e).powi(2) / 3.0,
                ((1.0 - e).powi(2) / 3.0).sqrt(),
            ),
        };
        let body0 = self.body0();
        let (mut best, mut name) = (0.0, None);
        for (i, d) in bp.dofs.iter().enumerate() {
            let mass = if d.axis.rotation() {
                d.mass + q * (bp.height * bp.height * blade_mass + 0.5 * r2)
            } else {
                d.mass + q * blade_mass
            };
            let a = v[body0 + 2 * i].norm() * mass.sqrt();
            if a > best {
                best = a;
                name = Some(format!("body {}", d.axis.name()));
            }
        }
        let blade = blade * blade_weight;
        name.map(|n| {
            (
                n,
                if blade > 0.0 {
                    best / blade
                } else {
                    f64::INFINITY
                },
            )
        })
    }

    /// The first body state.
    fn body0(&self) -> usize {
        self.params.blades * self.blade_states + self.wake_state_count
    }

    /// Structural coordinates per blade (the rows whose accelerations the body moves).
    fn coordinates(&self) -> usize {
        self.structural_states / 2
    }

    /// The rate row of coordinate i's acceleration within a blade's block.
    fn accel_row(&self, i: usize) -> usize {
        match self.blade.elastic() {
            Some(_) => self.coordinates() + i,
            None => 2 * i + 1,
        }
    }

    fn body_slope_len(&self) -> usize {
        if !self.on_support() {
            0
        } else {
            self.params.blades * self.coordinates()
        }
    }

    /// Control k of column j: the column's, or the case's fixed one.
    fn control(&self, c: MatRef<'_, f64>, k: usize, j: usize) -> f64 {
        match self.params.trim_mode {
            TrimMode::Propulsive => c[(k, j)],
            TrimMode::Thrust { .. } if k == 0 => c[(0, j)],
            TrimMode::Fixed(v) | TrimMode::Thrust { fixed: v, .. } => v[k],
        }
    }

    /// Control k of a tangent block (fixed controls have no directions).
    fn control_lanes(&self, c: MatRef<'_, f64>, k: usize) -> Lanes {
        match self.params.trim_mode {
            TrimMode::Propulsive => Lanes::from_row(c, k),
            TrimMode::Thrust { .. } if k == 0 => Lanes::from_row(c, 0),
            TrimMode::Fixed(v) | TrimMode::Thrust { fixed: v, .. } => Lanes::c(v[k]),
        }
    }

    /// Whether the blades are not all alike (an override changes one).
    pub fn dissimilar(&self) -> bool {
        self.dissimilar
    }
}

impl PeriodicSystem for Rotor {
    type Workspace = RotorWorkspace;

    fn states(&self) -> usize {
        self.params.blades * self.blade_states + self.wake_state_count + self.body_states
    }

    fn controls(&self) -> usize {
        match self.params.trim_mode {
            TrimMode::Propulsive => 4,
            TrimMode::Thrust { .. } => 1,
            TrimMode::Fixed(_) => 0,
        }
    }

    fn trim_integrands(&self) -> usize {
        5
    }

    fn symmetry(&self) -> &BladeShift {
        &self.shift
    }

    fn workspace(&self, width: usize) -> RotorWorkspace {
        let qe = self.params.blades * self.params.elements;
        let (nc, ns) = match &self.peters_he {
            Some(ph) => (ph.cos_count, ph.len() - ph.cos_count),
            None => (0, 0),
        };
        RotorWorkspace {
            s: Mat::zeros(qe, self.wake_state_count),
            s_t: f64::NAN,
            lam: Mat::zeros(qe, width),
            fz: Mat::zeros(qe, width),
            tau: Mat::zeros(self.wake_state_count, width),
            trig: vec![(0.0, 0.0); self.params.wake_harmonics + 1],
            azimuth: vec![(0.0, 0.0, 0.0); self.params.blades],
            skew: vec![0.0; width],
            lambda_f: vec![0.0; width],
            alpha_s: vec![f64::NAN; width],
            flow: vec![(0.0, 0.0); width],
            yc: Mat::zeros(nc, width),
            ys: Mat::zeros(ns, width),
            gain_c: self
                .peters_he
                .as_ref()
                .map(|ph| GainSolver::new(&ph.gain_c, width)),
            gain_s: self
                .peters_he
                .as_ref()
                .map(|ph| GainSolver::new(&ph.gain_s, width)),
            gain_c1: self
                .peters_he
                .as_ref()
                .map(|ph| GainSolver::new(&ph.gain_c, 1)),
            gain_s1: self
                .peters_he
                .as_ref()
                .map(|ph| GainSolver::new(&ph.gain_s, 1)),
            t_x: vec![Lanes::c(0.0); self.blade_states],
            t_dx: vec![Lanes::c(0.0); self.blade_states],
            t_inflow: vec![Lanes::c(0.0); self.params.elements],
            t_fz: vec![Lanes::c(0.0); self.params.elements],
            skew_dot: vec![0.0; CHUNK_WIDTH],
            body_slope: vec![[0.0; HUB_COMPONENTS]; self.body_slope_len()],
            t_body_slope: vec![[Lanes::c(0.0); HUB_COMPONENTS]; self.body_slope_len()],
            t_body_x: vec![Lanes::c(0.0); self.body_states],
            t_body_dx: vec![Lanes::c(0.0); self.body_states],
        }
    }

    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut RotorWorkspace,
    ) {
        self.begin_block(t, x, ws);
        let body0 = self.body0();
        let body = self.params.body.as_ref();
        for j in 0..x.ncols() {
            let xj = column(x, j);
            let hub = body.map(|bp| bp.hub_motion(&xj[body0..body0 + self.body_states]));
            let mut body_loads = [0.0; 6];
            let mut body_slope = [[0.0; 6]; HUB_COMPONENTS];
            self.blades_column(
                j,
                x,
                c,
                dx.as_mut(),
                h.as_mut(),
                ws,
                hub.as_ref(),
                (&mut body_loads, &mut body_slope),
            );
            if let Some(bp) = body {
                // The body's accelerations, then each blade's share of them (§5).
                let dxj = column_mut(dx.as_mut(), j);
                let acc = bp.accelerations(
                    &xj[body0..body0 + self.body_states],
                    &body_loads,
                    &body_slope,
                    &mut dxj[body0..body0 + self.body_states],
                );
                self.add_body_share(dxj, ws, &acc, &bp.hub_components());
            }
        }
        self.wake_block(x, dx, ws);
    }

    fn fast_unsupported(&self) -> Option<String> {
        self.dissimilar.then(|| {
            "the blades are not identical ([[blade_override]] gives one its own dampers or \
             frequencies), so there is no blade symmetry"
                .to_string()
        })
    }

    fn tangent_unsupported(&self) -> Option<String> {
        if self.params.inflow == Inflow::PetersHe && self.params.mean_inflow == MeanInflow::Momentum
        {
            return Some("the momentum mean inflow's fixed point has no tangent model yet".into());
        }
        None
    }

    /// The rotor's variational equations: the blade loop (rigid or elastic), sections and inflow
    /// models run once on [`Dual`] numbers carrying the chunk's directions; the parts that
    /// are linear in the states (λ_i = S(ψ) X_w, τ = Sᵀ f_Z) are the same products over the
    /// block's 1 + L columns; the Peters-He gain solve is differentiated with one
    /// factorization at the point's skew (`GainSolver::solve_tangent`).
    fn tangent_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut RotorWorkspace,
    ) {
        const L: usize = CHUNK_WIDTH;
        assert_eq!(
            x.ncols(),
            1 + L,
            "a tangent block is a point and {L} directions"
        );
        let lambda_f = self.tangent_begin(t, x, c, ws);
        let body0 = self.body0();
        for (i, v) in ws.t_body_x.iter_mut().enumerate() {
            *v = Lanes::from_row(x, body0 + i);
        }
        let body = self.params.body.as_ref();
        let hub = body.map(|bp| bp.hub_motion(&ws.t_body_x));
        let zero = Lanes::c(0.0);
        let mut body_loads = [zero; 6];
        let mut body_slope = [[zero; 6]; HUB_COMPONENTS];
        tangent_blades(
            self,
            x,
            c,
            lambda_f,
            dx.as_mut(),
            h.as_mut(),
            ws,
            hub.as_ref(),
            &mut body_loads,
            &mut body_slope,
        );
        if let Some(bp) = body {
            let acc = bp.accelerations(&ws.t_body_x, &body_loads, &body_slope, &mut ws.t_body_dx);
            for (i, v) in ws.t_body_dx.iter().enumerate() {
                v.write_row(&mut dx, body0 + i);
            }
            self.add_body_share_tangent(&mut dx, ws, &acc, &bp.hub_components());
        }
        self.tangent_wake(x, lambda_f, dx, ws);
    }

    fn trim_error_tangent(
        &self,
        means: &[f64],
        c: &[f64],
        dmeans: &[f64],
        dc: &[f64],
        ddelta: &mut [f64],
    ) {
        let p = &self.params;
        match p.trim_mode {
            TrimMode::Fixed(_) => return,
            TrimMode::Thrust { .. } => {
                ddelta[0] = dmeans[0];
                return;
            }
            TrimMode::Propulsive => {}
        }
        let (ct, ch) = (means[0], means[1]);
        let (dct, dch, dcl, dcm) = (dmeans[0], dmeans[1], dmeans[3], dmeans[4]);
        let (a_s, da) = (c[3], dc[3]);
        let mu = p.advance_ratio;
        match p.trim_form {
            TrimForm::Exact => {
                let (sa, ca) = a_s.sin_cos();
                // d/dα_s of ½ (μ/cos α_s)² f = f μ² sin α_s / cos³ α_s.
                let dcdp = p.flat_plate_area * mu * mu * sa / ca.powi(3);
                ddelta[0] = dct * ca + dch * sa + (-ct * sa + ch * ca) * da;
                ddelta[1] = dct * sa - dch * ca + (ct * ca + ch * sa) * da - dcdp * da;
            }
            TrimForm::SmallAngle => {
                ddelta[0] = dct;
                ddelta[1] = p.weight_coefficient * da - dch;
            }
        }
        ddelta[2] = dcl;
        ddelta[3] = dcm;
    }

    fn trim_error(&self, means: &[f64], c: &[f64], delta: &mut [f64]) {
        let p = &self.params;
        match p.trim_mode {
            TrimMode::Fixed(_) => return,
            TrimMode::Thrust { target, .. } => {
                delta[0] = means[0] - target;
                return;
            }
            TrimMode::Propulsive => {}
        }
        let (ct, ch, cl, cm) = (means[0], means[1], means[3], means[4]);
        let a_s = c[3];
        let mu = p.advance_ratio;
        match p.trim_form {
            TrimForm::Exact => {
                let cdp = 0.5 * (mu / a_s.cos()).powi(2) * p.flat_plate_area;
                delta[0] = ct * a_s.cos() + ch * a_s.sin() - p.weight_coefficient;
                delta[1] = ct * a_s.sin() - ch * a_s.cos() - cdp;
            }
            TrimForm::SmallAngle => {
                delta[0] = ct - p.weight_coefficient;
                delta[1] = p.weight_coefficient * a_s - ch - 0.5 * mu * mu * p.flat_plate_area;
            }
        }
        delta[2] = cl;
        delta[3] = cm;
    }

    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        let mut x = vec![0.0; self.states()];
        let p = &self.params;
        let lmom = if p.advance_ratio > 0.05 {
            p.weight_coefficient / (2.0 * p.advance_ratio)
        } else {
            (p.weight_coefficient / 2.0).sqrt()
        };
        let w0 = p.blades * self.blade_states;
        match p.inflow {
            Inflow::PetersHe => x[w0] = lmom / 3f64.sqrt(),
            Inflow::PittPeters | Inflow::DynamicUniform => x[w0] = lmom,
            Inflow::Frozen => {}
        }
        match p.trim_mode {
            TrimMode::Fixed(_) => return (x, Vec::new()),
            TrimMode::Thrust { fixed, .. } => return (x, vec![fixed[0]]),
            TrimMode::Propulsive => {}
        }
        let c = [
            8f64,
            2.0,
            -4.0,
            if p.advance_ratio > 0.0 { 6.0 } else { 0.0 },
        ]
        .iter()
        .map(|d| d.to_radians())
        .collect();
        (x, c)
    }

    fn state_names(&self) -> Vec<String> {
        let mut v = Vec::with_capacity(self.states());
        for b in 1..=self.params.blades {
            if let Some(el) = self.blade.elastic() {
                let names: Vec<String> = (1..=el.nf)
                    .map(|i| format!("blade{b}.w{i}"))
                    .chain((1..=el.nl).map(|i| format!("blade{b}.v{i}")))
                    .chain((1..=el.nt).map(|i| format!("blade{b}.phi{i}")))
                    .collect();
                v.extend(names.iter().cloned());
                v.extend(names.iter().map(|s| format!("{s}_dot")));
            } else {
                v.push(format!("blade{b}.beta"));
                v.push(format!("blade{b}.beta_dot"));
            }
            if self.lag() {
                v.push(format!("blade{b}.zeta"));
                v.push(format!("blade{b}.zeta_dot"));
            }
            if self.onera() {
                for k in 1..=self.params.elements {
                    for s in ["x1", "y1", "y2", "d1", "d2"] {
                        v.push(format!("blade{b}.e{k}.{s}"));
                    }
                }
            }
        }
        match &self.peters_he {
            Some(ph) => {
                for st in &ph.states {
                    let kind = if st.sine { "beta" } else { "alpha" };
                    v.push(format!("wake.{kind}_{}_{}", st.m, st.n));
                }
            }
            None => match self.params.inflow {
                Inflow::PittPeters => {
                    v.extend(["wake.lambda0", "wake.lambda_s", "wake.lambda_c"].map(String::from))
                }
                Inflow::DynamicUniform => v.push("wake.lambda0".into()),
                _ => {}
            },
        }
        if let Some(bp) = &self.params.body {
            for d in &bp.dofs {
                v.push(format!("body.{}", d.axis.name()));
                v.push(format!("body.{}'", d.axis.name()));
            }
        }
        v
    }

    fn control_names(&self) -> Vec<String> {
        match self.params.trim_mode {
            TrimMode::Propulsive => CONTROL_NAMES.map(String::from).to_vec(),
            TrimMode::Thrust { .. } => vec![CONTROL_NAMES[0].to_string()],
            TrimMode::Fixed(_) => Vec::new(),
        }
    }

    fn trim_integrand_names(&self) -> Vec<String> {
        LOAD_NAMES.map(String::from).to_vec()
    }

    /// The four trim equations of §7 in their order in `trim_error`.
    fn trim_equation_names(&self) -> Vec<String> {
        match self.params.trim_mode {
            TrimMode::Fixed(_) => return Vec::new(),
            TrimMode::Thrust { .. } => return vec!["thrust".to_string()],
            TrimMode::Propulsive => {}
        }
        [
            "vertical_force",
            "propulsive_force",
            "roll_moment",
            "pitch_moment",
        ]
        .map(String::from)
        .to_vec()
    }

    fn trim_advice(&self, name: &str) -> Option<String> {
        let p = &self.params;
        let frozen = p.inflow == Inflow::Frozen;
        Some(match name {
            "propulsive_force" => format!(
                "the rotor cannot produce the propulsive force at advance ratio {}{}: reduce \
                 flight.flat_plate_area or flight.advance_ratio{}",
                p.advance_ratio,
                if frozen { " with frozen inflow" } else { "" },
                if frozen {
                    ", or free the inflow (rotor.inflow = \"dynamic-uniform\" or \"peters-he\")"
                } else {
                    ""
                }
            ),
            "vertical_force" => format!(
                "the rotor cannot carry the weight coefficient {}: reduce \
                 flight.weight_coefficient, or raise blade.solidity or blade.lift_slope (the \
                 blades may be stalled)",
                p.weight_coefficient
            ),
            "roll_moment" | "pitch_moment" => "the cyclic pitch cannot balance the hub moment: \
                 check the advance ratio and the blade stiffness (a very stiff hingeless blade \
                 needs large cyclic), or start from a nearby trim (--start)"
                .to_string(),
            _ => return None,
        })
    }

    /// flap/lag from the largest blade displacement component; "wake" when a wake state
    /// reaches half the largest displacement; "dynamic stall" when an ONERA state is 300
    /// times it (heuristic thresholds, set on the M = 94 baseline);
    /// collective/progressive/regressive from p.
    fn mode_label(
        &self,
        v: &[faer::c64],
        p: Option<i64>,
        _rotating_frequency: f64,
    ) -> Option<String> {
        let disp = self.frequency_states();
        let (mut best, mut best_i) = (0.0, 0);
        for &i in &disp {
            let a = self.frequency_state_weight(i) * v[i].norm();
            if a > best {
                best = a;
                best_i = i;
            }
        }
        // Compare the wake and ONERA components with the largest displacement itself.
        let best = v[best_i].norm();
        let wake0 = self.params.blades * self.blade_states;
        let wmax = v[wake0..wake0 + self.wake_state_count]
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        let body = self.body_mode(v, best);
        if let Some((name, ratio)) = &body {
            // The body carries the mode: blades and wake only follow.
            if *ratio > 2.0 {
                return Some(name.clone());
            }
        }
        // Blade modes carry wake components of a few percent of their largest
        // displacement; wake modes of the order of it (0.78 for the M = 94 wake mode).
        if wmax > 0.5 * best {
            return Some("wake".into());
        }
        if self.onera() {
            let mut amax: f64 = 0.0;
            for b in 0..self.params.blades {
                let el0 = b * self.blade_states + self.structural_states;
                for z in &v[el0..el0 + 5 * self.params.elements] {
                    amax = amax.max(z.norm());
                }
            }
            // Blade modes carry ONERA components ~30-50 times their largest displacement
            // (M = 94), the aerodynamic modes 10³-10⁵ times.
            if amax > 300.0 * best {
                return Some("dynamic stall".into());
            }
        }
        let local = best_i % self.blade_states;
        let dof = match self.blade.elastic() {
            // The elastic blade: which Galerkin coordinate dominates ("flap 1", "lag 2", ...).
            Some(el) => {
                let (kind, i) = if local < el.nf {
                    ("flap", local)
                } else if local < el.nf + el.nl {
                    ("lag", local - el.nf)
                } else {
                    ("torsion", local - el.nf - el.nl)
                };
                format!("{kind} {}", i + 1)
            }
            None if local == 0 => "flap".to_string(),
            None => "lag".to_string(),
        };
        let q = self.params.blades as i64;
        // p comes from the eigenvector's blade-to-blade phase (stability::floquet_modes),
        // the same in both theories.
        let p = p.unwrap_or(0);
        let kind = match p {
            0 => "collective".to_string(),
            // Q = 2: p = 1 is the differential mode, not a progressive one.
            _ if q % 2 == 0 && p.abs() == q / 2 => "differential".to_string(),
            1 => "progressive".to_string(),
            -1 => "regressive".to_string(),
            _ => format!("p={p}"),
        };
        let blade = if q == 1 {
            dof.to_string()
        } else {
            format!("{dof} {kind}")
        };
        Some(match body {
            // Blades and body alike (ground and air resonance).
            Some((name, ratio)) if ratio >= 0.5 => format!("{blade} + {name}"),
            _ => blade,
        })
    }

    /// The elastic blade's coordinates are in different units (bending per R, twist in
    /// rad): weighted by √ of their vacuum stiffness, the dominant one is the one with the
    /// largest share of the mode's strain energy. (Kinetic energy does not tell torsion
    /// from bending: the torsional inertia k_m² is so small that a 5/rev torsion mode's
    /// few percent of flap carry as much kinetic energy as its twist.)
    fn frequency_state_weight(&self, i: usize) -> f64 {
        match self.blade.elastic() {
            Some(_) => self.stiffness_weights[i % self.blade_states],
            None => 1.0,
        }
    }

    /// The blades' structural displacements, the wake's states and the body's
    /// displacements (not their rates).
    fn displacement_states(&self) -> Vec<usize> {
        let mut v = self.frequency_states();
        let wake0 = self.params.blades * self.blade_states;
        v.extend(wake0..wake0 + self.wake_state_count);
        v.extend((0..self.body_states / 2).map(|i| self.body0() + 2 * i));
        v
    }

    fn frequency_states(&self) -> Vec<usize> {
        let mut v = Vec::new();
        for b in 0..self.params.blades {
            match self.blade.elastic() {
                Some(el) => v.extend((0..el.coordinates()).map(|i| b * self.blade_states + i)),
                None => {
                    v.push(b * self.blade_states);
                    if self.lag() {
                        v.push(b * self.blade_states + 2);
                    }
                }
            }
        }
        v
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod series {
    /// The series against the library over [−1/4, 1/4].
    #[test]
    fn small_sin_cos_is_the_sine_to_round_off() {
        for i in -1000..=1000 {
            let y = 0.25 * i as f64 / 1000.0;
            let (s, c) = floquet_shared::dual::Real::sin_cos_small(y);
            let (ls, lc) = y.sin_cos();
            assert!(
                (s - ls).abs() <= 4e-17 && (c - lc).abs() <= 2.3e-16,
                "{y}: {s} {ls} {c} {lc}"
            );
        }
    }
}
