//! Several rotors in one system (issue: generalized blade symmetry): random linear
//! systems made symmetric by construction, fast theory over ΔT against classical theory
//! over the common period T_c and against a direct integration over T_c written here;
//! two uncoupled rotors; the case format.

use floquet_models::case::{parse_case, CaseSystem};
use floquet_models::linear::{Harmonic, LinearSystem};
use floquet_shared::faer::{c64, Mat};
use floquet_shared::integrate::Method;
use floquet_shared::permutation::{BladeShift, Ratio};
use floquet_shared::shooting::Theory;
use floquet_shared::stability::eigenpairs;
use floquet_shared::system::PeriodicSystem;
use floquet_tests::*;
use std::f64::consts::PI;

/// P^j as a dense matrix, (P x)[r] = x[source(r)].
fn p_power(sym: &BladeShift, j: usize) -> Mat<f64> {
    let n = sym.states();
    let mut m = Mat::<f64>::identity(n, n);
    let p = Mat::from_fn(n, n, |r, c| f64::from(u8::from(sym.source(r) == c)));
    for _ in 0..j {
        m = &p * &m;
    }
    m
}

/// A(ψ) = (1/K) Σ_j P^{-j} B(ψ + jΔT) P^j for a random B periodic over T_c with
/// harmonics m·2π/T_c, m = 1 … `harmonics`: then A(ψ + ΔT) = P A(ψ) Pᵀ exactly.
fn symmetric_by_averaging(seed: u64, sym: &BladeShift, harmonics: i64) -> LinearSystem {
    let mut rng = Rng::new(seed);
    let n = sym.states();
    let k_order = sym.order();
    let dt = sym.fast_interval();
    let tc = sym.period_revs();
    let rand = |rng: &mut Rng, s: f64| Mat::<f64>::from_fn(n, n, |_, _| s * rng.sym());
    let b0 = rand(&mut rng, 0.5);
    let terms: Vec<(Ratio, Mat<f64>, Mat<f64>)> = (1..=harmonics)
        .map(|m| {
            // k = m / (T_c/2π).
            let k = Ratio::new(m * tc.den, tc.num).unwrap();
            (
                k,
                rand(&mut rng, 0.3 / m as f64),
                rand(&mut rng, 0.3 / m as f64),
            )
        })
        .collect();
    let mut a0 = Mat::<f64>::zeros(n, n);
    let mut hs: Vec<Harmonic> = terms
        .iter()
        .map(|(k, _, _)| Harmonic {
            k: *k,
            cos: Mat::zeros(n, n),
            sin: Mat::zeros(n, n),
        })
        .collect();
    let inv = 1.0 / k_order as f64;
    for j in 0..k_order {
        let pj = p_power(sym, j);
        let pjt = pj.transpose().to_owned();
        // P^{-j} M P^j with P^{-1} = Pᵀ.
        let conj = |m: &Mat<f64>| &pjt * m * &pj;
        a0 += conj(&b0) * floquet_shared::faer::Scale(inv);
        for ((k, c, s), h) in terms.iter().zip(hs.iter_mut()) {
            let phi = k.value() * j as f64 * dt;
            let (sp, cp) = phi.sin_cos();
            let cm = c * floquet_shared::faer::Scale(cp) + s * floquet_shared::faer::Scale(sp);
            let sm = s * floquet_shared::faer::Scale(cp) - c * floquet_shared::faer::Scale(sp);
            h.cos += conj(&cm) * floquet_shared::faer::Scale(inv);
            h.sin += conj(&sm) * floquet_shared::faer::Scale(inv);
        }
    }
    for i in 0..n {
        a0[(i, i)] -= 0.4;
    }
    LinearSystem::new(
        format!("multirotor-{seed}"),
        a0,
        hs,
        vec![0.0; n],
        vec![],
        sym.clone(),
    )
}

fn check(sym: BladeShift, seed: u64, steps: usize) {
    let sys = symmetric_by_averaging(seed, &sym, 3);
    assert!(
        sys.symmetry_defect() < 1e-13,
        "defect {}",
        sys.symmetry_defect()
    );
    // Fast over ΔT and classical over T_c, with K-fold fewer steps for the fast run.
    let (f, _) = fast_against_classical(&sys, Method::Rk4, steps, 1e-9, 1e-9);
    let zf: Vec<c64> = modes(&sys, &f).iter().map(|m| m.multiplier).collect();
    let zd = eigenpairs(reference_ftm(&sys).as_ref()).unwrap().values;
    let e = match_sets(&zf, &zd);
    assert!(e < 1e-8, "fast and direct multipliers differ by {e:e}");
}

/// Main rotor Q = 4 with a tail rotor Q = 2 at speed 5 (k = 2, 5; K = 2), one shared state.
#[test]
fn main_and_tail_rotor() {
    let r = |p, q| Ratio::new(p, q).unwrap();
    let sym = BladeShift::rotors(&[(4, 2, r(1, 1)), (2, 2, r(5, 1))], 13).unwrap();
    assert_eq!((sym.order(), sym.interval_revs()), (2, r(1, 2)));
    check(sym, 11, 2000);
}

/// A tandem, Q = 3 and Q = 3 counter-rotating (speeds 1 and −1: k = 1, −1; K = 3).
#[test]
fn counter_rotating_tandem() {
    let r = |p, q| Ratio::new(p, q).unwrap();
    let sym = BladeShift::rotors(&[(3, 2, r(1, 1)), (3, 2, r(-1, 1))], 13).unwrap();
    assert_eq!(sym.order(), 3);
    check(sym, 12, 1500);
}

/// Speeds 1 and 3/2 with Q = 3 and 2: T_c = 4π, ΔT = 2π/3, K = 6.
#[test]
fn rational_speed_ratio() {
    let r = |p, q| Ratio::new(p, q).unwrap();
    let sym = BladeShift::rotors(&[(3, 1, r(1, 1)), (2, 2, r(3, 2))], 8).unwrap();
    assert_eq!((sym.order(), sym.period_revs()), (6, r(2, 1)));
    check(sym, 13, 1500);
}

/// Two uncoupled rotors: the shipped hill-ring-q3 case (Q = 3, two states per blade and
/// a shared state) and a random single-rotor system, side by side at speed 1 (rotor-major
/// blades, both shared states last): the multipliers are the union of each system's own.
#[test]
fn two_uncoupled_rotors_give_the_union_of_their_multipliers() {
    let text = std::fs::read_to_string(format!(
        "{}/../cases/hill-ring-q3.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let CaseSystem::Linear(a) = parse_case(&text, "hill-ring-q3").unwrap().system else {
        panic!("linear")
    };
    let b = random_symmetric_linear(22, 3, 2, 1, 2);
    let (a, b) = (a.unforced(), b.unforced());
    let (na, nb) = (a.states(), b.states());
    let (ba, bb) = (a.symmetry().blade_states(), b.symmetry().blade_states());
    let n = na + nb;
    // Old index of each system → new index.
    let map_a = |i: usize| if i < ba { i } else { ba + bb + (i - ba) };
    let map_b = |i: usize| {
        if i < bb {
            ba + i
        } else {
            ba + bb + (na - ba) + (i - bb)
        }
    };
    let block = |x: &Mat<f64>, y: &Mat<f64>| {
        let mut m = Mat::<f64>::zeros(n, n);
        for i in 0..na {
            for j in 0..na {
                m[(map_a(i), map_a(j))] = x[(i, j)];
            }
        }
        for i in 0..nb {
            for j in 0..nb {
                m[(map_b(i), map_b(j))] = y[(i, j)];
            }
        }
        m
    };
    // Both systems have harmonics 1 and 2 only, so A0, C_k, S_k follow from 16 samples of
    // A(ψ) by the discrete Fourier sums.
    let fourier = |s: &LinearSystem| -> Vec<Mat<f64>> {
        let m = 16;
        let ns = s.states();
        let mut out = vec![Mat::<f64>::zeros(ns, ns); 5];
        for i in 0..m {
            let t = 2.0 * PI * i as f64 / m as f64;
            let a = s.a_at(t);
            out[0] += &a * floquet_shared::faer::Scale(1.0 / m as f64);
            for k in 1..=2 {
                let (sk, ck) = (k as f64 * t).sin_cos();
                out[2 * k - 1] += &a * floquet_shared::faer::Scale(2.0 * ck / m as f64);
                out[2 * k] += &a * floquet_shared::faer::Scale(2.0 * sk / m as f64);
            }
        }
        out
    };
    let (fa, fb) = (fourier(&a), fourier(&b));
    // The samples reproduce each system (no harmonic above 2).
    let t = 0.77;
    let mut rebuilt = fa[0].clone();
    for k in 1..=2 {
        let (sk, ck) = (k as f64 * t).sin_cos();
        rebuilt += &fa[2 * k - 1] * floquet_shared::faer::Scale(ck)
            + &fa[2 * k] * floquet_shared::faer::Scale(sk);
    }
    assert!((rebuilt - a.a_at(t)).norm_max() < 1e-13);
    let harmonics = (1..=2)
        .map(|k| Harmonic {
            k: Ratio::int(k as i64),
            cos: block(&fa[2 * k - 1], &fb[2 * k - 1]),
            sin: block(&fa[2 * k], &fb[2 * k]),
        })
        .collect();
    let sym = BladeShift::rotors(&[(3, 2, Ratio::int(1)), (3, 2, Ratio::int(1))], n).unwrap();
    let both = LinearSystem::new(
        "two rotors".into(),
        block(&fa[0], &fb[0]),
        harmonics,
        vec![0.0; n],
        vec![],
        sym,
    );
    let s = setup(Theory::Fast, Method::Rk4, 1800);
    let z: Vec<c64> = modes(&both, &trim(&both, &s))
        .iter()
        .map(|m| m.multiplier)
        .collect();
    let mut union: Vec<c64> = modes(&a, &trim(&a, &s))
        .iter()
        .map(|m| m.multiplier)
        .collect();
    union.extend(modes(&b, &trim(&b, &s)).iter().map(|m| m.multiplier));
    let e = match_sets(&z, &union);
    assert!(e < 1e-9, "multipliers differ from the union by {e:e}");
}

/// The case format: `[[symmetry.rotor]]` with integer and "p/q" speeds, rational harmonic
/// numbers checked periodic over T_c, the declared symmetry checked, and every refusal
/// naming its key.
#[test]
fn the_multirotor_case_format() {
    let text = |k: &str, a01: f64| {
        format!(
            "kind = \"linear\"\nstates = 3\n[symmetry]\n[[symmetry.rotor]]\nblades = 2\nstates_per_blade = 1\nspeed = 1\n[[symmetry.rotor]]\nblades = 1\nstates_per_blade = 1\nspeed = \"3/2\"\n[matrix]\na0 = [[-1.0, {a01}, 0.0], [{a01}, -1.0, 0.0], [0.0, 0.0, -2.0]]\n[[matrix.harmonic]]\nk = {k}\ncos = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.3]]\n"
        )
    };
    let case = parse_case(&text("\"3/2\"", 0.1), "case.toml").expect("a valid case");
    let CaseSystem::Linear(sys) = &case.system else {
        panic!("linear")
    };
    let sym = sys.symmetry();
    // Rotor 1 (Q = 2, speed 1): ΔT ∈ πZ; rotor 2 (Q = 1, speed 3/2): ΔT ∈ (4π/3)Z, so
    // ΔT = 4π, T_c = 4π, K = 1.
    assert_eq!(sym.period_revs(), Ratio::int(2));
    assert_eq!(sym.interval_revs(), Ratio::int(2));
    assert_eq!(sym.rotor_blocks()[0].shift, 4);
    assert_eq!(sym.rotor_blocks()[1].shift, 3);
    let err = |t: &str| match parse_case(t, "case.toml") {
        Ok(_) => panic!("accepted:\n{t}"),
        Err(e) => e.to_string(),
    };
    let e = err(&text("\"1/3\"", 0.1));
    assert!(
        e.contains("matrix.harmonic[0].k") && e.contains("1/3"),
        "{e}"
    );
    let e = err(&text("\"3/0\"", 0.1));
    assert!(e.contains("matrix.harmonic[0].k"), "{e}");
    let bad_speed = text("1", 0.1).replace("speed = \"3/2\"", "speed = 0");
    assert!(err(&bad_speed).contains("symmetry.rotor[1].speed"));
    let both = text("1", 0.1).replace("[symmetry]\n", "[symmetry]\nblades = 2\n");
    assert!(err(&both).contains("not both"));
    // Main Q = 4 and tail Q = 2 at speed 5 (k = 2 and 5): main blades 1 and 3 must match,
    // so different damping on them breaks the declared symmetry.
    let main_tail = |d: f64| {
        format!(
            "kind = \"linear\"\nstates = 6\n[[symmetry.rotor]]\nblades = 4\nstates_per_blade = 1\n[[symmetry.rotor]]\nblades = 2\nstates_per_blade = 1\nspeed = 5\n[matrix]\na0 = [[{d}, 0, 0, 0, 0, 0], [0, -1, 0, 0, 0, 0], [0, 0, -1, 0, 0, 0], [0, 0, 0, -1, 0, 0], [0, 0, 0, 0, -2, 0], [0, 0, 0, 0, 0, -2]]\n"
        )
    };
    parse_case(&main_tail(-1.0), "case.toml").expect("symmetric");
    let e = err(&main_tail(-1.5));
    assert!(
        e.contains("rotor symmetry does not hold") && e.contains("ΔT = 2π·1/2"),
        "{e}"
    );
}
