//! A nonlinear test system with controls and Q-fold symmetry: Q identical forced Duffing
//! oscillators ("blades") at azimuths ψ_q = ψ + 2π(q−1)/Q, coupled to their ring
//! neighbours and to one shared lag state w (a stand-in for a wake):
//!
//! u_q'' + 2ζω u_q' + ω²(1 + ε cos ψ_q) u_q + α u_q³
//!     = c₁ + c₂ sin ψ_q + b cos ψ_q − κ w + k_r (u_{q+1} − 2u_q + u_{q−1})
//! τ w' = −w + (1/Q) Σ_q u_q
//!
//! Trim: the period means of (1/Q) Σ u_q and (2/Q) Σ u_q sin ψ_q equal two targets. Both
//! integrands are symmetric sums over the blades, so they are ΔT-periodic on the orbit
//! (the analogue of the paper's Eq. 16) and the fast and classical trims coincide.

use crate::{check, ParamError};
use faer::{MatMut, MatRef};
use floquet_shared::columns::CHUNK_WIDTH;
use floquet_shared::dual::{Dual, Real};
use floquet_shared::permutation::BladeShift;
use floquet_shared::system::PeriodicSystem;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub struct DuffingParams {
    pub blades: usize,
    pub omega: f64,
    pub damping: f64,
    pub modulation: f64,
    pub cubic: f64,
    pub forcing: f64,
    pub coupling: f64,
    pub ring: f64,
    pub lag: f64,
    /// Targets of the mean response and of the first sine harmonic.
    pub targets: [f64; 2],
}

impl Default for DuffingParams {
    fn default() -> Self {
        DuffingParams {
            blades: 3,
            omega: 1.4,
            damping: 0.08,
            modulation: 0.3,
            cubic: 0.8,
            forcing: 0.2,
            coupling: 0.4,
            ring: 0.15,
            lag: 1.5,
            targets: [0.3, 0.1],
        }
    }
}

#[derive(Clone, Debug)]
pub struct DuffingRing {
    p: DuffingParams,
    shift: BladeShift,
}

impl DuffingParams {
    /// Checks every parameter (errors name the case key `duffing.…`).
    pub fn validate(&self) -> Result<(), ParamError> {
        let p = self;
        if !(1..=1000).contains(&p.blades) {
            return Err(check::err(
                "duffing.blades",
                format!("expected 1 ≤ Q ≤ 1000, found {}", p.blades),
            ));
        }
        check::positive("duffing.omega", p.omega)?;
        check::nonneg("duffing.damping", p.damping)?;
        check::finite("duffing.modulation", p.modulation)?;
        check::nonneg("duffing.cubic", p.cubic)?;
        check::finite("duffing.forcing", p.forcing)?;
        check::finite("duffing.coupling", p.coupling)?;
        check::finite("duffing.ring", p.ring)?;
        check::positive("duffing.lag", p.lag)?;
        check::finite("duffing.targets[0]", p.targets[0])?;
        check::finite("duffing.targets[1]", p.targets[1])?;
        Ok(())
    }
}

impl DuffingRing {
    /// The ring for validated parameters ([`DuffingParams::validate`]).
    pub fn try_new(p: DuffingParams) -> Result<DuffingRing, ParamError> {
        p.validate()?;
        Ok(DuffingRing::build(p))
    }

    /// Panics with the parameter's error when one is out of range (use
    /// [`DuffingRing::try_new`] for parameters from users).
    pub fn new(p: DuffingParams) -> DuffingRing {
        DuffingRing::try_new(p).unwrap_or_else(|e| panic!("invalid Duffing parameters: {e}"))
    }

    fn build(p: DuffingParams) -> DuffingRing {
        let q = p.blades;
        DuffingRing {
            shift: BladeShift::new(q, 2, 2 * q + 1),
            p,
        }
    }

    pub fn params(&self) -> &DuffingParams {
        &self.p
    }
}

impl DuffingRing {
    /// One column's rates and trim integrands, in `f64` or with directional derivatives
    /// (the same operations in the same order): `x(i)` reads state i, `dx`, `h` receive the
    /// rates and the two integrands.
    #[inline(always)]
    fn column<D: Real>(
        &self,
        t: f64,
        x: impl Fn(usize) -> D,
        c: [D; 2],
        mut dx: impl FnMut(usize, D),
        mut h: impl FnMut(usize, D),
    ) {
        let p = &self.p;
        let q = p.blades;
        let w_idx = 2 * q;
        let qf = q as f64;
        let w = x(w_idx);
        let (mut mean, mut sine) = (D::c(0.0), D::c(0.0));
        for b in 0..q {
            let psi = t + 2.0 * PI * b as f64 / qf;
            let (s, co) = psi.sin_cos();
            let u = x(2 * b);
            let v = x(2 * b + 1);
            let up = x(2 * ((b + 1) % q));
            let um = x(2 * ((b + q - 1) % q));
            let acc = c[0] + c[1] * s + p.forcing * co - w * p.coupling
                + (up - u * 2.0 + um) * p.ring
                - v * (2.0 * p.damping * p.omega)
                - u * (p.omega * p.omega * (1.0 + p.modulation * co))
                - u * p.cubic * u * u;
            dx(2 * b, v);
            dx(2 * b + 1, acc);
            mean += u;
            sine += u * s;
        }
        dx(w_idx, (-w + mean / qf) / p.lag);
        h(0, mean / qf);
        h(1, sine * 2.0 / qf);
    }
}

impl PeriodicSystem for DuffingRing {
    type Workspace = ();

    fn states(&self) -> usize {
        2 * self.p.blades + 1
    }

    fn controls(&self) -> usize {
        2
    }

    fn trim_integrands(&self) -> usize {
        2
    }

    fn symmetry(&self) -> &BladeShift {
        &self.shift
    }

    fn workspace(&self, _width: usize) {}

    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        _ws: &mut (),
    ) {
        for j in 0..x.ncols() {
            self.column(
                t,
                |i| x[(i, j)],
                [c[(0, j)], c[(1, j)]],
                |i, v| dx[(i, j)] = v,
                |k, v| h[(k, j)] = v,
            );
        }
    }

    fn tangent_unsupported(&self) -> Option<String> {
        None
    }

    /// The same column code on [`Dual`] numbers carrying the chunk's directions.
    fn tangent_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        _ws: &mut (),
    ) {
        type Lanes = Dual<CHUNK_WIDTH>;
        self.column(
            t,
            |i| Lanes::from_row(x, i),
            [Lanes::from_row(c, 0), Lanes::from_row(c, 1)],
            |i, v| v.write_row(&mut dx, i),
            |k, v| v.write_row(&mut h, k),
        );
    }

    fn trim_error_tangent(&self, _: &[f64], _: &[f64], dm: &[f64], _: &[f64], dd: &mut [f64]) {
        dd[0] = dm[0];
        dd[1] = dm[1];
    }

    fn trim_error(&self, means: &[f64], _c: &[f64], delta: &mut [f64]) {
        delta[0] = means[0] - self.p.targets[0];
        delta[1] = means[1] - self.p.targets[1];
    }

    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; self.states()], vec![0.0, 0.0])
    }

    fn state_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for b in 1..=self.p.blades {
            v.push(format!("blade{b}.u"));
            v.push(format!("blade{b}.v"));
        }
        v.push("w".into());
        v
    }

    fn control_names(&self) -> Vec<String> {
        vec!["mean_force".into(), "sine_force".into()]
    }

    fn frequency_states(&self) -> Vec<usize> {
        (0..self.p.blades).map(|b| 2 * b).collect()
    }
}
