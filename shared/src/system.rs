//! The periodic system the shooting method trims: `x' = F(ψ, x, c)` with period 2π in the
//! azimuth ψ, controls `c`, Q-fold blade symmetry, and trim integrands whose average over
//! the shooting interval gives the trim error δ (the paper's Eq. 9).

use crate::permutation::BladeShift;
use faer::{MatMut, MatRef};

/// A 2π-periodic system with controls and blade symmetry, evaluated on blocks of columns.
///
/// Symmetry contract (what fast Floquet theory relies on):
/// `F(ψ + 2π/Q, P x, c) = P F(ψ, x, c)`, and the trim integrands `h` are invariant,
/// `h(ψ + 2π/Q, P x, c) = h(ψ, x, c)`.
pub trait PeriodicSystem: Send + Sync {
    /// Scratch reused between calls on blocks of one width.
    type Workspace: Send;

    /// N, structural and aerodynamic states.
    fn states(&self) -> usize;

    /// c, control inputs; also the number of trim equations (the Newton system is square).
    fn controls(&self) -> usize;

    /// K, trim integrands accumulated by quadrature alongside the states.
    fn trim_integrands(&self) -> usize;

    /// The blade permutation of Eq. (22); Q = 1 when the system declares no symmetry.
    fn symmetry(&self) -> &BladeShift;

    fn workspace(&self, width: usize) -> Self::Workspace;

    /// For every column j: `dx[:, j] = F(t, x[:, j], c[:, j])` and `h[:, j]` = the trim
    /// integrands. `x`, `dx` are `N × w`, `c` is `controls × w`, `h` is `K × w`.
    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        dx: MatMut<'_, f64>,
        h: MatMut<'_, f64>,
        ws: &mut Self::Workspace,
    );

    /// δ = f(mean integrands, c), length `controls()`. `means` has length K.
    fn trim_error(&self, means: &[f64], c: &[f64], delta: &mut [f64]);

    /// Why the fast theory does not apply although the system has blades (they are not
    /// all alike, so the symmetry contract does not hold), or None when it applies. The
    /// shooting refuses [`Theory::Fast`](crate::shooting::Theory::Fast) with this reason,
    /// and the contract harness skips the symmetry checks.
    fn fast_unsupported(&self) -> Option<String> {
        None
    }

    /// Why this system has no tangent (variational) right-hand side, or None when
    /// [`PeriodicSystem::tangent_block`] and [`PeriodicSystem::trim_error_tangent`] are
    /// implemented. The shooting falls back to finite differences and reports the reason.
    fn tangent_unsupported(&self) -> Option<String> {
        Some("the system has no tangent right-hand side".into())
    }

    /// The variational equations on a block of `1 + L` columns: column 0 of `x`, `c` is a
    /// point (x, c) and gets `dx[:, 0] = F`, `h[:, 0] = h` exactly as [`rhs_block`] would give
    /// at width 1 up to round-off; every other column k is a direction (ẋ_k, ċ_k) and gets the
    /// directional derivatives `dx[:, k] = ∂F/∂x ẋ_k + ∂F/∂c ċ_k` and `h[:, k]` likewise.
    /// Called only where [`tangent_unsupported`] is None, with a workspace of width `1 + L`.
    ///
    /// [`rhs_block`]: PeriodicSystem::rhs_block
    /// [`tangent_unsupported`]: PeriodicSystem::tangent_unsupported
    fn tangent_block(
        &self,
        _t: f64,
        _x: MatRef<'_, f64>,
        _c: MatRef<'_, f64>,
        _dx: MatMut<'_, f64>,
        _h: MatMut<'_, f64>,
        _ws: &mut Self::Workspace,
    ) {
        unreachable!("tangent_block of a system whose tangent_unsupported() is Some")
    }

    /// The directional derivative of [`PeriodicSystem::trim_error`] at (means, c) along
    /// (dmeans, dc), into `ddelta`. Called only where `tangent_unsupported()` is None.
    fn trim_error_tangent(
        &self,
        _means: &[f64],
        _c: &[f64],
        _dmeans: &[f64],
        _dc: &[f64],
        _ddelta: &mut [f64],
    ) {
        unreachable!("trim_error_tangent of a system whose tangent_unsupported() is Some")
    }

    /// A starting point for Newton: (x(0), c).
    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>);

    fn state_names(&self) -> Vec<String>;

    fn control_names(&self) -> Vec<String>;

    /// States whose eigenvector component may serve as the dominant one when the
    /// frequency's integer multiple is resolved (rotor: flap and lag displacements).
    fn frequency_states(&self) -> Vec<usize> {
        (0..self.states()).collect()
    }

    /// The states a mode shape is reported over: the displacements (a blade's flap, lag
    /// and torsion coordinates, the body's displacements, the wake's states), not their
    /// rates or aerodynamic lag states. Default: every state.
    fn displacement_states(&self) -> Vec<usize> {
        (0..self.states()).collect()
    }

    /// The weight of state `i`'s eigenvector component when the dominant frequency state is
    /// chosen (default 1): states in different units are compared by this scale (the
    /// elastic rotor blade: √ of the generalized mass, so the dominant coordinate is the one
    /// with the largest share of the mode's kinetic energy).
    fn frequency_state_weight(&self, _i: usize) -> f64 {
        1.0
    }

    /// Names of the c trim equations δ (default `trim equation k`).
    fn trim_equation_names(&self) -> Vec<String> {
        (1..=self.controls())
            .map(|k| format!("trim equation {k}"))
            .collect()
    }

    /// What to try when a failed trim's residual is carried by the component `name` (a
    /// trim equation or `periodicity of STATE`), where the model can tell.
    fn trim_advice(&self, _name: &str) -> Option<String> {
        None
    }

    /// Names of the K trim integrands (reported as the trim outputs).
    fn trim_integrand_names(&self) -> Vec<String> {
        (1..=self.trim_integrands())
            .map(|k| format!("h{k}"))
            .collect()
    }

    /// A physical name for a mode from its (unit) eigenvector, its inter-blade phase index
    /// (read off the eigenvector in both theories; None where unknown) and Im ρ, where the
    /// system can tell.
    fn mode_label(
        &self,
        _vector: &[faer::c64],
        _phase_index: Option<i64>,
        _rotating_frequency: f64,
    ) -> Option<String> {
        None
    }
}
