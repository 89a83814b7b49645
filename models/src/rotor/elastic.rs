//! The elastic flap-lag-torsion hingeless blade (`blade_model = "elastic"`,
//! `docs/elastic-blade.md`): moderate-deflection beam equations to second order (§3),
//! reduced by Galerkin's method on the nonrotating uniform-cantilever modes (§2, §4, the
//! reduced equations E1-E3), with the sectional kinematics, pitch and generalized forces of
//! §6 and the hub loads of §7. The aerodynamics, inflow and trim are the rotor's.
//!
//! Per blade the states are q_w (flap), q_v (lag), q_t (torsion), then their rates, then
//! the ONERA states of every station (§8).

// The tensor contractions are written with the indices of the equations they implement.
#![allow(clippy::needless_range_loop)]

use super::blade::{Blade, BladeAero, BladeIn, BladeOut};
use super::body::{
    add, basis_to_body, constant, cross, cross_c, dot as dot3, scale, scale_c, to_blade, to_body,
    BodyOut, HubAccel, HubMotion, HUB_COMPONENTS,
};
use super::gauss_legendre;
use crate::{check, ParamError};
use floquet_shared::dual::Real;

/// Largest number of Galerkin modes of each kind (the quadrature below is sized for it).
pub const MAX_MODES: usize = 24;

/// The `[elastic]` case section (nondimensional: stiffnesses by mΩ²R⁴, lengths by R).
#[derive(Clone, Debug, PartialEq)]
pub struct ElasticParams {
    pub flap_modes: usize,
    pub lag_modes: usize,
    pub torsion_modes: usize,
    /// EI_flap / (mΩ²R⁴).
    pub flap_stiffness: f64,
    /// EI_lag / (mΩ²R⁴).
    pub lag_stiffness: f64,
    /// GJ / (mΩ²R⁴).
    pub torsion_stiffness: f64,
    /// k_m / R, the section's mass radius of gyration (mass along the chord).
    pub mass_radius_of_gyration: f64,
    /// R_s: 0 = principal bending axes do not turn with the pitch, 1 = they turn with it.
    pub structural_coupling: f64,
    /// β_p (rad).
    pub precone: f64,
    /// ζ_m: the viscous damping ratio of every Galerkin coordinate, on its own vacuum
    /// frequency at zero pitch (`modal_damping`; 0 = none).
    pub modal_damping: f64,
    /// The Galerkin functions of flap and lag (not a case key: `Linear` is the
    /// rigid-rotation limit the tests compare with the rigid blade).
    pub basis: GalerkinBasis,
}

/// Which functions the flap and lag bending are expanded in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GalerkinBasis {
    /// The nonrotating clamped-free beam modes (§2): the model.
    Cantilever,
    /// One linear function W = V = (x − e)/ℓ per kind: a rigid rotation about the clamp, the
    /// model document's rigid-blade limit (E6); at most one flap and one lag mode.
    Linear,
}

impl Default for ElasticParams {
    /// The soft-inplane hingeless blade of the model document's examples (E8).
    fn default() -> Self {
        ElasticParams {
            flap_modes: 2,
            lag_modes: 2,
            torsion_modes: 1,
            flap_stiffness: 0.0145,
            lag_stiffness: 0.0267,
            torsion_stiffness: 0.006,
            mass_radius_of_gyration: 0.025,
            structural_coupling: 0.0,
            precone: 0.0,
            modal_damping: 0.0,
            basis: GalerkinBasis::Cantilever,
        }
    }
}

impl ElasticParams {
    /// The ranges of the mode counts (flap, lag, torsion; the case loader reads them here
    /// too). A linear basis holds one flap and one lag mode at most.
    pub const FLAP_MODES: (usize, usize) = (1, MAX_MODES);
    pub const LAG_MODES: (usize, usize) = (0, MAX_MODES);
    pub const TORSION_MODES: (usize, usize) = (0, MAX_MODES);

    pub fn validate(&self) -> Result<(), ParamError> {
        let most = if self.basis == GalerkinBasis::Linear {
            1
        } else {
            MAX_MODES
        };
        let (flap, lag, torsion) = (Self::FLAP_MODES, Self::LAG_MODES, Self::TORSION_MODES);
        check::count(
            "elastic.flap_modes",
            self.flap_modes,
            flap.0,
            most.min(flap.1),
        )?;
        check::count("elastic.lag_modes", self.lag_modes, lag.0, most.min(lag.1))?;
        check::count(
            "elastic.torsion_modes",
            self.torsion_modes,
            torsion.0,
            torsion.1,
        )?;
        check::within(
            "elastic.flap_stiffness",
            self.flap_stiffness,
            0.0,
            true,
            100.0,
            "EI_flap/(mΩ²R⁴)",
        )?;
        check::within(
            "elastic.lag_stiffness",
            self.lag_stiffness,
            0.0,
            true,
            100.0,
            "EI_lag/(mΩ²R⁴)",
        )?;
        check::within(
            "elastic.torsion_stiffness",
            self.torsion_stiffness,
            0.0,
            true,
            100.0,
            "GJ/(mΩ²R⁴)",
        )?;
        check::within(
            "elastic.mass_radius_of_gyration",
            self.mass_radius_of_gyration,
            0.0,
            true,
            0.2,
            "k_m/R",
        )?;
        check::within(
            "elastic.structural_coupling",
            self.structural_coupling,
            0.0,
            false,
            1.0,
            "R_s",
        )?;
        check::within(
            "elastic.precone",
            self.precone,
            -0.2,
            false,
            0.2,
            "β_p (rad)",
        )?;
        check::within(
            "elastic.modal_damping",
            self.modal_damping,
            0.0,
            false,
            1.0,
            "ζ_m",
        )?;
        Ok(())
    }
}

/// One clamped-free beam function φ_i(ξ) = cosh βξ − cos βξ − α(sinh βξ − sin βξ) (§2.1),
/// evaluated in the cancellation-free form of §2 (cosh βξ − α sinh βξ written with
/// exponentials and 1 − α formed without subtraction).
#[derive(Clone, Copy, Debug)]
pub struct CantileverMode {
    pub beta: f64,
    pub alpha: f64,
    one_minus_alpha: f64,
}

impl CantileverMode {
    /// Mode i ≥ 1: the i-th root of cos β cosh β = −1, by Newton on cos β + 1/cosh β.
    pub fn new(i: usize) -> CantileverMode {
        assert!(i >= 1);
        let mut b = if i == 1 {
            1.875
        } else {
            (2.0 * i as f64 - 1.0) * std::f64::consts::PI / 2.0
        };
        for _ in 0..50 {
            let f = b.cos() + 1.0 / b.cosh();
            let df = -b.sin() - b.tanh() / b.cosh();
            let db = f / df;
            b -= db;
            if db.abs() < 1e-15 * b {
                break;
            }
        }
        let (sh, s, c) = (b.sinh(), b.sin(), b.cos());
        let den = sh + s;
        CantileverMode {
            beta: b,
            alpha: (b.cosh() + c) / den,
            one_minus_alpha: (-(-b).exp() + s - c) / den,
        }
    }

    /// (φ, dφ/dξ, d²φ/dξ², ∫₀^ξ φ) at ξ.
    pub fn eval(&self, xi: f64) -> [f64; 4] {
        let (b, a) = (self.beta, self.alpha);
        let bx = b * xi;
        let (ep, em) = (bx.exp(), (-bx).exp());
        // cosh − α sinh and sinh − α cosh.
        let ch = 0.5 * (self.one_minus_alpha * ep + (1.0 + a) * em);
        let sh = 0.5 * (self.one_minus_alpha * ep - (1.0 + a) * em);
        let (s, c) = bx.sin_cos();
        // The antiderivative at 0: sinh 0 − α cosh 0 − sin 0 − α cos 0 = −2α.
        [
            ch - c + a * s,
            b * (sh + s + a * c),
            b * b * (ch + c - a * s),
            (sh - s - a * c + 2.0 * a) / b,
        ]
    }
}

/// Mode functions and their x-derivatives (d/dx = ℓ⁻¹ d/dξ) at one radius.
#[derive(Clone, Debug, Default)]
struct ModeValues {
    w: Vec<f64>,
    wd: Vec<f64>,
    wdd: Vec<f64>,
    v: Vec<f64>,
    vd: Vec<f64>,
    vdd: Vec<f64>,
    /// ∫ₓ¹ V_j (the Coriolis-tension kernel Ā_j of §4).
    v_tail: Vec<f64>,
    t: Vec<f64>,
    td: Vec<f64>,
}

/// What one aerodynamic station needs (§6.1): mode values and the foreshortening and
/// kinematic-twist integrals I^w_k, I^v_k, J_k from the clamp to x_k.
#[derive(Clone, Debug)]
struct Station {
    x: f64,
    w: Vec<f64>,
    wd: Vec<f64>,
    v: Vec<f64>,
    vd: Vec<f64>,
    t: Vec<f64>,
    /// n_f × n_f, row-major.
    iw: Vec<f64>,
    /// n_l × n_l.
    iv: Vec<f64>,
    /// J_{k,ji} = ∫ V_j'' W_i', n_l × n_f.
    j: Vec<f64>,
}

/// The Galerkin tensors of §4 (computed once from the geometry) and the station tables.
/// Matrices are row-major; a tensor T_{k,im} is stored at `(k * rows + i) * cols + m`.
#[derive(Clone, Debug)]
pub struct ElasticBlade {
    pub nf: usize,
    pub nl: usize,
    pub nt: usize,
    /// Clamp radius e and beam length ℓ = 1 − e.
    pub clamp: f64,
    pub length: f64,
    params: ElasticParams,
    pub(super) cos_precone: f64,
    pub(super) sin_precone: f64,
    pub ktw: Vec<f64>,
    pub ktv: Vec<f64>,
    pub bw: Vec<f64>,
    pub bv: Vec<f64>,
    pub bwv: Vec<f64>,
    pub kt: Vec<f64>,
    pub bt: Vec<f64>,
    pub fw: Vec<f64>,
    pub c: Vec<f64>,
    pub gw: Vec<f64>,
    pub gv: Vec<f64>,
    pub hww: Vec<f64>,
    pub hwv: Vec<f64>,
    pub hvv: Vec<f64>,
    /// ∫W_iW_j, ∫V_iV_j, ∫Φ_kΦ_l by quadrature (ℓδ, ℓδ, ℓδ/2 analytically; the equations
    /// use the analytic diagonals, the tests compare).
    pub mw: Vec<f64>,
    pub mv: Vec<f64>,
    pub mt: Vec<f64>,
    stations: Vec<Station>,
    /// 2 ζ_m √(K_ii M_ii) per coordinate: the modal dampers (empty without damping).
    dampers: Vec<f64>,
    /// The span tensors of a moving support (docs/rotor-body.md §3.4), built by
    /// [`ElasticBlade::add_support_tensors`] for a rotor with a body.
    support: Option<SupportTensors>,
}

/// The span integrals over the beam (x from the clamp e to 1, ξ = x − e, unit mass per
/// length) that the blade on a moving support contracts with its state
/// (docs/rotor-body.md §3.4). Bending coordinates are numbered flap then lag; φ_i is W_i
/// or V_j; matrices are n_b × n_b row-major.
#[derive(Clone, Debug)]
struct SupportTensors {
    /// ∫ 1, ∫ ξ, ∫ ξ².
    ell: f64,
    x1: f64,
    x2: f64,
    /// ∫ φ_i and ∫ ξ φ_i.
    p1: Vec<f64>,
    px: Vec<f64>,
    /// ∫ φ_i φ_k (flap and lag alike, so the flap-lag products too).
    m: Vec<f64>,
    /// ∫ I_ik and ∫ ξ I_ik, the foreshortening kernel's integrals (zero across kinds): by
    /// the order of integration swapped, ∫ f(s) (1 − s) ds and ∫ f(s) ½(ℓ² − (s − e)²) ds with
    /// f = φ_i′ φ_k′.
    a: Vec<f64>,
    ax: Vec<f64>,
}

/// Gauss points used for the structural integrals: the integrands are products of up to
/// three mode functions oscillating like sin β_max ξ; 16 per mode plus 32 makes every
/// tensor exact to round-off for the mode counts allowed (tested against twice as many).
pub fn quadrature_points(max_modes: usize) -> usize {
    16 * max_modes.max(1) + 32
}

/// An indexable product of matrices: the helper the tensor loops below fill.
fn tensor(n: usize) -> Vec<f64> {
    vec![0.0; n]
}

/// The Galerkin basis: cantilever bending modes (or the linear shape) and the torsion
/// sines, on the span from the clamp.
struct ModeBasis {
    bending: Vec<CantileverMode>,
    linear: bool,
    clamp: f64,
    len: f64,
    nf: usize,
    nl: usize,
    nt: usize,
}

impl ModeBasis {
    fn new(p: &ElasticParams, clamp: f64) -> ModeBasis {
        let (nf, nl) = (p.flap_modes, p.lag_modes);
        ModeBasis {
            bending: (1..=nf.max(nl)).map(CantileverMode::new).collect(),
            linear: p.basis == GalerkinBasis::Linear,
            clamp,
            len: 1.0 - clamp,
            nf,
            nl,
            nt: p.torsion_modes,
        }
    }

    /// Every mode's value and derivatives at radius `xr`.
    fn values(&self, xr: f64) -> ModeValues {
        let (clamp, len, linear) = (self.clamp, self.len, self.linear);
        let (nf, nl, nt) = (self.nf, self.nl, self.nt);
        let xi = (xr - clamp) / len;
        let mut m = ModeValues::default();
        for (i, mode) in self.bending.iter().enumerate() {
            // (φ, φ′, φ″, ∫₀^ξ φ) in ξ.
            let [f, d, dd, int] = if linear {
                [xi, 1.0, 0.0, 0.5 * xi * xi]
            } else {
                mode.eval(xi)
            };
            let total = if linear { 0.5 } else { mode.eval(1.0)[3] };
            if i < nf {
                m.w.push(f);
                m.wd.push(d / len);
                m.wdd.push(dd / (len * len));
            }
            if i < nl {
                m.v.push(f);
                m.vd.push(d / len);
                m.vdd.push(dd / (len * len));
                m.v_tail.push(len * (total - int));
            }
        }
        for k in 1..=nt {
            let h = (2 * k - 1) as f64 * std::f64::consts::FRAC_PI_2;
            let (s, c) = (h * xi).sin_cos();
            m.t.push(s);
            m.td.push(h * c / len);
        }
        m
    }
}

/// A station's table: the mode values at x_k and the integrals from the clamp to x_k by
/// their own Gauss rule (nodes `g`, weights `gw` on [−1, 1]).
fn station(basis: &ModeBasis, xk: f64, g: &[f64], gw: &[f64]) -> Station {
    let (clamp, nf, nl) = (basis.clamp, basis.nf, basis.nl);
    let m = basis.values(xk);
    let mut st = Station {
        x: xk,
        w: m.w.clone(),
        wd: m.wd.clone(),
        v: m.v.clone(),
        vd: m.vd.clone(),
        t: m.t.clone(),
        iw: tensor(nf * nf),
        iv: tensor(nl * nl),
        j: tensor(nl * nf),
    };
    let span = xk - clamp;
    for (z, wz) in g.iter().zip(gw) {
        let xr = clamp + 0.5 * span * (z + 1.0);
        let wq = 0.5 * span * wz;
        let mm = basis.values(xr);
        for i in 0..nf {
            for l in 0..nf {
                st.iw[i * nf + l] += wq * mm.wd[i] * mm.wd[l];
            }
        }
        for i in 0..nl {
            for l in 0..nl {
                st.iv[i * nl + l] += wq * mm.vd[i] * mm.vd[l];
            }
            for l in 0..nf {
                st.j[i * nf + l] += wq * mm.vdd[i] * mm.wd[l];
            }
        }
    }
    st
}

impl ElasticBlade {
    /// The tensors for clamp radius `clamp` and aerodynamic stations `x` (radii on
    /// (clamp, 1)); `points` Gauss points for the integrals (see [`quadrature_points`]).
    pub fn new(p: &ElasticParams, clamp: f64, x: &[f64], points: usize) -> ElasticBlade {
        let (nf, nl, nt) = (p.flap_modes, p.lag_modes, p.torsion_modes);
        let len = 1.0 - clamp;
        let basis = ModeBasis::new(p, clamp);
        let (g, gw) = gauss_legendre(points);
        let nodes: Vec<(f64, f64, ModeValues)> = g
            .iter()
            .zip(&gw)
            .map(|(z, wz)| {
                let xr = clamp + 0.5 * len * (z + 1.0);
                (xr, 0.5 * len * wz, basis.values(xr))
            })
            .collect();
        let mut b = ElasticBlade {
            nf,
            nl,
            nt,
            clamp,
            length: len,
            params: p.clone(),
            cos_precone: p.precone.cos(),
            sin_precone: p.precone.sin(),
            ktw: tensor(nf * nf),
            ktv: tensor(nl * nl),
            bw: tensor(nf * nf),
            bv: tensor(nl * nl),
            bwv: tensor(nf * nl),
            kt: tensor(nt * nt),
            bt: tensor(nt),
            fw: tensor(nf),
            c: tensor(nf * nl),
            gw: tensor(nl * nf * nf),
            gv: tensor(nl * nl * nl),
            hww: tensor(nt * nf * nf),
            hwv: tensor(nt * nf * nl),
            hvv: tensor(nt * nl * nl),
            mw: tensor(nf * nf),
            mv: tensor(nl * nl),
            mt: tensor(nt * nt),
            stations: Vec::new(),
            dampers: Vec::new(),
            support: None,
        };
        for (xr, wq, m) in &nodes {
            b.add_node(*xr, *wq, m);
        }
        // Station tables: the integrals from the clamp to x_k by their own Gauss rule.
        b.stations = x.iter().map(|&xk| station(&basis, xk, &g, &gw)).collect();
        if p.modal_damping != 0.0 {
            // Each coordinate's own vacuum frequency √(K_ii/M_ii) at zero pitch.
            b.dampers = (0..b.coordinates())
                .map(|i| 2.0 * p.modal_damping * (b.stiffness(i).max(0.0) * b.mass(i)).sqrt())
                .collect();
        }
        b
    }

    /// One Gauss node's share (radius x_r, weight w_q) of every Galerkin tensor.
    fn add_node(&mut self, xr: f64, wq: f64, m: &ModeValues) {
        let (nf, nl, nt) = (self.nf, self.nl, self.nt);
        let tension = 0.5 * (1.0 - xr * xr);
        for i in 0..nf {
            self.fw[i] += wq * xr * m.w[i];
            for l in 0..nf {
                self.mw[i * nf + l] += wq * m.w[i] * m.w[l];
                self.ktw[i * nf + l] += wq * tension * m.wd[i] * m.wd[l];
                self.bw[i * nf + l] += wq * m.wdd[i] * m.wdd[l];
            }
            for j in 0..nl {
                self.bwv[i * nl + j] += wq * m.wdd[i] * m.vdd[j];
                self.c[i * nl + j] += wq * m.w[i] * m.v[j];
            }
        }
        for i in 0..nl {
            for l in 0..nl {
                self.mv[i * nl + l] += wq * m.v[i] * m.v[l];
                self.ktv[i * nl + l] += wq * tension * m.vd[i] * m.vd[l];
                self.bv[i * nl + l] += wq * m.vdd[i] * m.vdd[l];
            }
        }
        for j in 0..nl {
            let a = wq * m.v_tail[j];
            for i in 0..nf {
                for l in 0..nf {
                    self.gw[(j * nf + i) * nf + l] += a * m.wd[i] * m.wd[l];
                }
            }
            for i in 0..nl {
                for l in 0..nl {
                    self.gv[(j * nl + i) * nl + l] += a * m.vd[i] * m.vd[l];
                }
            }
        }
        for k in 0..nt {
            self.bt[k] += wq * m.t[k];
            for l in 0..nt {
                self.mt[k * nt + l] += wq * m.t[k] * m.t[l];
                self.kt[k * nt + l] += wq * m.td[k] * m.td[l];
            }
            let a = wq * m.t[k];
            for i in 0..nf {
                for l in 0..nf {
                    self.hww[(k * nf + i) * nf + l] += a * m.wdd[i] * m.wdd[l];
                }
                for j in 0..nl {
                    self.hwv[(k * nf + i) * nl + j] += a * m.wdd[i] * m.vdd[j];
                }
            }
            for i in 0..nl {
                for l in 0..nl {
                    self.hvv[(k * nl + i) * nl + l] += a * m.vdd[i] * m.vdd[l];
                }
            }
        }
    }

    /// The span tensors of a moving support (docs/rotor-body.md §3.4) by the `points`-point
    /// rule of [`ElasticBlade::new`]. Built only for a rotor with a body.
    pub fn add_support_tensors(&mut self, points: usize) {
        let basis = ModeBasis::new(&self.params, self.clamp);
        let (g, gw) = gauss_legendre(points);
        let (e, len, nf) = (self.clamp, self.length, self.nf);
        let nb = nf + self.nl;
        let mut t = SupportTensors {
            ell: 0.0,
            x1: 0.0,
            x2: 0.0,
            p1: tensor(nb),
            px: tensor(nb),
            m: tensor(nb * nb),
            a: tensor(nb * nb),
            ax: tensor(nb * nb),
        };
        for (z, wz) in g.iter().zip(&gw) {
            let xr = e + 0.5 * len * (z + 1.0);
            let (wq, xi) = (0.5 * len * wz, xr - e);
            let m = basis.values(xr);
            let (phi, slope): (Vec<f64>, Vec<f64>) =
                m.w.iter()
                    .chain(&m.v)
                    .copied()
                    .zip(m.wd.iter().chain(&m.vd).copied())
                    .unzip();
            t.ell += wq;
            t.x1 += wq * xi;
            t.x2 += wq * xi * xi;
            for i in 0..nb {
                t.p1[i] += wq * phi[i];
                t.px[i] += wq * xi * phi[i];
                for k in 0..nb {
                    t.m[i * nb + k] += wq * phi[i] * phi[k];
                    if (i < nf) == (k < nf) {
                        let f = wq * slope[i] * slope[k];
                        t.a[i * nb + k] += f * (1.0 - xr);
                        t.ax[i * nb + k] += f * 0.5 * (len * len - xi * xi);
                    }
                }
            }
        }
        self.support = Some(t);
    }

    /// Generalized coordinates per blade, n_q = n_f + n_l + n_t.
    pub fn coordinates(&self) -> usize {
        self.nf + self.nl + self.nt
    }

    /// D̄ and D̄′ of Eq. (3.6) at control pitch θ: (D̄_ww, D̄_vv, D̄_wv, D̄′_ww, D̄′_vv, D̄′_wv).
    pub fn stiffness_factors(&self, theta: f64) -> [f64; 6] {
        self.factors(theta, (2.0 * theta).sin_cos())
    }

    /// [`ElasticBlade::stiffness_factors`] with (sin 2θ, cos 2θ) given.
    fn factors<D: Real>(&self, theta: D, (s2, c2): (D, D)) -> [D; 6] {
        let p = &self.params;
        let (rs, delta) = (p.structural_coupling, p.lag_stiffness - p.flap_stiffness);
        let (s, c) = theta.sin_cos();
        [
            s * (rs * delta) * s + p.flap_stiffness,
            (s * (rs * delta) * s).rsub(p.lag_stiffness),
            s * (rs * delta) * c,
            s2 * (rs * delta),
            s2 * (-rs * delta),
            (c2 * rs + (1.0 - rs)) * delta,
        ]
    }

    /// The structural left sides of (E1)-(E3) without the mass terms, at control pitch θ
    /// and its second derivative θ̈, for displacements `q` and rates `r` (each n_q long,
    /// flap, lag, torsion): `out[i]` is what M q̈ must balance besides the aerodynamic
    /// forces. Public for the tests (potential, symmetry and vacuum frequencies).
    pub fn structural_forces(
        &self,
        theta: f64,
        theta_dd: f64,
        q: &[f64],
        r: &[f64],
        out: &mut [f64],
    ) {
        self.forces(theta, (2.0 * theta).sin_cos(), theta_dd, q, r, out)
    }

    /// [`ElasticBlade::structural_forces`] with (sin 2θ, cos 2θ) given (the blade's
    /// right-hand side forms them once for this and its sections); in `f64` or with
    /// directional derivatives (the same operations in the same order either way).
    #[inline(always)]
    fn forces<D: Real>(
        &self,
        theta: D,
        twice: (D, D),
        theta_dd: D,
        q: &[D],
        r: &[D],
        out: &mut [D],
    ) {
        let (nf, nl, nt) = (self.nf, self.nl, self.nt);
        let p = &self.params;
        let [dww, dvv, dwv, pww, pvv, pwv] = self.factors(theta, twice);
        let bp = p.precone;
        let (qw, qv, qt) = (&q[..nf], &q[nf..nf + nl], &q[nf + nl..nf + nl + nt]);
        let (rw, rv) = (&r[..nf], &r[nf..nf + nl]);
        let zero = D::c(0.0);
        // Flap (E1).
        for i in 0..nf {
            let mut s = D::c(bp * self.fw[i]);
            for m in 0..nf {
                s += (dww * self.bw[i * nf + m] + self.ktw[i * nf + m]) * qw[m];
            }
            for j in 0..nl {
                s += dwv * self.bwv[i * nl + j] * qv[j] + rv[j] * (2.0 * bp * self.c[i * nl + j]);
            }
            for (k, &t) in qt.iter().enumerate() {
                for m in 0..nf {
                    s += t * pww * self.hww[(k * nf + i) * nf + m] * qw[m];
                }
                for j in 0..nl {
                    s += t * pwv * self.hwv[(k * nf + i) * nl + j] * qv[j];
                }
            }
            for (j, &rvj) in rv.iter().enumerate() {
                for m in 0..nf {
                    s += rvj * 2.0 * self.gw[(j * nf + i) * nf + m] * qw[m];
                }
            }
            out[i] = s;
        }
        // Lag (E2), row l.
        for l in 0..nl {
            let mut s = zero;
            for m in 0..nl {
                // −M^v q_v: the in-plane centrifugal softening (M^v diagonal).
                let soft = if l == m { self.mass(nf + l) } else { 0.0 };
                s += (dvv * self.bv[l * nl + m] + (self.ktv[l * nl + m] - soft)) * qv[m];
            }
            for i in 0..nf {
                s += dwv * self.bwv[i * nl + l] * qw[i] - rw[i] * (2.0 * bp * self.c[i * nl + l]);
            }
            for (k, &t) in qt.iter().enumerate() {
                for i in 0..nf {
                    s += t * pwv * self.hwv[(k * nf + i) * nl + l] * qw[i];
                }
                for m in 0..nl {
                    s += t * pvv * self.hvv[(k * nl + l) * nl + m] * qv[m];
                }
            }
            // Coriolis: −2[q_wᵀ G^w_l ṙ_w + q_vᵀ G^v_l ṙ_v] + 2 Σ_j q̇_v,j (G^v_j q_v)_l.
            let mut cor = zero;
            for i in 0..nf {
                for m in 0..nf {
                    cor -= qw[i] * self.gw[(l * nf + i) * nf + m] * rw[m];
                }
            }
            for i in 0..nl {
                for m in 0..nl {
                    cor -= qv[i] * self.gv[(l * nl + i) * nl + m] * rv[m];
                    cor += rv[i] * self.gv[(i * nl + l) * nl + m] * qv[m];
                }
            }
            out[nf + l] = s + cor * 2.0;
        }
        // Torsion (E3), row k.
        let km2 = p.mass_radius_of_gyration.powi(2);
        let (s2, c2) = twice;
        for k in 0..nt {
            let mut s = (theta_dd + s2 * 0.5) * (km2 * self.bt[k]);
            for m in 0..nt {
                s += qt[m] * (p.torsion_stiffness * self.kt[k * nt + m]);
            }
            s += c2 * km2 * 0.5 * self.length * qt[k];
            let mut quad = zero;
            for i in 0..nf {
                for m in 0..nf {
                    quad += pww * qw[i] * self.hww[(k * nf + i) * nf + m] * qw[m];
                }
                for j in 0..nl {
                    quad += pwv * 2.0 * qw[i] * self.hwv[(k * nf + i) * nl + j] * qv[j];
                }
            }
            for i in 0..nl {
                for m in 0..nl {
                    quad += pvv * qv[i] * self.hvv[(k * nl + i) * nl + m] * qv[m];
                }
            }
            out[nf + nl + k] = s + quad * 0.5;
        }
    }

    /// Rotating natural frequencies in vacuum (per rev) at control pitch θ with the blade
    /// undeformed, lowest first, each with the kind of coordinate that dominates its mode
    /// ("flap", "lag", "torsion"): the generalized eigenproblem K v = ω² M v of the
    /// linearized (E1)-(E3). K is read off [`ElasticBlade::structural_forces`] by central
    /// differences, exact here because the forces are at most quadratic in q.
    pub fn vacuum_frequencies(&self, theta: f64) -> Vec<(f64, &'static str)> {
        let nq = self.coordinates();
        let cols: Vec<Vec<f64>> = (0..nq).map(|j| self.stiffness_column(theta, j)).collect();
        let k = faer::Mat::<f64>::from_fn(nq, nq, |i, j| cols[j][i]);
        // M^(-1/2) K M^(-1/2), symmetrized against round-off.
        let s = faer::Mat::<f64>::from_fn(nq, nq, |i, j| {
            0.5 * (k[(i, j)] + k[(j, i)]) / (self.mass(i) * self.mass(j)).sqrt()
        });
        let Ok(eig) = s.self_adjoint_eigen(faer::Side::Lower) else {
            return Vec::new();
        };
        let mut out: Vec<(f64, &'static str)> = (0..nq)
            .map(|m| {
                let v = eig.U().col(m);
                let (mut best, mut at) = (0.0, 0);
                for i in 0..nq {
                    // In M^(1/2)-scaled coordinates |v_i|² is coordinate i's share of the
                    // mode's kinetic energy.
                    let a = v[i].abs();
                    if a > best {
                        best = a;
                        at = i;
                    }
                }
                let kind = if at < self.nf {
                    "flap"
                } else if at < self.nf + self.nl {
                    "lag"
                } else {
                    "torsion"
                };
                (eig.S().column_vector()[m].max(0.0).sqrt(), kind)
            })
            .collect();
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    /// The diagonal of the vacuum stiffness at θ = 0 per generalized coordinate (its strain
    /// energy per unit amplitude squared, ×2).
    pub fn stiffness(&self, i: usize) -> f64 {
        self.stiffness_column(0.0, i)[i]
    }

    /// Column j of the vacuum stiffness at pitch θ about the undeformed blade, by central
    /// differences (exact: the structural forces are at most quadratic in q).
    fn stiffness_column(&self, theta: f64, j: usize) -> Vec<f64> {
        let nq = self.coordinates();
        let zero = vec![0.0; nq];
        let (mut fp, mut fm) = (vec![0.0; nq], vec![0.0; nq]);
        let mut q = zero.clone();
        q[j] = 1e-3;
        self.structural_forces(theta, 0.0, &q, &zero, &mut fp);
        q[j] = -1e-3;
        self.structural_forces(theta, 0.0, &q, &zero, &mut fm);
        fp.iter().zip(&fm).map(|(a, b)| (a - b) / 2e-3).collect()
    }

    /// The diagonal of the mass matrix per generalized coordinate: ℓ (flap, lag; ℓ/3 for
    /// the linear basis), k_m² ℓ/2 (torsion).
    pub fn mass(&self, i: usize) -> f64 {
        if self.params.basis == GalerkinBasis::Linear && i < self.nf + self.nl {
            // ∫ ξ² dx = ℓ/3 (the beam modes' ℓ holds for their normalization only).
            self.length / 3.0
        } else if i < self.nf + self.nl {
            self.length
        } else {
            self.params.mass_radius_of_gyration.powi(2) * 0.5 * self.length
        }
    }
}

/// The elastic blade as a rotor part: the beam ([`ElasticBlade`]: its Galerkin tensors
/// and stations) with the section aerodynamics it carries.
#[derive(Clone, Debug)]
pub(crate) struct ElasticRotorBlade {
    pub aero: BladeAero,
    pub beam: ElasticBlade,
}

impl Blade for ElasticRotorBlade {
    /// One elastic blade's right-hand side (§9): kinematics per station, the section
    /// aerodynamics, generalized forces (6.6), hub loads (§7) and (E1)-(E3); in `f64` or
    /// with directional derivatives (the same operations in the same order).
    #[inline(always)]
    fn rates<D: Real>(&self, b: BladeIn<'_, D>, o: BladeOut<'_, D>) {
        let (el, air) = (&self.beam, &self.aero);
        let section = &air.section;
        let (nf, nl, nt) = (el.nf, el.nl, el.nt);
        let nq = nf + nl + nt;
        let (sp, cp) = b.azimuth;
        let (th0, th1c, th1s) = b.pitch;
        let theta_c = th0 + th1c * cp + th1s * sp;
        let theta_dd = (-th1c) * cp - th1s * sp;
        // sin 2θ, cos 2θ of the control pitch, once per blade: for the structural stiffness
        // factors and, turned per station by the twist (table) and by the elastic part
        // 2(φ − kinematic twist) (small: a series), for ONERA's attached lift.
        let twice_c = (theta_c * 2.0).sin_cos();
        let x = b.x;
        let (qw, qv, qt) = (&x[..nf], &x[nf..nf + nl], &x[nf + nl..nq]);
        let (rw, rv) = (&x[nq..nq + nf], &x[nq + nf..nq + nf + nl]);
        let (cb, sb) = (el.cos_precone, el.sin_precone);
        let e0 = el.clamp;
        let mu = b.advance_ratio;
        let sq = air.solidity_share;
        let zero = D::c(0.0);
        let mut qaw = [zero; MAX_MODES];
        let mut qav = [zero; MAX_MODES];
        let mut aw = [zero; MAX_MODES];
        let mut av = [zero; MAX_MODES];
        let ons = 2 * nq;
        // As `Iterator::sum` of the products, which starts from −0.0.
        let dot = |a: &[D], b: &[f64]| {
            let mut s = D::c(-0.0);
            for (x, y) in a.iter().zip(b) {
                s += *x * *y;
            }
            s
        };
        let dot2 = |a: &[D], b: &[D]| {
            let mut s = D::c(-0.0);
            for (x, y) in a.iter().zip(b) {
                s += *x * *y;
            }
            s
        };
        // On a moving support: the body's share of every section's air velocity,
        // δV = A₀ + ω × r with A₀ = v_h + Θ × V∞ (blade axes, docs/rotor-body.md §3.1), and
        // the blade's aerodynamic force and moment about the hub centre (rotating axes).
        let support = b.hub.map(|hub| {
            let az = (sp, cp);
            let free = [D::c(mu * cp), D::c(-mu * sp), -b.lambda_f];
            let a0 = add(
                to_blade(hub.velocity, az),
                cross(to_blade(hub.attitude, az), free),
            );
            (hub, to_blade(hub.rate, az), a0)
        });
        let (mut fa, mut ma) = ([zero; 3], [zero; 3]);
        for (k, st) in el.stations.iter().enumerate() {
            let (w, wd, wdot) = (dot(qw, &st.w), dot(qw, &st.wd), dot(rw, &st.w));
            let (v, vd, vdot) = (dot(qv, &st.v), dot(qv, &st.vd), dot(rv, &st.v));
            let phi = dot(qt, &st.t);
            for i in 0..nf {
                aw[i] = dot(qw, &st.iw[i * nf..(i + 1) * nf]);
            }
            for j in 0..nl {
                av[j] = dot(qv, &st.iv[j * nl..(j + 1) * nl]);
            }
            // Foreshortening u and its rate (6.1); I^w, I^v are symmetric.
            let u = (dot2(qw, &aw[..nf]) + dot2(qv, &av[..nl])) * -0.5;
            let udot = -(dot2(&aw[..nf], rw) + dot2(&av[..nl], rv));
            let mut kin = zero;
            for j in 0..nl {
                kin += qv[j] * dot(qw, &st.j[j * nf..(j + 1) * nf]);
            }
            // Position (1.1) and velocity of the elastic axis, rotating components.
            let xe = u + (st.x - e0);
            let r = [xe * cb + e0 - w * sb, v, xe * sb + w * cb];
            let vb = [
                udot * cb - wdot * sb - r[1],
                vdot + r[0],
                udot * sb + wdot * cb,
            ];
            // Section frame (6.2): e2 the chord reference, e3 the blade normal.
            let n2 = (vd * vd + 1.0).sqrt().rdiv(1.0);
            let e2b = [(-vd) * n2, n2, zero];
            let e1x = ((vd * vd + wd * wd) * 0.5).rsub(1.0);
            let c3 = [-wd, (-vd) * wd, e1x + vd * vd];
            let n3 = (c3[0] * c3[0] + c3[1] * c3[1] + c3[2] * c3[2])
                .sqrt()
                .rdiv(1.0);
            let e3b = [c3[0] * n3, c3[1] * n3, c3[2] * n3];
            let coned = |a: [D; 3]| [a[0] * cb - a[2] * sb, a[1], a[0] * sb + a[2] * cb];
            let (e2, e3) = (coned(e2b), coned(e3b));
            // Air velocity relative to the section (6.3).
            let lam = b.lambda_f + b.inflow[k];
            let mut rel = [vb[0] - mu * cp, vb[1] + mu * sp, vb[2] + lam];
            if let Some((_, rate, a0)) = &support {
                rel = add(rel, add(*a0, cross(*rate, r)));
            }
            let ut = rel[0] * e2[0] + rel[1] * e2[1] + rel[2] * e2[2];
            let up = rel[0] * e3[0] + rel[1] * e3[1] + rel[2] * e3[2];
            // Pitch seen by the airfoil (6.4).
            let theta = theta_c + air.twist * (st.x - 0.75) + phi - kin;
            let so = ons + 5 * k;
            let (f3, fl) = if section.onera() {
                let (st_, ct_) = air.stations.twice_twist[k];
                let (s1, c1) = (
                    twice_c.0 * ct_ + twice_c.1 * st_,
                    twice_c.1 * ct_ - twice_c.0 * st_,
                );
                let (se, ce) = ((phi - kin) * 2.0).sin_cos_small();
                let twice_theta = (s1 * ce + c1 * se, c1 * ce - s1 * se);
                section.loads(
                    ut,
                    up,
                    theta,
                    twice_theta,
                    &x[so..so + 5],
                    &mut o.dx[so..so + 5],
                )
            } else {
                section.loads(ut, up, theta, (zero, D::c(1.0)), &[], &mut [])
            };
            // Section force F = f3 e3 − f_L e2 and the virtual displacements (6.5).
            let f = [
                f3 * e3[0] - fl * e2[0],
                f3 * e3[1] - fl * e2[1],
                f3 * e3[2] - fl * e2[2],
            ];
            let wk = air.stations.weight[k];
            if support.is_some() {
                let fw = scale_c(f, wk);
                fa = add(fa, fw);
                ma = add(ma, cross(r, fw));
            }
            for i in 0..nf {
                let du = -aw[i];
                qaw[i] += (f[0] * (du * cb - sb * st.w[i]) + f[2] * (du * sb + cb * st.w[i])) * wk;
            }
            for j in 0..nl {
                let du = -av[j];
                qav[j] += (f[0] * cb * du + f[1] * st.v[j] + f[2] * sb * du) * wk;
            }
            o.fz[k] = f[2] * wk;
            // Hub frame (rotation by ψ_q) and the rotor coefficients (§7).
            let fh = [f[0] * cp - f[1] * sp, f[0] * sp + f[1] * cp, f[2]];
            let rh = [r[0] * cp - r[1] * sp, r[0] * sp + r[1] * cp, r[2]];
            let s = sq * wk;
            o.loads[0] += fh[2] * s;
            o.loads[1] += fh[0] * s;
            o.loads[2] += fh[1] * s;
            o.loads[3] -= (rh[1] * fh[2] - rh[2] * fh[1]) * s;
            o.loads[4] += (rh[2] * fh[0] - rh[0] * fh[2]) * s;
        }
        // Structural equations: M q̈ = (γ/3a) Q^A − (everything else).
        let kappa = air.lock_number / (3.0 * section.lift_slope);
        let mut lhs = [zero; 3 * MAX_MODES];
        el.forces(
            theta_c,
            twice_c,
            theta_dd,
            &x[..nq],
            &x[nq..2 * nq],
            &mut lhs,
        );
        let mut force = [zero; 3 * MAX_MODES];
        for i in 0..nq {
            let qa = if i < nf {
                qaw[i]
            } else if i < nf + nl {
                qav[i - nf]
            } else {
                zero
            };
            let mut fi = qa * kappa - lhs[i];
            if let Some(&c) = el.dampers.get(i) {
                // The modal damper (docs/rotor-body.md §6).
                fi -= x[nq + i] * c;
            }
            force[i] = fi;
        }
        if let Some((hub, rate, _)) = support {
            let body = o
                .body
                .expect("a blade on a moving support returns its body loads");
            let aero = (scale_c(fa, kappa), scale_c(ma, kappa));
            el.on_support(hub, rate, (sp, cp), x, aero, &mut force[..nq], body);
        }
        for i in 0..nq {
            o.dx[i] = x[nq + i];
            o.dx[nq + i] = force[i] / el.mass(i);
        }
    }
}

/// The span integrals of a blade on a moving support (docs/rotor-body.md §3.4), blade
/// axes, to the elastic blade's ordering: blade deflections, rates and the body's rates
/// and accelerations of first order, the foreshortening u of second, every equation to
/// second order.
pub(super) struct SpanTerms<D> {
    /// ∫ r dx and ∫ r rᵀ dx (00, 01, 02, 11, 12, 22) to first order (they multiply the
    /// body's accelerations).
    pub r: [D; 3],
    pub rrt: [D; 6],
    /// The inertial field at q̈ = 0 and zero body acceleration,
    /// A₀ = ü₀ e_a + 2ẑ × ṙ + ẑ × (ẑ × r) + 2ω × v, as ∫ A₀ dx and ∫ r × A₀ dx (second order).
    pub force: [D; 3],
    pub moment: [D; 3],
}

/// The span integrals of one bending coordinate i (blade axes).
pub(super) struct CoordinateTerms<D> {
    /// G_i = ∫ ∂r/∂q_i dx and H_i = ∫ r × ∂r/∂q_i dx (first order: they multiply q̈ and
    /// the body's accelerations).
    pub g: [D; 3],
    pub h: [D; 3],
    /// ∫ ∂r/∂q_i · 2ω × v dx (second order).
    pub coriolis: D,
}

impl ElasticBlade {
    /// The beam on a moving support (docs/rotor-body.md §3.4): adds to the generalized
    /// forces `force` the Coriolis share of the body's rate, −∫ ∂r/∂q_i · 2ω × v dx, and
    /// returns to the body the blade's total hub loads (aerodynamic `aero`, force and
    /// moment about the hub centre in rotating axes, less the inertial reaction) and how
    /// they and the blade's accelerations depend on the hub's accelerations. The blade's
    /// equations and the body's loads share one set of span integrals ([`SpanTerms`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn on_support<D: Real>(
        &self,
        hub: &HubMotion<D>,
        rate: [D; 3],
        az: (f64, f64),
        x: &[D],
        aero: ([D; 3], [D; 3]),
        force: &mut [D],
        mut body: BodyOut<'_, D>,
    ) {
        let zero = D::c(0.0);
        // Summed over the bending coordinates as they come: the inertial reaction of the
        // blade's accelerations at zero body acceleration, Σ q̈_i (G_i, H_i), and per unit
        // hub acceleration component (a_h along the blade's x, y, z, then α) the
        // generalized force −(G_i·a_h + H_i·α) / M_ii and its reaction Σ s_i (G_i, H_i) (§5).
        let (mut f_q, mut m_q) = ([zero; 3], [zero; 3]);
        let mut f_s = [[zero; 3]; HUB_COMPONENTS];
        let mut m_s = [[zero; 3]; HUB_COMPONENTS];
        let accel_slope = &mut *body.accel_slope;
        let t = self.span_terms(x, rate, |i, c| {
            force[i] -= c.coriolis;
            let inv = 1.0 / self.mass(i);
            let a = force[i] * inv;
            f_q = add(f_q, scale(c.g, a));
            m_q = add(m_q, scale(c.h, a));
            let mut per = |k: [HubAccel; 3], comp: [D; 3], plane: bool, axial: bool| {
                let s = [comp[0] * -inv, comp[1] * -inv, comp[2] * -inv];
                for (j, &kj) in k.iter().enumerate() {
                    if (j < 2 && plane) || (j == 2 && axial) {
                        let kj = kj as usize;
                        f_s[kj] = add(f_s[kj], scale(c.g, s[j]));
                        m_s[kj] = add(m_s[kj], scale(c.h, s[j]));
                    }
                }
                if plane {
                    let (x, y) = basis_to_body(s[0], s[1], az);
                    accel_slope[i][k[0] as usize] = x;
                    accel_slope[i][k[1] as usize] = y;
                }
                if axial {
                    accel_slope[i][k[2] as usize] = s[2];
                }
            };
            if hub.translates || hub.heaves {
                per(
                    [HubAccel::X, HubAccel::Y, HubAccel::Z],
                    c.g,
                    hub.translates,
                    hub.heaves,
                );
            }
            if hub.rotates || hub.yaws {
                per(
                    [HubAccel::RotX, HubAccel::RotY, HubAccel::RotZ],
                    c.h,
                    hub.rotates,
                    hub.yaws,
                );
            }
        });
        let (fa, ma) = aero;
        let f = to_body(add(fa, scale_c(add(t.force, f_q), -1.0)), az);
        let m = to_body(add(ma, scale_c(add(t.moment, m_q), -1.0)), az);
        for i in 0..3 {
            body.loads[i] += f[i];
            body.loads[3 + i] += m[i];
        }
        // The reaction at q̈ = 0: ℓ a_h and ∫ r × a_h; α × ∫ r and J α,
        // J = ∫(|r|² 1 − r rᵀ); the disk-plane pairs turned into body X and Y, the shaft
        // components as they are.
        let (s_r, rr) = (t.r, t.rrt);
        let s_rr = rr[0] + rr[3] + rr[5];
        let ell = D::c(self.support.as_ref().map_or(0.0, |s| s.ell));
        let react = |k: HubAccel, f0: [D; 3], m0: [D; 3]| {
            (add(f0, f_s[k as usize]), add(m0, m_s[k as usize]))
        };
        if hub.translates {
            body.subtract_reaction(
                [HubAccel::X, HubAccel::Y],
                az,
                [
                    react(HubAccel::X, [ell, zero, zero], [zero, s_r[2], -s_r[1]]),
                    react(HubAccel::Y, [zero, ell, zero], [-s_r[2], zero, s_r[0]]),
                ],
            );
        }
        if hub.rotates {
            body.subtract_reaction(
                [HubAccel::RotX, HubAccel::RotY],
                az,
                [
                    react(
                        HubAccel::RotX,
                        [zero, -s_r[2], s_r[1]],
                        [s_rr - rr[0], -rr[1], -rr[2]],
                    ),
                    react(
                        HubAccel::RotY,
                        [s_r[2], zero, -s_r[0]],
                        [-rr[1], s_rr - rr[3], -rr[4]],
                    ),
                ],
            );
        }
        if hub.heaves {
            body.subtract_axial_reaction(
                HubAccel::Z,
                az,
                react(HubAccel::Z, [zero, zero, ell], [s_r[1], -s_r[0], zero]),
            );
        }
        if hub.yaws {
            body.subtract_axial_reaction(
                HubAccel::RotZ,
                az,
                react(
                    HubAccel::RotZ,
                    [-s_r[1], s_r[0], zero],
                    [-rr[2], -rr[4], s_rr - rr[5]],
                ),
            );
        }
    }

    /// The span integrals of [`SpanTerms`] from the blade's state `x` and the body's rate
    /// (blade axes), contracted from [`SupportTensors`] (docs/rotor-body.md §3.4, each term
    /// there), and each bending coordinate's [`CoordinateTerms`] handed to `each` as it is
    /// computed (no per-coordinate tables). r = r₀ + r₁ + u e_a with r₀ = e x̂ + ξ e_a,
    /// r₁ = w e_w + v ŷ; the velocity relative to the body v = ṙ + ẑ × r,
    /// v₀ = (e + ξ cβ_p) ŷ.
    #[inline(always)]
    pub(super) fn span_terms<D: Real>(
        &self,
        x: &[D],
        rate: [D; 3],
        mut each: impl FnMut(usize, CoordinateTerms<D>),
    ) -> SpanTerms<D> {
        let t = self
            .support
            .as_ref()
            .expect("a body needs add_support_tensors");
        let (nf, nb, nq) = (self.nf, self.nf + self.nl, self.coordinates());
        let (q, qd) = (&x[..nb], &x[nq..nq + nb]);
        let (cb, sb, e) = (self.cos_precone, self.sin_precone, self.clamp);
        let zero = D::c(0.0);
        let (fl, lg) = (0..nf, nf..nb);
        let kind = |i: usize| if i < nf { fl.clone() } else { lg.clone() };
        // Row i of a matrix times y over the columns `cols`.
        let row = |m: &[f64], y: &[D], i: usize, cols: std::ops::Range<usize>| {
            let mut s = zero;
            for k in cols {
                s += y[k] * m[i * nb + k];
            }
            s
        };
        let sum_c = |a: &[f64], y: &[D], r: std::ops::Range<usize>| {
            let mut s = zero;
            for i in r {
                s += y[i] * a[i];
            }
            s
        };
        // ∫u, ∫u̇, ∫ü₀ (ü without q̈), ∫ξu, ∫ξu̇ (u = −½ qᵀI q, a_i = (I q)_i), and ∫w²,
        // ∫wv, ∫wẇ, ∫wv̇, ∫vv̇ (φ_i w, ... by the rows of ∫φφ).
        let (mut u, mut u_d, mut u_dd, mut xu, mut xu_d) = (zero, zero, zero, zero, zero);
        let (mut ww, mut wv, mut wwd, mut wvd, mut vvd) = (zero, zero, zero, zero, zero);
        for i in 0..nb {
            let (aq, aqd, axq) = (
                row(&t.a, q, i, kind(i)),
                row(&t.a, qd, i, kind(i)),
                row(&t.ax, q, i, kind(i)),
            );
            u += q[i] * aq;
            u_d += qd[i] * aq;
            u_dd += qd[i] * aqd;
            xu += q[i] * axq;
            xu_d += qd[i] * axq;
            if i < nf {
                let m_vd = row(&t.m, qd, i, lg.clone());
                ww += q[i] * row(&t.m, q, i, fl.clone());
                wv += q[i] * row(&t.m, q, i, lg.clone());
                wwd += q[i] * row(&t.m, qd, i, fl.clone());
                wvd += q[i] * m_vd;
            } else {
                vvd += q[i] * row(&t.m, qd, i, lg.clone());
            }
        }
        let (u, u_d, u_dd, xu, xu_d) = (u * -0.5, -u_d, -u_dd, xu * -0.5, -xu_d);
        // ∫w, ∫v, ∫ξw, ∫ξv and their rates.
        let (pf, pl) = (sum_c(&t.p1, q, fl.clone()), sum_c(&t.p1, q, lg.clone()));
        let (xf, xl) = (sum_c(&t.px, q, fl.clone()), sum_c(&t.px, q, lg.clone()));
        let (pfd, pld) = (sum_c(&t.p1, qd, fl.clone()), sum_c(&t.p1, qd, lg.clone()));
        let (xfd, xld) = (sum_c(&t.px, qd, fl.clone()), sum_c(&t.px, qd, lg.clone()));
        let (ea, ew) = ([cb, 0.0, sb], [-sb, 0.0, cb]);
        // a e_w + b ŷ.
        let bend = |a: D, b: D| [a * -sb, b, a * cb];
        let zc = |v: [D; 3]| [-v[1], v[0], zero]; // ẑ × v
        let (ell, x1, x2) = (t.ell, t.x1, t.x2);
        // ∫r₀, ∫r₁, ∫ξr₁, ∫ṙ₁, ∫ξṙ₁.
        let r0 = [ell * e + x1 * cb, 0.0, x1 * sb];
        let (r1, r1x) = (bend(pf, pl), bend(xf, xl));
        let (r1d, r1xd) = (bend(pfd, pld), bend(xfd, xld));
        let s_r = add(constant(r0), r1);
        // ∫A₀ = ∫ü₀ e_a + 2ẑ × ∫ṙ + ẑ × (ẑ × ∫r) + 2ω × ∫v, ∫v to first order.
        let r_2 = add(s_r, [u * cb, zero, u * sb]);
        let rd_2 = add(r1d, [u_d * cb, zero, u_d * sb]);
        let v_1 = add(r1d, zc(s_r));
        let force = [
            u_dd * cb - rd_2[1] * 2.0 - r_2[0],
            rd_2[0] * 2.0 - r_2[1],
            u_dd * sb,
        ];
        let force = add(force, scale_c(cross(rate, v_1), 2.0));
        // ∫ r × A₀ term by term (§3.4): ü₀ with r₀; 2 r × (ẑ × ṙ) over r₀ṙ₁, r₀ṙ₂, r₁ṙ₁;
        // the centrifugal ∫ r × (ẑ × (ẑ × r)) = (∫r_z r_y, −∫r_z r_x, 0); and
        // 2 ∫ r × (ω × v) = 2 Σ [ω (a·b) − a (b·ω)] over ∫ v rᵀ = Σ a bᵀ.
        let mut moment = [zero, u_dd * (-sb * e), zero];
        let zr1d = zc(r1d);
        let rzr = add(
            add([zero, zero, zr1d[1] * e], cross_c(ea, zc(r1xd))),
            add(
                [xu_d * (-sb * cb), zero, (u_d * e + xu_d * cb) * cb],
                [wwd * (sb * cb), wvd * -cb, wwd * (sb * sb) + vvd],
            ),
        );
        moment = add(moment, scale_c(rzr, 2.0));
        let szy = xl * sb + wv * cb;
        let szx = (u + x1) * (e * sb)
            + pf * (e * cb)
            + (xu * 2.0 + x2) * (sb * cb)
            + xf * (cb * cb - sb * sb)
            - ww * (sb * cb);
        moment = add(moment, [szy, -szx, zero]);
        let c0 = [
            e * e * ell + e * cb * x1 + (e * x1 + cb * x2) * cb,
            0.0,
            (e * x1 + cb * x2) * sb,
        ];
        let c = add(constant(c0), bend(pf * e + xf * cb, pl * e + xl * cb));
        let v1 = add(r1d, zc(r1));
        let v1x = add(r1xd, zc(r1x));
        let mut wv_pairs = [zero; 3];
        for (a, b) in [
            (constant([0.0, 1.0, 0.0]), c),
            (scale_c(v1, e), constant([1.0, 0.0, 0.0])),
            (v1x, constant(ea)),
        ] {
            let ab = dot3(a, b);
            let bw = dot3(b, rate);
            for k in 0..3 {
                wv_pairs[k] += rate[k] * ab - a[k] * bw;
            }
        }
        moment = add(moment, scale_c(wv_pairs, 2.0));
        // ∫ r rᵀ to first order: ∫ r₀r₀ᵀ + e (x̂ ∫r₁ᵀ + ∫r₁ x̂ᵀ) + (e_a ∫ξr₁ᵀ + ∫ξr₁ e_aᵀ).
        let upper = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        let r0m = [e, 0.0, 0.0];
        let mut rrt = [zero; 6];
        for (n, (k, l)) in upper.into_iter().enumerate() {
            let s0 =
                ell * r0m[k] * r0m[l] + x1 * (r0m[k] * ea[l] + ea[k] * r0m[l]) + x2 * ea[k] * ea[l];
            rrt[n] =
                D::c(s0) + (r1[l] * r0m[k] + r1[k] * r0m[l]) + (r1x[l] * ea[k] + r1x[k] * ea[l]);
        }
        // Per bending coordinate: G_i = ∫φ_i e_i − ∫a_i e_a; H_i = ∫φ_i (r₀ + r₁) × e_i
        // − e ∫a_i x̂ × e_a; and ∫ g_i · 2ω × v = 2ω · [∫φ_i v × e_i − ∫a_i v₀ × e_a].
        let (y_ea, x_ea) = ([sb, 0.0, -cb], [0.0, -sb, 0.0]);
        for i in 0..nb {
            let dir = if i < nf { ew } else { [0.0, 1.0, 0.0] };
            let (p1, px) = (t.p1[i], t.px[i]);
            let (aq, axq) = (row(&t.a, q, i, kind(i)), row(&t.ax, q, i, kind(i)));
            let (m_w, m_v) = (row(&t.m, q, i, fl.clone()), row(&t.m, q, i, lg.clone()));
            let (m_wd, m_vd) = (row(&t.m, qd, i, fl.clone()), row(&t.m, qd, i, lg.clone()));
            let g = [0, 1, 2].map(|k| D::c(p1 * dir[k]) - aq * ea[k]);
            let r_phi = add(constant([e * p1 + px * cb, 0.0, px * sb]), bend(m_w, m_v));
            let h = add(
                scale_c(cross_c(dir, r_phi), -1.0),
                scale_c(constant::<D>(x_ea), -e).map(|c| c * aq),
            );
            let v_phi = [
                -m_v - m_wd * sb,
                m_vd - m_w * sb + D::c(e * p1 + cb * px),
                m_wd * cb,
            ];
            let k = add(
                scale_c(cross_c(dir, v_phi), -1.0),
                constant::<D>(y_ea).map(|c| c * (aq * -e - axq * cb)),
            );
            each(
                i,
                CoordinateTerms {
                    g,
                    h,
                    coriolis: dot3(rate, k) * 2.0,
                },
            );
        }
        SpanTerms {
            r: s_r,
            rrt,
            force,
            moment,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;
