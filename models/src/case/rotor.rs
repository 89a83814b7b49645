//! `kind = "rotor"`: TOML → [`Rotor::try_new`]; `defaults = "paper-baseline"` fills missing sections.

use super::{choice, Case, CaseError, CaseSystem, Ctx, IntegrationToml, NewtonToml};
use crate::rotor::body::{BodyAxis, BodyDof, BodyParams};
use crate::rotor::elastic::ElasticParams;
use crate::rotor::{
    Aerodynamics, BladeModel, BladeOverride, Inflow, Kinematics, MeanInflow, Rotor, RotorParams,
    Stations, TrimForm, TrimMode, CONTROL_NAMES,
};
use crate::rotorcraft::{RotorPlacement, Rotorcraft, RotorcraftParams};
use floquet_shared::permutation::Ratio;
use floquet_shared::system::PeriodicSystem;
use serde::Deserialize;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorCaseToml {
    #[allow(dead_code)]
    kind: String,
    name: Option<String>,
    /// "paper-baseline": missing [rotor], [flight] or [blade] sections take the paper's
    /// baseline values (without it a missing section is an error).
    defaults: Option<String>,
    rotor: Option<RotorToml>,
    flight: Option<FlightToml>,
    blade: Option<BladeToml>,
    elastic: Option<ElasticToml>,
    trim: Option<TrimToml>,
    controls: Option<ControlsToml>,
    body: Option<BodyToml>,
    blade_override: Option<Vec<BladeOverrideToml>>,
    integration: Option<IntegrationToml>,
    newton: Option<NewtonToml>,
}

/// `[controls]`: the fixed controls of `[trim] mode = "none"` (rad).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControlsToml {
    collective: Option<f64>,
    lateral_cyclic: Option<f64>,
    longitudinal_cyclic: Option<f64>,
    shaft_tilt: Option<f64>,
}

/// `[body]`: the moving support (docs/rotor-body.md).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BodyToml {
    height: Option<f64>,
    x: Option<SupportToml>,
    y: Option<SupportToml>,
    roll: Option<SupportToml>,
    pitch: Option<SupportToml>,
}

/// One support degree of freedom: `mass` (x, y) or `inertia` (roll, pitch), `frequency`,
/// `damping`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SupportToml {
    mass: Option<f64>,
    inertia: Option<f64>,
    frequency: Option<f64>,
    damping: Option<f64>,
}

/// `[[blade_override]]`: one blade's own dampers and frequencies.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BladeOverrideToml {
    index: Option<i64>,
    flap_damping: Option<f64>,
    lag_damping: Option<f64>,
    flap_frequency: Option<f64>,
    lag_frequency: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorToml {
    blades: Option<i64>,
    elements: Option<i64>,
    stations: Option<String>,
    blade_model: Option<String>,
    aerodynamics: Option<String>,
    inflow: Option<String>,
    wake_harmonics: Option<i64>,
    mean_inflow: Option<String>,
    frozen_inflow: Option<f64>,
    kinematics: Option<String>,
    hinge_offset: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FlightToml {
    advance_ratio: Option<f64>,
    weight_coefficient: Option<f64>,
    flat_plate_area: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct BladeToml {
    lock_number: Option<f64>,
    flap_frequency: Option<f64>,
    lag_frequency: Option<f64>,
    solidity: Option<f64>,
    lift_slope: Option<f64>,
    profile_drag: Option<f64>,
    twist: Option<f64>,
    flap_damping: Option<f64>,
    lag_damping: Option<f64>,
}

/// `[elastic]`: the elastic blade (with `rotor.blade_model = "elastic"` only).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ElasticToml {
    flap_modes: Option<i64>,
    lag_modes: Option<i64>,
    torsion_modes: Option<i64>,
    flap_stiffness: Option<f64>,
    lag_stiffness: Option<f64>,
    torsion_stiffness: Option<f64>,
    mass_radius_of_gyration: Option<f64>,
    structural_coupling: Option<f64>,
    precone: Option<f64>,
    modal_damping: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TrimToml {
    form: Option<String>,
    mode: Option<String>,
}

fn whole(
    cx: &Ctx,
    key: &str,
    v: Option<i64>,
    (lo, hi): (usize, usize),
    default: usize,
) -> Result<usize, CaseError> {
    let (lo, hi) = (lo as i64, hi as i64);
    match v {
        None => Ok(default),
        Some(x) if (lo..=hi).contains(&x) => Ok(x as usize),
        Some(x) => Err(cx.err(
            key,
            format!("expected a whole number from {lo} to {hi}, found {x}"),
        )),
    }
}

/// `table` is the file as parsed once by `parse_case`: `[[rotors]]` makes it a rotorcraft.
pub(super) fn parse_rotor(cx: &Ctx, text: &str, table: &toml::Table) -> Result<Case, CaseError> {
    if table.contains_key("rotors") {
        return parse_rotorcraft(cx, text, table);
    }
    let t: RotorCaseToml = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    let baseline = match t.defaults.as_deref() {
        None => false,
        Some("paper-baseline") => true,
        Some(other) => {
            return Err(cx.err(
                "defaults",
                format!("expected \"paper-baseline\", found \"{other}\""),
            ))
        }
    };
    if !baseline {
        for (section, present) in [
            ("rotor", t.rotor.is_some()),
            ("flight", t.flight.is_some()),
            ("blade", t.blade.is_some()),
        ] {
            if !present {
                return Err(cx.err(
                    section,
                    format!(
                        "section [{section}] is missing; give it, or write defaults = \
                         \"paper-baseline\" at the top to take the paper's baseline for every \
                         missing section (M = 430, minutes of run time)"
                    ),
                ));
            }
        }
    }
    let mut p = RotorParams::default();
    read_rotor_parts(cx, t.rotor, t.blade, t.elastic, &mut p)?;
    if let Some(f) = t.flight {
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut p.advance_ratio, f.advance_ratio);
        set(&mut p.weight_coefficient, f.weight_coefficient);
        set(&mut p.flat_plate_area, f.flat_plate_area);
    }
    read_support(
        cx,
        t.trim.as_ref(),
        t.controls,
        t.body,
        t.blade_override,
        &mut p,
    )?;
    if let Some(tr) = t.trim {
        p.trim_form = choice(
            cx,
            "trim.form",
            &tr.form,
            &[
                ("exact", TrimForm::Exact),
                ("small-angle", TrimForm::SmallAngle),
            ],
            p.trim_form,
        )?;
    }
    let q = p.blades;
    Ok(Case {
        name: cx.name(t.name, "rotor")?,
        integration: cx.integration(t.integration, q, super::CaseKind::Rotor)?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Rotor(Rotor::try_new(p).map_err(|e| cx.param(e))?),
    })
}

/// `[rotor]`, `[blade]` and `[elastic]` (a rotor's own sections; a rotorcraft's
/// `[rotors.rotor]`, ... under `cx`'s prefix) onto `p`.
fn read_rotor_parts(
    cx: &Ctx,
    rotor: Option<RotorToml>,
    blade: Option<BladeToml>,
    elastic_section: Option<ElasticToml>,
    p: &mut RotorParams,
) -> Result<(), CaseError> {
    let r = rotor.unwrap_or(RotorToml {
        blades: None,
        elements: None,
        stations: None,
        blade_model: None,
        aerodynamics: None,
        inflow: None,
        wake_harmonics: None,
        mean_inflow: None,
        frozen_inflow: None,
        kinematics: None,
        hinge_offset: None,
    });
    read_rotor_section(cx, r, p)?;
    let elastic = p.blade_model == BladeModel::Elastic;
    if let Some(b) = &blade {
        for (key, v) in [
            ("blade.flap_frequency", b.flap_frequency),
            ("blade.lag_frequency", b.lag_frequency),
        ] {
            if elastic && v.is_some() {
                return Err(cx.err(
                    key,
                    "does not apply to blade_model = \"elastic\": its frequencies follow from \
                     the [elastic] stiffnesses (`floquet info` prints them)",
                ));
            }
        }
    }
    match elastic_section {
        Some(_) if !elastic => {
            return Err(cx.err(
                "elastic",
                "the [elastic] section needs rotor.blade_model = \"elastic\"",
            ))
        }
        Some(el) => read_elastic_section(cx, el, &mut p.elastic)?,
        None => {}
    }
    if let Some(b) = &blade {
        if b.lag_damping.is_some() && p.blade_model == BladeModel::Flap {
            return Err(cx.err(
                "blade.lag_damping",
                "needs rotor.blade_model = \"flap-lag\" (the flap blade does not lag)",
            ));
        }
    }
    if let Some(b) = blade {
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut p.flap_damping, b.flap_damping);
        set(&mut p.lag_damping, b.lag_damping);
        set(&mut p.lock_number, b.lock_number);
        set(&mut p.flap_frequency, b.flap_frequency);
        set(&mut p.lag_frequency, b.lag_frequency);
        set(&mut p.solidity, b.solidity);
        set(&mut p.lift_slope, b.lift_slope);
        set(&mut p.profile_drag, b.profile_drag);
        set(&mut p.twist, b.twist);
    }
    Ok(())
}

/// `[rotor]`: the blade count, stations, blade model, aerodynamics, inflow and its
/// options, kinematics and hinge offset, each checked against the others it goes with.
fn read_rotor_section(cx: &Ctx, r: RotorToml, p: &mut RotorParams) -> Result<(), CaseError> {
    p.blades = whole(cx, "rotor.blades", r.blades, RotorParams::BLADES, p.blades)?;
    p.elements = whole(
        cx,
        "rotor.elements",
        r.elements,
        RotorParams::ELEMENTS,
        p.elements,
    )?;
    p.stations = choice(
        cx,
        "rotor.stations",
        &r.stations,
        &[("gauss", Stations::Gauss), ("midpoint", Stations::Midpoint)],
        p.stations,
    )?;
    p.blade_model = choice(
        cx,
        "rotor.blade_model",
        &r.blade_model,
        &BladeModel::ALL
            .iter()
            .map(|&m| (m.name(), m))
            .collect::<Vec<_>>(),
        p.blade_model,
    )?;
    p.aerodynamics = choice(
        cx,
        "rotor.aerodynamics",
        &r.aerodynamics,
        &Aerodynamics::ALL
            .iter()
            .map(|&m| (m.name(), m))
            .collect::<Vec<_>>(),
        p.aerodynamics,
    )?;
    p.inflow = choice(
        cx,
        "rotor.inflow",
        &r.inflow,
        &Inflow::ALL
            .iter()
            .map(|&m| (m.name(), m))
            .collect::<Vec<_>>(),
        p.inflow,
    )?;
    if r.wake_harmonics.is_some() && p.inflow != Inflow::PetersHe {
        return Err(cx.err(
            "rotor.wake_harmonics",
            "only goes with inflow = \"peters-he\"",
        ));
    }
    p.wake_harmonics = whole(
        cx,
        "rotor.wake_harmonics",
        r.wake_harmonics,
        RotorParams::WAKE_HARMONICS,
        p.wake_harmonics,
    )?;
    if r.mean_inflow.is_some() && p.inflow != Inflow::PetersHe {
        return Err(cx.err("rotor.mean_inflow", "only goes with inflow = \"peters-he\""));
    }
    p.mean_inflow = choice(
        cx,
        "rotor.mean_inflow",
        &r.mean_inflow,
        &[
            ("sqrt3", MeanInflow::Sqrt3),
            ("momentum", MeanInflow::Momentum),
        ],
        p.mean_inflow,
    )?;
    if let Some(v) = r.frozen_inflow {
        if p.inflow != Inflow::Frozen {
            return Err(cx.err("rotor.frozen_inflow", "only goes with inflow = \"frozen\""));
        }
        p.frozen_inflow = Some(v);
    }
    let classical = p.aerodynamics == Aerodynamics::Classical;
    let elastic = p.blade_model == BladeModel::Elastic;
    if elastic && r.kinematics.is_some() {
        return Err(cx.err(
            "rotor.kinematics",
            "does not apply to blade_model = \"elastic\" (the elastic blade's kinematics are \
             its own second-order ones)",
        ));
    }
    p.kinematics = choice(
        cx,
        "rotor.kinematics",
        &r.kinematics,
        &[
            ("exact", Kinematics::Exact),
            ("small-angle", Kinematics::SmallAngle),
        ],
        if classical {
            Kinematics::SmallAngle
        } else {
            Kinematics::Exact
        },
    )?;
    if let Some(v) = r.hinge_offset {
        p.hinge_offset = v;
    }
    Ok(())
}

/// `[elastic]`: the Galerkin mode counts and the beam's properties.
fn read_elastic_section(cx: &Ctx, el: ElasticToml, d: &mut ElasticParams) -> Result<(), CaseError> {
    d.flap_modes = whole(
        cx,
        "elastic.flap_modes",
        el.flap_modes,
        ElasticParams::FLAP_MODES,
        d.flap_modes,
    )?;
    d.lag_modes = whole(
        cx,
        "elastic.lag_modes",
        el.lag_modes,
        ElasticParams::LAG_MODES,
        d.lag_modes,
    )?;
    d.torsion_modes = whole(
        cx,
        "elastic.torsion_modes",
        el.torsion_modes,
        ElasticParams::TORSION_MODES,
        d.torsion_modes,
    )?;
    let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
    set(&mut d.flap_stiffness, el.flap_stiffness);
    set(&mut d.lag_stiffness, el.lag_stiffness);
    set(&mut d.torsion_stiffness, el.torsion_stiffness);
    set(&mut d.mass_radius_of_gyration, el.mass_radius_of_gyration);
    set(&mut d.structural_coupling, el.structural_coupling);
    set(&mut d.precone, el.precone);
    set(&mut d.modal_damping, el.modal_damping);
    Ok(())
}

/// `[trim] mode` with `[controls]`, `[body]` and `[[blade_override]]` (docs/rotor-body.md
/// §6): the parts of the case the moving support brought.
fn read_support(
    cx: &Ctx,
    trim: Option<&TrimToml>,
    controls: Option<ControlsToml>,
    body: Option<BodyToml>,
    overrides: Option<Vec<BladeOverrideToml>>,
    p: &mut RotorParams,
) -> Result<(), CaseError> {
    let fixed = choice(
        cx,
        "trim.mode",
        &trim.and_then(|t| t.mode.clone()),
        &[("propulsive", false), ("none", true)],
        false,
    )?;
    match (fixed, controls) {
        (false, Some(_)) => {
            return Err(cx.err(
                "controls",
                "fixed [controls] go with [trim] mode = \"none\" (a propulsive trim finds them)",
            ))
        }
        (false, None) => {}
        (true, c) => {
            let c = c.unwrap_or(ControlsToml {
                collective: None,
                lateral_cyclic: None,
                longitudinal_cyclic: None,
                shaft_tilt: None,
            });
            let v = [
                c.collective,
                c.lateral_cyclic,
                c.longitudinal_cyclic,
                c.shaft_tilt,
            ];
            debug_assert_eq!(CONTROL_NAMES.len(), v.len());
            p.trim_mode = TrimMode::Fixed(v.map(|x| x.unwrap_or(0.0)));
        }
    }
    if let Some(b) = body {
        p.body = Some(BodyParams {
            height: b.height.unwrap_or(0.0),
            dofs: read_body(cx, b)?,
        });
    }
    read_overrides(cx, overrides, p)
}

/// `[body]`'s degrees of freedom (x, y, roll, pitch; each its size, frequency, damping).
fn read_body(cx: &Ctx, b: BodyToml) -> Result<Vec<BodyDof>, CaseError> {
    let mut dofs = Vec::new();
    for (axis, s) in [
        (BodyAxis::X, b.x),
        (BodyAxis::Y, b.y),
        (BodyAxis::Roll, b.roll),
        (BodyAxis::Pitch, b.pitch),
    ] {
        let Some(s) = s else { continue };
        let name = axis.name();
        let (size, wrong, given, other) = if axis.rotation() {
            ("inertia", "mass", s.inertia, s.mass)
        } else {
            ("mass", "inertia", s.mass, s.inertia)
        };
        if other.is_some() {
            return Err(cx.err(
                format!("body.{name}.{wrong}"),
                format!("body.{name} takes `{size}`, not `{wrong}`"),
            ));
        }
        let need = |key: &str, v: Option<f64>| {
            v.ok_or_else(|| {
                cx.err(
                    format!("body.{name}.{key}"),
                    "is missing (each support degree of freedom needs its size and \
                     frequency)",
                )
            })
        };
        dofs.push(BodyDof {
            axis,
            mass: need(size, given)?,
            frequency: need("frequency", s.frequency)?,
            damping: s.damping.unwrap_or(0.0),
        });
    }
    if dofs.is_empty() {
        return Err(cx.err(
            "body",
            "has no degree of freedom: give x, y, roll or pitch (or leave [body] out for a \
             fixed hub)",
        ));
    }
    Ok(dofs)
}

/// `[[blade_override]]`: dissimilar blades.
fn read_overrides(
    cx: &Ctx,
    overrides: Option<Vec<BladeOverrideToml>>,
    p: &mut RotorParams,
) -> Result<(), CaseError> {
    for o in overrides.unwrap_or_default() {
        let index = whole(
            cx,
            "blade_override.index",
            Some(o.index.ok_or_else(|| {
                cx.err(
                    "blade_override.index",
                    "is missing (which blade, 1 to rotor.blades)",
                )
            })?),
            (1, p.blades),
            1,
        )?;
        p.blade_overrides.push(BladeOverride {
            index,
            flap_damping: o.flap_damping,
            lag_damping: o.lag_damping,
            flap_frequency: o.flap_frequency,
            lag_frequency: o.lag_frequency,
        });
    }
    Ok(())
}

// ---- several rotors (docs/rotorcraft.md) -------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorcraftToml {
    #[allow(dead_code)]
    kind: String,
    name: Option<String>,
    rotors: Vec<RotorEntryToml>,
    flight: Option<VehicleFlightToml>,
    body: Option<BodyToml>,
    interference: Option<Vec<Vec<f64>>>,
    trim: Option<TrimToml>,
    integration: Option<IntegrationToml>,
    newton: Option<NewtonToml>,
}

/// `[flight]` of a rotorcraft: the vehicle's.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleFlightToml {
    advance_ratio: Option<f64>,
    weight_coefficient: Option<f64>,
    flat_plate_area: Option<f64>,
}

/// `[rotors.flight]`: the rotor's share, in its own units.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorFlightToml {
    advance_ratio: Option<f64>,
    weight_coefficient: Option<f64>,
    thrust_coefficient: Option<f64>,
    flat_plate_area: Option<f64>,
}

/// One `[[rotors]]` entry.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RotorEntryToml {
    name: Option<String>,
    speed: Option<toml::Value>,
    position: Option<Vec<f64>>,
    shaft: Option<Vec<f64>>,
    radius: Option<f64>,
    mass: Option<f64>,
    trim: Option<String>,
    rotor: Option<RotorToml>,
    blade: Option<BladeToml>,
    elastic: Option<ElasticToml>,
    blade_override: Option<Vec<BladeOverrideToml>>,
    flight: Option<RotorFlightToml>,
    controls: Option<ControlsToml>,
}

/// A three-vector key.
fn vector3(
    cx: &Ctx,
    key: &str,
    v: Option<Vec<f64>>,
    default: [f64; 3],
) -> Result<[f64; 3], CaseError> {
    match v {
        None => Ok(default),
        Some(v) if v.len() == 3 => Ok([v[0], v[1], v[2]]),
        Some(v) => Err(cx.err(
            key,
            format!(
                "expected 3 numbers [X, Y, Z] (body axes), found {}",
                v.len()
            ),
        )),
    }
}

fn parse_rotorcraft(cx: &Ctx, text: &str, table: &toml::Table) -> Result<Case, CaseError> {
    for single in [
        "rotor",
        "blade",
        "elastic",
        "controls",
        "blade_override",
        "defaults",
    ] {
        if table.contains_key(single) {
            return Err(cx.err(
                single,
                "with [[rotors]] each rotor's sections are its own ([rotors.rotor], \
                 [rotors.blade], [rotors.elastic], [rotors.controls], [[rotors.blade_override]]); \
                 a top-level one is not read",
            ));
        }
    }
    for section in ["flight", "body", "trim"] {
        if let Some(toml::Value::Table(t)) = table.get(section) {
            if t.contains_key("interference") {
                return Err(cx.err(
                    format!("{section}.interference"),
                    "`interference` is a top-level key: write it before the first [section] \
                     (TOML puts a key after [section] into that section)",
                ));
            }
        }
    }
    let t: RotorcraftToml = toml::from_str(text).map_err(|e| cx.toml_err(e))?;
    let mut trim_form = TrimForm::Exact;
    if let Some(tr) = &t.trim {
        if tr.mode.is_some() {
            return Err(cx.err(
                "trim.mode",
                "with [[rotors]] each rotor says how it trims: `trim = \"propulsive\" | \
                 \"thrust\" | \"none\"` in its [[rotors]] entry",
            ));
        }
        trim_form = choice(
            cx,
            "trim.form",
            &tr.form,
            &[
                ("exact", TrimForm::Exact),
                ("small-angle", TrimForm::SmallAngle),
            ],
            trim_form,
        )?;
    }
    let mut advance_ratio = 0.0;
    if let Some(f) = t.flight {
        for (key, v) in [
            ("flight.weight_coefficient", f.weight_coefficient.is_some()),
            ("flight.flat_plate_area", f.flat_plate_area.is_some()),
        ] {
            if v {
                return Err(cx.err(
                    key,
                    "with [[rotors]] each rotor carries its share in its [rotors.flight]",
                ));
            }
        }
        advance_ratio = f.advance_ratio.unwrap_or(0.0);
    }
    let mut rotors = Vec::with_capacity(t.rotors.len());
    for (i, e) in t.rotors.into_iter().enumerate() {
        let rx = cx.within(format!("rotors[{}].", i + 1));
        for (section, present) in [("rotor", e.rotor.is_some()), ("blade", e.blade.is_some())] {
            if !present {
                return Err(rx.err(
                    section,
                    format!("section [rotors.{section}] is missing (every rotor gives its own)"),
                ));
            }
        }
        let name = match e.name {
            None => format!("rotor{}", i + 1),
            Some(n) => {
                let ok = !n.is_empty()
                    && n.len() <= 32
                    && n.chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                if !ok {
                    return Err(rx.err(
                        "name",
                        format!(
                            "expected 1 to 32 letters, digits, '_' or '-' (it prefixes the \
                             rotor's control names), found \"{n}\""
                        ),
                    ));
                }
                if rotors.iter().any(|r: &RotorPlacement| r.name == n) {
                    return Err(rx.err("name", format!("\"{n}\" names two rotors")));
                }
                n
            }
        };
        let speed = match e.speed {
            None => Ratio::int(1),
            Some(toml::Value::Integer(n)) => Ratio::int(n),
            Some(toml::Value::String(s)) => Ratio::parse(&s).ok_or_else(|| {
                rx.err(
                    "speed",
                    format!("expected a whole number or \"p/q\", found \"{s}\""),
                )
            })?,
            Some(v) => {
                return Err(rx.err(
                    "speed",
                    format!(
                        "expected a whole number or \"p/q\" (a rational speed), found {}",
                        v.type_str()
                    ),
                ))
            }
        };
        let mut p = RotorParams::default();
        read_rotor_parts(&rx, e.rotor, e.blade, e.elastic, &mut p)?;
        read_overrides(&rx, e.blade_override, &mut p)?;
        p.trim_form = trim_form;
        let f = e.flight.unwrap_or(RotorFlightToml {
            advance_ratio: None,
            weight_coefficient: None,
            thrust_coefficient: None,
            flat_plate_area: None,
        });
        if f.advance_ratio.is_some() {
            return Err(rx.err(
                "flight.advance_ratio",
                "is the vehicle's: give it in the top-level [flight]; each rotor sees it in \
                 its own frame and units",
            ));
        }
        let mode = choice(
            &rx,
            "trim",
            &e.trim,
            &[("propulsive", 0), ("thrust", 1), ("none", 2)],
            0,
        )?;
        let controls = e.controls.map(|c| {
            [
                c.collective,
                c.lateral_cyclic,
                c.longitudinal_cyclic,
                c.shaft_tilt,
            ]
        });
        let given = |k: usize| controls.and_then(|c| c[k]);
        let fixed = [0, 1, 2, 3].map(|k| given(k).unwrap_or(0.0));
        let mut start = None;
        if mode == 1 {
            for (key, given) in [
                ("flight.weight_coefficient", f.weight_coefficient.is_some()),
                ("flight.flat_plate_area", f.flat_plate_area.is_some()),
            ] {
                if given {
                    return Err(rx.err(
                        key,
                        "trim = \"thrust\" trims the collective to flight.thrust_coefficient \
                         (weight and drag shares go with trim = \"propulsive\")",
                    ));
                }
            }
            let target = f.thrust_coefficient.ok_or_else(|| {
                rx.err(
                    "flight.thrust_coefficient",
                    "is missing (trim = \"thrust\" trims the collective to it)",
                )
            })?;
            let mut fixed = fixed;
            fixed[0] = given(0).unwrap_or(8f64.to_radians());
            p.trim_mode = TrimMode::Thrust { target, fixed };
            // The thrust a momentum-theory inflow (frozen, and the start) is formed from.
            p.weight_coefficient = target;
        } else {
            if f.thrust_coefficient.is_some() {
                return Err(rx.err("flight.thrust_coefficient", "goes with trim = \"thrust\""));
            }
            let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
            set(&mut p.weight_coefficient, f.weight_coefficient);
            set(&mut p.flat_plate_area, f.flat_plate_area);
            if mode == 2 {
                p.trim_mode = TrimMode::Fixed(fixed);
            } else if controls.is_some() {
                // Missing ones from the rotor's own start (8°, 2°, −4°, 6° or 0 in hover).
                let tilt = if advance_ratio > 0.0 { 6.0 } else { 0.0 };
                let own = [8.0f64, 2.0, -4.0, tilt].map(f64::to_radians);
                let fixed = [0, 1, 2, 3].map(|k| given(k).unwrap_or(own[k]));
                crate::rotor::check_controls(fixed).map_err(|e| rx.param(e))?;
                start = Some(fixed);
            }
        }
        rotors.push(RotorPlacement {
            name,
            speed,
            position: vector3(&rx, "position", e.position, [0.0; 3])?,
            shaft: vector3(&rx, "shaft", e.shaft, [0.0, 0.0, 1.0])?,
            radius: e.radius.unwrap_or(1.0),
            mass: e.mass.unwrap_or(1.0),
            start,
            rotor: p,
        });
    }
    let body = match t.body {
        None => Vec::new(),
        Some(b) => {
            if b.height.is_some() {
                return Err(cx.err(
                    "body.height",
                    "with [[rotors]] each rotor's `position` says where its hub is relative \
                     to the pivot",
                ));
            }
            read_body(cx, b)?
        }
    };
    let craft = Rotorcraft::try_new(RotorcraftParams {
        rotors,
        advance_ratio,
        body,
        interference: t.interference,
    })
    .map_err(|e| cx.param(e))?;
    let multiple = craft.symmetry().step_multiple();
    Ok(Case {
        name: cx.name(t.name, "rotorcraft")?,
        integration: cx.integration(t.integration, multiple, super::CaseKind::Rotor)?,
        newton: cx.newton(t.newton)?,
        system: CaseSystem::Rotorcraft(craft),
    })
}
