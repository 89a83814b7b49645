//! Linear periodic systems x' = A(ψ) x + G(ψ) (the paper's Eq. 1), with
//! A(ψ) = A0 + Σₖ (Cₖ cos kψ + Sₖ sin kψ) and G of the same form. No controls: the
//! "trim" is the periodic forced response, found by the same shooting method.

use crate::{check, compact, ParamError, MAX_COEFFICIENT};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use floquet_shared::permutation::{BladeShift, Ratio};
use floquet_shared::system::PeriodicSystem;

/// One harmonic of A(ψ): cos kψ, sin kψ with k > 0 a whole or (with several rotors)
/// rational multiple of ψ.
#[derive(Clone, Debug, PartialEq)]
pub struct Harmonic {
    pub k: Ratio,
    pub cos: Mat<f64>,
    pub sin: Mat<f64>,
}

#[derive(Clone, Debug)]
pub struct LinearSystem {
    name: String,
    a0: Mat<f64>,
    harmonics: Vec<Harmonic>,
    g0: Vec<f64>,
    forcing: Vec<(Ratio, Vec<f64>, Vec<f64>)>,
    shift: BladeShift,
}

/// Scratch: A(t) for the last t seen.
pub struct LinearWorkspace {
    a: Mat<f64>,
    t: f64,
}

/// Largest relative symmetry defect a declared blade symmetry may have
/// ([`LinearSystem::symmetry_defect`]): round-off of the harmonic sums, not a modelling
/// difference.
pub const SYMMETRY_TOLERANCE: f64 = 1e-11;

impl LinearSystem {
    /// The system A(ψ) = A0 + Σ (Cₖ cos kψ + Sₖ sin kψ), G(ψ) = g0 + Σ (cₖ cos kψ + sₖ sin kψ)
    /// with the declared blade symmetry, checked: shapes (N × N, N), finite coefficients of
    /// magnitude at most [`MAX_COEFFICIENT`] (forcing: finite), each k once, and the
    /// symmetry A(ψ+ΔT) = P A(ψ) Pᵀ, G(ψ+ΔT) = P G(ψ) to [`SYMMETRY_TOLERANCE`]. Errors
    /// name the case key (`matrix.harmonic[1].cos[0][2]`).
    pub fn try_new(
        name: String,
        a0: Mat<f64>,
        harmonics: Vec<Harmonic>,
        g0: Vec<f64>,
        forcing: Vec<(Ratio, Vec<f64>, Vec<f64>)>,
        shift: BladeShift,
    ) -> Result<LinearSystem, ParamError> {
        let n = a0.nrows();
        let matrix = |key: &str, m: &Mat<f64>| check_matrix(key, m, n);
        let vector = |key: &str, v: &[f64]| check_vector(key, v, n);
        let twice = given_twice;
        let periodic = |key: String, k: Ratio| check_periodic(key, k, &shift);
        matrix("matrix.a0", &a0)?;
        for (i, h) in harmonics.iter().enumerate() {
            if harmonics[..i].iter().any(|o| o.k == h.k) {
                return Err(twice(format!("matrix.harmonic[{i}].k"), h.k));
            }
            periodic(format!("matrix.harmonic[{i}].k"), h.k)?;
            matrix(&format!("matrix.harmonic[{i}].cos"), &h.cos)?;
            matrix(&format!("matrix.harmonic[{i}].sin"), &h.sin)?;
        }
        vector("forcing.g0", &g0)?;
        for (i, (k, c, s)) in forcing.iter().enumerate() {
            if forcing[..i].iter().any(|o| o.0 == *k) {
                return Err(twice(format!("forcing.harmonic[{i}].k"), *k));
            }
            periodic(format!("forcing.harmonic[{i}].k"), *k)?;
            vector(&format!("forcing.harmonic[{i}].cos"), c)?;
            vector(&format!("forcing.harmonic[{i}].sin"), s)?;
        }
        if shift.states() != n {
            return Err(check::err(
                "symmetry",
                format!(
                    "the blade layout covers {} states, the system has {n}",
                    shift.states()
                ),
            ));
        }
        let sys = LinearSystem {
            name,
            a0,
            harmonics,
            g0,
            forcing,
            shift,
        };
        sys.check_symmetry()?;
        Ok(sys)
    }

    /// The declared blade (or rotor) symmetry holds: A(ψ+ΔT) = P A(ψ) Pᵀ and
    /// G(ψ+ΔT) = P G(ψ) to [`SYMMETRY_TOLERANCE`] relative to the largest coefficient.
    fn check_symmetry(&self) -> Result<(), ParamError> {
        let q = self.shift.blades();
        let single = self.shift.is_single();
        // One rotor of one blade has no symmetry to check.
        if single && q == 1 {
            return Ok(());
        }
        let defect = self.symmetry_defect();
        if defect > SYMMETRY_TOLERANCE || !defect.is_finite() {
            let (what, dt) = if single {
                (format!("{q}-fold blade"), format!("2π/{q}"))
            } else {
                ("rotor".to_string(), "ΔT".to_string())
            };
            let interval = if single {
                String::new()
            } else {
                format!(", ΔT = 2π·{},", self.shift.interval_revs().text())
            };
            return Err(check::err(
                "symmetry",
                format!(
                    "the declared {what} symmetry does not hold: A(ψ+{dt}) differs from \
                     P A(ψ) Pᵀ (or G(ψ+{dt}) from P G(ψ)){interval} by {defect:.3e} relative \
                     to the largest coefficient; expected at most {SYMMETRY_TOLERANCE:e}"
                ),
            ));
        }
        Ok(())
    }

    /// As [`LinearSystem::try_new`], panicking with its error (for systems built in code
    /// that are known to be right).
    pub fn new(
        name: String,
        a0: Mat<f64>,
        harmonics: Vec<Harmonic>,
        g0: Vec<f64>,
        forcing: Vec<(Ratio, Vec<f64>, Vec<f64>)>,
        shift: BladeShift,
    ) -> LinearSystem {
        LinearSystem::try_new(name, a0, harmonics, g0, forcing, shift)
            .unwrap_or_else(|e| panic!("invalid linear system: {e}"))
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
            let (s, c) = (h.k.value() * t).sin_cos();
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
            let (sn, cs) = (k.value() * t).sin_cos();
            for i in 0..g.len() {
                g[i] += cs * c[i] + sn * s[i];
            }
        }
        g
    }

    /// ∫₀^{T_c} trace A(ψ) dψ = T_c trace A0 (harmonics integrate to zero over the common
    /// period T_c, 2π for one rotor), so that det φ(T_c) = exp(T_c trace A0) (Liouville).
    pub fn trace_integral(&self) -> f64 {
        self.shift.period() * (0..self.a0.nrows()).map(|i| self.a0[(i, i)]).sum::<f64>()
    }

    /// max over sample azimuths of |A(ψ+ΔT) − P A(ψ) Pᵀ| and |G(ψ+ΔT) − P G(ψ)|, relative
    /// to the largest coefficient: 0 (to round-off) when the declared symmetry holds.
    pub fn symmetry_defect(&self) -> f64 {
        let n = self.a0.nrows();
        let dt = self.shift.fast_interval();
        let period = self.shift.period();
        let mut scale: f64 = 1e-300;
        let mut worst: f64 = 0.0;
        for i in 0..64 {
            let t = period * (i as f64 + 0.37) / 64.0;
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

impl LinearSystem {
    /// dx = A(t) x for a block. RK stages revisit the same t (t + h/2 twice): A(t) is
    /// rebuilt only when t changes.
    fn apply_a(&self, t: f64, x: MatRef<'_, f64>, dx: MatMut<'_, f64>, ws: &mut LinearWorkspace) {
        if ws.t.to_bits() != t.to_bits() {
            self.a_into(t, ws.a.as_mut());
            ws.t = t;
        }
        matmul(dx, Accum::Replace, ws.a.as_ref(), x, 1.0, Par::Seq);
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
        self.apply_a(t, x, dx.as_mut(), ws);
        let g = self.g_at(t);
        for j in 0..dx.ncols() {
            for (i, gi) in g.iter().enumerate() {
                dx[(i, j)] += gi;
            }
        }
    }

    fn trim_error(&self, _means: &[f64], _c: &[f64], _delta: &mut [f64]) {}

    fn tangent_unsupported(&self) -> Option<String> {
        None
    }

    /// x' = A(ψ) x + G(ψ): the point gets the forcing, a direction only A(ψ) ẋ.
    fn tangent_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        _c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        _h: MatMut<'_, f64>,
        ws: &mut LinearWorkspace,
    ) {
        self.apply_a(t, x, dx.as_mut(), ws);
        for (i, gi) in self.g_at(t).iter().enumerate() {
            dx[(i, 0)] += gi;
        }
    }

    fn trim_error_tangent(&self, _: &[f64], _: &[f64], _: &[f64], _: &[f64], _: &mut [f64]) {}

    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        (vec![0.0; self.a0.nrows()], vec![])
    }

    fn state_names(&self) -> Vec<String> {
        if !self.shift.is_single() {
            return (0..self.a0.nrows())
                .map(|i| match self.shift.rotor_of(i) {
                    Some(r) => {
                        let b = &self.shift.rotor_blocks()[r];
                        let local = i - b.offset;
                        let nb = b.states_per_blade.max(1);
                        format!("rotor{}.blade{}.x{}", r + 1, local / nb + 1, local % nb + 1)
                    }
                    None => format!("shared.x{}", i - self.shift.blade_states() + 1),
                })
                .collect();
        }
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

    /// With several rotors: which rotor's blades dominate the eigenvector (the largest
    /// blade-state component; "shared" when a shared state is larger), with the
    /// inter-blade phase index read within that rotor.
    fn mode_label(
        &self,
        v: &[faer::c64],
        phase_index: Option<i64>,
        _rotating_frequency: f64,
    ) -> Option<String> {
        if self.shift.is_single() {
            return None;
        }
        let (mut best, mut at) = (0.0, 0);
        for (i, z) in v.iter().enumerate() {
            if z.norm() > best {
                best = z.norm();
                at = i;
            }
        }
        let Some(r) = self.shift.rotor_of(at) else {
            return Some("shared".into());
        };
        let q = self.shift.rotor_blocks()[r].blades as i64;
        let p = phase_index.unwrap_or(0);
        let kind = match p {
            _ if q == 1 => String::new(),
            0 => " collective".into(),
            // Q = 2: p = 1 is the differential mode, not a progressive one.
            _ if q % 2 == 0 && p.abs() == q / 2 => " differential".into(),
            1 => " progressive".into(),
            -1 => " regressive".into(),
            _ => format!(" p={p}"),
        };
        Some(format!("rotor {}{kind}", r + 1))
    }
}

/// An n × n coefficient matrix: its shape and every entry finite and at most
/// [`MAX_COEFFICIENT`] in magnitude.
fn check_matrix(key: &str, m: &Mat<f64>, n: usize) -> Result<(), ParamError> {
    if m.nrows() != n || m.ncols() != n {
        return Err(check::err(
            key,
            format!(
                "expected {n} × {n} (states = {n}), found {} × {}",
                m.nrows(),
                m.ncols()
            ),
        ));
    }
    for i in 0..n {
        for j in 0..n {
            let v = m[(i, j)];
            if !(v.is_finite() && v.abs() <= MAX_COEFFICIENT) {
                return Err(check::err(
                    &format!("{key}[{i}][{j}]"),
                    format!(
                        "expected a finite number of magnitude at most {}, found {}",
                        compact(MAX_COEFFICIENT),
                        compact(v)
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// A forcing vector of n finite entries.
fn check_vector(key: &str, v: &[f64], n: usize) -> Result<(), ParamError> {
    if v.len() != n {
        return Err(check::err(
            key,
            format!("expected {n} entries (states = {n}), found {}", v.len()),
        ));
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(check::err(
            &format!("{key}[{i}]"),
            format!("expected a finite number, found {}", v[i]),
        )),
        None => Ok(()),
    }
}

/// A harmonic number given twice in one list.
fn given_twice(key: String, k: Ratio) -> ParamError {
    check::err(
        &key,
        format!(
            "harmonic k = {} is given twice; expected each k once (add the terms)",
            k.text()
        ),
    )
}

/// Every harmonic must repeat over the common period: k T_c/2π whole.
fn check_periodic(key: String, k: Ratio, shift: &BladeShift) -> Result<(), ParamError> {
    let turns = k.times(shift.period_revs());
    if k.num <= 0 {
        return Err(check::err(
            &key,
            format!("expected k > 0, found {}", k.text()),
        ));
    }
    if !turns.is_integer() {
        return Err(check::err(
            &key,
            format!(
                "harmonic k = {} is not periodic over the common period T_c = 2π·{}: \
                 expected k T_c/2π whole, found {}",
                k.text(),
                shift.period_revs().text(),
                turns.text()
            ),
        ));
    }
    Ok(())
}
