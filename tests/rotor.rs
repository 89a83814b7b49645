//! The rotor model against independent references (rotor-model spec §10): textbook
//! hover and forward-flight flapping, momentum theory, the spec's prototype trim and
//! modes, fast against classical theory, and the ONERA limits.
// The paper's lift slope is 6.28 per rad, not 2π.
#![allow(clippy::approx_constant)]

use floquet_models::case::parse_case;
use floquet_models::rotor::airfoil::Airfoil;
use floquet_models::rotor::{Rotor, LOAD_NAMES};
use floquet_shared::faer::{c64, Mat, MatMut, MatRef};
use floquet_shared::integrate::{integrate_on_grid, Method, Stages};
use floquet_shared::ode::BlockOde;
use floquet_shared::shooting::Theory;
use floquet_shared::stability::eigenpairs;
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;
use std::f64::consts::PI;

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// The paper's M = 94 baseline (ONERA + Peters-He, Q = 3, E = 5, Mh = 1) against the
/// spec's independent prototype (RK4, 240 steps per ΔT): trim to 1e-3 deg, and the
/// structural modes (damping, frequency) to their printed digits.
#[test]
fn baseline_m94_matches_the_prototype_and_trims_exactly() {
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    assert_eq!(sys.states() + 4, 94);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 720));
    let c = sol.controls();
    for (got, want, name) in [
        (deg(c[0]), 9.6084, "θ0"),
        (deg(c[1]), 1.3093, "θ1c"),
        (deg(c[2]), -5.5732, "θ1s"),
        (deg(c[3]), 7.1976, "αs"),
    ] {
        assert!(
            (got - want).abs() < 1e-3,
            "{name}: {got:.5}° vs prototype {want}°"
        );
    }
    // Vertical force balance (7.1) to 1e-8 relative, moments vanish.
    let out = &sol.trim_outputs;
    let (ct, ch) = (out[0], out[1]);
    let cw = 0.00375;
    let vertical = ct * c[3].cos() + ch * c[3].sin();
    assert!(
        ((vertical - cw) / cw).abs() < 1e-8,
        "C_T cos αs + C_H sin αs = {vertical:e}"
    );
    assert!(
        out[3].abs() < 1e-12 && out[4].abs() < 1e-12,
        "{:?} {:?}",
        LOAD_NAMES,
        out
    );
    let modes = modes(&sys, &sol);
    let find = |f: f64| {
        modes
            .iter()
            .filter(|m| m.frequency > 0.0)
            .min_by(|a, b| (a.frequency - f).abs().total_cmp(&(b.frequency - f).abs()))
            .unwrap()
            .clone()
    };
    // (damping, frequency) printed by the spec: lag regressive / collective / progressive,
    // flap regressive / collective / progressive.
    for (sigma, omega) in [
        (-0.001151f64, 0.1421f64),
        (-0.000657, 1.1419),
        (-0.000585, 2.1420),
        (-0.2705, 0.1313),
        (-0.2955, 1.1022),
        (-0.3066, 2.1092),
    ] {
        let m = find(omega);
        assert!(
            (m.frequency - omega).abs() < 1e-4,
            "frequency {} vs {omega}",
            m.frequency
        );
        let digits = if sigma.abs() < 0.01 { 1e-6 } else { 1e-4 };
        assert!(
            (m.damping - sigma).abs() <= digits,
            "damping {} vs {sigma}",
            m.damping
        );
    }
}

/// Fast and classical theory on the full ONERA + Peters-He flap-lag model (M = 94):
/// the same trim and eig(EFTM)^Q = eig(FTM).
#[test]
fn fast_and_classical_agree_on_the_m94_rotor() {
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    fast_against_classical(&sys, Method::Rk4, 360, 1e-9, 1e-8);
}

/// Oracle 1: hover, flap only, QS-linear, frozen λ = 0, c_d0 = 0: exponents
/// −γ/16 ± i√(P² − (γ/16)²) with the inter-blade shifts p = 0, ±1.
#[test]
fn hover_flap_oracle() {
    let sys = rotor(&case_file("hover-flap.toml"));
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let g = 5.0 / 16.0;
    let wd = (1.15f64 * 1.15 - g * g).sqrt();
    let mut pos: Vec<f64> = modes(&sys, &sol)
        .iter()
        .inspect(|m| assert!((m.damping + g).abs() < 1e-8, "damping {}", m.damping))
        .map(|m| m.frequency)
        .filter(|f| *f > 0.0)
        .collect();
    pos.sort_by(f64::total_cmp);
    let expect = [wd - 1.0, wd, wd + 1.0];
    for (a, b) in pos.iter().zip(expect) {
        assert!((a - b).abs() < 1e-8, "{pos:?} vs {expect:?}");
    }
    assert!((wd - 1.106727).abs() < 1e-6);
}

/// The classical flapping equation (10.1) of the spec, integrated directly.
struct Flapping {
    gamma: f64,
    p: f64,
    mu: f64,
}

impl BlockOde for Flapping {
    type Workspace = ();
    fn dim(&self) -> usize {
        2
    }
    fn workspace(&self, _w: usize) {}
    fn rhs(&self, t: f64, y: MatRef<'_, f64>, mut dy: MatMut<'_, f64>, _ws: &mut ()) {
        let g = self.gamma / 8.0;
        let (s, c) = t.sin_cos();
        for j in 0..y.ncols() {
            let (b, bd) = (y[(0, j)], y[(1, j)]);
            dy[(0, j)] = bd;
            dy[(1, j)] = -g * (1.0 + 4.0 / 3.0 * self.mu * s) * bd
                - (self.p * self.p
                    + g * (4.0 / 3.0 * self.mu * c + self.mu * self.mu * (2.0 * t).sin()))
                    * b;
        }
    }
}

/// The full-period multipliers of (10.1) at γ = 5, P = 1.15 and advance ratio `mu`.
fn flapping_multipliers(mu: f64) -> Vec<c64> {
    let ode = Flapping {
        gamma: 5.0,
        p: 1.15,
        mu,
    };
    let mut ftm = Mat::<f64>::zeros(2, 2);
    for j in 0..2 {
        let mut y = vec![0.0; 2];
        y[j] = 1.0;
        reference_solve(&ode, &mut y, 2.0 * PI);
        ftm[(0, j)] = y[0];
        ftm[(1, j)] = y[1];
    }
    eigenpairs(ftm.as_ref()).unwrap().values
}

/// Oracle 3: classical aerodynamics, flap only, frozen inflow, μ = 0.3: the model's
/// full-period multipliers equal those of (10.1) (each blade contributes the same pair).
#[test]
fn forward_flight_classical_flapping_oracle() {
    let sys = rotor(&case_file("flap-classical-mu03.toml"));
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let reference = flapping_multipliers(0.3);
    // The spec's printed value.
    for z in &reference {
        assert!(
            (z.re - 0.113123).abs() < 1e-6 && (z.im.abs() - 0.083102).abs() < 1e-6,
            "{z}"
        );
    }
    let z: Vec<c64> = modes(&sys, &sol).iter().map(|m| m.multiplier).collect();
    let repeated: Vec<c64> = (0..3).flat_map(|_| reference.iter().copied()).collect();
    let e = match_sets(&z, &repeated);
    assert!(
        e < 1e-9,
        "multipliers differ from the flapping equation's by {e:e}"
    );
}

fn hover_text(inflow: &str, extra: &str) -> String {
    hover_text_e(inflow, extra, 6)
}

fn hover_text_e(inflow: &str, extra: &str, elements: usize) -> String {
    format!(
        "kind = \"rotor\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 3\nelements = {elements}\nblade_model = \"flap\"\naerodynamics = \"qs-linear\"\ninflow = \"{inflow}\"\n{extra}\n[flight]\nadvance_ratio = 0.0\n"
    )
}

/// Oracle 6: dynamic-uniform inflow in hover is momentum theory exactly, λ0 = √(C_T/2);
/// oracle 7: Peters-He with one axisymmetric state gives λm = (3/4)√C_T.
#[test]
fn hover_inflow_limits() {
    let du = rotor(&hover_text("dynamic-uniform", ""));
    let sol = trim(&du, &setup(Theory::Fast, Method::Rk4, 360));
    let ct = sol.trim_outputs[0];
    let l0 = sol.initial_state()[du.states() - 1];
    assert!(
        (l0 - (ct / 2.0).sqrt()).abs() < 1e-10,
        "λ0 {l0} vs √(C_T/2) {}",
        (ct / 2.0).sqrt()
    );
    let ph = rotor(&hover_text("peters-he", "wake_harmonics = 0"));
    let sol = trim(&ph, &setup(Theory::Fast, Method::Rk4, 360));
    let ct = sol.trim_outputs[0];
    let lm = 3f64.sqrt() * sol.initial_state()[ph.states() - 1];
    assert!(
        (lm - 0.75 * ct.sqrt()).abs() < 1e-10,
        "λm {lm} vs (3/4)√C_T {}",
        0.75 * ct.sqrt()
    );
    // The momentum mean-inflow option reproduces momentum theory instead.
    let pm = rotor(&hover_text(
        "peters-he",
        "wake_harmonics = 0\nmean_inflow = \"momentum\"",
    ));
    let sol = trim(&pm, &setup(Theory::Fast, Method::Rk4, 360));
    let ct = sol.trim_outputs[0];
    let a10 = sol.initial_state()[pm.states() - 1];
    // Steady state: λm = (2/√3)(α/L₀₀) with L₀₀ = 3/4.
    let lm = 2.0 / 3f64.sqrt() * a10 / 0.75;
    assert!(
        (lm - (ct / 2.0).sqrt()).abs() < 1e-10,
        "λm {lm} vs √(C_T/2)"
    );
}

/// The steady Peters-He mean inflow λm = √3 α₁⁰ converges as radial states are added
/// (hover, same thrust; spec §6.7).
#[test]
fn peters_he_mean_inflow_converges_with_harmonics() {
    let mut values = Vec::new();
    for mh in [1, 3, 5, 7] {
        let r = rotor(&hover_text_e(
            "peters-he",
            &format!("wake_harmonics = {mh}"),
            12,
        ));
        let sol = trim(&r, &setup(Theory::Fast, Method::Rk4, 360));
        let w0 = r.states() - r.wake_states();
        let lm = 3f64.sqrt() * sol.initial_state()[w0];
        values.push((lm, (sol.trim_outputs[0] / 2.0).sqrt()));
    }
    eprintln!("(λm, √(C_T/2)) for Mh = 1, 3, 5, 7: {values:?}");
    let d: Vec<f64> = values.windows(2).map(|w| (w[1].0 - w[0].0).abs()).collect();
    assert!(d[1] < d[0] && d[2] < d[1], "no convergence: {values:?}");
    // Mh = 1 sits 6 % above momentum theory (the exact (3/4)√C_T is tested above); with
    // more radial states λm ends within 1 % of it, slightly below, as the spec's
    // prototype found (0.04449 against 0.04464 at Mh = 3).
    let (lm, mom) = values[3];
    assert!(((lm - mom) / mom).abs() < 0.01 && lm < mom, "{values:?}");
}

/// ONERA attached flow, small angles, constant U: c_l/(aα̂) = (λ + α_L ik)/(λ + ik),
/// the one-lag Theodorsen approximation, checked by integrating the state equation.
#[test]
fn onera_attached_flow_frequency_response() {
    let air = Airfoil::new(6.28, 0.0079);
    let omega = 40.0; // U/b̂ per radian
    let k = 0.3; // reduced frequency on the semichord
    let amp = 1e-3;
    // α(ψ) = amp sin(k ω ψ); integrate x1 with RK4 at a fine step for 40 periods.
    let w = k * omega;
    let h = 2.0 * PI / w / 2000.0;
    let mut s = [(1.0 - air.alpha_l) * 0.0, 0.0, 0.0, 0.0, 0.0];
    let (mut t, mut cl_hist) = (0.0, Vec::new());
    let mut ds = [0.0; 5];
    let steps = 2000 * 40;
    for i in 0..steps {
        // RK4 on the 5 states with α(t).
        let f = |tt: f64, st: &[f64; 5], out: &mut [f64; 5]| {
            let mut d = [0.0; 5];
            air.onera(amp * (w * tt).sin(), omega, st, &mut d);
            *out = d;
        };
        let (mut k1, mut k2, mut k3, mut k4) = ([0.0; 5], [0.0; 5], [0.0; 5], [0.0; 5]);
        f(t, &s, &mut k1);
        let add = |a: &[f64; 5], b: &[f64; 5], c: f64| {
            let mut o = [0.0; 5];
            for j in 0..5 {
                o[j] = a[j] + c * b[j];
            }
            o
        };
        f(t + h / 2.0, &add(&s, &k1, h / 2.0), &mut k2);
        f(t + h / 2.0, &add(&s, &k2, h / 2.0), &mut k3);
        f(t + h, &add(&s, &k3, h), &mut k4);
        for j in 0..5 {
            s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        t += h;
        if i >= steps - 2000 {
            let (cl, _) = air.onera(amp * (w * t).sin(), omega, &s, &mut ds);
            cl_hist.push((t, cl));
        }
    }
    // Fundamental of c_l over the last period.
    let (mut cs, mut sn) = (0.0, 0.0);
    for (tt, cl) in &cl_hist {
        cs += cl * (w * tt).cos();
        sn += cl * (w * tt).sin();
    }
    let nh = cl_hist.len() as f64;
    let measured = c64::new(2.0 * sn / nh, 2.0 * cs / nh) / (6.28 * amp);
    let ik = c64::new(0.0, k);
    let expect =
        (c64::new(air.lambda_l, 0.0) + ik * air.alpha_l) / (c64::new(air.lambda_l, 0.0) + ik);
    assert!((measured - expect).norm() < 2e-3, "{measured} vs {expect}");
}

/// A pitch oscillation through stall: the lift lags the static curve (a hysteresis loop
/// of finite area, clockwise for lift) and returns to it once the angle is held.
#[test]
fn onera_dynamic_stall_hysteresis() {
    let air = Airfoil::new(6.28, 0.0079);
    let omega = 20.0;
    let (mean, amp, w) = (12f64.to_radians(), 8f64.to_radians(), 0.05 * omega);
    let alpha = |t: f64| mean + amp * (w * t).sin();
    let mut s = [
        (1.0 - air.alpha_l) * air.cl_lin(alpha(0.0)),
        -air.delta_cl(alpha(0.0)),
        0.0,
        0.0,
        0.0,
    ];
    s[2] = air.e2 / 3.0 * air.delta_cl(alpha(0.0)).powi(3);
    let h = 2.0 * PI / w / 4000.0;
    let mut t = 0.0;
    let mut area = 0.0;
    let mut prev: Option<(f64, f64)> = None;
    let mut ds = [0.0; 5];
    for i in 0..4000 * 6 {
        let mut d = [0.0; 5];
        air.onera(alpha(t), omega, &s, &mut d);
        let mid: Vec<f64> = (0..5).map(|j| s[j] + 0.5 * h * d[j]).collect();
        let mut d2 = [0.0; 5];
        air.onera(alpha(t + 0.5 * h), omega, &mid, &mut d2);
        for j in 0..5 {
            s[j] += h * d2[j];
        }
        t += h;
        if i >= 4000 * 5 {
            let (cl, _) = air.onera(alpha(t), omega, &s, &mut ds);
            if let Some((a0, c0)) = prev {
                area += 0.5 * (cl + c0) * (alpha(t) - a0);
            }
            prev = Some((alpha(t), cl));
        }
    }
    // ∮ c_l dα over one cycle: nonzero (hysteresis). Lift is lower on the downstroke
    // (pitching down) than on the upstroke → the loop integral ∮ c_l dα > 0.
    assert!(area.abs() > 1e-3, "no hysteresis: area {area}");
    assert!(area > 0.0, "loop orientation: area {area}");
    // Hold the angle: the lift relaxes to the static curve.
    let held = alpha(t);
    for _ in 0..200_000 {
        let mut d = [0.0; 5];
        air.onera(held, omega, &s, &mut d);
        for j in 0..5 {
            s[j] += 1e-3 * d[j];
        }
    }
    let (cl, cd) = air.onera(held, omega, &s, &mut ds);
    assert!(
        (cl - air.cl_static(held)).abs() < 1e-6,
        "{cl} vs static {}",
        air.cl_static(held)
    );
    assert!((cd - air.cd_static(held)).abs() < 1e-6);
}

/// The uniform-inflow closed form (spec §10 oracles 4-5, the first-harmonic balance of the
/// textbook flapping equation with zero hub moment, i.e. β1c = β1s = 0, the thrust
/// formula C_T/σ = (a/2)[θ0/3 (1 + 3/2 μ²) + μ/2 θ1s − λ/2], Glauert's momentum inflow and
/// the propulsive balance tan αs = (C_Dp + σ c_d0 μ/4)/C_T) lands within 1° of the
/// baseline trim of the full ONERA + Peters-He model (they differ by 0.1°-0.6°).
#[test]
fn baseline_trim_is_near_the_uniform_inflow_closed_form() {
    let (mu, cw, fa, g, p, s, a, cd0) = (
        0.3f64,
        0.00375,
        0.01,
        5.0 / 8.0,
        1.15f64,
        0.05,
        6.28,
        0.0079,
    );
    let (mut al, mut lam) = (0.1f64, 0.04f64);
    let (mut th0, mut th1c, mut th1s) = (0.0, 0.0, 0.0);
    for _ in 0..200 {
        let ct = cw / al.cos();
        let li = ct / (2.0 * (mu * mu + lam * lam).sqrt());
        lam = mu * al.tan() + li;
        let a11 = (1.0 + 1.5 * mu * mu) / 3.0;
        let a12 = mu / 2.0;
        let a21 = 8.0 / 3.0 * mu;
        let a22 = 1.0 + 1.5 * mu * mu;
        let b1 = 2.0 * ct / (s * a) + lam / 2.0;
        let b2 = 2.0 * mu * lam;
        let det = a11 * a22 - a12 * a21;
        th0 = (b1 * a22 - a12 * b2) / det;
        th1s = (a11 * b2 - a21 * b1) / det;
        let beta0 = g * (th0 * (1.0 + mu * mu) + 4.0 / 3.0 * mu * th1s - 4.0 / 3.0 * lam) / (p * p);
        th1c = 4.0 / 3.0 * mu * beta0 / (1.0 + mu * mu / 2.0);
        let cdp = 0.5 * (mu / al.cos()).powi(2) * fa;
        al = ((cdp + s * cd0 * mu / 4.0) / ct).atan();
    }
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 360));
    let c = sol.controls();
    for (got, est, name) in [
        (c[0], th0, "θ0"),
        (c[1], th1c, "θ1c"),
        (c[2], th1s, "θ1s"),
        (c[3], al, "αs"),
    ] {
        assert!(
            (deg(got) - deg(est)).abs() < 1.0,
            "{name}: trim {:.3}° vs closed form {:.3}°",
            deg(got),
            deg(est)
        );
    }
}

/// Distance of a |frequency| from the nearest of ω_d + p, p = −1, 0, 1 (Q = 3 EFTM).
fn off_phase_shifts(f: f64, wd: f64) -> f64 {
    [wd - 1.0, wd, wd + 1.0]
        .iter()
        .map(|e| (f - e).abs())
        .fold(f64::INFINITY, f64::min)
}

/// Oracle 1a: the same hover flapping with profile drag: γ → γ(1 + c_d0/a) in the damping.
#[test]
fn hover_flap_oracle_with_profile_drag() {
    let text = case_file("hover-flap.toml").replace("profile_drag = 0.0", "profile_drag = 0.0079");
    let sys = rotor(&text);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let g = 5.0 * (1.0 + 0.0079 / 6.28) / 16.0;
    let wd = (1.15f64 * 1.15 - g * g).sqrt();
    for m in modes(&sys, &sol) {
        assert!(
            (m.damping + g).abs() < 1e-8,
            "damping {} vs {}",
            m.damping,
            -g
        );
        let f = m.frequency.abs();
        assert!(off_phase_shifts(f, wd) < 1e-8, "frequency {f}");
    }
}

/// β of blade 1 over one revolution of the trimmed orbit, sampled at `n` equal steps.
fn blade1_flapping(sys: &Rotor, x0: &[f64], c: &[f64], n: usize) -> Vec<f64> {
    use floquet_shared::columns::ShootingOde;
    use floquet_shared::integrate::Grid;
    let ode = ShootingOde {
        system: sys,
        controls: c,
        tangent: false,
    };
    let mut y = x0.to_vec();
    y.extend([0.0; 5]);
    let dim = y.len();
    let mut ws = ode.workspace(1);
    let mut st = Stages::new(dim, 1);
    let h = 2.0 * PI / n as f64;
    let mut beta = Vec::with_capacity(n);
    for i in 0..n {
        beta.push(y[0]);
        let g = Grid::uniform(i as f64 * h, (i + 1) as f64 * h, 1);
        integrate_on_grid(&ode, Method::Rk4, &g, &mut y, 1, &mut ws, &mut st).unwrap();
    }
    assert!((y[0] - x0[0]).abs() < 1e-9, "not periodic over 2π");
    beta
}

fn harmonic(v: &[f64], k: f64, sine: bool) -> f64 {
    let n = v.len() as f64;
    v.iter()
        .enumerate()
        .map(|(i, b)| {
            let psi = 2.0 * PI * i as f64 / n;
            b * if sine {
                (k * psi).sin()
            } else {
                (k * psi).cos()
            }
        })
        .sum::<f64>()
        * 2.0
        / n
}

/// Oracles 4 and 5 on the trimmed classical forward-flight rotor: the mean thrust equals
/// (a/2)σ[θ0/3 (1 + 3/2 μ²) + μ/2 θ1s − λ/2 − μ²/4 β2s] exactly (β2s from the orbit),
/// and the orbit's β0, β1c, β1s approach the first-harmonic balance (10.2) as μ → 0: the
/// spec quotes < 1e-4 rad at μ = 0.1 and about 4e-4 rad at μ = 0.3 (at its sample
/// controls; at these trimmed controls β1c differs by 6.8e-4 at μ = 0.3, 1 % of β0 —
/// the balance neglects the second harmonic, an O(μ²) effect).
#[test]
fn classical_thrust_formula_and_flapping_harmonics() {
    harmonics_at(0.1, 1e-4);
    harmonics_at(0.3, 1e-3);
}

fn harmonics_at(mu: f64, tol: f64) {
    let text = case_file("flap-classical-mu03.toml")
        .replace("advance_ratio = 0.3", &format!("advance_ratio = {mu}"));
    let sys = rotor(&text);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let c = sol.controls().to_vec();
    let (th0, th1c, th1s, als) = (c[0], c[1], c[2], c[3]);
    let (s, a, g, p) = (0.05, 6.28, 5.0 / 8.0, 1.15f64);
    let lam = mu * als.tan() + 0.05;
    let beta = blade1_flapping(&sys, sol.initial_state(), &c, 3600);
    let b0 = beta.iter().sum::<f64>() / beta.len() as f64;
    let (b1c, b1s, b2s) = (
        harmonic(&beta, 1.0, false),
        harmonic(&beta, 1.0, true),
        harmonic(&beta, 2.0, true),
    );
    let ct = sol.trim_outputs[0];
    let formula = s * a / 2.0
        * (th0 / 3.0 * (1.0 + 1.5 * mu * mu) + mu / 2.0 * th1s - lam / 2.0 - mu * mu / 4.0 * b2s);
    assert!(
        ((ct - formula) / ct).abs() < 1e-7,
        "C_T {ct:e} vs formula {formula:e}"
    );
    // (10.2) at these controls.
    let e0 = g * (th0 * (1.0 + mu * mu) + 4.0 / 3.0 * mu * th1s - 4.0 / 3.0 * lam) / (p * p);
    let a11 = p * p - 1.0;
    let a12 = g * (1.0 + mu * mu / 2.0);
    let a21 = -g * (1.0 - mu * mu / 2.0);
    let a22 = p * p - 1.0;
    let r1 = g * (1.0 + mu * mu / 2.0) * th1c - 4.0 / 3.0 * g * mu * e0;
    let r2 = g * ((1.0 + 1.5 * mu * mu) * th1s + 8.0 / 3.0 * mu * th0 - 2.0 * mu * lam);
    let det = a11 * a22 - a12 * a21;
    let e1c = (r1 * a22 - a12 * r2) / det;
    let e1s = (a11 * r2 - a21 * r1) / det;
    for (got, est, name) in [(b0, e0, "β0"), (b1c, e1c, "β1c"), (b1s, e1s, "β1s")] {
        assert!(
            (got - est).abs() < tol,
            "μ = {mu}, {name}: orbit {got:.6} vs harmonic balance {est:.6}"
        );
    }
}

/// Oracle 2: hover lag. Flap-lag, QS-linear, frozen λ = 0 and (nearly) zero thrust, so that
/// β0 = 0 and flap and lag decouple: lag exponents −γc_d0/(8a) ± i√(ω_ζ² − (γc_d0/8a)²)
/// (with the inter-blade shifts p) and the equilibrium ζ0 = γc_d0/(8aω_ζ²).
#[test]
fn hover_lag_oracle() {
    let text = "kind = \"rotor\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 3\nelements = 6\nblade_model = \"flap-lag\"\naerodynamics = \"qs-linear\"\ninflow = \"frozen\"\nfrozen_inflow = 0.0\nkinematics = \"small-angle\"\n[flight]\nadvance_ratio = 0.0\nweight_coefficient = 1e-12\n";
    let sys = rotor(text);
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 3600));
    let (g, a, cd0, wz) = (5.0f64, 6.28f64, 0.0079f64, 1.14f64);
    let d = g * cd0 / (8.0 * a);
    assert!((d - 7.862e-4).abs() < 1e-6, "the spec's baseline value");
    let zeta0 = sol.initial_state()[2];
    assert!(
        (zeta0 - d / (wz * wz)).abs() < 1e-9,
        "ζ0 = {zeta0:e} vs {:e}",
        d / (wz * wz)
    );
    let wd = (wz * wz - d * d).sqrt();
    let lag: Vec<_> = modes(&sys, &sol)
        .into_iter()
        .filter(|m| (m.damping + d).abs() < 1e-6)
        .collect();
    assert_eq!(lag.len(), 6, "three lag pairs expected");
    for m in &lag {
        assert!(
            (m.damping + d).abs() < 1e-9,
            "damping {} vs {}",
            m.damping,
            -d
        );
        let f = m.frequency.abs();
        assert!(off_phase_shifts(f, wd) < 1e-8, "frequency {f}");
    }
}

/// Oracle 10: the mean aerodynamic hub forces equal the mean forces the blade roots
/// transmit, inertia included. The root force of blade q is Σ_k w_k [f_k − (3a/γ) a_k]
/// (uniform blade, e = 0: the element mass per span is 3a/γ in load units), with the
/// element accelerations a_k from the kinematics and the model's own β″, ζ″; over the
/// periodic orbit the inertial part averages out (spec §7.2 "exactness"). Checked on the
/// trimmed M = 94 rotor for the vertical force and the in-plane H force, sampling the
/// orbit over ΔT.
#[test]
fn mean_aerodynamic_loads_equal_mean_root_loads() {
    use floquet_shared::columns::ShootingOde;
    use floquet_shared::integrate::Grid;
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    let sol = trim(&sys, &setup(Theory::Fast, Method::Rk4, 720));
    let (q, nb, n) = (3usize, sys.states_per_blade(), sys.states());
    let (r, w) = sys.stations();
    let (r, w) = (r.to_vec(), w.to_vec());
    let c = sol.controls().to_vec();
    let ode = ShootingOde {
        system: &sys,
        controls: &c,
        tangent: false,
    };
    let mut y = sol.initial_state().to_vec();
    y.extend([0.0; 5]);
    let mut ws = ode.workspace(1);
    let mut st = Stages::new(n + 5, 1);
    let steps = 240; // one ΔT at the case's step size
    let dt = 2.0 * PI / 3.0 / steps as f64;
    let (mut aero_t, mut aero_h, mut inert_z, mut inert_x) = (0.0, 0.0, 0.0, 0.0);
    let mut peak: f64 = 0.0;
    let mut rws = sys.workspace(1);
    for i in 0..steps {
        let t = i as f64 * dt;
        let mut dx = vec![0.0; n];
        let mut h = vec![0.0; 5];
        sys.rhs_block(
            t,
            MatRef::from_column_major_slice(&y[..n], n, 1),
            MatRef::from_column_major_slice(&c, 4, 1),
            MatMut::from_column_major_slice_mut(&mut dx, n, 1),
            MatMut::from_column_major_slice_mut(&mut h, 5, 1),
            &mut rws,
        );
        aero_t += h[0];
        aero_h += h[1];
        let z_before = inert_z;
        for b in 0..q {
            let o = b * nb;
            let (be, bd, bdd) = (y[o], y[o + 1], dx[o + 1]);
            let (ze, zd, zdd) = (y[o + 2], y[o + 3], dx[o + 3]);
            let u = t + 2.0 * PI * b as f64 / q as f64 - ze;
            let (ud, udd) = (1.0 - zd, -zdd);
            let (sb, cb, su, cu) = (be.sin(), be.cos(), u.sin(), u.cos());
            for k in 0..r.len() {
                let rho = r[k];
                // Z = ρ sin β; X = ρ cos β cos(ψ_q − ζ).
                inert_z += w[k] * rho * (cb * bdd - sb * bd * bd);
                inert_x += w[k]
                    * rho
                    * (-cb * bd * bd * cu - sb * bdd * cu + 2.0 * sb * bd * su * ud
                        - cb * cu * ud * ud
                        - cb * su * udd);
            }
        }
        peak = peak.max((inert_z - z_before).abs());
        let g = Grid::uniform(t, t + dt, 1);
        integrate_on_grid(&ode, Method::Rk4, &g, &mut y, 1, &mut ws, &mut st).unwrap();
    }
    let s = 0.05 / q as f64 * 3.0 * 6.28 / 5.0; // (σ/Q)(3a/γ)
                                                // The test can fail: instant by instant the inertial vertical force is not small.
    assert!(
        s * peak > 1e-3 * 3.75e-3,
        "inertial term {:e} too small to test",
        s * peak
    );
    let nf = steps as f64;
    let (ct, ch) = (aero_t / nf, aero_h / nf);
    let (ct_root, ch_root) = (ct - s * inert_z / nf, ch - s * inert_x / nf);
    // The sampled means match the integrator's interval means…
    assert!(
        (ct - sol.trim_outputs[0]).abs() < 1e-6 * ct,
        "{ct:e} vs {:e}",
        sol.trim_outputs[0]
    );
    // …and the root loads carry the same means.
    assert!(
        (ct_root - ct).abs() < 1e-7 * ct,
        "C_T root {ct_root:e} vs aero {ct:e}"
    );
    assert!(
        (ch_root - ch).abs() < 1e-7 * ct,
        "C_H root {ch_root:e} vs aero {ch:e}"
    );
}

/// The M = 94 rotor's EFTM (fast) and FTM (classical) have exactly repeated dynamic-stall
/// multipliers (an element's lift and drag states obey the same equations below stall):
/// every eigenpair, right and left, meets the backward-stable residual bound, and the
/// repeated ones are reported as clusters; fast and classical agree on the clusters'
/// full-period multipliers.
#[test]
fn m94_eigenpairs_are_checked_and_clusters_reported() {
    let sys = rotor(&case_file("paper-q3-e5-h1.toml"));
    let mut clustered = Vec::new();
    let mut all = Vec::new();
    for theory in [Theory::Fast, Theory::Classical] {
        let sol = trim(&sys, &setup(theory, Method::Rk4, 360));
        let ms = modes(&sys, &sol);
        all.push(ms.clone());
        for m in &ms {
            assert!(
                m.residual <= m.residual_bound,
                "{theory:?}: z̄ = {} residual {:e} above {:e}",
                m.eigenvalue,
                m.residual,
                m.residual_bound
            );
        }
        let f = match theory {
            Theory::Fast => floquet_shared::stability::eftm(sol.phi11().as_ref(), sys.symmetry()),
            Theory::Classical => sol.phi11(),
        };
        let ep = eigenpairs(f.as_ref()).unwrap();
        let bound = floquet_shared::stability::residual_bound(f.as_ref());
        let at = f.transpose().to_owned();
        for k in 0..ep.values.len() {
            let y: Vec<c64> = (0..f.nrows()).map(|i| ep.left[(i, k)]).collect();
            let r = floquet_shared::stability::eigenpair_residual(at.as_ref(), ep.values[k], &y);
            assert!(
                r * ep.values[k].norm() <= bound,
                "{theory:?} left pair {k}: {r:e}"
            );
        }
        let c: Vec<c64> = ms
            .iter()
            .filter(|m| m.cluster.is_some())
            .map(|m| m.multiplier)
            .collect();
        assert!(
            !c.is_empty(),
            "{theory:?}: the repeated stall multipliers form clusters"
        );
        clustered.push(c);
    }
    // Each fast cluster multiplier z = z̄³ is one of the classical ones.
    for z in &clustered[0] {
        let near = clustered[1]
            .iter()
            .map(|w| (w - z).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near < 1e-9,
            "{z}: nearest classical cluster multiplier {near:e}"
        );
    }
}

/// The largest accepted wake (`MAX_WAKE_HARMONICS`) gives a finite right-hand side at the
/// starting point, and one more harmonic is refused with the key named.
#[test]
fn the_wake_harmonics_limit_is_finite_and_enforced() {
    use floquet_models::case::MAX_WAKE_HARMONICS;
    let text = |mh: usize| {
        format!(
            "kind = \"rotor\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 2\nelements = 2\nwake_harmonics = {mh}\n"
        )
    };
    let sys = rotor(&text(MAX_WAKE_HARMONICS));
    let (x0, c0) = sys.initial_guess();
    let n = sys.states();
    let mut ws = sys.workspace(1);
    let mut dx = vec![0.0; n];
    let k = sys.trim_integrands();
    let mut h = vec![0.0; k];
    sys.rhs_block(
        0.3,
        MatRef::from_column_major_slice(&x0, n, 1),
        MatRef::from_column_major_slice(&c0, c0.len(), 1),
        MatMut::from_column_major_slice_mut(&mut dx, n, 1),
        MatMut::from_column_major_slice_mut(&mut h, k, 1),
        &mut ws,
    );
    assert!(
        dx.iter().chain(&h).all(|v| v.is_finite()),
        "non-finite rhs at Mh = {MAX_WAKE_HARMONICS}"
    );
    let e = parse_case(&text(MAX_WAKE_HARMONICS + 1), "t")
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("rotor.wake_harmonics"), "{e}");
}

/// The block gain solve (one factorization per chunk, refined per column) against one
/// factorization per column: the same trim to 1e-10 (relative) and the same multipliers
/// to 1e-9 of the spectral radius, in forward flight with √3 and with momentum mean
/// inflow, at Mh = 4 (several harmonic blocks) and Q = 3.
#[test]
fn the_block_wake_solve_equals_the_per_column_solve() {
    use floquet_models::rotor::WakeSolve;
    for mean in ["sqrt3", "momentum"] {
        let text = format!(
            "kind = \"rotor\"\nname = \"t\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = 3\n\
             elements = 4\nwake_harmonics = 4\nmean_inflow = \"{mean}\"\n"
        );
        let block = rotor(&text);
        let mut p = block.params().clone();
        p.wake_solve = WakeSolve::PerColumn;
        let per_column = Rotor::new(p);
        let st = setup(Theory::Fast, Method::Rk4, 120);
        let (a, b) = (trim(&block, &st), trim(&per_column, &st));
        let rel = |x: &[f64], y: &[f64]| {
            let s = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            x.iter()
                .zip(y)
                .fold(0.0f64, |m, (u, v)| m.max((u - v).abs()))
                / s
        };
        assert!(rel(a.controls(), b.controls()) < 1e-10, "{mean}: controls");
        assert!(
            rel(a.initial_state(), b.initial_state()) < 1e-10,
            "{mean}: x(0)"
        );
        let za: Vec<c64> = modes(&block, &a).iter().map(|m| m.multiplier).collect();
        let zb: Vec<c64> = modes(&per_column, &b)
            .iter()
            .map(|m| m.multiplier)
            .collect();
        let radius = za.iter().fold(0.0f64, |m, z| m.max(z.norm()));
        let d = match_sets(&za, &zb);
        assert!(
            d < 1e-9 * radius.max(1.0),
            "{mean}: multipliers differ by {d:e}"
        );
        eprintln!(
            "{mean}: controls {:.1e}, x(0) {:.1e}, multipliers {d:.1e}",
            rel(a.controls(), b.controls()),
            rel(a.initial_state(), b.initial_state())
        );
    }
}

/// Every point's analysis, every point's tracked modes, and the tracks.
type Swept = (
    Vec<(f64, floquet_shared::analysis::Analysis)>,
    Vec<Vec<floquet_shared::sweep::Tracked>>,
    Vec<floquet_shared::sweep::Track>,
);

/// Trim and modes of `case` at each advance ratio, each point started from the secant
/// through the trims before it, the modes placed on tracks.
fn sweep_mu(case: &str, mus: &[f64], steps: usize) -> Swept {
    use floquet_shared::analysis::{analyze, AnalysisOptions};
    use floquet_shared::farm::SequentialFarm;
    use floquet_shared::shooting::NoObserver;
    use floquet_shared::sweep::{extrapolate, point_modes, Tracker};
    let base = case_file(case);
    let mut tracker = Tracker::new();
    let mut history: Vec<(f64, Vec<f64>)> = Vec::new();
    let (mut analyses, mut placed) = (Vec::new(), Vec::new());
    for &mu in mus {
        let sys = rotor(&base.replace("advance_ratio = 0.3", &format!("advance_ratio = {mu}")));
        let n = sys.states();
        let start = extrapolate(&history[history.len().saturating_sub(2)..], mu)
            .map(|s| (s[..n].to_vec(), s[n..].to_vec()));
        let options = AnalysisOptions {
            setup: setup(Theory::Fast, Method::Rk4, steps),
            start,
            ..Default::default()
        };
        let an = analyze(
            &sys,
            &mut SequentialFarm::new(&sys),
            &options,
            &mut NoObserver,
        )
        .unwrap();
        history.push((mu, an.trim.s.clone()));
        let (shape_names, modes) = point_modes(&sys, &an);
        placed.push(tracker.push(mu, &shape_names, &modes));
        analyses.push((mu, an));
    }
    (analyses, placed, tracker.tracks())
}

/// A sweep of the classical flap-only rotor over μ = 0 … 0.35: every point's multipliers
/// equal those of the flapping equation (10.1) integrated here, and the collective flap
/// mode keeps one track and its label at every point.
#[test]
fn sweep_over_advance_ratio_tracks_the_flapping_modes() {
    let mus: Vec<f64> = (0..=7).map(|k| 0.05 * k as f64).collect();
    let (analyses, placed, tracks) = sweep_mu("flap-classical-mu03.toml", &mus, 3600);
    let mut collective = None;
    for ((mu, an), placed) in analyses.iter().zip(&placed) {
        let reference = flapping_multipliers(*mu);
        let z: Vec<c64> = an.modes.iter().map(|m| m.multiplier).collect();
        let repeated: Vec<c64> = (0..3).flat_map(|_| reference.iter().copied()).collect();
        let e = match_sets(&z, &repeated);
        assert!(
            e < 1e-9,
            "μ = {mu}: multipliers differ from the flapping equation by {e:e}"
        );
        let c: Vec<_> = placed
            .iter()
            .filter(|m| m.label.as_deref() == Some("flap collective"))
            .collect();
        assert_eq!(c.len(), 1, "μ = {mu}: {placed:?}");
        match collective {
            None => collective = Some(c[0].track),
            Some(id) => assert_eq!(
                c[0].track, id,
                "μ = {mu}: the collective mode changed track"
            ),
        }
    }
    let t = &tracks[collective.unwrap()];
    assert_eq!(t.label.as_deref(), Some("flap collective"));
    assert_eq!(t.points.len(), 8);
    assert!(t.crossings.is_empty());
}

/// The M = 94 ONERA + Peters-He rotor across the onset of stall (μ = 0.15 … 0.25): the
/// three lag modes keep their tracks and labels at every point. (Compared on all states,
/// the ONERA components decided the match and the tracks swapped at μ = 0.2.)
#[test]
fn sweep_keeps_the_m94_lag_tracks_through_stall_onset() {
    let (_, placed, tracks) = sweep_mu("paper-q3-e5-h1.toml", &[0.15, 0.2, 0.25], 360);
    for name in ["lag collective", "lag progressive", "lag regressive"] {
        let ids: Vec<usize> = placed
            .iter()
            .map(|p| {
                let v: Vec<_> = p
                    .iter()
                    .filter(|m| m.label.as_deref() == Some(name))
                    .collect();
                assert_eq!(v.len(), 1, "{name}: {p:?}");
                v[0].track
            })
            .collect();
        assert!(ids.iter().all(|&i| i == ids[0]), "{name} tracks {ids:?}");
        assert_eq!(tracks[ids[0]].label.as_deref(), Some(name));
    }
}
