//! Linear periodic systems x' = A(ψ) x + G(ψ) (the paper's Eq. 1), with
//! A(ψ) = A0 + Σₖ (Cₖ cos kψ + Sₖ sin kψ) and G of the same form. No controls: the
//! "trim" is the periodic forced response, found by the same shooting method.

use crate::permutation::BladeShift;
use crate::system::PeriodicSystem;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use std::f64::consts::PI;

/// One harmonic `k ≥ 1` of A(ψ) (or, with `n × 1` matrices, of G(ψ)).
#[derive(Clone, Debug, PartialEq)]
pub struct Harmonic {
    pub k: u32,
    pub cos: Mat<f64>,
    pub sin: Mat<f64>,
}

#[derive(Clone, Debug)]
pub struct LinearSystem {
    name: String,
    a0: Mat<f64>,
    harmonics: Vec<Harmonic>,
    g0: Vec<f64>,
    forcing: Vec<(u32, Vec<f64>, Vec<f64>)>,
    shift: BladeShift,
}

/// Scratch: A(t) for the last t seen.
pub struct LinearWorkspace {
    a: Mat<f64>,
    t: f64,
}

impl LinearSystem {
    /// Shapes must agree (the case loader checks them and reports which key is off).
    pub fn new(
        name: String,
        a0: Mat<f64>,
        harmonics: Vec<Harmonic>,
        g0: Vec<f64>,
        forcing: Vec<(u32, Vec<f64>, Vec<f64>)>,
        shift: BladeShift,
    ) -> LinearSystem {
        let n = a0.nrows();
        assert_eq!(a0.ncols(), n);
        assert_eq!(g0.len(), n);
        assert_eq!(shift.states(), n);
        for h in &harmonics {
            assert!(h.cos.nrows() == n && h.cos.ncols() == n);
            assert!(h.sin.nrows() == n && h.sin.ncols() == n);
        }
        for (_, c, s) in &forcing {
            assert!(c.len() == n && s.len() == n);
        }
        LinearSystem {
            name,
            a0,
            harmonics,
            g0,
            forcing,
            shift,
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The same A(ψ) without forcing: x' = A(ψ) x, whose periodic "trim" is x = 0 (the
    /// usual form of a linearized system exported from another code).
    pub fn unforced(&self) -> LinearSystem {
        LinearSystem {
            name: format!("{} (unforced)", self.name),
            g0: vec![0.0; self.g0.len()],
            forcing: Vec::new(),
            ..self.clone()
        }
    }

    /// A(t) into `out`.
    pub fn a_into(&self, t: f64, mut out: MatMut<'_, f64>) {
        out.copy_from(&self.a0);
        for h in &self.harmonics {
            let (s, c) = (h.k as f64 * t).sin_cos();
            let n = self.a0.nrows();
            for j in 0..n {
                for i in 0..n {
                    out[(i, j)] += c * h.cos[(i, j)] + s * h.sin[(i, j)];
                }
            }
        }
    }

    pub fn a_at(&self, t: f64) -> Mat<f64> {
        let n = self.a0.nrows();
        let mut a = Mat::zeros(n, n);
        self.a_into(t, a.as_mut());
        a
    }

    pub fn g_at(&self, t: f64) -> Vec<f64> {
        let mut g = self.g0.clone();
        for (k, c, s) in &self.forcing {
            let (sn, cs) = (*k as f64 * t).sin_cos();
            for i in 0..g.len() {
                g[i] += cs * c[i] + sn * s[i];
            }
        }
        g
    }

    /// ∫₀^{2π} trace A(ψ) dψ = 2π trace A0 (harmonics integrate to zero), so that
    /// det φ(2π) = exp(2π trace A0) (Liouville).
    pub fn trace_integral(&self) -> f64 {
        2.0 * PI * (0..self.a0.nrows()).map(|i| self.a0[(i, i)]).sum::<f64>()
    }

    /// max over sample azimuths of |A(ψ+ΔT) − P A(ψ) Pᵀ| and |G(ψ+ΔT) − P G(ψ)|, relative
    /// to the largest coefficient: 0 (to round-off) when the declared symmetry holds.
    pub fn symmetry_defect(&self) -> f64 {
        let q = self.shift.blades();
        let n = self.a0.nrows();
        let dt = 2.0 * PI / q as f64;
        let mut scale: f64 = 1e-300;
        let mut worst: f64 = 0.0;
        for i in 0..64 {
            let t = 2.0 * PI * (i as f64 + 0.37) / 64.0;
            let a = self.a_at(t);
            let b = self.a_at(t + dt);
            let g = self.g_at(t);
            let gb = self.g_at(t + dt);
            for r in 0..n {
                let sr = self.shift.source(r);
                for c in 0..n {
                    let sc = self.shift.source(c);
                    scale = scale.max(a[(r, c)].abs());
                    worst = worst.max((b[(r, c)] - a[(sr, sc)]).abs());
                }
                scale = scale.max(g[r].abs());
                worst = worst.max((gb[r] - g[sr]).abs());
            }
        }
        worst / scale
    }
}

impl PeriodicSystem for LinearSystem {
    type Workspace = LinearWorkspace;

    fn states(&self) -> usize {
        self.a0.nrows()
    }

    fn controls(&self) -> usize {
        0
    }

    fn trim_integrands(&self) -> usize {
        0
    }

    fn symmetry(&self) -> &BladeShift {
        &self.shift
    }

    fn workspace(&self, _width: usize) -> LinearWorkspace {
        let n = self.a0.nrows();
        LinearWorkspace {
            a: Mat::zeros(n, n),
            t: f64::NAN,
        }
    }

    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        _c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        _h: MatMut<'_, f64>,
        ws: &mut LinearWorkspace,
    ) {
        // RK stages revisit the same t (t + h/2 twice): rebuild A(t) only when t changes.
        if ws.t.to_bits() != t.to_bits() {
            self.a_into(t, ws.a.as_mut());
            ws.t = t;
        }
        matmul(dx.as_mut(), Accum::Replace, ws.a.as_ref(), x, 1.0, Par::Seq);
        let g = self.g_at(t);
        for j in 0..dx.ncols() {
            for (i, gi) in g.iter().enumerate() {
                dx[(i, j)] += gi;
            }
        }
    }

    fn trim_error(&self, _means: &[f64], _c: &[f64], _delta: &mut [f64]) {}

    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; self.a0.nrows()], vec![])
    }

    fn state_names(&self) -> Vec<String> {
        let nb = self.shift.states_per_blade();
        let q = self.shift.blades();
        (0..self.a0.nrows())
            .map(|i| {
                if q > 1 && i < q * nb {
                    format!("blade{}.x{}", i / nb + 1, i % nb + 1)
                } else if q > 1 {
                    format!("shared.x{}", i - q * nb + 1)
                } else {
                    format!("x{}", i + 1)
                }
            })
            .collect()
    }

    fn control_names(&self) -> Vec<String> {
        vec![]
    }
}
