//! `floquet accuracy`: the case at several step densities or tolerances.

use super::*;
use crate::accuracy;

#[derive(clap::Args)]
pub struct AccuracyArgs {
    #[command(flatten)]
    pub input: CaseArgs,
    #[command(flatten)]
    pub theory: TheoryArgs,
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub integration: IntegrationArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Number of levels (at least 2; 3 gives an observed convergence rate).
    #[arg(long, default_value_t = 3)]
    pub levels: usize,
    /// Accuracy wanted on every control, damping and frequency: prints the setting.
    #[arg(long)]
    pub target: Option<f64>,
}

pub fn run_accuracy(a: AccuracyArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    let (case, text) = load_for_run(
        &a.input,
        &a.integration,
        &[("--json", a.output.json.as_ref())],
    )?;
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
    let workers = check_workers(a.workers.workers.unwrap_or_else(report::cores))?;
    let setup = ShootingSetup {
        theory: a.theory.for_case(&case)?,
        integration: case.integration,
        newton: case.newton,
    };
    let pb = scaling::progress(a.levels as u64, a.output.quiet);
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
        .map_err(|e| Failure::from(e.error).context(&e.level))?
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
        accuracy::human(
            &rep,
            case.kind().controls_are_angles(),
            &report::period_modulus(case.symmetry())
        )
    );
    if let Some(path) = &a.output.json {
        write_json(path, &rep)?;
    }
    Ok(())
}
