//! The ODE problem as the integrators see it: `y' = f(t, y)` evaluated on a block of
//! independent columns at once. Integrators know nothing about rotors or shooting.

use faer::{MatMut, MatRef};

/// A first-order system evaluated on a block of `width` independent columns.
///
/// `y` and `dy` are `dim() × width`; column `j` of `dy` must depend on column `j` of `y`
/// only (columns are independent initial-value problems).
pub trait BlockOde {
    /// Scratch memory reused between right-hand-side calls on blocks of one width.
    type Workspace;

    /// Number of rows of `y`.
    fn dim(&self) -> usize;

    /// Allocates the scratch for blocks of `width` columns.
    fn workspace(&self, width: usize) -> Self::Workspace;

    /// Writes `f(t, y)` into `dy`.
    fn rhs(&self, t: f64, y: MatRef<'_, f64>, dy: MatMut<'_, f64>, ws: &mut Self::Workspace);
}
