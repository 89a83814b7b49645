//! `floquet accuracy`: the case at several step densities or tolerances.

use super::*;
use crate::accuracy;

#[derive(clap::Args)]
pub struct AccuracyArgs {
    /// Run a case whose estimated memory exceeds the limit (8 GiB or 60 % of the
    /// available memory).
    #[arg(long)]
    pub allow_large: bool,
    /// A case file (TOML) or a built-in case name.
    pub case: Option<String>,
    /// Worker processes (default: the available cores; 0 = in-process).
    #[arg(long)]
    pub workers: Option<usize>,
    #[arg(long, value_enum, default_value = "fast")]
    pub theory: TheoryArg,
    /// Integrator (overrides the case's [integration] method).
    #[arg(long, value_enum)]
    pub integrator: Option<MethodArg>,
    /// The coarsest level's step density (RK4; doubled per level).
    #[arg(long)]
    pub steps_per_rev: Option<usize>,
    /// The coarsest level's rtol (adaptive methods; divided by 10 per level).
    #[arg(long)]
    pub rtol: Option<f64>,
    #[arg(long)]
    pub atol: Option<f64>,
    /// Number of levels (at least 2; 3 gives an observed convergence rate).
    #[arg(long, default_value_t = 3)]
    pub levels: usize,
    /// Accuracy wanted on every control, damping and frequency: prints the setting.
    #[arg(long)]
    pub target: Option<f64>,
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run_accuracy(a: AccuracyArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(a.case.as_deref(), &[("--json", a.json.as_ref())])?;
    let (case, text) = load_with_integration(
        a.case.as_deref(),
        a.integrator,
        a.steps_per_rev,
        a.rtol,
        a.atol,
    )?;
    check_size(&case, a.allow_large)?;
    check_fixed_step(&case)?;
    if !(2..=8).contains(&a.levels) {
        return Err(Failure::input(format!(
            "--levels {}: expected 2 to 8 levels",
            a.levels
        )));
    }
    if let Some(t) = a.target {
        if !(t > 0.0 && t.is_finite()) {
            return Err(Failure::input(format!(
                "--target {t}: expected a positive accuracy"
            )));
        }
    }
    let finest = accuracy::level_config(&case.integration, a.levels - 1);
    check_integration(&finest, case.symmetry().step_multiple()).map_err(|(k, m)| {
        Failure::input(format!(
            "--levels {}: the finest level's {k} is out of range: {m}",
            a.levels
        ))
    })?;
    let workers = check_workers(a.workers.unwrap_or_else(report::cores))?;
    let setup = ShootingSetup {
        theory: a.theory.theory(),
        integration: case.integration,
        newton: case.newton,
    };
    let pb = scaling::progress(a.levels as u64, a.quiet);
    let rep = with_system!(case, sys => {
        let mut farm: Box<dyn Farm + '_> = if workers == 0 {
            Box::new(SequentialFarm::new(sys))
        } else {
            let opts = farm_opts(workers);
            floquet_farm::for_system(&opts, &text, sys, &finest)?
        };
        accuracy::run(sys, farm.as_mut(), &setup, a.levels, a.target, &mut |l| {
            pb.set_message(l.to_string());
            pb.inc(1);
        })
        ?
    });
    pb.finish_and_clear();
    outln!(
        "integration accuracy — {}; {} theory, {}",
        facts_line(&case_facts(&case)),
        rep.theory,
        rep.method
    );
    out!(
        "{}",
        accuracy::human(&rep, case.kind().controls_are_angles())
    );
    if let Some(path) = &a.json {
        write_json(path, &rep)?;
    }
    Ok(())
}
