//! Bringing your own model: Q identical rigid flapping blades in forward flight (the
//! classical flap equation with centre-spring hinge, quasi-steady aerodynamics), trimmed
//! by the collective pitch θ to a target coning angle, then its Floquet stability.
//!
//!   β_q'' + (γ/8)(1 + 4/3 μ sin ψ_q) β_q' + (ν² + γ/8 (4/3 μ cos ψ_q + μ² sin 2ψ_q)) β_q
//!       = (γ/8)(1 + 8/3 μ sin ψ_q + 2 μ² sin² ψ_q) θ,      ψ_q = ψ + 2π q / Q.
//!
//! Run with `cargo run --release -p floquet-shared --example own_model`. In hover (μ = 0)
//! every mode has the damping −γ/16 and the trim θ = 8 β₀ ν²/γ exactly, which the example
//! checks.

use faer::{MatMut, MatRef};
use floquet_shared::analysis::{analyze, AnalysisOptions};
use floquet_shared::farm::ThreadFarm;
use floquet_shared::permutation::BladeShift;
use floquet_shared::shooting::IterationRecord;
use floquet_shared::system::PeriodicSystem;
use floquet_shared::testing::check_system;
use std::f64::consts::PI;
use std::ops::ControlFlow;

struct FlappingRotor {
    blades: usize,
    lock: f64,      // γ
    flap_freq: f64, // ν, per rev
    mu: f64,        // advance ratio
    coning: f64,    // trim target: the mean of β over blades and period
    shift: BladeShift,
}

impl PeriodicSystem for FlappingRotor {
    type Workspace = ();
    fn states(&self) -> usize {
        2 * self.blades // (β, β') per blade, blade-major: what BladeShift expects
    }
    fn controls(&self) -> usize {
        1 // θ
    }
    fn trim_integrands(&self) -> usize {
        1 // mean coning; a sum over the blades, so invariant under the blade shift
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
        _: &mut (),
    ) {
        let (g8, mu) = (self.lock / 8.0, self.mu);
        for j in 0..x.ncols() {
            let mut coning = 0.0;
            for q in 0..self.blades {
                let psi = t + 2.0 * PI * q as f64 / self.blades as f64;
                let (s, co) = psi.sin_cos();
                let (beta, rate) = (x[(2 * q, j)], x[(2 * q + 1, j)]);
                let damping = g8 * (1.0 + 4.0 / 3.0 * mu * s);
                let stiffness = self.flap_freq.powi(2)
                    + g8 * (4.0 / 3.0 * mu * co + mu * mu * (2.0 * psi).sin());
                let forcing = g8 * (1.0 + 8.0 / 3.0 * mu * s + 2.0 * mu * mu * s * s) * c[(0, j)];
                dx[(2 * q, j)] = rate;
                dx[(2 * q + 1, j)] = forcing - damping * rate - stiffness * beta;
                coning += beta / self.blades as f64;
            }
            h[(0, j)] = coning;
        }
    }
    fn trim_error(&self, means: &[f64], _c: &[f64], delta: &mut [f64]) {
        delta[0] = means[0] - self.coning;
    }
    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; self.states()], vec![0.0])
    }
    fn state_names(&self) -> Vec<String> {
        (1..=self.blades)
            .flat_map(|q| [format!("beta{q}"), format!("beta{q}_rate")])
            .collect()
    }
    fn control_names(&self) -> Vec<String> {
        vec!["theta".into()]
    }
}

fn rotor(mu: f64) -> FlappingRotor {
    let blades = 4;
    FlappingRotor {
        blades,
        lock: 8.0,
        flap_freq: 1.08,
        mu,
        coning: 0.05,
        shift: BladeShift::new(blades, 2, 2 * blades),
    }
}

fn main() {
    for mu in [0.0, 0.3] {
        let sys = rotor(mu);
        // The contract fast Floquet theory relies on: fails loudly if the model breaks it.
        let contract = check_system(&sys).expect("the model keeps the PeriodicSystem contract");
        let mut farm = ThreadFarm::new(&sys, 2);
        let mut show = |r: &IterationRecord| {
            println!("  iteration {}: ‖E‖ = {:.3e}", r.iteration, r.residual_norm);
            ControlFlow::Continue(())
        };
        let an = analyze(&sys, &mut farm, &AnalysisOptions::default(), &mut show)
            .expect("the analysis runs");
        println!(
            "mu = {mu}: theta = {:.6} rad for coning {} (symmetry defect {:.1e}), cond(J) = {:.2e}",
            an.trim.controls()[0],
            sys.coning,
            contract.symmetry_defect,
            an.jacobian_condition
        );
        for m in an.modes.iter().step_by(2).take(4) {
            println!(
                "  mode p = {:>2}: damping {:+.6} /rev, frequency {:.6} /rev",
                m.phase_index, m.damping, m.frequency
            );
        }
        if mu == 0.0 {
            let worst = an
                .modes
                .iter()
                .map(|m| (m.damping + sys.lock / 16.0).abs())
                .fold(0.0, f64::max);
            println!(
                "  hover check: every damping = -γ/16 = {} to {worst:.1e}",
                -sys.lock / 16.0
            );
            assert!(worst < 1e-6, "hover damping off by {worst}");
            // β'' + (γ/8) β' + ν² β = (γ/8) θ: the mean coning is (γ/8) θ / ν².
            let theta = sys.coning * sys.flap_freq.powi(2) / (sys.lock / 8.0);
            assert!((an.trim.controls()[0] - theta).abs() < 1e-9, "hover theta");
        }
    }
}
