//! `floquet compare`: the paper's four analyses (its Table 1).

use super::*;

#[derive(clap::Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub input: CaseArgs,
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// `mpi`: the parallel analyses on the MPI farm (run under mpirun; the workers are the
    /// job's ranks but rank 0).
    #[arg(long, value_name = "mpi")]
    pub farm: Option<String>,
    #[arg(long, help = STEPS_HELP)]
    pub steps_per_rev: Option<usize>,
}

pub fn run_compare(a: CompareArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        a.input.case.as_deref(),
        &[("--json", a.output.json.as_ref())],
    )?;
    let (case, text) = load_with_steps(a.input.case.as_deref(), a.steps_per_rev)?;
    check_size(&case, a.input.allow_large)?;
    if a.workers.workers == Some(0) {
        return Err(Failure::input(
            "--workers 0: compare's parallel analyses need at least 1 worker (its sequential \
             ones already run in-process)",
        ));
    }
    let workers = farm_workers(a.farm.as_deref(), a.workers.workers)?;
    let facts = case_facts(&case);
    let pb = scaling::progress(4, a.output.quiet);
    let mut rows = Vec::new();
    for (name, theory, w) in [
        ("sequential classical", Theory::Classical, 0),
        ("sequential fast", Theory::Fast, 0),
        ("parallel classical", Theory::Classical, workers),
        ("parallel fast", Theory::Fast, workers),
    ] {
        pb.set_message(name);
        let setup = bench_setup(&case, theory);
        let farm = (w > 0).then(|| farm_opts_on(w, a.farm.as_deref()));
        let t = scaling::timed_run(&case, &text, &setup, farm.as_ref())?;
        pb.inc(1);
        rows.push((name, theory, w, t));
    }
    pb.finish_and_clear();
    outln!(
        "four analyses (the paper's Table 1) — {}",
        facts_line(&facts)
    );
    outln!(
        "{:<22} {:>7} {:>9} {:>5} {:>8} {:>12} {:>11} {:>10} {:>11} {:>10}",
        "analysis",
        "workers",
        "wall s",
        "its",
        "integr.",
        "cond(Φ)",
        "mode cond",
        "residual",
        "lag-r cond",
        "residual"
    );
    let opt = |v: Option<f64>, p: usize| v.map_or("-".to_string(), |x| format!("{x:.p$e}"));
    for (name, _, w, t) in &rows {
        outln!(
            "{:<22} {:>7} {:>9.4} {:>5} {:>8} {:>12.5e} {:>11.5} {:>10.2e} {:>11} {:>10}",
            name,
            w,
            t.wall_s,
            t.iterations,
            t.integrations,
            t.jacobian_condition,
            t.mode_condition,
            t.mode_residual,
            t.lag_regressive_condition
                .map_or("-".into(), |c| format!("{c:.5}")),
            opt(t.lag_regressive_residual, 2)
        );
    }
    let w = |i: usize| rows[i].3.wall_s;
    let ratios = serde_json::json!({
        "classical_over_fast_sequential": w(0) / w(1),
        "classical_over_fast_parallel": w(2) / w(3),
        "sequential_over_parallel_fast": w(1) / w(3),
    });
    outln!(
        "classical/fast: {:.2} sequential, {:.2} parallel (Q = {}); sequential/parallel (fast): {:.2}",
        w(0) / w(1),
        w(2) / w(3),
        case.blades(),
        w(1) / w(3)
    );
    if let Some(path) = &a.output.json {
        let analyses: Vec<serde_json::Value> = rows
            .iter()
            .map(|(name, th, w, t)| {
                serde_json::json!({
                    "name": name, "theory": th.name(), "workers": w, "wall_s": t.wall_s,
                    "iterations": t.iterations, "integrations": t.integrations,
                    "jacobian_condition": t.jacobian_condition, "mode_condition": t.mode_condition,
                    "mode_residual": t.mode_residual,
                    "lag_regressive_condition": t.lag_regressive_condition,
                    "lag_regressive_residual": t.lag_regressive_residual,
                })
            })
            .collect();
        write_json(
            path,
            &serde_json::json!({"facts": facts, "analyses": analyses, "ratios": ratios}),
        )?;
    }
    Ok(())
}
