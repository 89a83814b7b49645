//! `floquet campbell`: trim and stability over the rotor speed Ω/Ω_ref with the case's
//! dimensional quantities held (`floquet_models::campbell`, docs/campbell.md), modes
//! tracked as in `floquet sweep`; the Campbell diagram (frequencies in the nonrotating
//! frame in units of the reference speed, with the 1P … 4P lines) over the damping.

use super::sweep::{self as sw, SweepOutcome};
use super::*;
use floquet_models::campbell::{at_speed, speed_keys, Law};
use floquet_models::sweep::{PointResult, SweepPoint};
use floquet_shared::sweep::{Track, Tracked};

#[derive(clap::Args)]
pub struct CampbellArgs {
    #[command(flatten)]
    pub theory: TheoryArgs,
    #[command(flatten)]
    pub workers: WorkersArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// A rotor case file (TOML) or a built-in case name.
    pub case: String,
    /// START:STOP:STEP (STOP included) or V1,V2,...: the rotor speed Ω/Ω_ref.
    #[arg(long, value_name = "SPEEDS", required = true)]
    pub speed: String,
    /// The speed (Ω/Ω_ref) at which the case's own numbers hold (default 1: the case is
    /// written at the reference speed).
    #[arg(long, default_value_t = 1.0)]
    pub reference_speed: f64,
    #[arg(long, help = STEPS_HELP)]
    pub steps_per_rev: Option<usize>,
    /// One row per speed and track.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// The Campbell diagram over the damping, as SVG.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Run points whose estimated memory exceeds the limit.
    #[arg(long)]
    pub allow_large: bool,
}

pub fn run_campbell(a: CampbellArgs) -> Result<(), Failure> {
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
    let r = a.reference_speed;
    if !(r.is_finite() && r > 0.0) {
        return Err(Failure::input(format!(
            "--reference-speed {r}: expected a positive number"
        )));
    }
    let (_, speeds) = sw::parse_set(&format!("speed={}", a.speed))
        .map_err(|f| Failure::input(f.message.replacen("--set speed=", "--speed ", 1)))?;
    let speeds: Vec<f64> = speeds.iter().map(|v| v.as_f64()).collect();
    if let Some(s) = speeds.iter().find(|s| **s <= 0.0) {
        return Err(Failure::input(format!(
            "--speed {}: expected positive speeds, found {s}",
            a.speed
        )));
    }
    let (case, text) = load_case(Some(&a.case))?;
    let keys = speed_keys(&case).map_err(|m| Failure::input(format!("{}: {m}", a.case)))?;
    let mut points: Vec<SweepPoint> = Vec::with_capacity(speeds.len());
    for &s in &speeds {
        let t = at_speed(&text, &keys, s / r)
            .map_err(|m| Failure::input(format!("{} at speed {s}: {m}", a.case)))?;
        let label = format!("{} at speed {s}", a.case);
        points.push(sw::point(s, t, &label, a.steps_per_rev, a.allow_large)?);
    }
    let theory = sw::theory_of(&a.theory, &points)?;
    iceoryx_log(false);
    let workers = check_workers(a.workers.workers.unwrap_or_else(report::cores))?;
    if workers == 0 {
        sw::catch_interrupts();
    }
    let pb = scaling::progress(points.len() as u64, a.output.quiet);
    let mut farms = sw::CliFarms((workers > 0).then(|| farm_opts(workers)));
    let SweepOutcome {
        results,
        tracks,
        stopped,
    } = sw::run_points(
        &points,
        "speed",
        theory,
        &mut farms,
        &|| sw::INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst),
        &mut |p: &SweepPoint, done: usize| {
            pb.set_position(done as u64);
            pb.set_message(format!("speed = {}", p.value));
        },
    );
    pb.finish_and_clear();
    sw::report_human(&a.case, "speed", &results, &tracks)?;
    outln!(
        "held fixed in dimensional terms (the case's values hold at speed {r}): {}",
        keys.iter()
            .map(|(k, _, law)| format!(
                "{k} {}",
                match law {
                    Law::Inverse(1) => "∝ 1/Ω",
                    Law::Inverse(2) => "∝ 1/Ω²",
                    Law::Inverse(_) => "∝ 1/Ωᵏ",
                    Law::Spring { .. } => "(spring ∝ 1/Ω²)",
                }
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(p) = &a.output.json {
        write_json(p, &json(&a.case, r, &keys, &results, &tracks))?;
    }
    if let Some(p) = &a.csv {
        output::write(p, sw::csv(&results, &tracks).as_bytes()).map_err(Failure::io)?;
    }
    if let Some(p) = &a.plot {
        let svg = plot(&a.case, &results, &tracks)
            .map_err(|m| Failure::io(format!("{}: {m}", p.display())))?;
        output::write(p, svg.as_bytes()).map_err(Failure::io)?;
    }
    sw::end_of_sweep(stopped, &results, points.len())
}

/// The sweep's document with `speed` as the parameter, the reference speed, the scaled
/// keys, and each mode's frequencies and damping in units of the reference speed.
pub fn json(
    case: &str,
    reference: f64,
    keys: &[(String, f64, Law)],
    results: &[(PointResult, Vec<Tracked>)],
    tracks: &[Track],
) -> serde_json::Value {
    let mut doc = sw::json(case, "speed", results, tracks);
    doc["parameter"]["reference_speed"] = reference.into();
    doc["parameter"]["scaled_keys"] = keys
        .iter()
        .map(|(k, x, law)| {
            let law = match law {
                Law::Inverse(p) => format!("x / f^{p}"),
                Law::Spring { centrifugal } => {
                    format!("sqrt({centrifugal} + (x^2 - {centrifugal}) / f^2)")
                }
            };
            serde_json::json!({"key": k, "value": x, "law": law})
        })
        .collect();
    if let Some(points) = doc["points"].as_array_mut() {
        for p in points {
            // Per rev at speed s (in units of Ω_ref) is s per reference rev.
            let s = p["value"].as_f64().unwrap_or(f64::NAN);
            if let Some(modes) = p["modes"].as_array_mut() {
                for m in modes {
                    let ff = &m["frame_frequency"];
                    let (r, n) = (
                        ff["rotating"].as_f64().unwrap_or(f64::NAN),
                        ff["nonrotating"].as_f64().unwrap_or(f64::NAN),
                    );
                    m["frequency_reference"] =
                        serde_json::json!({"rotating": r * s, "nonrotating": n * s});
                    m["damping_reference"] = (m["damping"].as_f64().unwrap_or(f64::NAN) * s).into();
                }
            }
        }
    }
    doc
}

/// The Campbell diagram (|nonrotating frequency| × speed against speed, 1P … 4P) over the
/// damping in units of the reference speed; unstable speed ranges shaded in both.
fn plot(
    case: &str,
    results: &[(PointResult, Vec<Tracked>)],
    tracks: &[Track],
) -> Result<String, String> {
    use plotters::prelude::*;
    let e = |x: plotters::drawing::DrawingAreaErrorKind<std::io::Error>| x.to_string();
    let speeds: Vec<f64> = results.iter().map(|(r, _)| r.value).collect();
    let (x0, x1) = speeds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &v| {
            (a.0.min(v), a.1.max(v))
        });
    // Per track: (speed, damping × s, |ω_NR| × s, frames resolved).
    let series = |t: &Track| -> Vec<(f64, f64, f64, bool)> {
        t.points
            .iter()
            .map(|p| {
                let s = speeds[p.point];
                (
                    s,
                    p.damping * s,
                    p.frame_frequency.nonrotating.abs() * s,
                    !p.frame_frequency.nominal,
                )
            })
            .collect()
    };
    let all: Vec<(f64, f64, f64, bool)> = tracks.iter().flat_map(series).collect();
    if all.is_empty() {
        return Err("no converged point to plot".into());
    }
    let resolved: Vec<&Track> = tracks
        .iter()
        .filter(|t| series(t).iter().any(|p| p.3))
        .collect();
    let (d0, d1) = all
        .iter()
        .filter(|p| p.3)
        .fold((0.0f64, 0.0f64), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let f1 = all
        .iter()
        .filter(|p| p.3)
        .fold(x1, |a, p| a.max(p.2))
        .min(4.2 * x1);
    let px = 0.03 * (x1 - x0).max(1e-9);
    let unstable: Vec<[f64; 2]> = tracks
        .iter()
        .flat_map(|t| t.unstable_between.clone())
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(&format!("{case}: Campbell diagram"), ("sans-serif", 18))
            .map_err(e)?;
        let (upper, lower) = root.split_vertically(470);
        let mut f = ChartBuilder::on(&upper)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(x0 - px..x1 + px, 0.0..f1 * 1.05 + 1e-6)
            .map_err(e)?;
        f.configure_mesh()
            .x_desc("rotor speed Ω/Ω_ref")
            .y_desc("|frequency|, nonrotating frame, per Ω_ref")
            .draw()
            .map_err(e)?;
        let shade = RGBColor(255, 215, 215).filled();
        for [a, b] in &unstable {
            f.draw_series(std::iter::once(Rectangle::new(
                [(*a, 0.0), (*b, f1 * 1.05 + 1e-6)],
                shade,
            )))
            .map_err(e)?;
        }
        for k in 1..=4 {
            let kf = k as f64;
            let style = ShapeStyle {
                color: RGBColor(150, 150, 150).to_rgba(),
                filled: false,
                stroke_width: 1,
            };
            f.draw_series(DashedLineSeries::new(
                [(x0 - px, kf * (x0 - px)), (x1 + px, kf * (x1 + px))],
                5,
                4,
                style,
            ))
            .map_err(e)?;
            let (lx, ly) = if kf * x1 <= f1 {
                (x1, kf * x1)
            } else {
                (f1 / kf, f1)
            };
            f.draw_series(std::iter::once(Text::new(
                format!("{k}P"),
                (lx, ly),
                ("sans-serif", 13)
                    .into_font()
                    .color(&RGBColor(110, 110, 110)),
            )))
            .map_err(e)?;
        }
        let pd = 0.05 * (d1 - d0).max(1e-6);
        let mut c = ChartBuilder::on(&lower)
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(70)
            .build_cartesian_2d(x0 - px..x1 + px, d0 - pd..d1 + pd)
            .map_err(e)?;
        c.configure_mesh()
            .x_desc("rotor speed Ω/Ω_ref")
            .y_desc("damping per Ω_ref")
            .draw()
            .map_err(e)?;
        for [a, b] in &unstable {
            c.draw_series(std::iter::once(Rectangle::new(
                [(*a, d0 - pd), (*b, d1 + pd)],
                shade,
            )))
            .map_err(e)?;
        }
        c.draw_series(LineSeries::new([(x0 - px, 0.0), (x1 + px, 0.0)], BLACK))
            .map_err(e)?;
        for (k, t) in resolved.iter().enumerate() {
            let v: Vec<(f64, f64, f64, bool)> = series(t).into_iter().filter(|p| p.3).collect();
            let style = ShapeStyle {
                color: Palette99::pick(k).to_rgba(),
                filled: false,
                stroke_width: 2,
            };
            let name = format!("{} {}", t.id, sw::track_label(tracks, t.id));
            sw::line_with_dots(&mut f, v.iter().map(|p| (p.0, p.2)), style, Some(name))?;
            sw::line_with_dots(&mut c, v.iter().map(|p| (p.0, p.1)), style, None)?;
        }
        f.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(svg)
}
