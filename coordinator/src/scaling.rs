//! The paper's "Results" as commands: processor scaling (Eqs. 36-45), the four analyses of
//! Table 1, and run time against model order. Every number here is measured by running
//! the same trim + stability as `analyze`; nothing is a timed test.

use crate::exit::Failure;
use floquet_farm::FarmOptions;
use floquet_models::case::Case;
use floquet_models::with_system;
use floquet_shared::analysis::{analyze, AnalysisOptions};
use floquet_shared::farm::{Farm, FarmStats, SequentialFarm};
use floquet_shared::shooting::NoObserver;
use floquet_shared::shooting::ShootingSetup;
use floquet_shared::system::PeriodicSystem;
use serde::Serialize;
use std::time::Instant;

/// One measured trim + stability.
#[derive(Clone, Debug, Serialize)]
pub struct Timed {
    pub workers: usize,
    /// From the farm being ready to the end of the eigenanalysis.
    pub wall_s: f64,
    /// Spawning workers until all were ready (not part of `wall_s`).
    pub startup_s: f64,
    pub integrate_s: f64,
    pub serial_s: f64,
    pub ipc_s: f64,
    pub iterations: usize,
    pub integrations: usize,
    /// Column right-hand-side evaluations (one column, one stage).
    pub rhs_evaluations: usize,
    pub jacobian_condition: f64,
    /// Eigenvalue condition and eigenpair residual of the least-damped mode.
    pub mode_condition: f64,
    pub mode_residual: f64,
    /// The same for the lag-regressive mode, where the model names one.
    pub lag_regressive_condition: Option<f64>,
    pub lag_regressive_residual: Option<f64>,
    pub converged: bool,
}

/// Runs one analysis; `farm = None` is in-process sequential.
pub fn timed_run(
    case: &Case,
    text: &str,
    setup: &ShootingSetup,
    farm: Option<&FarmOptions>,
) -> Result<Timed, Failure> {
    with_system!(case, sys => timed_generic(sys, text, setup, farm))
}

fn timed_generic<S: PeriodicSystem>(
    sys: &S,
    text: &str,
    setup: &ShootingSetup,
    farm_opts: Option<&FarmOptions>,
) -> Result<Timed, Failure> {
    let mut farm: Box<dyn Farm + '_> = match farm_opts {
        None => Box::new(SequentialFarm::new(sys)),
        Some(o) => floquet_farm::for_system(o, text, sys, &setup.integration)?,
    };
    let t0 = Instant::now();
    let options = AnalysisOptions {
        setup: *setup,
        start: None,
        ..Default::default()
    };
    let an = analyze(sys, farm.as_mut(), &options, &mut NoObserver)?;
    let wall_s = t0.elapsed().as_secs_f64();
    let stats: FarmStats = farm.stats();
    let least = an.modes.first();
    let lag = an
        .modes
        .iter()
        .zip(&an.labels)
        .find(|(_, l)| matches!(l.as_deref(), Some("lag regressive" | "lag 1 regressive")))
        .map(|(m, _)| m);
    Ok(Timed {
        workers: farm.workers(),
        wall_s,
        startup_s: stats.startup_s,
        integrate_s: an.trim.timing.integrate_s,
        serial_s: (wall_s - an.trim.timing.integrate_s).max(0.0),
        ipc_s: stats.publish_s + stats.gather_s,
        iterations: an.trim.history.len(),
        integrations: an.trim.integrations,
        rhs_evaluations: an.trim.rhs_evaluations,
        jacobian_condition: an.jacobian_condition,
        mode_condition: least.map_or(f64::NAN, |m| m.condition),
        mode_residual: least.map_or(f64::NAN, |m| m.residual),
        lag_regressive_condition: lag.map(|m| m.condition),
        lag_regressive_residual: lag.map(|m| m.residual),
        converged: an.trim.converged,
    })
}

pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Least squares y = a + b x; returns (a, b).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (sx, sy) = (x.iter().sum::<f64>(), y.iter().sum::<f64>());
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    let d = n * sxx - sx * sx;
    if d.abs() < 1e-300 {
        return (sy / n, 0.0);
    }
    let b = (n * sxy - sx * sy) / d;
    ((sy - b * sx) / n, b)
}

/// Eq. (43): f = 1 − (1 − 1/S_p)/(1 − 1/p), undefined for p = 1.
pub fn serial_fraction(speedup: f64, p: usize) -> Option<f64> {
    (p > 1).then(|| 1.0 - (1.0 - 1.0 / speedup) / (1.0 - 1.0 / p as f64))
}

#[derive(Serialize, Clone, Debug)]
pub struct ScalePoint {
    pub workers: usize,
    /// Median over the repeats (s), with the extremes.
    pub t_p: f64,
    pub t_min: f64,
    pub t_max: f64,
    /// Eq. (36): t_1 / t_p.
    pub speedup: f64,
    /// Eq. (37): S_p / p.
    pub efficiency: f64,
    /// Eq. (43), null for p = 1.
    pub serial_fraction: Option<f64>,
    pub oversubscribed: bool,
    /// Medians of the measured parts.
    pub integrate_s: f64,
    pub serial_s: f64,
    pub ipc_s: f64,
}

#[derive(Serialize, Clone, Debug)]
pub struct ScaleFit {
    /// Eq. (39) least squares t_p = t1s + t1p / p.
    pub t1s: f64,
    pub t1p: f64,
    /// Eq. (40): t1s / (t1s + t1p).
    pub serial_fraction: f64,
    /// Eq. (45): slope of 1/E_p against p (≈ f).
    pub inv_efficiency_slope: f64,
    /// RMS of t_p − (t1s + t1p/p) over the points.
    pub residual_rms: f64,
    /// The measured serial share at p = 1: serial_s / t_1.
    pub measured_serial_fraction: f64,
}

pub fn fit(points: &[ScalePoint]) -> ScaleFit {
    let x: Vec<f64> = points.iter().map(|p| 1.0 / p.workers as f64).collect();
    let y: Vec<f64> = points.iter().map(|p| p.t_p).collect();
    let (t1s, t1p) = linear_fit(&x, &y);
    let res = (x
        .iter()
        .zip(&y)
        .map(|(xi, yi)| (yi - t1s - t1p * xi).powi(2))
        .sum::<f64>()
        / x.len() as f64)
        .sqrt();
    let px: Vec<f64> = points.iter().map(|p| p.workers as f64).collect();
    let inv_e: Vec<f64> = points.iter().map(|p| 1.0 / p.efficiency).collect();
    let (_, slope) = linear_fit(&px, &inv_e);
    let one = points.iter().find(|p| p.workers == 1).unwrap_or(&points[0]);
    ScaleFit {
        t1s,
        t1p,
        serial_fraction: t1s / (t1s + t1p),
        inv_efficiency_slope: slope,
        residual_rms: res,
        measured_serial_fraction: one.serial_s / one.t_p,
    }
}

/// A progress bar on stderr (hidden when quiet or not a terminal).
pub fn progress(len: u64, quiet: bool) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(len);
    pb.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .expect("valid template"),
    );
    pb
}

/// SVG: speedup and efficiency against p with the ideal line, and 1/E_p against p.
pub fn plot_scaling(points: &[ScalePoint], f: &ScaleFit, title: &str) -> Result<String, String> {
    let mut svg = String::new();
    draw_scaling(&mut svg, points, f, title)?;
    Ok(svg)
}

fn draw_scaling(
    svg: &mut String,
    points: &[ScalePoint],
    f: &ScaleFit,
    title: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    let root = SVGBackend::with_string(svg, (1000, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (left, right) = root.split_horizontally(500);
    let pmax = points.iter().map(|p| p.workers).max().unwrap_or(1) as f64;
    let smax = points.iter().map(|p| p.speedup).fold(pmax, f64::max) * 1.1;
    let mut c = ChartBuilder::on(&left)
        .caption(format!("{title}: speedup, efficiency"), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(0.5..pmax + 0.5, 0.0..smax.max(1.1))
        .map_err(|e| e.to_string())?;
    c.configure_mesh()
        .x_desc("worker processes p")
        .y_desc("S_p, E_p")
        .draw()
        .map_err(|e| e.to_string())?;
    c.draw_series(LineSeries::new([(1.0, 1.0), (pmax, pmax)], BLACK.mix(0.4)))
        .map_err(|e| e.to_string())?
        .label("ideal S_p = p")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.mix(0.4)));
    let sp: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.workers as f64, p.speedup))
        .collect();
    c.draw_series(LineSeries::new(sp.clone(), BLUE))
        .map_err(|e| e.to_string())?
        .label("speedup S_p")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLUE));
    c.draw_series(
        sp.iter()
            .map(|&(x, y)| Circle::new((x, y), 4, BLUE.filled())),
    )
    .map_err(|e| e.to_string())?;
    let ep: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.workers as f64, p.efficiency))
        .collect();
    c.draw_series(LineSeries::new(ep.clone(), RED))
        .map_err(|e| e.to_string())?
        .label("efficiency E_p")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RED));
    c.draw_series(
        ep.iter()
            .map(|&(x, y)| Circle::new((x, y), 4, RED.filled())),
    )
    .map_err(|e| e.to_string())?;
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(|e| e.to_string())?;
    let inv: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.workers as f64, 1.0 / p.efficiency))
        .collect();
    let imax = inv.iter().map(|p| p.1).fold(1.0, f64::max) * 1.1;
    let mut c2 = ChartBuilder::on(&right)
        .caption(
            format!("1/E_p (Eq. 45: slope = f = {:.4})", f.inv_efficiency_slope),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(0.5..pmax + 0.5, 0.0..imax)
        .map_err(|e| e.to_string())?;
    c2.configure_mesh()
        .x_desc("worker processes p")
        .y_desc("1/E_p")
        .draw()
        .map_err(|e| e.to_string())?;
    c2.draw_series(LineSeries::new(inv.clone(), GREEN.mix(0.9)))
        .map_err(|e| e.to_string())?;
    c2.draw_series(
        inv.iter()
            .map(|&(x, y)| Circle::new((x, y), 4, GREEN.filled())),
    )
    .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())?;
    Ok(())
}

/// SVG: run time against order M on log-log axes (log10 of both, labelled in M and s).
pub fn plot_orders(seq: &[(f64, f64)], par: &[(f64, f64)], title: &str) -> Result<String, String> {
    let mut svg = String::new();
    draw_orders(&mut svg, seq, par, title)?;
    Ok(svg)
}

fn draw_orders(
    svg: &mut String,
    seq: &[(f64, f64)],
    par: &[(f64, f64)],
    title: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    let e = |x: plotters::drawing::DrawingAreaErrorKind<std::io::Error>| x.to_string();
    let lg = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
        v.iter().map(|(m, t)| (m.log10(), t.log10())).collect()
    };
    let (ls, lp) = (lg(seq), lg(par));
    let all: Vec<&(f64, f64)> = ls.iter().chain(&lp).collect();
    let (x0, x1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (y0, y1) = all.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    let (px, py) = (0.1 * (x1 - x0).max(0.05), 0.1 * (y1 - y0).max(0.05));
    let root = SVGBackend::with_string(svg, (640, 460)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x0 - px..x1 + px, y0 - py..y1 + py)
        .map_err(e)?;
    c.configure_mesh()
        .x_desc("order M (log scale)")
        .y_desc("run time t, s (log scale)")
        .x_label_formatter(&|v| format!("{:.0}", 10f64.powf(*v)))
        .y_label_formatter(&|v| format!("{:.3}", 10f64.powf(*v)))
        .draw()
        .map_err(e)?;
    for (data, color, name) in [
        (&ls, BLUE, "sequential (in-process)"),
        (&lp, RED, "parallel (farm)"),
    ] {
        if data.is_empty() {
            continue;
        }
        c.draw_series(LineSeries::new(data.to_vec(), color))
            .map_err(e)?
            .label(name)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color));
        c.draw_series(
            data.iter()
                .map(|&(x, y)| Circle::new((x, y), 4, color.filled())),
        )
        .map_err(e)?;
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .border_style(BLACK)
        .background_style(WHITE)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
