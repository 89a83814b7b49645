//! `floquet scale`: processor scaling (Eqs. 36-45).

use super::*;

#[derive(clap::Args)]
pub struct ScaleArgs {
    #[command(flatten)]
    pub input: CaseArgs,
    #[command(flatten)]
    pub theory: TheoryArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Worker counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub workers: Vec<usize>,
    /// Runs per worker count (the median is used).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    #[arg(long, help = STEPS_HELP)]
    pub steps_per_rev: Option<usize>,
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// SVG plot: speedup and efficiency against p with the ideal line, 1/E_p against p.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

pub fn run_scale(a: ScaleArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        a.input.case.as_deref(),
        &[
            ("--json", a.output.json.as_ref()),
            ("--csv", a.csv.as_ref()),
            ("--plot", a.plot.as_ref()),
        ],
    )?;
    if a.workers.is_empty()
        || a.workers
            .iter()
            .any(|&w| w == 0 || w > floquet_farm::messages::MAX_WORKERS)
    {
        return Err(Failure::input(
            "--workers: expected a list of worker counts from 1 to 64",
        ));
    }
    if a.repeats == 0 {
        return Err(Failure::input("--repeats: expected at least 1"));
    }
    let (case, text) = load_with_steps(a.input.case.as_deref(), a.steps_per_rev)?;
    check_size(&case, a.input.allow_large)?;
    let theory = a.theory.for_case(&case)?;
    let setup = bench_setup(&case, theory);
    let facts = case_facts(&case);
    let cores = report::cores();
    let mut ws = a.workers.clone();
    if !ws.contains(&1) {
        ws.insert(0, 1); // S_p needs t_1
    }
    ws.sort_unstable();
    ws.dedup();
    let pb = scaling::progress(((ws.len() + 1) * a.repeats) as u64, a.output.quiet);
    let mut seq = Vec::new();
    for _ in 0..a.repeats {
        pb.set_message("in-process");
        seq.push(scaling::timed_run(&case, &text, &setup, None)?);
        pb.inc(1);
    }
    let mut raw = Vec::new();
    for &p in &ws {
        let mut runs = Vec::new();
        for _ in 0..a.repeats {
            pb.set_message(format!("{p} workers"));
            runs.push(scaling::timed_run(
                &case,
                &text,
                &setup,
                Some(&farm_opts(p)),
            )?);
            pb.inc(1);
        }
        raw.push((p, runs));
    }
    pb.finish_and_clear();
    let med = |v: &[scaling::Timed], f: fn(&scaling::Timed) -> f64| {
        scaling::median(&v.iter().map(f).collect::<Vec<_>>())
    };
    let t1 = med(&raw[0].1, |t| t.wall_s);
    let points: Vec<scaling::ScalePoint> = raw
        .iter()
        .map(|(p, runs)| {
            let tp = med(runs, |t| t.wall_s);
            let sp = t1 / tp;
            scaling::ScalePoint {
                workers: *p,
                t_p: tp,
                t_min: runs.iter().map(|t| t.wall_s).fold(f64::INFINITY, f64::min),
                t_max: runs.iter().map(|t| t.wall_s).fold(0.0, f64::max),
                speedup: sp,
                efficiency: sp / *p as f64,
                serial_fraction: scaling::serial_fraction(sp, *p),
                oversubscribed: *p > cores,
                integrate_s: med(runs, |t| t.integrate_s),
                serial_s: med(runs, |t| t.serial_s),
                ipc_s: med(runs, |t| t.ipc_s),
            }
        })
        .collect();
    let fit = scaling::fit(&points);
    let t_seq = med(&seq, |t| t.wall_s);
    outln!(
        "processor scaling, {} theory — {}",
        theory.name(),
        facts_line(&facts)
    );
    outln!(
        "in-process sequential: {t_seq:.3} s (median of {}; worker runs exclude the farm's start-up)",
        a.repeats
    );
    outln!(
        "{:>4} {:>10} {:>22} {:>8} {:>8} {:>8} {:>10} {:>10} {:>9}",
        "p",
        "t_p s",
        "[min, max]",
        "S_p",
        "E_p",
        "f",
        "integr. s",
        "serial s",
        "IPC s"
    );
    for p in &points {
        outln!(
            "{:>4} {:>10.4} {:>22} {:>8.3} {:>8.3} {:>8} {:>10.4} {:>10.4} {:>9.4}{}",
            p.workers,
            p.t_p,
            format!("[{:.4}, {:.4}]", p.t_min, p.t_max),
            p.speedup,
            p.efficiency,
            p.serial_fraction.map_or("-".into(), |f| format!("{f:.4}")),
            p.integrate_s,
            p.serial_s,
            p.ipc_s,
            if p.oversubscribed {
                "  (oversubscribed)"
            } else {
                ""
            }
        );
    }
    outln!(
        "fit t_p = t1s + t1p/p (Eq. 39): t1s = {:.4} s, t1p = {:.4} s, f = {:.4} (Eq. 40), slope of 1/E_p = {:.4} (Eq. 45), rms residual {:.2e} s",
        fit.t1s, fit.t1p, fit.serial_fraction, fit.inv_efficiency_slope, fit.residual_rms
    );
    outln!(
        "measured serial share at p = 1: {:.4}",
        fit.measured_serial_fraction
    );
    if let Some(path) = &a.output.json {
        write_json(
            path,
            &serde_json::json!({
                "facts": facts, "cores": cores, "theory": theory.name(), "repeats": a.repeats,
                "in_process": {"t": t_seq, "runs": seq},
                "points": points, "fit": fit,
                "runs": raw.iter().map(|(p, r)| serde_json::json!({"workers": p, "runs": r})).collect::<Vec<_>>(),
            }),
        )?;
    }
    if let Some(path) = &a.csv {
        let mut t = String::from(
            "workers,t_p,t_min,t_max,speedup,efficiency,serial_fraction,oversubscribed\n",
        );
        for p in &points {
            t += &format!(
                "{},{},{},{},{},{},{},{}\n",
                p.workers,
                p.t_p,
                p.t_min,
                p.t_max,
                p.speedup,
                p.efficiency,
                p.serial_fraction.map_or(String::new(), |f| f.to_string()),
                p.oversubscribed
            );
        }
        output::write(path, t.as_bytes()).map_err(Failure::io)?;
    }
    if let Some(path) = &a.plot {
        let svg = scaling::plot_scaling(&points, &fit, &case.name)
            .map_err(|m| Failure::io(format!("{}: {m}", path.display())))?;
        output::write(path, svg.as_bytes()).map_err(Failure::io)?;
    }
    Ok(())
}
