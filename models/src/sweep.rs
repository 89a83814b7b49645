//! A parameter sweep of a case: every point's case text is the base text with the swept
//! key set ([`with_key`]); each point is trimmed from the previous trims (secant
//! extrapolation, `floquet_shared::sweep::extrapolate`), its modes are taken
//! (`point_modes`) and tracked from point to point (`Tracker`). [`run_sweep`] is the
//! point loop; where the columns are integrated is the caller's ([`FarmSource`]), and so
//! are the command line, the progress display and the outputs (`floquet sweep`).

use crate::case::Case;
use crate::with_system;
use floquet_shared::analysis::{analyze, AnalysisError, AnalysisOptions};
use floquet_shared::diagnosis::diagnose;
use floquet_shared::farm::{Farm, FarmError};
use floquet_shared::integrate::IntegrationConfig;
use floquet_shared::shooting::{
    IterationRecord, ShootingError, ShootingSetup, Theory, TrimSolution,
};
use floquet_shared::sweep::{extrapolate, point_modes, PointMode, Track, Tracked, Tracker};
use floquet_shared::system::PeriodicSystem;
use std::ops::ControlFlow;

/// A value a swept key takes, whole or not (a whole-number key takes whole values only).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyValue {
    Int(i64),
    Float(f64),
}

impl KeyValue {
    pub fn as_f64(self) -> f64 {
        match self {
            KeyValue::Int(i) => i as f64,
            KeyValue::Float(f) => f,
        }
    }

    fn toml(self) -> toml::Value {
        match self {
            KeyValue::Int(i) => toml::Value::Integer(i),
            KeyValue::Float(f) => toml::Value::Float(f),
        }
    }
}

/// The case text with the dotted `key` set to `v` (sections created when the file omits
/// them); the message says why not (not a section, not a numeric key, not whole).
pub fn with_key(text: &str, key: &str, v: KeyValue) -> Result<String, String> {
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = &mut doc;
    for p in &parts[..parts.len() - 1] {
        // `rotors[2]`: entry 2 (from 1, as error messages number them) of an array of
        // tables such as a rotorcraft's [[rotors]].
        if let Some((name, index)) = p.strip_suffix(']').and_then(|q| q.split_once('[')) {
            let n: usize = index
                .parse()
                .map_err(|_| format!("{p}: expected {name}[N] with N a whole number from 1"))?;
            let entries = match t.get_mut(name) {
                Some(toml::Value::Array(a)) => a,
                _ => return Err(format!("{name} is not an array of sections ([[{name}]])")),
            };
            let count = entries.len();
            t = match n.checked_sub(1).and_then(|i| entries.get_mut(i)) {
                Some(toml::Value::Table(tt)) => tt,
                _ => {
                    return Err(format!(
                        "{p}: the case has {count} [[{name}]] entries, from 1"
                    ))
                }
            };
            continue;
        }
        let entry = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(tt) => tt,
            _ => return Err(format!("{p} is not a section")),
        };
    }
    let last = parts[parts.len() - 1];
    if let Some(old) = t.get(last) {
        if !matches!(old, toml::Value::Integer(_) | toml::Value::Float(_)) {
            return Err(format!("{key} is not a numeric key (it holds {old})"));
        }
    }
    // A float key given a whole number stays a float where the file had one; a whole-number
    // key takes whole values only.
    let val = match (t.get(last), v) {
        (Some(toml::Value::Float(_)), KeyValue::Int(i)) => toml::Value::Float(i as f64),
        (Some(toml::Value::Integer(_)), KeyValue::Float(f))
            if f.fract() == 0.0 && f.abs() < 1e15 =>
        {
            toml::Value::Integer(f as i64)
        }
        (Some(toml::Value::Integer(_)), KeyValue::Float(f)) => {
            return Err(format!("{key} takes whole numbers, found {f}"))
        }
        _ => v.toml(),
    };
    t.insert(last.to_string(), val);
    toml::to_string(&doc).map_err(|e| e.to_string())
}

/// One point of a sweep: the swept value, its case, and the case's text (what a farm's
/// workers rebuild the system from).
pub struct SweepPoint {
    pub value: f64,
    pub case: Case,
    pub text: String,
}

/// One point's result. A point that did not trim, or trimmed without modes, carries its
/// last iterate and why (`error`); it takes no part in the tracking.
pub struct PointResult {
    pub value: f64,
    pub converged: bool,
    pub iterations: usize,
    /// The trim's unknowns s = [x(0); c] (the next points' secant start).
    pub s: Vec<f64>,
    pub controls: Vec<(String, f64)>,
    pub outputs: Vec<(String, f64)>,
    pub names: Vec<String>,
    pub modes: Vec<PointMode>,
    pub error: Option<String>,
}

/// Where a point's columns are integrated: a farm for its system, made per point (a
/// point's system is a new one).
pub trait FarmSource {
    fn farm<'s, S: PeriodicSystem>(
        &mut self,
        text: &str,
        sys: &'s S,
        integration: &IntegrationConfig,
    ) -> Result<Box<dyn Farm + 's>, FarmError>;
}

/// Why a point ended the sweep (the points before it are results).
#[derive(Debug)]
pub enum PointError {
    /// No farm for the point.
    Farm(FarmError),
    /// The analysis failed in a way no later point can recover from (a farm's failure
    /// during the run, a setup error).
    Analysis(AnalysisError),
}

/// Why a sweep stopped before its last point.
#[derive(Debug)]
pub enum SweepStop {
    Failed {
        value: f64,
        error: PointError,
    },
    /// `interrupted()` said so; the point in progress is not a result.
    Interrupted {
        value: f64,
    },
}

/// A sweep's results: every finished point with its tracked modes, the tracks, and why it
/// stopped early (None: every point ran).
pub struct SweepRun {
    pub results: Vec<(PointResult, Vec<Tracked>)>,
    pub tracks: Vec<Track>,
    pub stopped: Option<SweepStop>,
}

/// Runs the points in order: each trimmed from a secant extrapolation of the previous
/// converged trims of the same order, its modes tracked. `interrupted` is asked at every
/// Newton iteration and after each point; `on_point` sees each point before it runs, with
/// the number of points finished so far (a progress display).
pub fn run_sweep<F: FarmSource>(
    points: &[SweepPoint],
    theory: Theory,
    farms: &mut F,
    interrupted: &dyn Fn() -> bool,
    on_point: &mut dyn FnMut(&SweepPoint, usize),
) -> SweepRun {
    let mut history: Vec<(f64, Vec<f64>)> = Vec::new();
    let mut tracker = Tracker::new();
    let mut results: Vec<(PointResult, Vec<Tracked>)> = Vec::new();
    let mut stopped = None;
    for point in points {
        on_point(point, results.len());
        let (value, case) = (point.value, &point.case);
        let setup = ShootingSetup {
            theory,
            integration: case.integration,
            newton: case.newton,
        };
        let m = case.states() + case.controls();
        let same: Vec<(f64, Vec<f64>)> = history
            .iter()
            .filter(|(_, s)| s.len() == m)
            .cloned()
            .collect();
        let start = extrapolate(&same[same.len().saturating_sub(2)..], value);
        let r = with_system!(case, sys => {
            run_point(sys, &point.text, &setup, farms, start, value, interrupted)
        });
        let r = match r {
            Ok(r) => r,
            Err(error) => {
                stopped = Some(SweepStop::Failed { value, error });
                break;
            }
        };
        if interrupted() {
            stopped = Some(SweepStop::Interrupted { value });
            break;
        }
        let tracked = if r.converged && r.error.is_none() {
            history.push((value, r.s.clone()));
            tracker.push(value, &r.names, &r.modes)
        } else {
            Vec::new()
        };
        results.push((r, tracked));
    }
    SweepRun {
        results,
        tracks: tracker.tracks(),
        stopped,
    }
}

/// One point: trim and modes, or its last iterate and why it has none.
fn run_point<S: PeriodicSystem, F: FarmSource>(
    sys: &S,
    text: &str,
    setup: &ShootingSetup,
    farms: &mut F,
    start: Option<Vec<f64>>,
    value: f64,
    interrupted: &dyn Fn() -> bool,
) -> Result<PointResult, PointError> {
    let mut f = farms
        .farm(text, sys, &setup.integration)
        .map_err(PointError::Farm)?;
    let n = sys.states();
    let options = AnalysisOptions {
        setup: *setup,
        start: start.map(|s| (s[..n].to_vec(), s[n..].to_vec())),
        ..Default::default()
    };
    let names = sys.state_names();
    let pair = |names: Vec<String>, v: &[f64]| names.into_iter().zip(v.iter().copied()).collect();
    let base = |trim: &TrimSolution, converged, error| PointResult {
        value,
        converged,
        iterations: trim.history.len(),
        s: trim.s.clone(),
        controls: pair(sys.control_names(), trim.controls()),
        outputs: pair(sys.trim_integrand_names(), &trim.trim_outputs),
        names: names.clone(),
        modes: Vec::new(),
        error,
    };
    let mut stop_on_signal = |_: &IterationRecord| {
        if interrupted() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    };
    match analyze(sys, f.as_mut(), &options, &mut stop_on_signal) {
        Ok(an) => {
            let mut r = base(&an.trim, true, None);
            (r.names, r.modes) = point_modes(sys, &an);
            Ok(r)
        }
        Err(AnalysisError::Shooting(ShootingError::NotConverged { reason, solution })) => {
            let d = diagnose(sys, &solution, &reason);
            let msg = format!("{reason}; {}", d.summary().replace('\n', " "));
            Ok(base(&solution, false, Some(msg)))
        }
        Err(AnalysisError::Stability { error, trim }) => Ok(base(
            &trim,
            true,
            Some(format!("trimmed, but no modes: {error}")),
        )),
        Err(AnalysisError::Shooting(ShootingError::Farm(FarmError::NonFinite(c)))) => {
            Ok(PointResult {
                value,
                converged: false,
                iterations: 0,
                s: Vec::new(),
                controls: Vec::new(),
                outputs: Vec::new(),
                names,
                modes: Vec::new(),
                error: Some(format!("the integration became non-finite: {c}")),
            })
        }
        Err(e) => Err(PointError::Analysis(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A float key given a whole number stays a float, a whole-number key takes a whole
    /// float as an integer and refuses a fraction, a missing section is created, and a
    /// non-numeric key or a value under a non-section is refused.
    #[test]
    fn with_key_keeps_the_files_types() {
        let text = "kind = \"rotor\"\n[rotor]\nblades = 3\ninflow = \"frozen\"\n[flight]\nadvance_ratio = 0.1\n";
        let t = with_key(text, "flight.advance_ratio", KeyValue::Int(0)).unwrap();
        let doc: toml::Table = toml::from_str(&t).unwrap();
        assert_eq!(doc["flight"]["advance_ratio"], toml::Value::Float(0.0));
        let t = with_key(text, "rotor.blades", KeyValue::Float(4.0)).unwrap();
        let doc: toml::Table = toml::from_str(&t).unwrap();
        assert_eq!(doc["rotor"]["blades"], toml::Value::Integer(4));
        let e = with_key(text, "rotor.blades", KeyValue::Float(4.5)).unwrap_err();
        assert_eq!(e, "rotor.blades takes whole numbers, found 4.5");
        let t = with_key(text, "blade.lock_number", KeyValue::Float(6.0)).unwrap();
        let doc: toml::Table = toml::from_str(&t).unwrap();
        assert_eq!(doc["blade"]["lock_number"], toml::Value::Float(6.0));
        let e = with_key(text, "rotor.inflow", KeyValue::Float(1.0)).unwrap_err();
        assert!(e.starts_with("rotor.inflow is not a numeric key"), "{e}");
        let e = with_key(text, "kind.x", KeyValue::Float(1.0)).unwrap_err();
        assert_eq!(e, "kind is not a section");
    }

    /// `rotors[2].blade.lock_number` sets the second [[rotors]] entry's key and no other;
    /// an index outside the entries, or a name that holds no array, is refused.
    #[test]
    fn with_key_reaches_one_rotor_of_a_rotorcraft() {
        let text = "kind = \"rotor\"\n[[rotors]]\n[rotors.blade]\nlock_number = 5.0\n[[rotors]]\n[rotors.blade]\nlock_number = 5.0\n";
        let t = with_key(text, "rotors[2].blade.lock_number", KeyValue::Float(7.0)).unwrap();
        let doc: toml::Table = toml::from_str(&t).unwrap();
        let rotors = doc["rotors"].as_array().unwrap();
        assert_eq!(rotors[0]["blade"]["lock_number"], toml::Value::Float(5.0));
        assert_eq!(rotors[1]["blade"]["lock_number"], toml::Value::Float(7.0));
        let e = with_key(text, "rotors[3].blade.lock_number", KeyValue::Float(7.0)).unwrap_err();
        assert_eq!(e, "rotors[3]: the case has 2 [[rotors]] entries, from 1");
        let e = with_key(text, "rotors[0].blade.lock_number", KeyValue::Float(7.0)).unwrap_err();
        assert!(e.starts_with("rotors[0]"), "{e}");
        let e = with_key(text, "kind[1].x", KeyValue::Float(1.0)).unwrap_err();
        assert_eq!(e, "kind is not an array of sections ([[kind]])");
    }
}
