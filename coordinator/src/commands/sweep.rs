//! `floquet sweep`: trim and stability over a range of one case key. The point loop (each
//! point started from the previous trims, modes tracked from point to point) is
//! `floquet_models::sweep::run_sweep`; here are the `--set` specs, the checks of every
//! point before anything runs, the farms, and the outputs (text, JSON, CSV, SVG) with the
//! damping crossings.

use super::*;
use floquet_models::sweep::{
    run_sweep as sweep_points, with_key, FarmSource, KeyValue as Value, PointError, PointResult,
    SweepPoint, SweepStop,
};
use floquet_shared::farm::FarmError;
use floquet_shared::integrate::IntegrationConfig;
use floquet_shared::stability::Verdict;
use floquet_shared::sweep::{Track, Tracked};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by SIGINT/SIGTERM during an in-process sweep (with workers, the farm reports the
/// signal itself): the sweep stops at the next Newton iteration and writes what it has.
pub(crate) static INTERRUPTED: AtomicBool = AtomicBool::new(false);

pub(crate) extern "C" fn on_signal(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

#[derive(clap::Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub theory: TheoryArgs,
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// A case file (TOML) or a built-in case name.
    pub case: String,
    /// KEY=START:STOP:STEP (STOP included) or KEY=V1,V2,... for the swept key, in dotted
    /// form (`flight.advance_ratio`); more `--set KEY=V` fix other keys for every point.
    #[arg(long = "set", value_name = "KEY=VALUES", required = true)]
    pub set: Vec<String>,
    /// `mpi`: every point on the MPI farm (run under mpirun; the workers are the job's
    /// ranks but rank 0).
    #[arg(long, value_name = "mpi")]
    pub farm: Option<String>,
    #[arg(long, help = STEPS_HELP)]
    pub steps_per_rev: Option<usize>,
    /// One row per point and track.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Damping and frequency per track against the parameter.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Run points whose estimated memory exceeds the limit (8 GiB or 60 % of the available
    /// memory).
    #[arg(long)]
    pub allow_large: bool,
}

fn number(spec: &str, s: &str) -> Result<Value, Failure> {
    let t = s.trim();
    let whole = !t.contains(['.', 'e', 'E']) && !t.contains("inf") && !t.contains("nan");
    if whole {
        if let Ok(i) = t.parse::<i64>() {
            return Ok(Value::Int(i));
        }
    }
    match t.parse::<f64>() {
        Ok(f) if f.is_finite() => Ok(Value::Float(f)),
        _ => Err(Failure::input(format!(
            "--set {spec}: expected a number, found \"{t}\""
        ))),
    }
}

/// KEY and its values from one `--set`.
pub(crate) fn parse_set(spec: &str) -> Result<(String, Vec<Value>), Failure> {
    let Some((key, vals)) = spec.split_once('=') else {
        return Err(Failure::input(format!(
            "--set {spec}: expected KEY=START:STOP:STEP, KEY=V1,V2,... or KEY=V"
        )));
    };
    let key = key.trim();
    // A part is a name, or a name and an entry number of an array of sections (`rotors[2]`).
    let name = |p: &str| !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    let part = |p: &str| match p.strip_suffix(']').and_then(|q| q.split_once('[')) {
        Some((n, i)) => name(n) && !i.is_empty() && i.chars().all(|c| c.is_ascii_digit()),
        None => name(p),
    };
    let ok_key = !key.is_empty() && key.split('.').all(part);
    if !ok_key {
        return Err(Failure::input(format!(
            "--set {spec}: expected a dotted case key such as flight.advance_ratio or \
             rotors[2].blade.lock_number, found \"{key}\""
        )));
    }
    if vals.contains(':') {
        let parts: Vec<&str> = vals.split(':').collect();
        if parts.len() != 3 {
            return Err(Failure::input(format!(
                "--set {spec}: a range is START:STOP:STEP"
            )));
        }
        let (a, b, h) = (
            number(spec, parts[0])?,
            number(spec, parts[1])?,
            number(spec, parts[2])?,
        );
        let (fa, fb, fh) = (a.as_f64(), b.as_f64(), h.as_f64());
        if fh == 0.0 || (fb - fa) * fh < 0.0 {
            return Err(Failure::input(format!(
                "--set {spec}: STEP {fh} does not lead from {fa} to {fb}"
            )));
        }
        // STOP is included up to rounding of the step.
        let n = ((fb - fa) / fh + 1e-9).floor() as usize + 1;
        if n > 10_000 {
            return Err(Failure::input(format!(
                "--set {spec}: {n} points (at most 10000)"
            )));
        }
        let ints = matches!((a, h), (Value::Int(_), Value::Int(_)));
        let v = (0..n)
            .map(|k| {
                if ints {
                    Value::Int(a.as_f64() as i64 + k as i64 * h.as_f64() as i64)
                } else {
                    // 12 significant digits: 0.1 + 2·0.1 is 0.3, not 0.30000000000000004.
                    let x = fa + k as f64 * fh;
                    Value::Float(format!("{x:.12e}").parse().unwrap_or(x))
                }
            })
            .collect();
        return Ok((key.to_string(), v));
    }
    let v: Vec<Value> = vals
        .split(',')
        .map(|s| number(spec, s))
        .collect::<Result<_, _>>()?;
    if v.is_empty() {
        return Err(Failure::input(format!("--set {spec}: no values")));
    }
    Ok((key.to_string(), v))
}

/// An in-process sweep's SIGINT/SIGTERM: set [`INTERRUPTED`] (the sweep stops at the next
/// Newton iteration and writes what it has) instead of ending the process.
pub(crate) fn catch_interrupts() {
    // SAFETY: the handler only stores to an atomic (async-signal-safe).
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// The farm of every point: in-process, or the farm the command line names.
pub(crate) struct CliFarms(pub(crate) Option<floquet_farm::FarmOptions>);

impl FarmSource for CliFarms {
    fn farm<'s, S: PeriodicSystem>(
        &mut self,
        text: &str,
        sys: &'s S,
        integration: &IntegrationConfig,
    ) -> Result<Box<dyn Farm + 's>, FarmError> {
        match &self.0 {
            None => Ok(Box::new(SequentialFarm::new(sys))),
            Some(o) => floquet_farm::for_system(o, text, sys, integration),
        }
    }
}

pub fn run_sweep(a: SweepArgs) -> Result<(), Failure> {
    check_outputs(
        Some(&a.case),
        &[
            ("--json", a.output.json.as_ref()),
            ("--csv", a.csv.as_ref()),
            ("--plot", a.plot.as_ref()),
        ],
    )?;
    if let Some(p) = &a.plot {
        if p.extension().and_then(|e| e.to_str()) != Some("svg") {
            return Err(Failure::input(format!(
                "--plot {}: expected a file name ending in .svg (the plot is written as SVG)",
                p.display()
            )));
        }
    }
    // The case is checked here; every point's text is derived from its text.
    let (_, mut text) = load_case(Some(&a.case))?;
    let mut swept: Option<(String, Vec<Value>)> = None;
    let mut seen: Vec<String> = Vec::new();
    for spec in &a.set {
        let (key, vals) = parse_set(spec)?;
        if seen.contains(&key) {
            return Err(Failure::input(format!(
                "--set {spec}: {key} is set twice (each key takes one --set)"
            )));
        }
        seen.push(key.clone());
        if vals.len() == 1 && !spec.contains(':') {
            text = with_key(&text, &key, vals[0])
                .map_err(|m| Failure::input(format!("--set {spec}: {m}")))?;
        } else if swept.is_some() {
            return Err(Failure::input(format!(
                "--set {spec}: one key is swept at a time (the others take one value)"
            )));
        } else {
            swept = Some((key, vals));
        }
    }
    let Some((key, values)) = swept else {
        return Err(Failure::input(
            "--set: give the swept key a range START:STOP:STEP or a list V1,V2,...",
        ));
    };
    let points = points_of(
        &a.case,
        &text,
        &key,
        &values,
        a.steps_per_rev,
        a.allow_large,
    )?;
    let theory = theory_of(&a.theory, &points)?;
    iceoryx_log(false);
    let workers = farm_workers(a.farm.as_deref(), a.workers.workers)?;
    if workers == 0 {
        catch_interrupts();
    }
    let pb = scaling::progress(points.len() as u64, a.output.quiet);
    let mut farms = CliFarms((workers > 0).then(|| farm_opts_on(workers, a.farm.as_deref())));
    // Ctrl-C (or a failure of the farm) ends the sweep; the finished points are still
    // written below.
    let SweepOutcome {
        results,
        tracks,
        stopped,
    } = run_points(
        &points,
        &key,
        theory,
        &mut farms,
        &|| INTERRUPTED.load(Ordering::SeqCst),
        &mut |p: &SweepPoint, done: usize| {
            pb.set_position(done as u64);
            pb.set_message(format!("{key} = {}", p.value));
        },
    );
    pb.finish_and_clear();
    report_human(&a.case, &key, &results, &tracks)?;
    if let Some(p) = &a.output.json {
        write_json(p, &json(&a.case, &key, &results, &tracks))?;
    }
    if let Some(p) = &a.csv {
        output::write(p, csv(&results, &tracks).as_bytes()).map_err(Failure::io)?;
    }
    if let Some(p) = &a.plot {
        let svg = plot(&a.case, &key, &results, &tracks)
            .map_err(|m| Failure::io(format!("{}: {m}", p.display())))?;
        output::write(p, svg.as_bytes()).map_err(Failure::io)?;
    }
    end_of_sweep(stopped, &results, points.len())
}

/// Every point's case: `text` with `key` set to each value, checked (integration, size)
/// before anything runs.
pub fn points_of(
    case: &str,
    text: &str,
    key: &str,
    values: &[Value],
    steps_per_rev: Option<usize>,
    allow_large: bool,
) -> Result<Vec<SweepPoint>, Failure> {
    let mut points = Vec::with_capacity(values.len());
    for &v in values {
        let t = with_key(text, key, v).map_err(|m| Failure::input(format!("--set {key}: {m}")))?;
        let label = format!("{case} with {key} = {}", v.as_f64());
        points.push(point(v.as_f64(), t, &label, steps_per_rev, allow_large)?);
    }
    Ok(points)
}

/// One point of a sweep: its case text, parsed and checked.
pub fn point(
    value: f64,
    text: String,
    label: &str,
    steps_per_rev: Option<usize>,
    allow_large: bool,
) -> Result<SweepPoint, Failure> {
    let mut case = parse_case(&text, label).map_err(|e| Failure::input(e.to_string()))?;
    if let Some(s) = steps_per_rev {
        case.integration.steps_per_rev = s;
    }
    check_integration(&case.integration, case.symmetry().step_multiple())
        .map_err(|(k, m)| Failure::input(format!("{label}: {k}: {m}")))?;
    check_size(&case, allow_large)?;
    Ok(SweepPoint { value, case, text })
}

/// The theory every point runs (`--theory`, or the first point's default), refused where a
/// point cannot take it.
pub fn theory_of(t: &TheoryArgs, points: &[SweepPoint]) -> Result<Theory, Failure> {
    let mut theory = None;
    for p in points {
        theory = Some(t.for_case(&p.case)?);
    }
    Ok(theory.unwrap_or_else(|| points[0].case.default_theory()))
}

/// A sweep's points, tracks, and why it stopped early (None: it ran every point).
pub struct SweepOutcome {
    pub results: Vec<(PointResult, Vec<Tracked>)>,
    pub tracks: Vec<Track>,
    pub stopped: Option<Failure>,
}

/// The point loop (`floquet_models::sweep::run_sweep`) with its stop as a [`Failure`].
pub fn run_points<F: FarmSource>(
    points: &[SweepPoint],
    key: &str,
    theory: Theory,
    farms: &mut F,
    interrupted: &dyn Fn() -> bool,
    on_point: &mut dyn FnMut(&SweepPoint, usize),
) -> SweepOutcome {
    let run = sweep_points(points, theory, farms, interrupted, on_point);
    let stopped = run.stopped.map(|stop| match stop {
        SweepStop::Failed { value, error } => {
            let f = match error {
                PointError::Farm(e) => Failure::from(e),
                PointError::Analysis(e) => Failure {
                    code: crate::exit::analysis_code(&e),
                    message: e.to_string(),
                },
            };
            f.context(&format!("{key} = {value}"))
        }
        // The point in progress is not a result.
        SweepStop::Interrupted { value } => Failure {
            code: crate::exit::INTERRUPTED,
            message: format!("interrupted at {key} = {value}"),
        },
    });
    SweepOutcome {
        results: run.results,
        tracks: run.tracks,
        stopped,
    }
}

/// The sweep's exit after its outputs are written: its stop, else exit 3 when a point has
/// no modes.
pub fn end_of_sweep(
    stopped: Option<Failure>,
    results: &[(PointResult, Vec<Tracked>)],
    points: usize,
) -> Result<(), Failure> {
    if let Some(f) = stopped {
        return Err(Failure {
            code: f.code,
            message: format!(
                "{}; the sweep stopped after {} of {} points (their results are written)",
                f.message,
                results.len(),
                points
            ),
        });
    }
    let failed = results.iter().filter(|(r, _)| r.error.is_some()).count();
    if failed > 0 {
        return Err(Failure {
            code: crate::exit::NOT_CONVERGED,
            message: format!(
                "{failed} of {} points of the sweep have no modes (no trim, or no eigenanalysis); \
                 every output is written",
                results.len()
            ),
        });
    }
    Ok(())
}

pub(crate) fn track_label(tracks: &[Track], id: usize) -> String {
    tracks[id]
        .label
        .clone()
        .unwrap_or_else(|| format!("mode {id}"))
}

pub(crate) fn report_human(
    case: &str,
    key: &str,
    results: &[(PointResult, Vec<Tracked>)],
    tracks: &[Track],
) -> Result<(), Failure> {
    outln!("sweep of {case} over {key}: {} points", results.len());
    outln!(
        "{:>12}  {:>5}  {}",
        key.rsplit('.').next().unwrap_or(key),
        "its",
        "least-damped modes (track: label damping @ frequency per rev)"
    );
    for (r, t) in results {
        if let Some(e) = &r.error {
            let what = if r.converged { "no modes" } else { "no trim" };
            outln!("{:>12}  {:>5}  {what}: {e}", r.value, r.iterations);
            continue;
        }
        let mut ms: Vec<&Tracked> = t.iter().collect();
        ms.sort_by(|a, b| b.damping.total_cmp(&a.damping));
        let shown: Vec<String> = ms
            .iter()
            .take(3)
            .map(|m| {
                let flag = match m.verdict {
                    Verdict::Stable => "",
                    Verdict::Neutral => " (neutral)",
                    Verdict::Unstable => " (UNSTABLE)",
                };
                // Five decimals, or three significant digits below 1e-4 (a neutral mode's
                // round-off is not −0.00000).
                let d = if m.damping.abs() < 1e-4 {
                    format!("{:+.3e}", m.damping)
                } else {
                    format!("{:+.5}", m.damping)
                };
                format!(
                    "{}: {} {d}{flag} @ {:.4}{}",
                    m.track,
                    track_label(tracks, m.track),
                    m.frame_frequency.rotating,
                    if m.frame_frequency.nominal { "~" } else { "" }
                )
            })
            .collect();
        outln!("{:>12}  {:>5}  {}", r.value, r.iterations, shown.join("; "));
    }
    let mut any = false;
    for t in tracks {
        let neutral = t
            .points
            .iter()
            .filter(|p| p.verdict() == Verdict::Neutral)
            .count();
        if t.crossings.is_empty() && t.unstable_between.is_empty() && neutral == 0 {
            continue;
        }
        any = true;
        let mut what = Vec::new();
        if !t.crossings.is_empty() {
            let cr: Vec<String> = t.crossings.iter().map(|c| format!("{c:.6}")).collect();
            what.push(format!("damping crosses zero at {key} = {}", cr.join(", ")));
        }
        if !t.unstable_between.is_empty() {
            let iv: Vec<String> = t
                .unstable_between
                .iter()
                .map(|[a, b]| format!("{a:.6}..{b:.6}"))
                .collect();
            what.push(format!("unstable over {}", iv.join(", ")));
        }
        if neutral > 0 {
            what.push(format!(
                "neutral (|σ| within its tolerance) at {neutral} of {} points",
                t.points.len()
            ));
        }
        outln!(
            "track {} ({}): {}",
            t.id,
            track_label(tracks, t.id),
            what.join("; ")
        );
    }
    if !any {
        outln!("every track is stable at every point (σ below −tolerance)");
    }
    Ok(())
}

pub fn json(
    case: &str,
    key: &str,
    results: &[(PointResult, Vec<Tracked>)],
    tracks: &[Track],
) -> serde_json::Value {
    let points: Vec<serde_json::Value> = results
        .iter()
        .map(|(r, t)| {
            let map = |v: &[(String, f64)]| -> serde_json::Map<String, serde_json::Value> {
                v.iter()
                    .map(|(k, x)| (k.clone(), serde_json::json!(x)))
                    .collect()
            };
            serde_json::json!({
                "value": r.value,
                "converged": r.converged,
                "iterations": r.iterations,
                "error": r.error,
                "controls": map(&r.controls),
                "outputs": map(&r.outputs),
                "modes": t.iter().map(|m| serde_json::json!({
                    "track": m.track,
                    "label": m.label,
                    "damping": m.damping,
                    "damping_tolerance": m.damping_tolerance,
                    "verdict": m.verdict.name(),
                    "frequency": m.frequency,
                    "frame_frequency": {
                        "rotating": m.frame_frequency.rotating,
                        "nonrotating": m.frame_frequency.nonrotating,
                        "nominal": m.frame_frequency.nominal,
                    },
                    "multiplier": [m.multiplier.re, m.multiplier.im],
                    "mac": m.mac,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    serde_json::json!({
        "case": case,
        "parameter": {"key": key, "values": results.iter().map(|(r, _)| r.value).collect::<Vec<_>>()},
        "points": points,
        "tracks": tracks.iter().map(|t| serde_json::json!({
            "track": t.id,
            "label": t.label,
            "crossings": t.crossings,
            "unstable_between": t.unstable_between,
        })).collect::<Vec<_>>(),
    })
}

pub(crate) fn csv(results: &[(PointResult, Vec<Tracked>)], tracks: &[Track]) -> String {
    let mut s = String::from(
        "value,converged,track,track_label,label,damping,damping_tolerance,verdict,frequency,\
         rotating_frequency,nonrotating_frequency,frames_nominal,multiplier_re,multiplier_im,mac\n",
    );
    let q = |x: &str| format!("\"{}\"", x.replace('"', "\"\""));
    for (r, t) in results {
        if t.is_empty() {
            s.push_str(&format!("{},{},,,,,,,,,,,,,\n", r.value, r.converged));
        }
        for m in t {
            s.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                r.value,
                r.converged,
                m.track,
                q(&track_label(tracks, m.track)),
                q(m.label.as_deref().unwrap_or("")),
                m.damping,
                m.damping_tolerance,
                m.verdict.name(),
                m.frequency,
                m.frame_frequency.rotating,
                m.frame_frequency.nonrotating,
                m.frame_frequency.nominal,
                m.multiplier.re,
                m.multiplier.im,
                m.mac.map_or(String::new(), |x| x.to_string())
            ));
        }
    }
    s
}

/// A chart of the sweep's and the Campbell diagram's SVG panels.
pub(crate) type Panel<'a, 'b> = plotters::chart::ChartContext<
    'a,
    plotters::backend::SVGBackend<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// One track's points on a panel: the line through them (with a legend entry when
/// `legend` names it), then a dot on each.
pub(crate) fn line_with_dots(
    panel: &mut Panel<'_, '_>,
    points: impl Iterator<Item = (f64, f64)> + Clone,
    style: plotters::style::ShapeStyle,
    legend: Option<String>,
) -> Result<(), String> {
    use plotters::prelude::*;
    let e = |x: plotters::drawing::DrawingAreaErrorKind<std::io::Error>| x.to_string();
    let line = panel
        .draw_series(LineSeries::new(points.clone(), style))
        .map_err(e)?;
    if let Some(name) = legend {
        line.label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
    }
    panel
        .draw_series(points.map(|p| Circle::new(p, 2, style.filled())))
        .map_err(e)?;
    Ok(())
}

/// Tracks drawn with a legend entry (the least damped); the others are drawn light.
const LABELLED_TRACKS: usize = 10;

fn plot(
    case: &str,
    key: &str,
    results: &[(PointResult, Vec<Tracked>)],
    tracks: &[Track],
) -> Result<String, String> {
    use plotters::prelude::*;
    let e = |x: plotters::drawing::DrawingAreaErrorKind<std::io::Error>| x.to_string();
    let values: Vec<f64> = results.iter().map(|(r, _)| r.value).collect();
    let (x0, x1) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| {
            (a.0.min(v), a.1.max(v))
        });
    let pts: Vec<(f64, f64)> = tracks
        .iter()
        .flat_map(|t| &t.points)
        .map(|p| (p.damping, p.frame_frequency.rotating))
        .collect();
    if pts.is_empty() {
        return Err("no converged point to plot".into());
    }
    let (d0, d1) = pts
        .iter()
        .fold((0.0f64, 0.0f64), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let f1 = pts.iter().fold(0.0f64, |a, p| a.max(p.1.abs()));
    let px = 0.03 * (x1 - x0).max(1e-9);
    let mut order: Vec<usize> = (0..tracks.len()).collect();
    let top = |t: &Track| {
        t.points
            .iter()
            .map(|p| p.damping)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    order.sort_by(|&a, &b| top(&tracks[b]).total_cmp(&top(&tracks[a])));
    let labelled: Vec<usize> = order.iter().copied().take(LABELLED_TRACKS).collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("{case}: modes against {key}"), ("sans-serif", 18))
            .map_err(e)?;
        let (upper, lower) = root.split_vertically(380);
        let values_of = |t: &Track| -> Vec<(f64, f64, f64)> {
            t.points
                .iter()
                .map(|p| (values[p.point], p.damping, p.frame_frequency.rotating))
                .collect()
        };
        let pd = 0.05 * (d1 - d0).max(1e-6);
        let mut c = ChartBuilder::on(&upper)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(x0 - px..x1 + px, d0 - pd..d1 + pd)
            .map_err(e)?;
        c.configure_mesh()
            .x_desc(key)
            .y_desc("damping per rev")
            .draw()
            .map_err(e)?;
        // The unstable region, shaded, and the zero line.
        if d1 > 0.0 {
            c.draw_series(std::iter::once(Rectangle::new(
                [(x0 - px, 0.0), (x1 + px, d1 + pd)],
                RGBColor(255, 220, 220).filled(),
            )))
            .map_err(e)?;
        }
        c.draw_series(LineSeries::new([(x0 - px, 0.0), (x1 + px, 0.0)], BLACK))
            .map_err(e)?;
        let mut f = ChartBuilder::on(&lower)
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0 - px..x1 + px, 0.0..f1 * 1.05 + 1e-6)
            .map_err(e)?;
        f.configure_mesh()
            .x_desc(key)
            .y_desc("frequency per rev (rotating frame)")
            .draw()
            .map_err(e)?;
        for &id in order.iter().rev() {
            let t = &tracks[id];
            let v = values_of(t);
            let k = labelled.iter().position(|&l| l == id);
            let color = match k {
                Some(k) => Palette99::pick(k).to_rgba(),
                None => RGBColor(200, 200, 200).to_rgba(),
            };
            let width = if k.is_some() { 2 } else { 1 };
            let style = ShapeStyle {
                color,
                filled: false,
                stroke_width: width,
            };
            let name = k.map(|_| format!("{} {}", id, track_label(tracks, id)));
            line_with_dots(&mut c, v.iter().map(|p| (p.0, p.1)), style, name)?;
            line_with_dots(&mut f, v.iter().map(|p| (p.0, p.2)), style, None)?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::LowerLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}
