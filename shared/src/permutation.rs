//! The blade permutation P of the paper's Eq. (22): with blade-major states (blade 1, …,
//! blade Q, then the shared states), `(P x)` of blade q is blade q+1's states and shared
//! (wake, hub) states map to themselves. On the periodic orbit x(ΔT) = P x(0) (Eq. 21).
//!
//! P is never formed as a matrix: it is an index map, and the EFTM Pᵀ Φ11 is a row
//! permutation of Φ11.

/// Q-fold blade symmetry of a state vector of length `states`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BladeShift {
    blades: usize,
    states_per_blade: usize,
    states: usize,
}

impl BladeShift {
    /// `blades ≥ 1` blocks of `states_per_blade`, followed by `states - blades·states_per_blade`
    /// shared states. Panics if the blocks do not fit (callers validate input first).
    pub fn new(blades: usize, states_per_blade: usize, states: usize) -> BladeShift {
        assert!(blades >= 1, "at least one blade");
        assert!(
            blades * states_per_blade <= states,
            "blade blocks exceed the state vector"
        );
        BladeShift {
            blades,
            states_per_blade,
            states,
        }
    }

    /// No symmetry: Q = 1, P = I.
    pub fn identity(states: usize) -> BladeShift {
        BladeShift::new(1, states, states)
    }

    /// Q, the symmetry order.
    pub fn blades(&self) -> usize {
        self.blades
    }

    pub fn states_per_blade(&self) -> usize {
        self.states_per_blade
    }

    pub fn states(&self) -> usize {
        self.states
    }

    /// Number of shared (non-blade) states at the end of the vector.
    pub fn shared_states(&self) -> usize {
        self.states - self.blades * self.states_per_blade
    }

    /// The source index of entry `r` of `P x`: `(P x)[r] = x[source(r)]`.
    pub fn source(&self, r: usize) -> usize {
        let nb = self.states_per_blade;
        let bl = self.blades * nb;
        if r >= bl || nb == 0 {
            r
        } else {
            let (q, i) = (r / nb, r % nb);
            ((q + 1) % self.blades) * nb + i
        }
    }

    /// `out = P x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate().take(self.states) {
            *o = x[self.source(r)];
        }
    }

    /// `out = Pᵀ x`.
    pub fn apply_transpose(&self, x: &[f64], out: &mut [f64]) {
        for r in 0..self.states {
            out[self.source(r)] = x[r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_matches_eq_22_and_is_orthogonal() {
        // Q = 3 blades of 2 states plus one shared state.
        let p = BladeShift::new(3, 2, 7);
        let x = [10.0, 11.0, 20.0, 21.0, 30.0, 31.0, 99.0];
        let mut px = [0.0; 7];
        p.apply(&x, &mut px);
        assert_eq!(px, [20.0, 21.0, 30.0, 31.0, 10.0, 11.0, 99.0]);
        let mut back = [0.0; 7];
        p.apply_transpose(&px, &mut back);
        assert_eq!(back, x);
        // P^Q = I.
        let mut y = x;
        for _ in 0..3 {
            let mut t = [0.0; 7];
            p.apply(&y, &mut t);
            y = t;
        }
        assert_eq!(y, x);
    }

    #[test]
    fn identity_is_identity() {
        let p = BladeShift::identity(4);
        let x = [1.0, 2.0, 3.0, 4.0];
        let mut o = [0.0; 4];
        p.apply(&x, &mut o);
        assert_eq!(o, x);
    }
}
