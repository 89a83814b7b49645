//! `floquet orders`: run time against model order.

use super::*;

#[derive(clap::Args)]
pub struct OrdersArgs {
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    #[arg(long, default_value_t = 4)]
    pub blades: usize,
    #[arg(long, value_delimiter = ',', default_value = "5,10")]
    pub elements: Vec<usize>,
    #[arg(long, value_delimiter = ',', default_value = "1,4")]
    pub harmonics: Vec<usize>,
    #[arg(long, default_value_t = 360)]
    pub steps_per_rev: usize,
    /// Skip the sequential (in-process) runs.
    #[arg(long)]
    pub parallel_only: bool,
    /// Elastic flap-lag-torsion blades with these Galerkin mode counts, FLAP,LAG,TORSION
    /// (default: rigid flap-lag blades).
    #[arg(long, value_name = "F,L,T", value_delimiter = ',')]
    pub elastic: Option<Vec<usize>>,
    /// SVG plot of t against M on log-log axes.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

pub fn run_orders(a: OrdersArgs) -> Result<(), Failure> {
    iceoryx_log(false);
    check_outputs(
        None,
        &[
            ("--json", a.output.json.as_ref()),
            ("--plot", a.plot.as_ref()),
        ],
    )?;
    if a.blades == 0 || a.elements.contains(&0) || a.elements.is_empty() || a.harmonics.is_empty() {
        return Err(Failure::input(
            "orders: --blades and --elements must be positive, with at least one --harmonics",
        ));
    }
    let elastic = match a.elastic.as_deref() {
        None => String::new(),
        Some([f, l, t]) => format!(
            "blade_model = \"elastic\"\n[elastic]\nflap_modes = {f}\nlag_modes = {l}\ntorsion_modes = {t}\n"
        ),
        Some(_) => {
            return Err(Failure::input(
                "orders: --elastic takes three mode counts, FLAP,LAG,TORSION (e.g. 3,2,1)",
            ))
        }
    };
    let workers = check_workers(a.workers.workers.unwrap_or_else(report::cores).max(1))?;
    let mut combos = Vec::new();
    for &e in &a.elements {
        for &h in &a.harmonics {
            combos.push((e, h));
        }
    }
    let runs_per = if a.parallel_only { 1 } else { 2 };
    let pb = scaling::progress((combos.len() * runs_per) as u64, a.output.quiet);
    let mut rows = Vec::new();
    for (e, h) in combos {
        let text = format!(
            "kind = \"rotor\"\nname = \"orders-q{q}-e{e}-h{h}\"\ndefaults = \"paper-baseline\"\n[integration]\nmethod = \"rk4\"\nsteps_per_rev = {s}\n[rotor]\nblades = {q}\nelements = {e}\nwake_harmonics = {h}\n{elastic}",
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
        "run time against order (Q = {}, {} blades, fast theory, rk4 {} steps/rev, {} workers; {} cores)",
        a.blades,
        match a.elastic.as_deref() {
            Some([f, l, t]) => format!("elastic {f}+{l}+{t}-mode"),
            _ => "rigid flap-lag".to_string(),
        },
        a.steps_per_rev,
        workers,
        report::cores()
    );
    outln!(
        "{:>6} {:>4} {:>4} {:>14} {:>14} {:>16}",
        "M",
        "E",
        "Mh",
        "sequential s",
        "parallel s",
        "µs/column-rhs"
    );
    for (m, e, h, s, p) in &rows {
        let (cost, approx) = column_rhs_us(s.as_ref(), p);
        outln!(
            "{:>6} {:>4} {:>4} {:>14} {:>14.4} {:>15.3}{}",
            m,
            e,
            h,
            s.as_ref()
                .map_or("-".into(), |t| format!("{:.4}", t.wall_s)),
            p.wall_s,
            cost,
            if approx { "≈" } else { " " }
        );
    }
    if rows.iter().any(|r| r.3.is_none()) {
        outln!("   ≈: from the parallel run, integration wall time × workers (no sequential run)");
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
    // Growth of the column-rhs cost in the wake harmonics at fixed E (Mh = 0 has no wake
    // term to grow, so it is left out of the fit).
    let mut harmonic_exponents = Vec::new();
    for &e in &a.elements {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter(|r| r.1 == e && r.2 > 0)
            .map(|r| (r.2 as f64, column_rhs_us(r.3.as_ref(), &r.4).0))
            .collect();
        if let Some(b) = exponent(&pts) {
            // The slope between the two largest Mh: the asymptotic rate, free of the
            // blade part that flattens the fit at small Mh.
            let mut p = pts.clone();
            p.sort_by(|x, y| x.0.total_cmp(&y.0));
            let (x0, y0) = p[p.len() - 2];
            let (x1, y1) = p[p.len() - 1];
            let last = (y1 / y0).ln() / (x1 / x0).ln();
            outln!(
                "column-rhs cost ∝ Mh^b at E = {e}: b = {b:.2} over Mh = {}..{}, {last:.2} between the last two",
                x0.min(p[0].0),
                x1
            );
            harmonic_exponents
                .push(serde_json::json!({"elements": e, "exponent": b, "last_exponent": last}));
        }
    }
    if let Some(path) = &a.output.json {
        let pts: Vec<serde_json::Value> = rows
            .iter()
            .map(|(m, e, h, s, p)| {
                serde_json::json!({"order": m, "elements": e, "wake_harmonics": h,
                    "sequential_s": s.as_ref().map(|t| t.wall_s), "parallel_s": p.wall_s,
                    "iterations": p.iterations,
                    "column_rhs_us": column_rhs_us(s.as_ref(), p).0})
            })
            .collect();
        write_json(
            path,
            &serde_json::json!({"blades": a.blades, "elastic_modes": a.elastic, "workers": workers, "cores": report::cores(),
                "steps_per_rev": a.steps_per_rev, "points": pts,
                "exponent": {"sequential": es, "parallel": ep},
                "harmonic_exponent": harmonic_exponents}),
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

/// Microseconds per column right-hand side: integration time over column-rhs evaluations,
/// from the sequential run when there is one (then exact), else from the parallel run's
/// integration wall time times its workers (flagged approximate: it includes IPC waits).
fn column_rhs_us(seq: Option<&scaling::Timed>, par: &scaling::Timed) -> (f64, bool) {
    let per =
        |t: &scaling::Timed, w: f64| 1e6 * t.integrate_s * w / t.rhs_evaluations.max(1) as f64;
    match seq {
        Some(t) => (per(t, 1.0), false),
        None => (per(par, par.workers.max(1) as f64), true),
    }
}
