//! `floquet accuracy`'s text: the engine's [`AccuracyReport`] (`floquet_shared::accuracy`)
//! as a table.

pub use floquet_shared::accuracy::*;

/// The human-readable report.
pub fn human(r: &AccuracyReport, control_in_degrees: bool, period_modulus: &str) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<16} {:>8} {:>12} {:>9} {:>12}",
        "level", "steps", "rhs evals", "wall s", "est. error"
    );
    // Level errors: the largest estimate over controls, dampings and frequencies.
    for l in &r.levels {
        let _ = writeln!(
            s,
            "{:<16} {:>8} {:>12} {:>9.3} {:>12.2e}",
            l.label, l.steps, l.rhs_evaluations, l.wall_s, l.error
        );
    }
    if !r.controls.is_empty() {
        let _ = writeln!(s, "\nTrim controls (finest level) with estimated error");
        for c in &r.controls {
            let deg = if control_in_degrees {
                format!(
                    "  ({:+.8}° ± {:.1e}°)",
                    c.value.to_degrees(),
                    c.error.to_degrees()
                )
            } else {
                String::new()
            };
            let f = if c.converging { "" } else { " *" };
            let _ = writeln!(
                s,
                "  {:<24} {:+.12e} ± {:.1e}{deg}{f}",
                c.name, c.value, c.error
            );
        }
    }
    let _ = writeln!(
        s,
        "\nModes (finest level, one row per conjugate pair): damping and frequencies per rev \
         with estimated errors (the frequency error holds in both frames)"
    );
    let _ = writeln!(
        s,
        "{:>4} {:>14} {:>9} {:>12} {:>12} {:>9}  mode",
        "#", "damping", "± error", "f rotating", "f nonrot.", "± error"
    );
    let flag = |q: &QuantityError| if q.converging { ' ' } else { '*' };
    let mut flagged = 0;
    let mut nominal = false;
    for (i, m) in r.modes.iter().filter(|m| m.primary).enumerate() {
        flagged += usize::from(!m.damping.converging || !m.frequency.converging);
        let frames = match (m.rotating_frequency, m.nonrotating_frequency) {
            (Some(a), Some(b)) => format!("{a:>+12.6} {b:>+12.6}"),
            _ => {
                nominal = true;
                format!(
                    "{:>25}",
                    format!("~{:.6} mod {}", m.period_frequency, period_modulus)
                )
            }
        };
        let _ = writeln!(
            s,
            "{:>4} {:>+14.6e} {:>9.1e}{} {frames} {:>9.1e}{} {}",
            i + 1,
            m.damping.value,
            m.damping.error,
            flag(&m.damping),
            m.frequency.error,
            flag(&m.frequency),
            m.label.as_deref().unwrap_or("")
        );
    }
    if nominal {
        let _ = writeln!(
            s,
            "~ frames not resolved (stall, wake): the frame-independent frequency of the period \
             multiplier only, as in the mode table"
        );
    }
    let flagged_controls = r.controls.iter().filter(|c| !c.converging).count();
    if flagged + flagged_controls > 0 {
        let _ = writeln!(
            s,
            "* not resolved by refinement ({flagged} modes, {flagged_controls} controls): the \
             differences do not shrink between levels or sit at the finite-difference noise \
             floor (heavily damped modes); the error shown is their scatter, and they are left \
             out of the level errors and the target advice"
        );
    }
    if let Some(t) = &r.target {
        let what = match (t.steps_per_rev, t.rtol) {
            (Some(n), _) => format!("{n} steps/rev ({})", t.basis),
            (_, Some(x)) => format!("rtol {x:.0e} ({})", t.basis),
            _ => format!("no setting: {}", t.basis),
        };
        let _ = writeln!(
            s,
            "\ntarget {:.0e} on every resolved control, damping and frequency: {what}",
            t.target
        );
    }
    s
}
