//! The engine's contracts, run on everything shipped: `testing::check_system` on the
//! system of every case in `cases/`, and `testing::check_farm` (the farm conformance
//! suite) on `SequentialFarm` and `ThreadFarm` with several thread counts, fixed-step and
//! adaptive; the shared-memory farm runs the same suite in `coordinator/tests/conformance.rs`.
//! Broken systems check that the checks can fail.

use faer::{MatMut, MatRef};
use floquet_models::case::parse_case;
use floquet_models::duffing::{DuffingParams, DuffingRing};
use floquet_models::with_system;
use floquet_shared::columns::IntegrationPlan;
use floquet_shared::farm::{SequentialFarm, ThreadFarm};
use floquet_shared::integrate::{Grid, Method};
use floquet_shared::permutation::BladeShift;
use floquet_shared::system::PeriodicSystem;
use floquet_shared::testing::{check_farm, check_system, Contract};

fn cases() -> Vec<(String, String)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");
    let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .map(|e| {
            let p = e.path();
            (
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_system_keeps_the_contract() {
    let all = cases();
    assert!(all.len() >= 10, "{} cases", all.len());
    for (path, text) in all {
        let case = parse_case(&text, &path).unwrap();
        let r = with_system!(case, sys => check_system(sys));
        let r = r.unwrap_or_else(|v| panic!("{path}: {v}"));
        // Linear and Duffing systems are evaluated exactly at ψ and ψ + ΔT up to the
        // trigonometric round-off; the rotor's too.
        assert!(r.symmetry_defect < 1e-11, "{path}: {r:?}");
        assert!(r.integrand_defect < 1e-11, "{path}: {r:?}");
        // Every shipped system has a tangent right-hand side.
        assert!(r.tangent_defect.is_some(), "{path}: {r:?}");
        println!("{path}: tangent defect {:?}", r.tangent_defect);
        // Measured ≤ 1.6e-9 (step 1e-7): the difference quotient's own rounding.
        assert!(r.tangent_defect.is_none_or(|d| d < 1e-8), "{path}: {r:?}");
    }
}

/// The rotor's tangent right-hand side against central differences for every
/// aerodynamics, inflow model, kinematics, blade model and trim form it supports, at a
/// point with reversed flow and stalled sections (μ = 0.45, a large collective).
#[test]
fn every_rotor_variant_has_the_derivative_of_its_right_hand_side() {
    use floquet_models::rotor::*;
    let mut seen = 0;
    for aero in [
        Aerodynamics::Onera,
        Aerodynamics::QsLinear,
        Aerodynamics::QsLinearPi,
        Aerodynamics::QsStatic,
        Aerodynamics::Classical,
    ] {
        for inflow in [
            Inflow::PetersHe,
            Inflow::PittPeters,
            Inflow::DynamicUniform,
            Inflow::Frozen,
        ] {
            for (model, kin) in [
                (BladeModel::FlapLag, Kinematics::Exact),
                (BladeModel::Flap, Kinematics::SmallAngle),
            ] {
                let small = aero == Aerodynamics::Classical;
                let p = RotorParams {
                    aerodynamics: aero,
                    inflow,
                    wake_harmonics: if inflow == Inflow::PetersHe { 3 } else { 0 },
                    blade_model: model,
                    kinematics: if small { Kinematics::SmallAngle } else { kin },
                    advance_ratio: 0.45,
                    hinge_offset: 0.05,
                    twist: -0.1,
                    frozen_inflow: (seen % 2 == 0).then_some(0.04),
                    trim_form: if seen % 3 == 0 {
                        TrimForm::SmallAngle
                    } else {
                        TrimForm::Exact
                    },
                    ..RotorParams::default()
                };
                let Ok(rotor) = Rotor::try_new(p.clone()) else {
                    continue;
                };
                let r = check_system(&rotor).unwrap_or_else(|v| panic!("{p:?}: {v}"));
                assert!(r.tangent_defect.unwrap() < 1e-8, "{p:?}: {r:?}");
                seen += 1;
            }
        }
    }
    assert!(seen >= 30, "{seen} variants");
}

/// A Duffing ring with one thing wrong, to show each check can fail.
struct Broken {
    inner: DuffingRing,
    flaw: Flaw,
}

#[derive(Clone, Copy)]
enum Flaw {
    /// Blade 1's stiffness is 1 % off: F is not symmetric under the blade shift.
    Asymmetric,
    /// Every column sees the block's first column: columns are not independent.
    Leaky,
    /// One name too few.
    Names,
    /// A trim integrand that depends on ψ with period 2π, not 2π/Q.
    Integrand,
    /// The tangent misses the cubic stiffness's derivative 3κu²u̇ (a linearization about
    /// u = 0 instead of the point).
    Tangent,
}

impl PeriodicSystem for Broken {
    type Workspace = <DuffingRing as PeriodicSystem>::Workspace;
    fn states(&self) -> usize {
        self.inner.states()
    }
    fn controls(&self) -> usize {
        self.inner.controls()
    }
    fn trim_integrands(&self) -> usize {
        self.inner.trim_integrands()
    }
    fn symmetry(&self) -> &BladeShift {
        self.inner.symmetry()
    }
    fn workspace(&self, width: usize) -> Self::Workspace {
        self.inner.workspace(width)
    }
    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut Self::Workspace,
    ) {
        self.inner.rhs_block(t, x, c, dx.as_mut(), h.as_mut(), ws);
        for j in 0..x.ncols() {
            match self.flaw {
                Flaw::Asymmetric => dx[(1, j)] -= 0.01 * x[(0, j)],
                Flaw::Leaky => dx[(0, j)] += 1e-3 * x[(0, 0)],
                Flaw::Integrand => h[(0, j)] += 0.1 * t.sin(),
                Flaw::Names | Flaw::Tangent => {}
            }
        }
    }
    fn tangent_unsupported(&self) -> Option<String> {
        None
    }
    fn tangent_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        h: MatMut<'_, f64>,
        ws: &mut Self::Workspace,
    ) {
        self.inner.tangent_block(t, x, c, dx.as_mut(), h, ws);
        if matches!(self.flaw, Flaw::Tangent) {
            let cubic = DuffingParams::default().cubic;
            for j in 1..x.ncols() {
                for b in 0..3 {
                    let u0 = x[(2 * b, 0)];
                    dx[(2 * b + 1, j)] += 3.0 * cubic * u0 * u0 * x[(2 * b, j)];
                }
            }
        }
    }
    fn trim_error_tangent(&self, m: &[f64], c: &[f64], dm: &[f64], dc: &[f64], dd: &mut [f64]) {
        self.inner.trim_error_tangent(m, c, dm, dc, dd)
    }
    fn trim_error(&self, means: &[f64], c: &[f64], delta: &mut [f64]) {
        self.inner.trim_error(means, c, delta)
    }
    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        self.inner.initial_guess()
    }
    fn state_names(&self) -> Vec<String> {
        let mut v = self.inner.state_names();
        if matches!(self.flaw, Flaw::Names) {
            v.pop();
        }
        v
    }
    fn control_names(&self) -> Vec<String> {
        self.inner.control_names()
    }
}

#[test]
fn broken_systems_are_caught() {
    for (flaw, want) in [
        (Flaw::Asymmetric, Contract::Symmetry),
        (Flaw::Leaky, Contract::ColumnIndependence),
        (Flaw::Names, Contract::Layout),
        (Flaw::Integrand, Contract::TrimIntegrandInvariance),
        (Flaw::Tangent, Contract::Tangent),
    ] {
        let sys = Broken {
            inner: DuffingRing::new(DuffingParams::default()),
            flaw,
        };
        let v = check_system(&sys).expect_err("a broken system passed");
        assert_eq!(v.contract, want, "{v}");
    }
}

fn plans(sys: &impl PeriodicSystem) -> Vec<IntegrationPlan> {
    let dt = 2.0 * std::f64::consts::PI / sys.symmetry().blades() as f64;
    // A non-uniform grid stands in for an adaptive one.
    let times: Vec<f64> = (0..=17).map(|i| dt * (i as f64 / 17.0).powf(1.3)).collect();
    vec![
        IntegrationPlan {
            method: Method::Rk4,
            grid: Grid::uniform(0.0, dt, 24),
        },
        IntegrationPlan {
            method: Method::Dop853,
            grid: Grid::from_times(times).unwrap(),
        },
    ]
}

#[test]
fn in_process_farms_conform() {
    for name in [
        "hill-ring-q3.toml",
        "duffing-ring.toml",
        "paper-q3-e5-h1.toml",
        "elastic-q3-e5.toml",
    ] {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases/").to_string() + name;
        let case = parse_case(&std::fs::read_to_string(&path).unwrap(), &path).unwrap();
        with_system!(case, sys => {
            for plan in plans(sys) {
                let n = check_farm(sys, &mut SequentialFarm::new(sys), &plan)
                    .unwrap_or_else(|v| panic!("{name} sequential: {v}"));
                assert!(n >= 10);
                for threads in [1, 2, 3] {
                    check_farm(sys, &mut ThreadFarm::new(sys, threads), &plan)
                        .unwrap_or_else(|v| panic!("{name}, {threads} threads: {v}"));
                }
            }
        });
    }
}

/// A farm that gets one column wrong by one ulp is caught.
#[test]
fn a_farm_off_by_one_ulp_is_caught() {
    use floquet_shared::columns::{ColumnBatch, ColumnResults};
    use floquet_shared::farm::{Farm, FarmError};
    struct Ulp<'a>(SequentialFarm<'a, DuffingRing>);
    impl Farm for Ulp<'_> {
        fn integrate(
            &mut self,
            plan: &IntegrationPlan,
            batch: &ColumnBatch,
        ) -> Result<ColumnResults, FarmError> {
            let mut r = self.0.integrate(plan, batch)?;
            if r.count > 9 {
                r.data[3] = f64::from_bits(r.data[3].to_bits() + 1);
            }
            Ok(r)
        }
        fn workers(&self) -> usize {
            0
        }
    }
    let sys = DuffingRing::new(DuffingParams::default());
    let plan = &plans(&sys)[0];
    let v = check_farm(&sys, &mut Ulp(SequentialFarm::new(&sys)), plan).unwrap_err();
    assert_eq!(v.contract, Contract::FarmResults);
}

/// A model built in code refuses a bad parameter with the same key and message a case
/// file gets: the validation lives beside the model, the loader only maps TOML.
#[test]
fn models_validate_their_own_parameters_like_the_case_loader() {
    use floquet_models::linear::LinearSystem;
    use floquet_models::rotor::{Rotor, RotorParams};
    let rotor_case =
        |extra: &str| format!("kind = \"rotor\"\ndefaults = \"paper-baseline\"\n{extra}");
    type Case = (&'static str, &'static str, fn(&mut RotorParams));
    let rotor_cases: [Case; 4] = [
        ("blade.lock_number", "[blade]\nlock_number = -1.0\n", |p| {
            p.lock_number = -1.0
        }),
        (
            "flight.advance_ratio",
            "[flight]\nadvance_ratio = 1.5\n",
            |p| p.advance_ratio = 1.5,
        ),
        ("rotor.hinge_offset", "[rotor]\nhinge_offset = 0.6\n", |p| {
            p.hinge_offset = 0.6
        }),
        (
            "blade.flap_frequency",
            "[rotor]\nhinge_offset = 0.2\n[blade]\nflap_frequency = 1.0\n",
            |p| {
                p.hinge_offset = 0.2;
                p.flap_frequency = 1.0
            },
        ),
    ];
    for (key, toml, set) in rotor_cases {
        let from_file = parse_case(&rotor_case(toml), "t.toml").unwrap_err();
        let mut p = RotorParams::default();
        set(&mut p);
        let in_code = Rotor::try_new(p).unwrap_err();
        assert_eq!(in_code.key, key);
        assert_eq!(from_file.key.as_deref(), Some(key));
        assert_eq!(from_file.message, in_code.message);
    }
    let dup = parse_case(
        "kind = \"linear\"\nstates = 1\n[matrix]\na0 = [[-1.0]]\n[[matrix.harmonic]]\nk = 1\ncos = [[0.1]]\n[[matrix.harmonic]]\nk = 1\nsin = [[0.1]]\n",
        "t.toml",
    )
    .unwrap_err();
    let h = |c: f64, s: f64| floquet_models::linear::Harmonic {
        k: floquet_shared::permutation::Ratio::int(1),
        cos: faer::Mat::from_fn(1, 1, |_, _| c),
        sin: faer::Mat::from_fn(1, 1, |_, _| s),
    };
    let in_code = LinearSystem::try_new(
        "t".into(),
        faer::Mat::from_fn(1, 1, |_, _| -1.0),
        vec![h(0.1, 0.0), h(0.0, 0.1)],
        vec![0.0],
        vec![],
        BladeShift::identity(1),
    )
    .unwrap_err();
    assert_eq!(dup.key.as_deref(), Some("matrix.harmonic[1].k"));
    assert_eq!(in_code.key, "matrix.harmonic[1].k");
    assert_eq!(dup.message, in_code.message);
    // A shape a case file cannot even express is refused, not a panic.
    let bad = LinearSystem::try_new(
        "t".into(),
        faer::Mat::zeros(2, 2),
        vec![],
        vec![0.0],
        vec![],
        BladeShift::identity(2),
    )
    .unwrap_err();
    assert_eq!(bad.key, "forcing.g0");
}
