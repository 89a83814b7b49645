//! Peters-He finite-state dynamic wake (rotor-model spec §6): shape functions φₙᵐ (6.2),
//! apparent mass K (6.3), gain matrices L(X) from the closed-form Γ (6.4)-(6.5), and the
//! state ordering of §2.1 (cosine states by m then n, then sine states).

use super::gain_solve::GainStructure;
use faer::Mat;
use std::f64::consts::PI;

fn double_factorial(n: i64) -> f64 {
    if n <= 0 {
        1.0
    } else {
        (1..=n).rev().step_by(2).map(|k| k as f64).product()
    }
}

/// Hₙᵐ = (n+m−1)!!(n−m−1)!! / ((n+m)!!(n−m)!!).
pub fn h_nm(m: usize, n: usize) -> f64 {
    let (m, n) = (m as i64, n as i64);
    double_factorial(n + m - 1) * double_factorial(n - m - 1)
        / (double_factorial(n + m) * double_factorial(n - m))
}

/// Kₙᵐ = (2/π) Hₙᵐ.
pub fn k_nm(m: usize, n: usize) -> f64 {
    2.0 / PI * h_nm(m, n)
}

/// φₙᵐ(r̂) = Pₙᵐ(ν)/(ρₙᵐ ν) with ν = √(1 − r̂²), by the Legendre recurrence (spec §6.1,
/// stable to n = 20 where the polynomial sum is not).
pub fn phi(m: usize, n: usize, r: f64) -> f64 {
    let nu = (1.0 - r * r).max(0.0).sqrt();
    // φ has the polynomial form in r̂; at the rim (ν = 0) use the limit by evaluating
    // just inside.
    let nu = nu.max(1e-12);
    let mf = m as f64;
    // P_m^m = (2m−1)!! (1−ν²)^{m/2}, no Condon-Shortley phase.
    let mut pmm = double_factorial(2 * m as i64 - 1) * (1.0 - nu * nu).max(0.0).powf(mf / 2.0);
    let pn = if n == m {
        pmm
    } else {
        let mut pm1 = (2.0 * mf + 1.0) * nu * pmm;
        let mut k = m + 1;
        while k < n {
            let kf = k as f64;
            let next = ((2.0 * kf + 1.0) * nu * pm1 - (kf + mf) * pmm) / (kf - mf + 1.0);
            pmm = pm1;
            pm1 = next;
            k += 1;
        }
        pm1
    };
    // ρ² = (n+m)! / ((2n+1)(n−m)!)
    let mut ratio = 1.0; // (n+m)!/(n−m)!
    for k in (n - m + 1)..=(n + m) {
        ratio *= k as f64;
    }
    let rho = (ratio / (2.0 * n as f64 + 1.0)).sqrt();
    pn / (rho * nu)
}

/// Γⱼₙʳᵐ of (6.5): row (r, j), column (m, n).
pub fn gamma(r: usize, j: usize, m: usize, n: usize) -> f64 {
    let (ri, ji, mi, ni) = (r as i64, j as i64, m as i64, n as i64);
    let hh = (h_nm(m, n) * h_nm(r, j)).sqrt();
    if (ri + mi) % 2 == 0 {
        let sign = if ((ni + ji - 2 * ri) / 2) % 2 == 0 {
            1.0
        } else {
            -1.0
        };
        let s = ((2 * ni + 1) as f64 * (2 * ji + 1) as f64).sqrt();
        let d = ((ji + ni) * (ji + ni + 2) * ((ji - ni) * (ji - ni) - 1)) as f64;
        sign * 2.0 * s / (hh * d)
    } else if (ji - ni).abs() == 1 {
        let sgn = (ri - mi).signum() as f64;
        PI / 2.0 * sgn / (hh * ((2 * ni + 1) as f64 * (2 * ji + 1) as f64).sqrt())
    } else {
        0.0
    }
}

/// One wake state: harmonic m, radial index n, cosine or sine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WakeState {
    pub m: usize,
    pub n: usize,
    pub sine: bool,
}

/// The Peters-He state set for highest harmonic Mh, in the spec's order.
#[derive(Clone, Debug)]
pub struct PetersHe {
    pub harmonics: usize,
    pub states: Vec<WakeState>,
    pub cos_count: usize,
    /// Apparent mass Kₙᵐ of every state, in state order.
    pub apparent_mass: Vec<f64>,
    /// Lᶜ and Lˢ in block form, Γ ∘ F(X), for the block gain solve.
    pub gain_c: GainStructure,
    pub gain_s: GainStructure,
}

/// The block form of one gain matrix: Γ, the harmonic blocks of `states` (contiguous, by
/// m), and per block pair the powers and sign of f_rm(X) = X^k1 + σ X^k2.
fn gain_structure(states: &[WakeState], sine: bool) -> GainStructure {
    let n = states.len();
    let mut blocks: Vec<std::ops::Range<usize>> = Vec::new();
    let mut harm = Vec::new();
    for (i, st) in states.iter().enumerate() {
        match blocks.last_mut() {
            Some(b) if harm.last() == Some(&st.m) => b.end = i + 1,
            _ => {
                blocks.push(i..i + 1);
                harm.push(st.m);
            }
        }
    }
    let nb = blocks.len();
    let mut factor = vec![(0u16, 0u16, 0.0); nb * nb];
    let mut max_power = 0;
    for b in 0..nb {
        for a in 0..nb {
            let (r, m) = (harm[a], harm[b]);
            let s = if r.min(m) % 2 == 0 { 1.0 } else { -1.0 };
            let f = if sine {
                (m.abs_diff(r) as u16, (m + r) as u16, -s)
            } else if r == 0 {
                (m as u16, 0, 0.0)
            } else {
                (m.abs_diff(r) as u16, (m + r) as u16, s)
            };
            max_power = max_power.max(f.0 as usize).max(f.1 as usize);
            factor[a + nb * b] = f;
        }
    }
    let gamma = Mat::from_fn(n, n, |i, l| {
        gamma(states[i].m, states[i].n, states[l].m, states[l].n)
    });
    GainStructure {
        gamma,
        blocks,
        factor,
        max_power,
    }
}

impl PetersHe {
    pub fn new(harmonics: usize) -> PetersHe {
        let mut cos = Vec::new();
        let mut sin = Vec::new();
        for m in 0..=harmonics {
            let mut n = m + 1;
            while n <= harmonics + 1 {
                cos.push(WakeState { m, n, sine: false });
                if m > 0 {
                    sin.push(WakeState { m, n, sine: true });
                }
                n += 2;
            }
        }
        let cos_count = cos.len();
        let gain_c = gain_structure(&cos, false);
        let gain_s = gain_structure(&sin, true);
        let mut states = cos;
        states.extend(sin);
        let apparent_mass = states.iter().map(|st| k_nm(st.m, st.n)).collect();
        PetersHe {
            harmonics,
            states,
            cos_count,
            apparent_mass,
            gain_c,
            gain_s,
        }
    }

    pub fn len(&self) -> usize {
        self.states.len()
    }

    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// Lᶜ(X) and Lˢ(X) of (6.4) into the given matrices (from the block form Γ ∘ F(X)).
    pub fn gains(&self, x: f64, lc: &mut Mat<f64>, ls: &mut Mat<f64>) {
        lc.copy_from(self.gain_c.matrix(x));
        ls.copy_from(self.gain_s.matrix(x));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_match_the_spec_table() {
        let rows: [(usize, usize, f64, f64, f64); 8] = [
            (0, 1, 1.0, 1.7320508076, 1.7320508076),
            (0, 3, 4.0 / 9.0, 0.9921567416, -2.7118950938),
            (1, 2, 2.0 / 3.0, 1.3693063938, 2.4647515088),
            (1, 4, 16.0 / 45.0, 1.8866823560, -2.5206076276),
            (2, 3, 8.0 / 15.0, 0.9057110466, 2.9345037911),
            (3, 4, 16.0 / 35.0, 0.5546324797, 3.2346166214),
            (0, 5, 64.0 / 225.0, -0.8550673288, 1.6476577380),
            (2, 5, 32.0 / 105.0, 1.8774398189, -2.0925193245),
        ];
        for (m, n, h, p5, p9) in rows {
            assert!((h_nm(m, n) - h).abs() < 1e-14, "H({m},{n})");
            assert!((k_nm(m, n) - 2.0 / PI * h).abs() < 1e-14);
            assert!(
                (phi(m, n, 0.5) - p5).abs() < 1e-9,
                "φ({m},{n})(0.5) = {}",
                phi(m, n, 0.5)
            );
            assert!(
                (phi(m, n, 0.9) - p9).abs() < 1e-9,
                "φ({m},{n})(0.9) = {}",
                phi(m, n, 0.9)
            );
        }
        // Closed forms.
        let r: f64 = 0.37;
        assert!((phi(0, 3, r) - 7f64.sqrt() * (1.0 - 2.5 * r * r)).abs() < 1e-13);
        assert!((phi(1, 4, r) - 5f64.sqrt() * (3.0 - 21.0 / 4.0 * r * r) * r).abs() < 1e-13);
        assert!((phi(3, 4, r) - 3.0 * 35f64.sqrt() / 4.0 * r.powi(3)).abs() < 1e-13);
    }

    /// ∫₀¹ f(r) dr by composite Gauss-Legendre (10 points on 50 panels).
    fn integrate(f: impl Fn(f64) -> f64) -> f64 {
        let (x, w) = crate::rotor::gauss_legendre(10);
        let panels = 50;
        let mut s = 0.0;
        for p in 0..panels {
            let (a, b) = (p as f64 / panels as f64, (p + 1) as f64 / panels as f64);
            for (xi, wi) in x.iter().zip(&w) {
                let t = a + (b - a) * 0.5 * (xi + 1.0);
                s += 0.5 * (b - a) * wi * f(t);
            }
        }
        s
    }

    #[test]
    fn shape_functions_are_orthonormal() {
        for m in 0..4 {
            for j in (m + 1..m + 8).step_by(2) {
                for n in (m + 1..m + 8).step_by(2) {
                    // r = sin θ removes the √(1 − r²) singularity at the rim.
                    let v = integrate(|u| {
                        let th = u * PI / 2.0;
                        let (r, c) = (th.sin(), th.cos());
                        PI / 2.0 * phi(m, j, r) * phi(m, n, r) * c * c * r
                    });
                    let e = if j == n { 1.0 } else { 0.0 };
                    assert!((v - e).abs() < 1e-12, "m {m} j {j} n {n}: {v}");
                }
            }
        }
    }

    #[test]
    fn gamma_matches_the_spec_table_and_the_galerkin_identity() {
        let table = [
            ((0, 1, 0, 1), 0.75),
            ((0, 1, 0, 3), 0.190940653956),
            ((0, 3, 0, 3), 0.65625),
            ((0, 1, 1, 2), -0.496729413290),
            ((1, 2, 0, 1), 0.496729413290),
            ((1, 2, 1, 2), 0.625),
            ((1, 2, 2, 3), -0.445278904396),
            ((2, 3, 1, 2), 0.445278904396),
            ((0, 3, 1, 2), -0.487778600638),
            ((1, 2, 0, 3), 0.487778600638),
            ((0, 1, 2, 3), 0.174304172195),
            ((1, 4, 1, 2), 0.191366386155),
        ];
        for ((r, j, m, n), v) in table {
            assert!(
                (gamma(r, j, m, n) - v).abs() < 1e-11,
                "Γ({r},{j}|{m},{n}) = {}",
                gamma(r, j, m, n)
            );
        }
        // At X = 0 the same-m entries are Galerkin integrals of φ φ (1 − r²) r.
        for m in 0..4 {
            for j in (m + 1..m + 8).step_by(2) {
                for n in (m + 1..m + 8).step_by(2) {
                    // L(0) = Γ on the same-m blocks (the X^{m+r} term vanishes).
                    let g = integrate(|r| phi(m, j, r) * phi(m, n, r) * (1.0 - r * r) * r);
                    assert!(
                        (gamma(m, j, m, n) - g).abs() < 1e-6,
                        "m {m} j {j} n {n}: Γ {} vs {g}",
                        gamma(m, j, m, n)
                    );
                }
            }
        }
    }

    #[test]
    fn gain_matrices_for_two_harmonics_at_half_skew() {
        let ph = PetersHe::new(2);
        assert_eq!(ph.len(), 6);
        let expect_c = [
            [0.75, 0.190940654, -0.2483647066, 0.043576043],
            [0.190940654, 0.65625, -0.2438893003, 0.1497678868],
            [0.4967294133, 0.4877786006, 0.46875, -0.1669795891],
            [0.0871520861, 0.2995357736, 0.1669795891, 0.5810546875],
        ];
        let expect_s = [[0.78125, -0.2782993152], [0.2782993152, 0.5126953125]];
        let mut lc = Mat::zeros(4, 4);
        let mut ls = Mat::zeros(2, 2);
        ph.gains(0.5, &mut lc, &mut ls);
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (lc[(i, j)] - expect_c[i][j]).abs() < 1e-9,
                    "Lc[{i},{j}] = {}",
                    lc[(i, j)]
                );
            }
        }
        for i in 0..2 {
            for j in 0..2 {
                assert!((ls[(i, j)] - expect_s[i][j]).abs() < 1e-9, "Ls[{i},{j}]");
            }
        }
    }

    #[test]
    fn one_harmonic_matches_the_explicit_matrices() {
        let ph = PetersHe::new(1);
        assert_eq!(ph.len(), 3);
        let x = 0.37;
        let mut lc = Mat::zeros(2, 2);
        let mut ls = Mat::zeros(1, 1);
        ph.gains(x, &mut lc, &mut ls);
        let s10 = 10f64.sqrt();
        let e = [
            [0.75, -PI / (2.0 * s10) * x],
            [PI / s10 * x, 0.625 * (1.0 - x * x)],
        ];
        for i in 0..2 {
            for j in 0..2 {
                assert!((lc[(i, j)] - e[i][j]).abs() < 1e-14);
            }
        }
        assert!((ls[(0, 0)] - 0.625 * (1.0 + x * x)).abs() < 1e-14);
        assert!((k_nm(0, 1) - 2.0 / PI).abs() < 1e-15);
        assert!((k_nm(1, 2) - 4.0 / (3.0 * PI)).abs() < 1e-15);
    }

    #[test]
    fn state_counts() {
        for mh in 0..=19 {
            assert_eq!(PetersHe::new(mh).len(), (mh + 1) * (mh + 2) / 2);
        }
        let p = PetersHe::new(19);
        assert_eq!(p.cos_count, 110);
    }
}

#[cfg(test)]
mod pitt_peters_form {
    use super::*;

    /// Spec §6.7 item 2: with λ0 = √3 α₁⁰, λc = √(15/2) α₂¹, λs = √(15/2) β₂¹ and the rows
    /// scaled so the forcing reads [C_T, C_c | C_s], the Mh = 1 Peters-He equations take
    /// the Pitt-Peters form: apparent mass diag(8/(3π), 16/(45π)) and
    /// L_PH = T L R⁻¹ = [[9/16, −3π/8 X], [3π/8 X, 75/32 (1 − X²)]] | 75/32 (1 + X²).
    #[test]
    fn one_harmonic_transforms_to_the_pitt_peters_structure() {
        let ph = PetersHe::new(1);
        let x = 0.41;
        let mut lc = Mat::zeros(2, 2);
        let mut ls = Mat::zeros(1, 1);
        ph.gains(x, &mut lc, &mut ls);
        let t = [3f64.sqrt(), 7.5f64.sqrt()];
        // τ₁⁰ᶜ = (√3/2) C_T and τ₂¹ᶜ = √(15/2) C_c: rows scaled by r = 4/√3, 2/√(15/2).
        let r = [4.0 / 3f64.sqrt(), 2.0 / 7.5f64.sqrt()];
        let expect = [
            [9.0 / 16.0, -3.0 * PI / 8.0 * x],
            [3.0 * PI / 8.0 * x, 75.0 / 32.0 * (1.0 - x * x)],
        ];
        for i in 0..2 {
            for j in 0..2 {
                let v = t[i] * lc[(i, j)] / r[j];
                assert!((v - expect[i][j]).abs() < 1e-14, "L_PH[{i},{j}] = {v}");
            }
        }
        assert!((t[1] * ls[(0, 0)] / r[1] - 75.0 / 32.0 * (1.0 + x * x)).abs() < 1e-14);
        // Apparent mass r K / t.
        assert!((r[0] * k_nm(0, 1) / t[0] - 8.0 / (3.0 * PI)).abs() < 1e-15);
        assert!((r[1] * k_nm(1, 2) / t[1] - 16.0 / (45.0 * PI)).abs() < 1e-15);
    }
}
