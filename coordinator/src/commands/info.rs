//! `floquet info` (a case's layout) and `floquet cases` (the built-in cases).

use super::*;
use floquet_models::case::CaseSystem;

#[derive(clap::Args)]
pub struct InfoArgs {
    #[arg(help = CASE_HELP)]
    pub case: Option<String>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run_info(i: InfoArgs) -> Result<(), Failure> {
    let (case, _) = load_case(i.case.as_deref())?;
    let (names, outputs, controls) = with_system!(case, sys => (sys.state_names(), sys.trim_integrand_names(), sys.control_names()));
    let sym = case.symmetry();
    let nb = sym.states_per_blade();
    let blade_frequencies = match &case.system {
        CaseSystem::Rotor(r) => r.blade_frequencies(),
        _ => None,
    };
    let mut info = serde_json::json!({
        "case": case.name,
        "kind": case.kind().name(),
        "states": case.states(),
        "controls": case.controls(),
        "order": case.states() + case.controls(),
        "blades": report::blade_counts(sym).0,
        "blade_states": nb,
        "wake_states": sym.shared_states(),
        "first_blade_state_names": names[..nb].to_vec(),
        "shared_state_names": names[sym.blade_states()..].to_vec(),
        "control_names": controls,
        "trim_outputs": outputs,
        "integration": {
            "method": case.integration.method.name(),
            "steps_per_rev": case.integration.steps_per_rev,
        },
    });
    info["symmetry"] = report::symmetry_json(sym);
    info["default_theory"] = case.default_theory().name().into();
    let fixed = match &case.system {
        CaseSystem::Rotor(r) => match r.params().trim_mode {
            floquet_models::rotor::TrimMode::Fixed(c) => Some(c),
            floquet_models::rotor::TrimMode::Propulsive
            | floquet_models::rotor::TrimMode::Thrust { .. } => None,
        },
        _ => None,
    };
    if let Some(c) = fixed {
        info["fixed_controls"] = floquet_models::rotor::CONTROL_NAMES
            .iter()
            .zip(c)
            .map(|(n, v)| (n.to_string(), serde_json::json!(v)))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    let craft = match &case.system {
        CaseSystem::Rotorcraft(c) => Some(rotorcraft_json(c)),
        _ => None,
    };
    if let Some(c) = &craft {
        info["rotorcraft"] = c.clone();
    }
    if let Some(f) = &blade_frequencies {
        info["blade_frequencies"] = f
            .iter()
            .map(|(label, w)| serde_json::json!({"label": label, "frequency": w}))
            .collect();
    }
    if i.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&info).expect("serializes")
        );
    } else {
        outln!("case          {} ({})", case.name, case.kind());
        outln!(
            "order         M = N + c = {} + {} = {}",
            case.states(),
            case.controls(),
            case.states() + case.controls()
        );
        if sym.is_single() {
            outln!(
                "layout        {} blades × {} states, then {} shared (nonrotating: wake, body) \
                 states",
                sym.blades(),
                nb,
                sym.shared_states()
            );
        } else {
            outln!(
                "layout        {} rotors (below), then {} shared states",
                sym.rotor_blocks().len(),
                sym.shared_states()
            );
        }
        if sym.is_single() {
            outln!("blade 1       {}", names[..nb].join(", "));
        } else {
            outln!(
                "symmetry      T_c = 2π·{} (the common period), ΔT = 2π·{} (the fast interval), K = T_c/ΔT = {}",
                sym.period_revs().text(),
                sym.interval_revs().text(),
                sym.order()
            );
            for (i, b) in sym.rotor_blocks().iter().enumerate() {
                outln!(
                    "rotor {}       {} blades × {} states (states {}..{}), speed {}, k = {} blade places per ΔT",
                    i + 1,
                    b.blades,
                    b.states_per_blade,
                    b.range().start,
                    b.range().end,
                    b.speed.text(),
                    b.shift
                );
                outln!(
                    "  blade 1     {}",
                    names[b.offset..b.offset + b.states_per_blade].join(", ")
                );
            }
        }
        if sym.shared_states() > 0 {
            let shared = &names[sym.blade_states()..];
            let shown: Vec<&str> = shared.iter().take(12).map(|s| s.as_str()).collect();
            let more = if shared.len() > 12 {
                format!(", … ({} in all)", shared.len())
            } else {
                String::new()
            };
            outln!("shared        {}{more}", shown.join(", "));
        }
        if let Some(c) = &craft {
            for r in c["rotors"].as_array().into_iter().flatten() {
                outln!(
                    "rotor {}       \"{}\": speed {} ({}), hub at {}, shaft {}, radius {}, blade mass {}, trim {}; blades at states {}..{}, wake at {}..{}",
                    r["rotor"],
                    r["name"].as_str().unwrap_or(""),
                    r["speed"].as_str().unwrap_or(""),
                    r["sense"].as_str().unwrap_or(""),
                    r["position"],
                    r["shaft"],
                    r["radius"],
                    r["mass"],
                    r["trim"].as_str().unwrap_or(""),
                    r["blade_states"][0],
                    r["blade_states"][1],
                    r["wake_states"][0],
                    r["wake_states"][1],
                );
            }
        }
        if !controls.is_empty() {
            outln!("controls      {}", controls.join(", "));
        }
        if let Some(c) = fixed {
            let shown: Vec<String> = floquet_models::rotor::CONTROL_NAMES
                .iter()
                .zip(c)
                .map(|(n, v)| format!("{n} {v} rad"))
                .collect();
            outln!(
                "fixed         {} ([trim] mode = \"none\")",
                shown.join(", ")
            );
        }
        if let Some(why) = case.fast_unsupported() {
            outln!("theory        classical by default: {why}");
        }
        if let Some(f) = &blade_frequencies {
            let shown: Vec<String> = f.iter().map(|(l, w)| format!("{l} {w:.4}")).collect();
            outln!(
                "blade modes   {} (/rev, rotating, in vacuum at zero pitch)",
                shown.join(", ")
            );
        }
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct CasesArgs {
    /// Print JSON (one object per case) instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// One row of `floquet cases`: what a case is, without running it.
pub fn case_row(name: &str, summary: &str, case: &Case) -> serde_json::Value {
    let rotors: Vec<&floquet_models::rotor::RotorParams> = match &case.system {
        CaseSystem::Rotor(r) => vec![r.params()],
        CaseSystem::Rotorcraft(c) => c.params().rotors.iter().map(|r| &r.rotor).collect(),
        _ => Vec::new(),
    };
    let joined = |f: &dyn Fn(&floquet_models::rotor::RotorParams) -> String| {
        let mut v: Vec<String> = rotors.iter().map(|p| f(p)).collect();
        v.dedup();
        (!v.is_empty()).then(|| v.join(" / "))
    };
    let blade_model = joined(&|p| p.blade_model.name().to_string());
    let aerodynamics = joined(&|p| {
        use floquet_models::rotor::Inflow;
        if p.lock_number == 0.0 {
            return "vacuum".to_string();
        }
        let inflow = match p.inflow {
            Inflow::PetersHe => format!("peters-he Mh = {}", p.wake_harmonics),
            other => other.name().to_string(),
        };
        format!("{}, {inflow}", p.aerodynamics.name())
    });
    serde_json::json!({
        "name": name,
        "kind": match &case.system {
            CaseSystem::Rotorcraft(_) => "rotorcraft",
            _ => case.kind().name(),
        },
        "blades": report::blade_counts(case.symmetry()).1,
        "states": case.states(),
        "controls": case.controls(),
        "order": case.states() + case.controls(),
        "blade_model": blade_model,
        "aerodynamics": aerodynamics,
        "summary": summary,
    })
}

/// Every built-in case (the shipped `cases/*.toml`, runnable by name from anywhere).
pub fn case_rows() -> Vec<serde_json::Value> {
    builtin::BUILTINS
        .iter()
        .map(|b| match parse_case(b.text, b.name) {
            Ok(c) => case_row(b.name, b.summary, &c),
            Err(e) => serde_json::json!({"name": b.name, "error": e.to_string()}),
        })
        .collect()
}

pub fn list_cases(a: CasesArgs) -> Result<(), Failure> {
    let rows = case_rows();
    if a.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&rows).expect("serializes")
        );
        return Ok(());
    }
    outln!(
        "{:<28} {:<10} {:>5} {:>5}  {:<9} {:<27} description",
        "name",
        "kind",
        "Q",
        "M",
        "blades",
        "aerodynamics"
    );
    for r in &rows {
        if let Some(e) = r["error"].as_str() {
            outln!("{:<28} (invalid: {e})", r["name"].as_str().unwrap_or(""));
            continue;
        }
        let text = |k: &str| r[k].as_str().unwrap_or("-").to_string();
        outln!(
            "{:<28} {:<10} {:>5} {:>5}  {:<9} {:<27} {}",
            text("name"),
            text("kind"),
            text("blades"),
            r["order"].as_u64().unwrap_or(0),
            text("blade_model"),
            text("aerodynamics"),
            text("summary")
        );
    }
    outln!(
        "\nEach runs by name from any directory (`floquet analyze NAME`); its text is \
         cases/NAME.toml. `floquet analyze` with no case runs {}.",
        builtin::DEFAULT_CASE
    );
    Ok(())
}

/// A rotorcraft's rotors as `floquet info` reports them.
fn rotorcraft_json(c: &floquet_models::rotorcraft::Rotorcraft) -> serde_json::Value {
    use floquet_models::rotor::TrimMode;
    let rotors: Vec<serde_json::Value> = c
        .params()
        .rotors
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let (blades, wake) = c.rotor_states(i);
            let trim = match r.rotor.trim_mode {
                TrimMode::Propulsive => "propulsive",
                TrimMode::Thrust { .. } => "thrust",
                TrimMode::Fixed(_) => "none",
            };
            serde_json::json!({
                "rotor": i + 1,
                "name": r.name,
                "speed": r.speed.text(),
                "sense": if r.speed.value() > 0.0 { "counterclockwise about the shaft" } else { "clockwise about the shaft" },
                "position": r.position,
                "shaft": r.shaft,
                "radius": r.radius,
                "mass": r.mass,
                "trim": trim,
                "blades": r.rotor.blades,
                "blade_states": [blades.start, blades.end],
                "wake_states": [wake.start, wake.end],
            })
        })
        .collect();
    serde_json::json!({ "rotors": rotors, "advance_ratio": c.params().advance_ratio })
}
