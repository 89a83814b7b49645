//! `floquet orders`: run time against model order.

use super::*;

#[derive(clap::Args)]
pub struct OrdersArgs {
    #[arg(long, default_value_t = 4)]
    pub blades: usize,
    #[arg(long, value_delimiter = ',', default_value = "5,10")]
    pub elements: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "1,4")]
    pub harmonics: Vec<usize>,
    /// Workers of the parallel runs (default: the available cores).
    #[arg(long)]
    pub workers: Option<usize>,
    #[arg(long, default_value_t = 360)]
    pub steps_per_rev: usize,
    /// Skip the sequential (in-process) runs.
    #[arg(long)]
    pub parallel_only: bool,
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// SVG plot of t against M on log-log axes.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run_orders(a: OrdersArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        None,
        &[("--json", a.json.as_ref()), ("--plot", a.plot.as_ref())],
    )?;
    if a.blades == 0 || a.elements.contains(&0) || a.elements.is_empty() || a.harmonics.is_empty() {
        return Err(Failure::input(
            "orders: --blades and --elements must be positive, with at least one --harmonics",
        ));
    }
    let workers = a.workers.unwrap_or_else(report::cores).max(1);
    let mut combos = Vec::new();
    for &e in &a.elements {
        for &h in &a.harmonics {
            combos.push((e, h));
        }
    }
    let runs_per = if a.parallel_only { 1 } else { 2 };
    let pb = scaling::progress((combos.len() * runs_per) as u64, a.quiet);
    let mut rows = Vec::new();
    for (e, h) in combos {
        let text = format!(
            "kind = \"rotor\"\nname = \"orders-q{q}-e{e}-h{h}\"\ndefaults = \"paper-baseline\"\n[rotor]\nblades = {q}\nelements = {e}\nwake_harmonics = {h}\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = {s}\n",
            q = a.blades,
            s = a.steps_per_rev
        );
        let case = parse_case(&text, "orders").map_err(|x| Failure::input(x.to_string()))?;
        let setup = bench_setup(&case, Theory::Fast);
        let m = case.states() + case.controls();
        pb.set_message(format!("M = {m}"));
        let seq = if a.parallel_only {
            None
        } else {
            let t = scaling::timed_run(&case, &text, &setup, None)?;
            pb.inc(1);
            Some(t)
        };
        let par = scaling::timed_run(&case, &text, &setup, Some(&farm_opts(workers)))?;
        pb.inc(1);
        rows.push((m, e, h, seq, par));
    }
    pb.finish_and_clear();
    rows.sort_by_key(|r| r.0);
    outln!(
        "run time against order (Q = {}, fast theory, rk4 {} steps/rev, {} workers; {} cores)",
        a.blades,
        a.steps_per_rev,
        workers,
        report::cores()
    );
    outln!(
        "{:>6} {:>4} {:>4} {:>14} {:>14}",
        "M",
        "E",
        "Mh",
        "sequential s",
        "parallel s"
    );
    for (m, e, h, s, p) in &rows {
        outln!(
            "{:>6} {:>4} {:>4} {:>14} {:>14.4}",
            m,
            e,
            h,
            s.as_ref()
                .map_or("-".into(), |t| format!("{:.4}", t.wall_s)),
            p.wall_s
        );
    }
    // A power law fitted over less than a factor 1.5 in M is noise, not a growth rate.
    let wide = |pts: &[(f64, f64)]| {
        let lo = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(|p| p.0).fold(0.0, f64::max);
        hi >= 1.5 * lo
    };
    let exponent = |pts: &[(f64, f64)]| {
        (pts.len() >= 2 && wide(pts)).then(|| {
            let x: Vec<f64> = pts.iter().map(|p| p.0.ln()).collect();
            let y: Vec<f64> = pts.iter().map(|p| p.1.ln()).collect();
            scaling::linear_fit(&x, &y).1
        })
    };
    let seq_pts: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| r.3.as_ref().map(|t| (r.0 as f64, t.wall_s)))
        .collect();
    let par_pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.0 as f64, r.4.wall_s)).collect();
    let (es, ep) = (exponent(&seq_pts), exponent(&par_pts));
    outln!(
        "fitted growth t ∝ M^b: sequential b = {}, parallel b = {} (the paper: ≈ 2.4 for its sequential code){}",
        es.map_or("-".into(), |b| format!("{b:.2}")),
        ep.map_or("-".into(), |b| format!("{b:.2}")),
        if wide(&par_pts) {
            ""
        } else {
            "; not fitted: the orders span less than a factor 1.5"
        }
    );
    if let Some(path) = &a.json {
        let pts: Vec<serde_json::Value> = rows
            .iter()
            .map(|(m, e, h, s, p)| {
                serde_json::json!({"order": m, "elements": e, "wake_harmonics": h,
                    "sequential_s": s.as_ref().map(|t| t.wall_s), "parallel_s": p.wall_s,
                    "iterations": p.iterations})
            })
            .collect();
        write_json(
            path,
            &serde_json::json!({"blades": a.blades, "workers": workers, "cores": report::cores(),
                "steps_per_rev": a.steps_per_rev, "points": pts,
                "exponent": {"sequential": es, "parallel": ep}}),
        )?;
    }
    if let Some(path) = &a.plot {
        let svg = scaling::plot_orders(
            &seq_pts,
            &par_pts,
            &format!("run time against order (Q = {})", a.blades),
        )
        .map_err(|m| Failure::io(format!("{}: {m}", path.display())))?;
        output::write(path, svg.as_bytes()).map_err(Failure::io)?;
    }
    Ok(())
}
