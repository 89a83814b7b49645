//! The rotor on a moving support (docs/rotor-body.md) against references written here,
//! independently of the model's code:
//!
//! - Coleman's constant-coefficient multiblade system (collective and cyclic lag plus the
//!   hub; M, C, K below) for Q ≥ 3 on isotropic and anisotropic supports, and the
//!   instability band it predicts;
//! - a direct integration of the individual-blade linearized equations (the blades' lag
//!   and the hub's x, y) where no constant-coefficient form exists: two blades on an
//!   anisotropic support, and one lag damper inoperative on four blades;
//! - the Jacobi integral E − Ω L_z of blades and body, from the element positions and
//!   velocities in ground axes, along a nonlinear trajectory (vacuum, no dampers,
//!   isotropic support);
//! - reciprocal multipliers without dampers (a Hamiltonian linearization), with roll and
//!   pitch;
//! - fast = classical theory with a body, and the right-hand side and tangent contracts.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::rotor::Rotor;
use floquet_shared::dual::{Dual, Real};
use floquet_shared::faer::linalg::solvers::{DenseSolveCore, Solve};
use floquet_shared::faer::{c64, Mat};
use floquet_shared::integrate::Method;
use floquet_shared::shooting::Theory;
use floquet_shared::system::PeriodicSystem;
use floquet_shared::testing::check_system;
use floquet_tests::*;
use std::f64::consts::PI;

/// A vacuum rotor case (γ = 0, fixed controls) with the given blade and body lines.
fn vacuum_case(blades: usize, hinge: f64, blade: &str, rest: &str) -> String {
    format!(
        r#"kind = "rotor"
name = "vacuum"
[rotor]
blades = {blades}
elements = 1
blade_model = "flap-lag"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
hinge_offset = {hinge}
[flight]
advance_ratio = 0.0
[blade]
lock_number = 0.0
{blade}
[trim]
mode = "none"
{rest}
"#
    )
}

fn rotor(text: &str) -> Rotor {
    match parse_case(text, "test")
        .unwrap_or_else(|e| panic!("{e}"))
        .system
    {
        CaseSystem::Rotor(r) => r,
        _ => unreachable!(),
    }
}

/// The Floquet multipliers over 2π (classical theory, DOP853 at rtol 1e-10).
fn multipliers(sys: &Rotor, theory: Theory) -> Vec<c64> {
    let sol = trim(sys, &setup(theory, Method::Dop853, 48));
    let q = sys.symmetry().blades() as i32;
    modes(sys, &sol)
        .iter()
        .map(|m| match theory {
            Theory::Classical => m.eigenvalue,
            Theory::Fast => m.eigenvalue.powi(q),
        })
        .collect()
}

fn eigenvalues(a: &Mat<f64>) -> Vec<c64> {
    a.as_ref().eigenvalues().expect("eigenvalues")
}

/// The roots of s² + η s + ν² = 0.
fn oscillator(eta: f64, nu: f64) -> [c64; 2] {
    let d = c64::new(eta * eta / 4.0 - nu * nu, 0.0).sqrt();
    [c64::new(-eta / 2.0, 0.0) + d, c64::new(-eta / 2.0, 0.0) - d]
}

fn exp2pi(s: c64) -> c64 {
    (s * (2.0 * PI)).exp()
}

/// One support axis: mass, frequency, damping ratio.
#[derive(Clone, Copy)]
struct Axis {
    mass: f64,
    freq: f64,
    damping: f64,
}

/// Coleman's ground-resonance system (lag-hinged uniform blades on an x-y support, Q ≥ 3),
/// q = [ζc, ζs, x, y]: M q″ + C q′ + K q = 0 with σ = 3/(2(1 − e)) and a = (1 − e)/2
/// (derived from the exact Lagrangian of the lag-hinged rods and the hub, then the
/// multiblade transformation; tests/reference/coleman-derivation.md). Its eight exponents.
fn coleman_exponents(q: usize, e: f64, nu: f64, eta: f64, x: Axis, y: Axis) -> Vec<c64> {
    let qf = q as f64;
    let (sigma, a) = (1.5 / (1.0 - e), 0.5 * (1.0 - e));
    let m = Mat::from_fn(4, 4, |i, j| {
        [
            [1.0, 0.0, 0.0, -sigma],
            [0.0, 1.0, sigma, 0.0],
            [0.0, qf * a / 2.0, x.mass + qf, 0.0],
            [-qf * a / 2.0, 0.0, 0.0, y.mass + qf],
        ][i][j]
    });
    let c = [
        [eta, 2.0, 0.0, 0.0],
        [-2.0, eta, 0.0, 0.0],
        [0.0, 0.0, 2.0 * x.damping * x.freq * x.mass, 0.0],
        [0.0, 0.0, 0.0, 2.0 * y.damping * y.freq * y.mass],
    ];
    let k = [
        [nu * nu - 1.0, eta, 0.0, 0.0],
        [-eta, nu * nu - 1.0, 0.0, 0.0],
        [0.0, 0.0, x.mass * x.freq * x.freq, 0.0],
        [0.0, 0.0, 0.0, y.mass * y.freq * y.freq],
    ];
    let minv = m.as_ref().partial_piv_lu().inverse();
    let ck = Mat::from_fn(4, 8, |i, j| if j < 4 { k[i][j] } else { c[i][j - 4] });
    let mck = &minv * &ck;
    let a8 = Mat::from_fn(8, 8, |i, j| {
        if i < 4 {
            (j == i + 4) as u8 as f64
        } else {
            -mck[(i - 4, j)]
        }
    });
    eigenvalues(&a8)
}

/// Every multiplier of the vacuum flap-lag rotor on an x-y support (Q ≥ 3): flap
/// (β″ + η_β β′ + P² β = 0, each blade), collective (and differential, even Q) lag
/// (ζ″ + η ζ′ + ν² ζ = 0), and Coleman's eight.
fn coleman_multipliers(
    q: usize,
    e: f64,
    flap: f64,
    nu: f64,
    eta: f64,
    x: Axis,
    y: Axis,
) -> Vec<c64> {
    let mut z = Vec::new();
    for _ in 0..q {
        z.extend(oscillator(0.0, flap).map(exp2pi));
    }
    for _ in 0..q - 2 {
        // Collective, differential and the higher cyclic pairs all follow the isolated
        // blade's lag equation in the rotating frame (their multipliers are frame-free).
        z.extend(oscillator(eta, nu).map(exp2pi));
    }
    z.extend(
        coleman_exponents(q, e, nu, eta, x, y)
            .into_iter()
            .map(exp2pi),
    );
    z
}

fn support_lines(x: Axis, y: Axis) -> String {
    format!(
        "[body]\nx = {{ mass = {}, frequency = {}, damping = {} }}\ny = {{ mass = {}, frequency = {}, damping = {} }}\n",
        x.mass, x.freq, x.damping, y.mass, y.freq, y.damping
    )
}

#[test]
fn ground_resonance_equals_colemans_constant_coefficient_system() {
    let iso = Axis {
        mass: 85.0,
        freq: 0.6,
        damping: 0.0,
    };
    let cases = [
        (4, 0.05, 0.3, 0.0, iso, iso),
        (4, 0.05, 0.3, 0.05, iso, iso),
        (
            3,
            0.05,
            0.3,
            0.05,
            Axis {
                mass: 85.0,
                freq: 0.6,
                damping: 0.02,
            },
            Axis {
                mass: 35.0,
                freq: 0.75,
                damping: 0.03,
            },
        ),
        (
            4,
            0.08,
            0.45,
            0.02,
            Axis {
                mass: 30.0,
                freq: 0.5,
                damping: 0.01,
            },
            Axis {
                mass: 50.0,
                freq: 0.9,
                damping: 0.04,
            },
        ),
    ];
    let flap = 1.1;
    for (q, e, nu, eta, x, y) in cases {
        let text = vacuum_case(
            q,
            e,
            &format!("flap_frequency = {flap}\nlag_frequency = {nu}\nlag_damping = {eta}"),
            &support_lines(x, y),
        );
        let sys = rotor(&text);
        let reference = coleman_multipliers(q, e, flap, nu, eta, x, y);
        for theory in [Theory::Classical, Theory::Fast] {
            let z = multipliers(&sys, theory);
            let d = match_sets(&z, &reference);
            assert!(
                d < 1e-8,
                "Q = {q}, e = {e}, ν = {nu}, η = {eta}, {theory:?}: {d:.2e}"
            );
        }
    }
    // The published numbers of the isotropic Q = 4 case (Coleman's unstable root at ω = 0.6).
    let s = coleman_exponents(4, 0.05, 0.3, 0.0, iso, iso);
    assert!(s
        .iter()
        .any(|s| (s - c64::new(0.01368683, 0.63164522)).norm() < 1e-8));
}

/// Along the support frequency, the model's least-damped exponent follows Coleman's
/// everywhere, so the unstable band is where the constant-coefficient system puts it
/// (0.59691 < ω < 0.88676 undamped), and a weaker lag damper widens it.
#[test]
fn the_instability_band_is_colemans_and_a_weaker_damper_widens_it() {
    let (flap, nu, e) = (1.1, 0.3, 0.05);
    let mut widths = Vec::new();
    for eta in [0.04, 0.01] {
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for k in 0..=12 {
            let w = 0.45 + 0.05 * k as f64;
            let ax = Axis {
                mass: 85.0,
                freq: w,
                damping: 0.03,
            };
            let sys = rotor(&vacuum_case(
                4,
                e,
                &format!("flap_frequency = {flap}\nlag_frequency = {nu}\nlag_damping = {eta}"),
                &support_lines(ax, ax),
            ));
            let worst =
                |z: &[c64]| z.iter().map(|z| z.norm()).fold(0.0, f64::max).ln() / (2.0 * PI);
            let model = worst(&multipliers(&sys, Theory::Fast));
            let reference = coleman_exponents(4, e, nu, eta, ax, ax)
                .iter()
                .map(|s| s.re)
                .fold(f64::NEG_INFINITY, f64::max);
            let reference = reference.max(worst(&coleman_multipliers(4, e, flap, nu, eta, ax, ax)));
            assert!(
                (model - reference).abs() < 1e-9,
                "η = {eta}, ω = {w}: σ {model} against {reference}"
            );
            if reference > 1e-6 {
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        assert!(hi > lo, "η = {eta}: no unstable support frequency found");
        widths.push(hi - lo);
    }
    println!("band widths {widths:?}");
    assert!(widths[1] > widths[0], "band widths {widths:?}");
}

/// The classical RK4 stages beyond the first, and the stage point.
struct Rk4Scratch {
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
}

impl Rk4Scratch {
    fn new(n: usize) -> Rk4Scratch {
        Rk4Scratch {
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            tmp: vec![0.0; n],
        }
    }
}

/// One classical RK4 step of s′ = f(t, s) from t to t + h, given k1 = f(t, s) (the
/// tests' own integrator, independent of the engine's). Indexed like the tableau.
#[allow(clippy::needless_range_loop)]
fn rk4_step(
    mut f: impl FnMut(f64, &[f64], &mut [f64]),
    t: f64,
    h: f64,
    s: &mut [f64],
    k1: &[f64],
    r: &mut Rk4Scratch,
) {
    let n = s.len();
    for i in 0..n {
        r.tmp[i] = s[i] + 0.5 * h * k1[i];
    }
    f(t + 0.5 * h, &r.tmp, &mut r.k2);
    for i in 0..n {
        r.tmp[i] = s[i] + 0.5 * h * r.k2[i];
    }
    f(t + 0.5 * h, &r.tmp, &mut r.k3);
    for i in 0..n {
        r.tmp[i] = s[i] + h * r.k3[i];
    }
    f(t + h, &r.tmp, &mut r.k4);
    for i in 0..n {
        s[i] += h / 6.0 * (k1[i] + 2.0 * r.k2[i] + 2.0 * r.k3[i] + r.k4[i]);
    }
}

/// The individual-blade linearized equations (lag ζ_q and hub x, y; blade q at
/// ψ_q = ψ + 2π(q − 1)/Q): ζ_q″ + η_q ζ_q′ + ν_q² ζ_q + σ(x″ sin ψ_q − y″ cos ψ_q) = 0,
/// (μ_x + Q) x″ + 2ζ_xω_xμ_x x′ + μ_xω_x² x + a Σ_q (ζ_q sin ψ_q)″ = 0,
/// (μ_y + Q) y″ + 2ζ_yω_yμ_y y′ + μ_yω_y² y − a Σ_q (ζ_q cos ψ_q)″ = 0; valid for any Q ≥ 2.
/// Their monodromy over 2π by RK4 with 40,000 steps.
fn direct_lag_hub_monodromy(e: f64, blades: &[(f64, f64)], x: Axis, y: Axis) -> Mat<f64> {
    let q = blades.len();
    let qf = q as f64;
    let (sigma, a) = (1.5 / (1.0 - e), 0.5 * (1.0 - e));
    let n = q + 2;
    let rhs = |t: f64, s: &[f64], ds: &mut [f64]| {
        let (pos, vel) = s.split_at(n);
        // Mass matrix and forcing of [ζ_1..ζ_Q, x, y]″.
        let mut m = Mat::<f64>::zeros(n, n);
        let mut f = vec![0.0; n];
        for (i, &(eta, nu)) in blades.iter().enumerate() {
            let (sp, cp) = (t + 2.0 * PI * i as f64 / qf).sin_cos();
            m[(i, i)] = 1.0;
            m[(i, q)] = sigma * sp;
            m[(i, q + 1)] = -sigma * cp;
            f[i] = -eta * vel[i] - nu * nu * pos[i];
            // (ζ sin ψ)″ = ζ″ sin ψ + 2ζ′ cos ψ − ζ sin ψ, and the cosine alike.
            m[(q, i)] = a * sp;
            f[q] -= a * (2.0 * vel[i] * cp - pos[i] * sp);
            m[(q + 1, i)] = -a * cp;
            f[q + 1] += a * (-2.0 * vel[i] * sp - pos[i] * cp);
        }
        m[(q, q)] = x.mass + qf;
        m[(q + 1, q + 1)] = y.mass + qf;
        f[q] -= 2.0 * x.damping * x.freq * x.mass * vel[q] + x.mass * x.freq * x.freq * pos[q];
        f[q + 1] -=
            2.0 * y.damping * y.freq * y.mass * vel[q + 1] + y.mass * y.freq * y.freq * pos[q + 1];
        let acc = m
            .as_ref()
            .partial_piv_lu()
            .solve(Mat::from_fn(n, 1, |i, _| f[i]));
        for i in 0..n {
            ds[i] = vel[i];
            ds[n + i] = acc[(i, 0)];
        }
    };
    rk4_monodromy(rhs, 2 * n, 40_000)
}

/// The monodromy over 2π of the linear s′ = f(ψ, s) of order `dim`, column by column, by
/// `steps` RK4 steps of the tests' own integrator.
fn rk4_monodromy(rhs: impl Fn(f64, &[f64], &mut [f64]), dim: usize, steps: usize) -> Mat<f64> {
    let h = 2.0 * PI / steps as f64;
    let mut phi = Mat::<f64>::zeros(dim, dim);
    for col in 0..dim {
        let mut s = vec![0.0; dim];
        s[col] = 1.0;
        let mut k1 = vec![0.0; dim];
        let mut scratch = Rk4Scratch::new(dim);
        for step in 0..steps {
            let t = step as f64 * h;
            rhs(t, &s, &mut k1);
            rk4_step(&rhs, t, h, &mut s, &k1, &mut scratch);
        }
        for i in 0..dim {
            phi[(i, col)] = s[i];
        }
    }
    phi
}

#[test]
fn periodic_cases_equal_a_direct_integration_of_the_blade_equations() {
    let flap = 1.1;
    // Two blades on an anisotropic support, blade 2 with its own lag frequency: periodic
    // coefficients in every frame.
    let (e, x, y) = (
        0.05,
        Axis {
            mass: 40.0,
            freq: 0.55,
            damping: 0.02,
        },
        Axis {
            mass: 25.0,
            freq: 0.8,
            damping: 0.01,
        },
    );
    let two = vacuum_case(
        2,
        e,
        &format!("flap_frequency = {flap}\nlag_frequency = 0.3\nlag_damping = 0.04"),
        &format!(
            "{}[[blade_override]]\nindex = 2\nlag_frequency = 0.33\n",
            support_lines(x, y)
        ),
    );
    // One lag damper inoperative on four blades.
    let (e4, x4, y4) = (
        0.05,
        Axis {
            mass: 85.0,
            freq: 0.6,
            damping: 0.02,
        },
        Axis {
            mass: 35.0,
            freq: 0.7,
            damping: 0.03,
        },
    );
    let four = vacuum_case(
        4,
        e4,
        &format!("flap_frequency = {flap}\nlag_frequency = 0.3\nlag_damping = 0.05"),
        &format!(
            "{}[[blade_override]]\nindex = 1\nlag_damping = 0.0\n",
            support_lines(x4, y4)
        ),
    );
    for (text, e, blades, x, y) in [
        (two, e, vec![(0.04, 0.3), (0.04, 0.33)], x, y),
        (
            four,
            e4,
            vec![(0.0, 0.3), (0.05, 0.3), (0.05, 0.3), (0.05, 0.3)],
            x4,
            y4,
        ),
    ] {
        let sys = rotor(&text);
        let mut reference = eigenvalues(&direct_lag_hub_monodromy(e, &blades, x, y));
        for _ in &blades {
            reference.extend(oscillator(0.0, flap).map(exp2pi));
        }
        let z = multipliers(&sys, Theory::Classical);
        let d = match_sets(&z, &reference);
        assert!(d < 1e-8, "Q = {}: {d:.2e}", blades.len());
        // Dissimilar blades: no fast theory, and the default is classical.
        assert!(sys.fast_unsupported().is_some());
    }
}

/// E − Ω L_z of blades and body in ground axes, from the states: positions of each blade's
/// Gauss points and their exact time derivatives (dual numbers along the trajectory's
/// rates), the support's kinetic and spring energies and the root springs.
fn jacobi_integral(sys: &Rotor, t: f64, s: &[f64], ds: &[f64], e: f64, mu: f64, w: f64) -> f64 {
    let q = sys.params().blades;
    let nb = sys.states_per_blade();
    let body0 = s.len() - 4;
    let eps = 1.5 * e / (1.0 - e);
    let (kb, kz) = (
        sys.params().flap_frequency.powi(2) - 1.0 - eps,
        sys.params().lag_frequency.powi(2) - eps,
    );
    let (g, gw) = floquet_models::rotor::gauss_legendre(4);
    type D1 = Dual<1>;
    let d = |v: f64, dv: f64| D1::new(v, [dv]);
    let (x, y) = (d(s[body0], s[body0 + 1]), d(s[body0 + 2], s[body0 + 3]));
    let mut kinetic = 0.5 * mu * (s[body0 + 1].powi(2) + s[body0 + 3].powi(2));
    let mut lz = mu * (s[body0] * s[body0 + 3] - s[body0 + 2] * s[body0 + 1]);
    let mut potential = 0.5 * mu * w * w * (s[body0].powi(2) + s[body0 + 2].powi(2));
    let ib = (1.0 - e).powi(2) / 3.0;
    for b in 0..q {
        let o = b * nb;
        let psi = d(t + 2.0 * PI * b as f64 / q as f64, 1.0);
        let beta = d(s[o], ds[o]);
        let zeta = d(s[o + 2], ds[o + 2]);
        potential += 0.5 * ib * (kb * s[o].powi(2) + kz * s[o + 2].powi(2));
        for (gk, wk) in g.iter().zip(&gw) {
            let rho = 0.5 * (1.0 - e) * (gk + 1.0);
            let dm = 0.5 * wk; // uniform: dm / m_b = dρ / (1 − e)
            let (sb, cb) = beta.sin_cos();
            let (sz, cz) = zeta.sin_cos();
            let (sp, cp) = psi.sin_cos();
            let rx = cb * cz * rho + e;
            let ry = -(cb * sz * rho);
            let px = x + rx * cp - ry * sp;
            let py = y + rx * sp + ry * cp;
            let pz = sb * rho;
            let (vx, vy, vz) = (px.eps[0], py.eps[0], pz.eps[0]);
            kinetic += 0.5 * dm * (vx * vx + vy * vy + vz * vz);
            lz += dm * (px.re * vy - py.re * vx);
        }
    }
    kinetic + potential - lz
}

#[test]
fn the_jacobi_integral_is_conserved_in_vacuum_on_an_isotropic_support() {
    let (e, mu, w) = (0.05, 20.0, 0.6);
    let ax = Axis {
        mass: mu,
        freq: w,
        damping: 0.0,
    };
    let sys = rotor(&vacuum_case(
        3,
        e,
        "flap_frequency = 1.1\nlag_frequency = 0.4",
        &support_lines(ax, ax),
    ));
    let n = sys.states();
    let mut ws = sys.workspace(1);
    let c = Mat::<f64>::zeros(0, 1);
    let mut hbuf = Mat::<f64>::zeros(sys.trim_integrands(), 1);
    let mut f = |t: f64, s: &[f64], out: &mut [f64]| {
        let xm = Mat::from_fn(n, 1, |i, _| s[i]);
        let mut dx = Mat::<f64>::zeros(n, 1);
        sys.rhs_block(
            t,
            xm.as_ref(),
            c.as_ref(),
            dx.as_mut(),
            hbuf.as_mut(),
            &mut ws,
        );
        for i in 0..n {
            out[i] = dx[(i, 0)];
        }
    };
    // Large nonlinear motion: 0.3 rad flap, 0.4 rad lag, hub 0.05 R.
    let mut s = vec![0.0; n];
    for (b, (beta, zeta)) in [(0.3, 0.4), (-0.2, 0.1), (0.1, -0.3)]
        .into_iter()
        .enumerate()
    {
        let o = b * sys.states_per_blade();
        s[o] = beta;
        s[o + 1] = 0.1;
        s[o + 2] = zeta;
        s[o + 3] = -0.05;
    }
    s[n - 4] = 0.05;
    s[n - 3] = -0.01;
    s[n - 2] = -0.02;
    s[n - 1] = 0.03;
    let h = 1e-3;
    let mut ds = vec![0.0; n];
    let mut scratch = Rk4Scratch::new(n);
    let mut values = Vec::new();
    let mut t = 0.0;
    for step in 0..=8000 {
        f(t, &s, &mut ds);
        if step % 500 == 0 {
            values.push(jacobi_integral(&sys, t, &s, &ds, e, mu, w));
        }
        if step == 8000 {
            break;
        }
        rk4_step(&mut f, t, h, &mut s, &ds, &mut scratch);
        t += h;
    }
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // The motion exchanges energy between blades and body (the spread of the kinetic
    // energy alone is of order 1e-2), the integral stays put to the integration's error.
    assert!(
        hi - lo < 1e-10 * hi.abs().max(1.0),
        "J spread {:.3e} of {hi}",
        hi - lo
    );
    assert!(s.iter().all(|v| v.is_finite()));
}

/// A support with every degree of freedom (isotropic or not), no dampers, in vacuum: the
/// linearized system is Hamiltonian, its multipliers come as z, 1/z.
#[test]
fn without_dampers_the_multipliers_are_reciprocal_pairs() {
    for (q, frequencies, body) in [
        (
            3,
            vec![0.55, 0.7, 0.45, 0.35],
            "[body]\nheight = 0.3\nx = { mass = 60.0, frequency = 0.55 }\ny = { mass = 35.0, frequency = 0.7 }\nroll = { inertia = 150.0, frequency = 0.45 }\npitch = { inertia = 400.0, frequency = 0.35 }\n",
        ),
        (
            2,
            vec![0.5, 0.3],
            "[body]\nheight = 0.2\nroll = { inertia = 120.0, frequency = 0.5 }\npitch = { inertia = 300.0, frequency = 0.3 }\n",
        ),
    ] {
        let sys = rotor(&vacuum_case(
            q,
            0.05,
            "flap_frequency = 1.08\nlag_frequency = 0.35",
            body,
        ));
        let z = multipliers(&sys, Theory::Classical);
        let inv: Vec<c64> = z.iter().map(|z| z.inv()).collect();
        let d = match_sets(&z, &inv);
        assert!(d < 1e-8, "Q = {q}: {d:.2e}");
        // And the coupling is there: the spectrum is not the uncoupled blades' (flap and
        // lag) and support's (each axis alone) together.
        let mut uncoupled: Vec<c64> = (0..q)
            .flat_map(|_| {
                let mut v = oscillator(0.0, 1.08).map(exp2pi).to_vec();
                v.extend(oscillator(0.0, 0.35).map(exp2pi));
                v
            })
            .collect();
        for w in frequencies {
            uncoupled.extend(oscillator(0.0, w).map(exp2pi));
        }
        assert!(match_sets(&z, &uncoupled) > 1e-3, "Q = {q}: no coupling");
    }
}

/// A trimmed hover rotor with ONERA stall and a Peters-He wake on a support with every
/// degree of freedom.
fn trimmed_with_body() -> String {
    r#"kind = "rotor"
name = "trimmed on a support"
[rotor]
blades = 3
elements = 3
blade_model = "flap-lag"
aerodynamics = "onera"
inflow = "peters-he"
wake_harmonics = 2
hinge_offset = 0.05
[flight]
advance_ratio = 0.2
weight_coefficient = 0.005
flat_plate_area = 0.01
[blade]
lock_number = 5.0
flap_frequency = 1.1
lag_frequency = 0.7
lag_damping = 0.05
flap_damping = 0.01
[body]
height = 0.25
x = { mass = 60.0, frequency = 0.55, damping = 0.02 }
y = { mass = 35.0, frequency = 0.7, damping = 0.03 }
roll = { inertia = 150.0, frequency = 0.45, damping = 0.02 }
pitch = { inertia = 400.0, frequency = 0.35, damping = 0.01 }
"#
    .to_string()
}

#[test]
fn fast_equals_classical_with_a_body() {
    let vacuum = vacuum_case(
        4,
        0.05,
        "flap_frequency = 1.05\nlag_frequency = 0.3\nlag_damping = 0.05\nflap_damping = 0.02",
        "[body]\nheight = 0.25\nx = { mass = 60.0, frequency = 0.55, damping = 0.02 }\ny = { mass = 35.0, frequency = 0.7, damping = 0.03 }\nroll = { inertia = 150.0, frequency = 0.45, damping = 0.02 }\npitch = { inertia = 400.0, frequency = 0.35, damping = 0.01 }\n",
    );
    for text in [vacuum, trimmed_with_body()] {
        let sys = rotor(&text);
        // One fixed grid for both: the comparison is of the theories, not the integrator.
        fast_equals_classical(&sys, 360);
    }
}

#[test]
fn the_contracts_hold_with_a_body() {
    let dissimilar = vacuum_case(
        4,
        0.05,
        "flap_frequency = 1.05\nlag_frequency = 0.3\nlag_damping = 0.05",
        "[body]\nx = { mass = 85.0, frequency = 0.6 }\ny = { mass = 35.0, frequency = 0.7 }\n[[blade_override]]\nindex = 3\nlag_damping = 0.0\nflap_frequency = 1.1\n",
    );
    for text in [trimmed_with_body(), dissimilar] {
        let sys = rotor(&text);
        let r = check_system(&sys).unwrap_or_else(|e| panic!("{e}"));
        let d = r.tangent_defect.expect("the rotor has a tangent");
        assert!(d < 1e-8, "tangent defect {d:.2e}");
    }
    // Identical blades keep the symmetry; the body states are shared ones.
    let sys = rotor(&trimmed_with_body());
    assert!(sys.fast_unsupported().is_none());
    let names = sys.state_names();
    assert_eq!(
        names[names.len() - 8..],
        [
            "body.x",
            "body.x'",
            "body.y",
            "body.y'",
            "body.roll",
            "body.roll'",
            "body.pitch",
            "body.pitch'"
        ]
    );
}

// The Floquet multipliers over 2π of four vacuum cases with every support degree of
// freedom, from a separate derivation: the exact kinetic energy of the blade elements
// P = (x, y, 0) + R_B [(0, 0, h) + R_z(ψ_q) r_rot] (R_B = R_x(φ) R_y(θ), exact rotations)
// differentiated symbolically (sympy) into the Lagrange equations, linearized about zero
// and integrated by RK4 (20,000 and 40,000 steps per 2π, and DOP853 at rtol 1e-13, agreeing
// to 2e-13); printed to 12 digits. Parameters with each case below.
/// Case A: 20 multipliers.
const CASE_A: [(f64, f64); 20] = [
    (-0.84349944301, -0.537130049095),
    (-0.811250934087, -0.584698146006),
    (-0.810152838734, -0.586218711652),
    (-0.743263175672, -0.668999141771),
    (-0.566232648238, -0.824245465908),
    (-0.564051140424, -0.825739856726),
    (-0.309016994375, -0.951056516295),
    (0.808971203334, -0.587848273091),
    (0.809016994375, -0.587785252292),
    (0.810306337593, -0.5860065181),
    (0.810306337593, 0.5860065181),
    (0.809016994375, 0.587785252292),
    (0.808971203334, 0.587848273091),
    (-0.309016994375, 0.951056516295),
    (-0.564051140424, 0.825739856726),
    (-0.566232648238, 0.824245465908),
    (-0.743263175672, 0.668999141771),
    (-0.810152838734, 0.586218711652),
    (-0.811250934087, 0.584698146006),
    (-0.84349944301, 0.537130049095),
];

/// Case B: 24 multipliers.
const CASE_B: [(f64, f64); 24] = [
    (-0.333030802797, -0.487094182986),
    (-0.333030802797, 0.487094182986),
    (-0.689336086524, -0.451710737343),
    (-0.689336086524, 0.451710737343),
    (-0.258762331421, -0.81452117645),
    (-0.258762331421, -0.81452117645),
    (-0.258762331421, 0.81452117645),
    (-0.258762331421, 0.81452117645),
    (-0.908889414146, -0.232582023088),
    (-0.908889414146, 0.232582023088),
    (0.893209189986, -0.289949497463),
    (0.893209189986, 0.289949497463),
    (0.893225264062, -0.289931036522),
    (0.893225264062, -0.289931036522),
    (0.893225264062, 0.289931036522),
    (0.893225264062, 0.289931036522),
    (0.893608111786, -0.289494912192),
    (0.893608111786, 0.289494912192),
    (-0.89866029492, -0.291326998542),
    (-0.89866029492, 0.291326998542),
    (-0.575544604979, -0.790799322472),
    (-0.575544604979, 0.790799322472),
    (-0.696887101291, -1.11053954505),
    (-0.696887101291, 1.11053954505),
];

/// Case C: 12 multipliers.
const CASE_C: [(f64, f64); 12] = [
    (-0.536805953125, -0.734811768621),
    (-0.536805953125, 0.734811768621),
    (-0.533429519911, -0.737331084788),
    (-0.533429519911, 0.737331084788),
    (-0.298934628703, -0.915445993793),
    (-0.298934628703, 0.915445993793),
    (-0.969105423035, -0.00210924840746),
    (-0.969105423035, 0.00210924840746),
    (0.876777433798, -0.480879497921),
    (0.876777433798, 0.480879497921),
    (0.876306680044, -0.481753674102),
    (0.876306680044, 0.481753674102),
];

/// Case D: 24 multipliers.
const CASE_D: [(f64, f64); 24] = [
    (-0.338887230438, -0.495297599756),
    (-0.338887230438, 0.495297599756),
    (-0.258762331421, -0.81452117645),
    (-0.258762331421, 0.81452117645),
    (-0.71691780112, -0.476152185653),
    (-0.71691780112, 0.476152185653),
    (-0.29007325783, -0.876800907396),
    (-0.29007325783, 0.876800907396),
    (-0.907021496682, -0.231867914945),
    (-0.907021496682, 0.231867914945),
    (0.893209190457, -0.289949497915),
    (0.893209190457, 0.289949497915),
    (0.893225264062, -0.289931036522),
    (0.893225264062, -0.289931036522),
    (0.893225264062, 0.289931036522),
    (0.893225264062, 0.289931036522),
    (0.893608111786, -0.289494912192),
    (0.893608111786, 0.289494912192),
    (-0.898647203662, -0.291323471512),
    (-0.898647203662, 0.291323471512),
    (-0.575543964236, -0.790798384311),
    (-0.575543964236, 0.790798384311),
    (-0.71347415003, -1.13768506017),
    (-0.71347415003, 1.13768506017),
];

/// A reference case: its name, its case text and its multipliers (re, im).
type LagrangianCase = (&'static str, String, &'static [(f64, f64)]);

/// A, B, C, D of the references above as cases.
fn lagrangian_cases() -> [LagrangianCase; 4] {
    let b_body = "[body]\nheight = 0.25\nx = { mass = 60.0, frequency = 0.55, damping = 0.02 }\ny = { mass = 35.0, frequency = 0.7, damping = 0.03 }\nroll = { inertia = 150.0, frequency = 0.45, damping = 0.02 }\npitch = { inertia = 400.0, frequency = 0.35, damping = 0.01 }\n";
    let b_blade =
        "flap_frequency = 1.05\nlag_frequency = 0.3\nflap_damping = 0.02\nlag_damping = 0.05";
    [
        (
            "A",
            vacuum_case(
                3,
                0.05,
                "flap_frequency = 1.1\nlag_frequency = 0.3",
                "[body]\nheight = 0.3\nx = { mass = 85.0, frequency = 0.6 }\ny = { mass = 85.0, frequency = 0.6 }\nroll = { inertia = 200.0, frequency = 0.4 }\npitch = { inertia = 200.0, frequency = 0.4 }\n",
            ),
            &CASE_A,
        ),
        ("B", vacuum_case(4, 0.05, b_blade, b_body), &CASE_B),
        (
            "C",
            vacuum_case(
                2,
                0.04,
                "flap_frequency = 1.08\nlag_frequency = 0.35\nlag_damping = 0.03",
                "[body]\nheight = 0.2\nroll = { inertia = 120.0, frequency = 0.5, damping = 0.01 }\npitch = { inertia = 300.0, frequency = 0.3, damping = 0.02 }\n",
            ),
            &CASE_C,
        ),
        (
            "D",
            vacuum_case(
                4,
                0.05,
                b_blade,
                &format!("{b_body}[[blade_override]]\nindex = 1\nlag_damping = 0.0\n"),
            ),
            &CASE_D,
        ),
    ]
}

/// Roll and pitch with the hub above the pivot (gyroscopic and hub-translation coupling of
/// flap and lag), anisotropic, damped, two to four blades, one damper off: the model's
/// multipliers equal the Lagrangian derivation's.
#[test]
fn the_support_rotations_equal_a_lagrangian_derivation() {
    for (name, text, reference) in lagrangian_cases() {
        let sys = rotor(&text);
        let reference: Vec<c64> = reference.iter().map(|&(a, b)| c64::new(a, b)).collect();
        let theory = if sys.fast_unsupported().is_some() {
            Theory::Classical
        } else {
            Theory::Fast
        };
        let z = multipliers(&sys, theory);
        let d = match_sets(&z, &reference);
        assert!(d < 1e-9, "case {name}: {d:.2e}");
    }
}

/// The elastic blade's modal damping: one flap mode in vacuum is a damped oscillator,
/// s = −ζ_m ω ± iω√(1 − ζ_m²) on its own vacuum frequency ω (the case's blade frequency).
#[test]
fn modal_damping_gives_each_coordinate_its_damping_ratio() {
    let zeta = 0.04;
    let text = format!(
        r#"kind = "rotor"
name = "elastic vacuum"
[rotor]
blades = 3
elements = 4
blade_model = "elastic"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
[flight]
advance_ratio = 0.0
[blade]
lock_number = 0.0
[elastic]
flap_modes = 1
lag_modes = 0
torsion_modes = 0
modal_damping = {zeta}
[trim]
mode = "none"
"#
    );
    let sys = rotor(&text);
    let w = sys.blade_frequencies().expect("elastic")[0].1;
    let s = [
        c64::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt()),
        c64::new(-zeta * w, -w * (1.0 - zeta * zeta).sqrt()),
    ];
    let reference: Vec<c64> = (0..3).flat_map(|_| s.map(exp2pi)).collect();
    let z = multipliers(&sys, Theory::Fast);
    let d = match_sets(&z, &reference);
    assert!(d < 1e-8, "ω = {w}: {d:.2e}");
}

/// An elastic vacuum rotor (γ = 0, fixed controls, no precone unless `elastic` says so).
fn elastic_vacuum_case(blades: usize, elastic: &str, rest: &str) -> String {
    format!(
        r#"kind = "rotor"
name = "elastic vacuum"
[rotor]
blades = {blades}
elements = 3
blade_model = "elastic"
aerodynamics = "qs-linear"
inflow = "frozen"
frozen_inflow = 0.0
hinge_offset = 0.05
[flight]
advance_ratio = 0.0
[blade]
lock_number = 0.0
[elastic]
{elastic}
[trim]
mode = "none"
{rest}
"#
    )
}

/// The elastic blade's linearized equations on an x-y support, derived here by Newton's law
/// in the rotating frame about the undeformed blade (vacuum, zero pitch, no precone):
/// blade q at ψ_q = ψ + 2π(q − 1)/Q, lag coordinate j with shape V_j and P_j = ∫V_j dx,
/// M q̈ + C q̇ + K q + P_j (−ẍ sin ψ_q + ÿ cos ψ_q) e_j = 0 (the hub's acceleration along the
/// blade's in-plane normal), and per unit span the element's acceleration
/// a_h + r̈ + 2ẑ × ṙ + ẑ × (ẑ × r) with r = (x, v, w), so that, with S_q = Σ_j P_j q_vj,
/// μ_x (ẍ + 2ζω ẋ + ω² x) = −Σ_q [ℓ ẍ − 2 S_q′ cos ψ_q − (S_q″ − S_q) sin ψ_q] and
/// μ_y (ÿ + ...) = −Σ_q [ℓ ÿ − 2 S_q′ sin ψ_q + (S_q″ − S_q) cos ψ_q]
/// (the undeformed blades' centrifugal pulls cancel for Q ≥ 2). K (the beam's own
/// stiffness, centrifugal included) comes from the blade's structural forces, M = ℓ I and
/// the modal dampers 2ζ_m √(K_ii M_ii); the coupling is this derivation's alone. The
/// monodromy over 2π by RK4 with 6,000 steps.
fn direct_elastic_hub_monodromy(
    el: &floquet_models::rotor::elastic::ElasticParams,
    q: usize,
    e: f64,
    x: Axis,
    y: Axis,
) -> Mat<f64> {
    use floquet_models::rotor::elastic::{quadrature_points, CantileverMode, ElasticBlade};
    let beam = ElasticBlade::new(el, e, &[0.5], quadrature_points(8));
    let nq = beam.coordinates();
    let (nf, nl) = (el.flap_modes, el.lag_modes);
    let len = 1.0 - e;
    // K by central differences of the structural forces (exact: at most quadratic).
    let mut k = Mat::<f64>::zeros(nq, nq);
    for j in 0..nq {
        let (mut fp, mut fm) = (vec![0.0; nq], vec![0.0; nq]);
        let mut d = vec![0.0; nq];
        let zero = vec![0.0; nq];
        d[j] = 1e-4;
        beam.structural_forces(0.0, 0.0, &d, &zero, &mut fp);
        d[j] = -1e-4;
        beam.structural_forces(0.0, 0.0, &d, &zero, &mut fm);
        for i in 0..nq {
            k[(i, j)] = (fp[i] - fm[i]) / 2e-4;
        }
    }
    let mass: Vec<f64> = (0..nq).map(|i| beam.mass(i)).collect();
    let damper: Vec<f64> = (0..nq)
        .map(|i| 2.0 * el.modal_damping * (k[(i, i)] * mass[i]).sqrt())
        .collect();
    // P_j = ℓ ∫₀¹ φ_j dξ by Simpson's rule on 2,000 panels.
    let p: Vec<f64> = (1..=nl)
        .map(|j| {
            let mode = CantileverMode::new(j);
            len * simpson(|xi| mode.eval(xi)[0], 2000)
        })
        .collect();
    let qf = q as f64;
    let n = q * nq + 2;
    let rhs = |t: f64, s: &[f64], ds: &mut [f64]| {
        // Unknowns: every blade's q̈, then ẍ, ÿ.
        let mut m = Mat::<f64>::zeros(n, n);
        let mut f = vec![0.0; n];
        let (bx, by) = (q * nq, q * nq + 1);
        let body = &s[2 * q * nq..];
        for b in 0..q {
            let (sp, cp) = (t + 2.0 * PI * b as f64 / qf).sin_cos();
            let (pos, vel) = (
                &s[2 * b * nq..2 * b * nq + nq],
                &s[2 * b * nq + nq..2 * (b + 1) * nq],
            );
            for i in 0..nq {
                m[(b * nq + i, b * nq + i)] = mass[i];
                f[b * nq + i] -= damper[i] * vel[i];
                for j in 0..nq {
                    f[b * nq + i] -= k[(i, j)] * pos[j];
                }
            }
            let (mut sv, mut sd) = (0.0, 0.0);
            for j in 0..nl {
                let row = b * nq + nf + j;
                m[(row, bx)] = -p[j] * sp;
                m[(row, by)] = p[j] * cp;
                sv += p[j] * pos[nf + j];
                sd += p[j] * vel[nf + j];
                // −(S″) sin ψ and + S″ cos ψ: the blade's acceleration in the body rows.
                m[(bx, row)] = -p[j] * sp;
                m[(by, row)] = p[j] * cp;
            }
            f[bx] -= -2.0 * sd * cp + sv * sp;
            f[by] -= -2.0 * sd * sp - sv * cp;
        }
        m[(bx, bx)] = x.mass + qf * len;
        m[(by, by)] = y.mass + qf * len;
        f[bx] -= x.mass * (2.0 * x.damping * x.freq * body[1] + x.freq * x.freq * body[0]);
        f[by] -= y.mass * (2.0 * y.damping * y.freq * body[3] + y.freq * y.freq * body[2]);
        let acc = m
            .as_ref()
            .partial_piv_lu()
            .solve(Mat::from_fn(n, 1, |i, _| f[i]));
        for b in 0..q {
            for i in 0..nq {
                ds[2 * b * nq + i] = s[2 * b * nq + nq + i];
                ds[2 * b * nq + nq + i] = acc[(b * nq + i, 0)];
            }
        }
        let o = 2 * q * nq;
        ds[o] = s[o + 1];
        ds[o + 1] = acc[(bx, 0)];
        ds[o + 2] = s[o + 3];
        ds[o + 3] = acc[(by, 0)];
    };
    rk4_monodromy(rhs, 2 * q * nq + 4, 6_000)
}

/// Elastic ground resonance: two soft-inplane hingeless blades (flap, two lag and a
/// torsion mode each, modal damping) on an anisotropic x-y support, genuinely periodic in
/// every frame: classical Floquet against the direct integration above.
#[test]
fn elastic_blades_on_a_support_equal_a_direct_integration() {
    let (x, y) = (
        Axis {
            mass: 8.0,
            freq: 0.35,
            damping: 0.02,
        },
        Axis {
            mass: 5.0,
            freq: 0.5,
            damping: 0.01,
        },
    );
    let el = floquet_models::rotor::elastic::ElasticParams {
        flap_modes: 1,
        lag_modes: 2,
        torsion_modes: 1,
        modal_damping: 0.01,
        ..Default::default()
    };
    let text = elastic_vacuum_case(
        2,
        "flap_modes = 1\nlag_modes = 2\ntorsion_modes = 1\nmodal_damping = 0.01",
        &support_lines(x, y),
    );
    let sys = rotor(&text);
    let phi = direct_elastic_hub_monodromy(&el, 2, 0.05, x, y);
    let reference = eigenvalues(&phi);
    let z = multipliers(&sys, Theory::Classical);
    let d = match_sets(&z, &reference);
    assert!(d < 1e-8, "{d:.2e}");
    // The coupling is there: the support alone (x and y) is not in the spectrum.
    let mut alone: Vec<c64> = Vec::new();
    for a in [x, y] {
        let s = c64::new(
            -a.damping * a.freq,
            a.freq * (1.0 - a.damping.powi(2)).sqrt(),
        );
        alone.extend([exp2pi(s), exp2pi(s.conj())]);
    }
    let nearest = alone
        .iter()
        .map(|a| {
            z.iter()
                .map(|b| (a - b).norm())
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    assert!(nearest > 1e-3, "the support is uncoupled: {nearest:.2e}");
}

/// Every support degree of freedom under elastic blades with precone (a deflected
/// equilibrium, so the foreshortening and the deflected geometry enter the coupling), no
/// dampers, in vacuum, with the x and y supports tuned to the regressive lag (1 − ν_ζ):
/// undamped ground resonance, multipliers off the unit circle. They must come as z, 1/z
/// (a Hamiltonian linearization: a dissipative or energy-feeding error leaves an unstable
/// z without its 1/z; the rotor's time-reversal symmetry keeps the pairs under some sign
/// errors of the gyroscopic coupling, which the rigid limit in the model's tests catches),
/// and fast = classical.
#[test]
fn elastic_blades_on_every_support_axis_keep_the_hamiltonian_pairs() {
    let blade = "flap_modes = 2\nlag_modes = 1\ntorsion_modes = 1\nprecone = 0.05";
    let lag = rotor(&elastic_vacuum_case(3, blade, ""))
        .blade_frequencies()
        .expect("elastic")
        .into_iter()
        .find(|(name, _)| name == "lag 1")
        .expect("a lag mode")
        .1;
    // The support's frequency with the blades' mass on it, 3ℓ: ω √(μ / (μ + 3ℓ)).
    let carried = |mu: f64| ((mu + 3.0 * 0.95) / mu).sqrt();
    let (wx, wy) = (
        (1.0 - lag) * carried(3.0),
        1.05 * (1.0 - lag) * carried(2.5),
    );
    let body = format!(
        "[body]\nheight = 0.3\nx = {{ mass = 3.0, frequency = {wx} }}\ny = {{ mass = 2.5, frequency = {wy} }}\nroll = {{ inertia = 10.0, frequency = 0.45 }}\npitch = {{ inertia = 25.0, frequency = 0.35 }}\n"
    );
    let sys = rotor(&elastic_vacuum_case(3, blade, &body));
    let z = multipliers(&sys, Theory::Classical);
    let largest = z.iter().map(|z| z.norm()).fold(0.0, f64::max);
    assert!(
        largest > 1.01,
        "not in resonance: largest |z| = {largest}, lag {lag}"
    );
    let inv: Vec<c64> = z.iter().map(|z| z.inv()).collect();
    let d = match_sets(&z, &inv);
    assert!(d < 1e-8, "reciprocal pairs: {d:.2e}");
    let f = multipliers(&sys, Theory::Fast);
    let d = match_sets(&z, &f);
    assert!(d < 1e-8, "fast against classical: {d:.2e}");
}

/// A trimmed elastic rotor in forward flight (ONERA, dynamic inflow) on a support with
/// every degree of freedom: fast = classical on one fixed grid, and the tangent contract.
#[test]
fn trimmed_elastic_blades_on_a_support() {
    let text = r#"kind = "rotor"
name = "elastic on a support"
[rotor]
blades = 3
elements = 3
blade_model = "elastic"
aerodynamics = "onera"
inflow = "dynamic-uniform"
hinge_offset = 0.05
[flight]
advance_ratio = 0.2
weight_coefficient = 0.005
flat_plate_area = 0.01
[blade]
lock_number = 5.0
[elastic]
flap_modes = 1
lag_modes = 1
torsion_modes = 1
modal_damping = 0.02
precone = 0.03
[body]
height = 0.25
x = { mass = 12.0, frequency = 0.55, damping = 0.02 }
y = { mass = 8.0, frequency = 0.7, damping = 0.03 }
roll = { inertia = 10.0, frequency = 0.45, damping = 0.02 }
pitch = { inertia = 25.0, frequency = 0.35, damping = 0.01 }
"#;
    let sys = rotor(text);
    let r = check_system(&sys).unwrap_or_else(|e| panic!("{e}"));
    let d = r.tangent_defect.expect("the rotor has a tangent");
    assert!(d < 1e-8, "tangent defect {d:.2e}");
    fast_equals_classical(&sys, 240);
}

/// Fast and classical trims on one fixed RK4 grid of `steps` per rev: the same controls and
/// the same multipliers (the fast z̄^Q against the classical z) to 1e-8.
fn fast_equals_classical(sys: &Rotor, steps: usize) {
    let f = trim(sys, &setup(Theory::Fast, Method::Rk4, steps));
    let c = trim(sys, &setup(Theory::Classical, Method::Rk4, steps));
    let dc = f
        .controls()
        .iter()
        .zip(c.controls())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(dc < 1e-8, "controls differ by {dc:.2e}");
    let q = sys.symmetry().blades() as i32;
    let zf: Vec<c64> = modes(sys, &f)
        .iter()
        .map(|m| m.eigenvalue.powi(q))
        .collect();
    let zc: Vec<c64> = modes(sys, &c).iter().map(|m| m.eigenvalue).collect();
    let d = match_sets(&zf, &zc);
    assert!(d < 1e-8, "multipliers differ by {d:.2e}");
}
