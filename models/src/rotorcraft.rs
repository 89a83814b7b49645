//! Several rotors of the rotor model on one aircraft (docs/rotorcraft.md): each rotor a
//! complete [`Rotor`] computed in its own frame and units, the rotors coupled through a
//! shared body (x, y, roll, pitch) and, optionally, through their mean inflow.
//!
//! - **Frames** (§1): rotor r's hub axes are C_r = [a_r, sgn(s_r) b_r, n_r] in body axes
//!   (a_r body +X projected on its disk, b_r = n_r × a_r): a clockwise rotor is computed as a
//!   counterclockwise one in a mirrored frame. Polar vectors turn with C_r, axial ones
//!   (rates, moments) with sgn(s_r) C_r.
//! - **Units** (§2): rotor r's states, time and loads are its own (radius ρ_r R, speed
//!   σ_r Ω = |s_r| Ω, blade mass κ_r m_b): its block of rates is σ_r f_r(x_r, σ_r ψ), hub
//!   velocities enter divided by σ_r ρ_r, rates by σ_r, accelerations by σ_r² ρ_r and σ_r²;
//!   its forces leave times κ_r ρ_r σ_r², its moments times κ_r ρ_r² σ_r².
//! - **Body** (§3): the hub of rotor r at p_r moves with v_P + ω × p_r; the body's equations
//!   take the sum of every rotor's instantaneous hub loads about the pivot,
//!   M_P = Σ (M_r + p_r × F_r), and are solved with every rotor's blades (the slopes of
//!   docs/rotor-body.md §5, per rotor in its own frame).
//! - **Interference** (§4): rotor i's induced inflow gains Σ_j K_ij λ₀_j, in reference units.
//! - **State layout**: every rotor's blades (rotor-major), then every rotor's wake states,
//!   then the body's: the layout of [`BladeShift::rotors`], whose T_c, ΔT, k_r and K the
//!   fast theory uses (each rotor at |s_r| in its own frame, so its blades move on by
//!   +k_r places over ΔT whatever its sense).

use crate::rotor::body::{
    add, cross, cross_c, dot, generalized, scale_c, solve_dofs, BodyAxis, BodyDof, HubMotion,
    HUB_COMPONENTS, MAX_BODY,
};
use crate::rotor::{column_mut, Rotor, RotorParams, RotorWorkspace, TrimMode};
use crate::{check, ParamError};
use faer::{Mat, MatMut, MatRef};
use floquet_shared::columns::CHUNK_WIDTH;
use floquet_shared::dual::{Dual, Real};
use floquet_shared::permutation::{BladeShift, Ratio};
use floquet_shared::system::PeriodicSystem;

/// Most rotors on one aircraft.
pub const MAX_ROTORS: usize = 8;

/// A number with the directional derivatives of one tangent chunk.
type Lanes = Dual<CHUNK_WIDTH>;

/// One rotor of a rotorcraft: where it is, how it turns, and its own model.
#[derive(Clone, Debug, PartialEq)]
pub struct RotorPlacement {
    /// The rotor's name (control and equation names: `upper.collective`).
    pub name: String,
    /// s_r: signed, relative to the reference speed Ω (negative: clockwise about `shaft`).
    pub speed: Ratio,
    /// The hub centre relative to the body pivot, body axes, per reference radius R.
    pub position: [f64; 3],
    /// The shaft: a unit vector in body axes.
    pub shaft: [f64; 3],
    /// R_r / R.
    pub radius: f64,
    /// One blade's mass over one blade of rotor 1.
    pub mass: f64,
    /// The start of a propulsive trim's four controls (rad), or None for the rotor's own.
    pub start: Option<[f64; 4]>,
    /// The rotor in its own units; its `advance_ratio` and `axial_inflow` are set from the
    /// vehicle's (`RotorcraftParams::advance_ratio`) and its `body` must be None.
    pub rotor: RotorParams,
}

impl RotorPlacement {
    /// The vehicle's free stream (μ, 0, 0) in the rotor's own frame and units (§2): the
    /// disk-plane part lies along own x (a_r), μ√(1 − n_x²)/(σρ), and the axial part
    /// through the disk, −μ n_x/(σρ), positive down through it.
    fn own_free_stream(&self, mu: f64) -> (f64, f64) {
        let n_x = self.shaft[0];
        let own = mu / (self.speed.value().abs() * self.radius);
        let axial = if n_x == 0.0 { 0.0 } else { -own * n_x };
        (own * (1.0 - n_x * n_x).max(0.0).sqrt(), axial)
    }
}

/// Everything a rotorcraft case sets.
#[derive(Clone, Debug, PartialEq)]
pub struct RotorcraftParams {
    pub rotors: Vec<RotorPlacement>,
    /// The vehicle's advance ratio V/(ΩR) (the free stream along body +X).
    pub advance_ratio: f64,
    /// The body's degrees of freedom (in [`BodyAxis`] order; masses per rotor 1's blade),
    /// or none for a fixed body.
    pub body: Vec<BodyDof>,
    /// K (R × R, zero diagonal), or None.
    pub interference: Option<Vec<Vec<f64>>>,
}

/// One rotor of the assembled rotorcraft.
#[derive(Clone, Debug)]
struct Part {
    rotor: Rotor,
    /// σ_r = |s_r|, sgn(s_r) and ρ_r = R_r/R.
    sigma: f64,
    sign: f64,
    rho: f64,
    /// The columns of C_r: a_r, sgn b_r, n_r (body axes).
    frame: [[f64; 3]; 3],
    position: [f64; 3],
    /// κ ρ σ² and sgn κ ρ² σ²: own forces and moments → reference ones.
    force_scale: f64,
    moment_scale: f64,
    /// Its blade rows and wake rows in the rotorcraft's state vector.
    blade0: usize,
    blade_len: usize,
    wake0: usize,
    wake_len: usize,
    /// Its controls in the rotorcraft's control vector.
    control0: usize,
    controls: usize,
    /// Per body degree of freedom, the hub's acceleration components in the rotor's own
    /// frame and units per unit b̈ (docs/rotorcraft.md §3).
    unit_own: [[f64; HUB_COMPONENTS]; MAX_BODY],
    /// Which own components the body can move.
    moved: [bool; HUB_COMPONENTS],
    /// Interference into this rotor: (source part, factor K_ij σ_j ρ_j/(σ_i ρ_i)).
    inflow_from: Vec<(usize, f64)>,
}

/// The rotorcraft as a [`PeriodicSystem`].
#[derive(Clone, Debug)]
pub struct Rotorcraft {
    params: RotorcraftParams,
    parts: Vec<Part>,
    shift: BladeShift,
    states: usize,
    body0: usize,
    controls: usize,
}

/// Scratch for one block width: each rotor's workspace and its states in its own layout.
pub struct RotorcraftWorkspace {
    parts: Vec<PartWorkspace>,
    inflow: Vec<f64>,
    t_body_x: Vec<Lanes>,
    t_body_dx: Vec<Lanes>,
}

struct PartWorkspace {
    ws: RotorWorkspace,
    x: Mat<f64>,
    dx: Mat<f64>,
}

/// A rotor's hub axes in body axes (docs/rotorcraft.md §1): the azimuth zero a (body +X
/// projected onto the disk; body +Z for a shaft along X), b = n × a.
pub fn hub_axes(shaft: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let n = shaft;
    let project = |v: [f64; 3]| {
        let d = dot(v, n);
        let p = [v[0] - d * n[0], v[1] - d * n[1], v[2] - d * n[2]];
        let l = dot(p, p).sqrt();
        (l, [p[0] / l, p[1] / l, p[2] / l])
    };
    let (l, a) = project([1.0, 0.0, 0.0]);
    let a = if l > 1e-6 {
        a
    } else {
        project([0.0, 0.0, 1.0]).1
    };
    // Exact zeros where they are zero (an axis-aligned shaft gives exact axes).
    let clean = |v: [f64; 3]| v.map(|c| if c.abs() < 1e-15 { 0.0 } else { c });
    let a = clean(a);
    (a, clean(cross(n, a)))
}

impl RotorcraftParams {
    fn validate(&self) -> Result<(), ParamError> {
        let r = self.rotors.len();
        if r == 0 || r > MAX_ROTORS {
            return Err(check::err(
                "rotors",
                format!("expected 1 to {MAX_ROTORS} rotors, found {r}"),
            ));
        }
        check::within(
            "flight.advance_ratio",
            self.advance_ratio,
            0.0,
            false,
            1.0,
            "μ",
        )?;
        for (i, p) in self.rotors.iter().enumerate() {
            let key = |k: &str| format!("rotors[{}].{k}", i + 1);
            if p.speed.num == 0 {
                return Err(check::err(
                    &key("speed"),
                    "a rotor cannot stand still: expected a nonzero whole number or \"p/q\"",
                ));
            }
            if p.speed.value().abs() > 20.0 || p.speed.den > 100 {
                return Err(check::err(
                    &key("speed"),
                    format!(
                        "expected |speed| ≤ 20 and a denominator ≤ 100, found {}",
                        p.speed.text()
                    ),
                ));
            }
            for (c, v) in p.position.iter().enumerate() {
                check::within(
                    &format!("{}[{c}]", key("position")),
                    *v,
                    -10.0,
                    true,
                    10.0,
                    "R",
                )?;
            }
            let norm = dot(p.shaft, p.shaft).sqrt();
            if !norm.is_finite() || (norm - 1.0).abs() > 1e-9 {
                return Err(check::err(
                    &key("shaft"),
                    format!("expected a unit vector (to 1e-9), found one of length {norm}"),
                ));
            }
            check::within(&key("radius"), p.radius, 0.01, false, 10.0, "R_r/R")?;
            check::within(&key("mass"), p.mass, 0.0, true, 100.0, "m_b,r/m_b")?;
            if i == 0 && p.mass != 1.0 {
                return Err(check::err(
                    &key("mass"),
                    "rotor 1's blade is the unit of mass: its mass is 1 (give the others' \
                     relative to it)",
                ));
            }
            // The free stream in the rotor's own units (§2): within the rotor's own range.
            let (sigma, n_x) = (p.speed.value().abs(), p.shaft[0]);
            let (own, _) = p.own_free_stream(self.advance_ratio);
            if own > 1.0 {
                return Err(check::err(
                    "flight.advance_ratio",
                    format!(
                        "rotor {} sees the flight speed as its own advance ratio μ/(|s| R_r/R) = \
                         {} / ({} · {}) = {}, above 1: raise its speed or radius, or lower μ",
                        i + 1,
                        self.advance_ratio,
                        sigma,
                        p.radius,
                        crate::compact(own)
                    ),
                ));
            }
            if n_x != 0.0 && matches!(p.rotor.trim_mode, TrimMode::Propulsive) {
                return Err(check::err(
                    &key("shaft"),
                    "a propulsive trim's shaft tilt (controls.shaft_tilt) is the disk's whole \
                     angle to the flight path: give a shaft without an X component and let the \
                     trim tilt it, or trim this rotor with trim = \"thrust\" or \"none\"",
                ));
            }
            if p.rotor.body.is_some() {
                return Err(check::err(
                    "body",
                    "a rotorcraft's body is the case's [body], not a rotor's",
                ));
            }
        }
        for (i, d) in self.body.iter().enumerate() {
            d.validate()?;
            if self.body[..i].iter().any(|e| e.axis == d.axis) {
                return Err(check::err(
                    &format!("body.{}", d.axis.name()),
                    "is given twice",
                ));
            }
        }
        if let Some(k) = &self.interference {
            if k.len() != r || k.iter().any(|row| row.len() != r) {
                return Err(check::err(
                    "interference",
                    format!(
                        "expected a {r} × {r} matrix (one row and one column per rotor), found \
                         {} row(s) of lengths {:?}",
                        k.len(),
                        k.iter().map(Vec::len).collect::<Vec<_>>()
                    ),
                ));
            }
            for (i, row) in k.iter().enumerate() {
                for (j, &v) in row.iter().enumerate() {
                    // Rows and columns numbered like the rotors, from 1.
                    let key = format!("interference[{}][{}]", i + 1, j + 1);
                    check::within(&key, v, -10.0, true, 10.0, "K_ij")?;
                    if i == j && v != 0.0 {
                        return Err(check::err(
                            &key,
                            "a rotor's own induced inflow is its wake's: the diagonal must be 0",
                        ));
                    }
                    if v != 0.0 {
                        for (which, rr) in [(i, i), (j, j)] {
                            if self.rotors[rr].rotor.inflow == crate::rotor::Inflow::Frozen {
                                return Err(check::err(
                                    &key,
                                    format!(
                                        "rotor {} has a frozen inflow, which has no mean-inflow \
                                         state to {}: give it a dynamic inflow (\"dynamic-uniform\", \
                                         \"pitt-peters\" or \"peters-he\")",
                                        which + 1,
                                        if which == i { "receive" } else { "give" }
                                    ),
                                ));
                            }
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

/// A [`ParamError`] from rotor r's own parameters, its key located in `rotors[r]`.
fn in_rotor(r: usize, e: ParamError) -> ParamError {
    ParamError {
        key: format!("rotors[{}].{}", r + 1, e.key),
        message: e.message,
    }
}

impl Rotorcraft {
    pub fn try_new(p: RotorcraftParams) -> Result<Rotorcraft, ParamError> {
        p.validate()?;
        let on_support = !p.body.is_empty();
        let mut parts = Vec::with_capacity(p.rotors.len());
        let mut blade0 = 0;
        let mut control0 = 0;
        for (r, pl) in p.rotors.iter().enumerate() {
            let sigma = pl.speed.value().abs();
            let sign = pl.speed.value().signum();
            let rho = pl.radius;
            let (a, b) = hub_axes(pl.shaft);
            let frame = [a, b.map(|v| sign * v), pl.shaft];
            let mut rp = pl.rotor.clone();
            // The vehicle's free stream (μ, 0, 0) in the rotor's own frame and units: the
            // disk-plane part lies along own x (a_r), the axial part along n_r (§2).
            (rp.advance_ratio, rp.axial_inflow) = pl.own_free_stream(p.advance_ratio);
            let rotor = Rotor::for_rotorcraft(rp, on_support).map_err(|e| in_rotor(r, e))?;
            let blade_len = rotor.params().blades * rotor.states_per_blade();
            let wake_len = rotor.wake_states();
            let controls = rotor.controls();
            // Per unit b̈ of each body degree of freedom: a_h = unit × p, α (body axes), into
            // own components: â = Cᵀ a/(σ² ρ), α̂ = sgn Cᵀ α/σ².
            let mut unit_own = [[0.0; HUB_COMPONENTS]; MAX_BODY];
            let mut moved = [false; HUB_COMPONENTS];
            for (j, d) in p.body.iter().enumerate() {
                let u = d.axis.unit_acceleration_at(pl.position);
                let (acc, rot) = ([u[0], u[1], u[2]], [u[3], u[4], u[5]]);
                for i in 0..3 {
                    let v = dot(frame[i], acc) / (sigma * sigma * rho);
                    let w = sign * dot(frame[i], rot) / (sigma * sigma);
                    unit_own[j][i] = if v.abs() < 1e-15 { 0.0 } else { v };
                    unit_own[j][3 + i] = if w.abs() < 1e-15 { 0.0 } else { w };
                }
                for (m, &v) in moved.iter_mut().zip(&unit_own[j]) {
                    *m |= v != 0.0;
                }
            }
            parts.push(Part {
                rotor,
                sigma,
                sign,
                rho,
                frame,
                position: pl.position,
                force_scale: pl.mass * rho * sigma * sigma,
                moment_scale: sign * pl.mass * rho * rho * sigma * sigma,
                blade0,
                blade_len,
                wake0: 0,
                wake_len,
                control0,
                controls,
                unit_own,
                moved,
                inflow_from: Vec::new(),
            });
            blade0 += blade_len;
            control0 += controls;
        }
        let mut wake0 = blade0;
        for part in &mut parts {
            part.wake0 = wake0;
            wake0 += part.wake_len;
        }
        let body0 = wake0;
        let states = body0 + 2 * p.body.len();
        if let Some(k) = &p.interference {
            let scale: Vec<f64> = parts
                .iter()
                .zip(&p.rotors)
                .map(|(pt, pl)| pt.sigma * pl.radius)
                .collect();
            for i in 0..parts.len() {
                for j in 0..parts.len() {
                    if k[i][j] != 0.0 {
                        parts[i]
                            .inflow_from
                            .push((j, k[i][j] * scale[j] / scale[i]));
                    }
                }
            }
        }
        let blocks: Vec<(usize, usize, Ratio)> = parts
            .iter()
            .zip(&p.rotors)
            .map(|(pt, pl)| {
                let s = pl.speed;
                (
                    pt.rotor.params().blades,
                    pt.rotor.states_per_blade(),
                    Ratio::new(s.num.abs(), s.den).expect("nonzero"),
                )
            })
            .collect();
        let shift = BladeShift::rotors(&blocks, states).map_err(|e| {
            check::err(
                "rotors",
                format!("the rotors' speeds have no common period the engine integrates: {e}"),
            )
        })?;
        Ok(Rotorcraft {
            params: p,
            parts,
            shift,
            states,
            body0,
            controls: control0,
        })
    }

    pub fn params(&self) -> &RotorcraftParams {
        &self.params
    }

    /// Rotor r's model (in its own units).
    pub fn rotor(&self, r: usize) -> &Rotor {
        &self.parts[r].rotor
    }

    /// The rotors' count.
    pub fn rotors(&self) -> usize {
        self.parts.len()
    }

    /// Rotor r's blade and wake state ranges in the state vector.
    pub fn rotor_states(&self, r: usize) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let p = &self.parts[r];
        (
            p.blade0..p.blade0 + p.blade_len,
            p.wake0..p.wake0 + p.wake_len,
        )
    }

    /// The own-frame hub motion of a part from the body's states (x, ẋ of each degree of
    /// freedom, body axes and reference units; docs/rotorcraft.md §3).
    fn hub_motion<D: Real>(&self, part: &Part, body: &[D]) -> HubMotion<D> {
        let zero = D::c(0.0);
        let mut pos = [zero; MAX_BODY];
        let mut vel = [zero; MAX_BODY];
        for (i, d) in self.params.body.iter().enumerate() {
            pos[d.axis.slot()] = body[2 * i];
            vel[d.axis.slot()] = body[2 * i + 1];
        }
        let [xd, yd, phid, thetad] = vel;
        let [_, _, phi, theta] = pos;
        let omega = [phid, thetad, zero];
        // v_h = v_P + ω × p.
        let wp = scale_c(cross_c(part.position, omega), -1.0);
        let v = [xd + wp[0], yd + wp[1], wp[2]];
        let att = [phi, theta, zero];
        let (vs, ws) = (1.0 / (part.sigma * part.rho), part.sign / part.sigma);
        let own = |u: [D; 3], s: f64| {
            let f = &part.frame;
            [0, 1, 2].map(|i| (u[0] * f[i][0] + u[1] * f[i][1] + u[2] * f[i][2]) * s)
        };
        let m = part.moved;
        HubMotion {
            velocity: own(v, vs),
            rate: own(omega, ws),
            attitude: own(att, part.sign),
            translates: m[0] || m[1],
            heaves: m[2],
            rotates: m[3] || m[4],
            yaws: m[5],
        }
    }

    /// Rotor loads (own frame and units: force, moment about its hub centre) into body
    /// axes and reference units, and the moment about the pivot (§3).
    fn to_pivot<D: Real>(&self, part: &Part, l: &[D; 6]) -> ([D; 3], [D; 3]) {
        let f = &part.frame;
        let body = |v: [D; 3], s: f64| {
            [0, 1, 2].map(|c| (v[0] * f[0][c] + v[1] * f[1][c] + v[2] * f[2][c]) * s)
        };
        let force = body([l[0], l[1], l[2]], part.force_scale);
        let moment = body([l[3], l[4], l[5]], part.moment_scale);
        (force, add(moment, cross_c(part.position, force)))
    }

    /// The body's equations with every rotor's blades (docs/rotorcraft.md §3): from the
    /// body's states, each rotor's hub loads and slopes per own [`HubAccel`] component,
    /// the body's rates into `rates`; returns each rotor's own hub accelerations.
    fn body_accelerations<D: Real>(
        &self,
        body: &[D],
        loads: &[[D; 6]; MAX_ROTORS],
        slopes: &[[[D; 6]; HUB_COMPONENTS]; MAX_ROTORS],
        rates: &mut [D],
    ) -> [[D; HUB_COMPONENTS]; MAX_ROTORS] {
        let zero = D::c(0.0);
        let dofs = &self.params.body;
        let (mut f0, mut m0) = ([zero; 3], [zero; 3]);
        let mut g = [zero; MAX_BODY];
        let mut lam = [[zero; MAX_BODY]; MAX_BODY];
        for (r, part) in self.parts.iter().enumerate() {
            let (f, m) = self.to_pivot(part, &loads[r]);
            f0 = add(f0, f);
            m0 = add(m0, m);
            for (j, u) in part.unit_own.iter().enumerate().take(dofs.len()) {
                let mut l = [zero; 6];
                for (k, s) in slopes[r].iter().enumerate() {
                    if u[k] != 0.0 {
                        for (li, si) in l.iter_mut().zip(s) {
                            *li += *si * u[k];
                        }
                    }
                }
                let (fj, mj) = self.to_pivot(part, &l);
                for (i, d) in dofs.iter().enumerate() {
                    lam[i][j] += generalized(d.axis, fj, mj);
                }
            }
        }
        // The body's attitude turns its axes (docs/rotor-body.md §4).
        let mut att = [zero; 3];
        for (i, d) in dofs.iter().enumerate() {
            match d.axis {
                BodyAxis::Roll => att[0] = body[2 * i],
                BodyAxis::Pitch => att[1] = body[2 * i],
                _ => {}
            }
        }
        let (f0, m0) = (add(f0, cross(att, f0)), add(m0, cross(att, m0)));
        for (i, d) in dofs.iter().enumerate() {
            g[i] = generalized(d.axis, f0, m0);
        }
        let sol = solve_dofs(dofs, body, &g, &lam, rates);
        let mut out = [[zero; HUB_COMPONENTS]; MAX_ROTORS];
        for (r, part) in self.parts.iter().enumerate() {
            for (j, u) in part.unit_own.iter().enumerate().take(dofs.len()) {
                for k in 0..HUB_COMPONENTS {
                    if u[k] != 0.0 {
                        out[r][k] += sol[j] * u[k];
                    }
                }
            }
        }
        out
    }

    /// Copies a block's rows of every rotor into its own layout (blades, then wake).
    fn gather(&self, x: MatRef<'_, f64>, ws: &mut RotorcraftWorkspace) {
        let w = x.ncols();
        for (part, pw) in self.parts.iter().zip(&mut ws.parts) {
            let mut dst = pw.x.as_mut().subcols_mut(0, w);
            dst.as_mut()
                .subrows_mut(0, part.blade_len)
                .copy_from(x.subrows(part.blade0, part.blade_len));
            dst.subrows_mut(part.blade_len, part.wake_len)
                .copy_from(x.subrows(part.wake0, part.wake_len));
        }
    }

    /// Every rotor's rates in its own time times σ_r, into the rotorcraft's rows.
    fn scatter(&self, mut dx: MatMut<'_, f64>, ws: &mut RotorcraftWorkspace) {
        let w = dx.ncols();
        for (part, pw) in self.parts.iter().zip(&mut ws.parts) {
            let mut src = pw.dx.as_mut().subcols_mut(0, w);
            if part.sigma != 1.0 {
                for j in 0..w {
                    for i in 0..part.blade_len + part.wake_len {
                        src[(i, j)] *= part.sigma;
                    }
                }
            }
            dx.as_mut()
                .subrows_mut(part.blade0, part.blade_len)
                .copy_from(src.as_ref().subrows(0, part.blade_len));
            dx.as_mut()
                .subrows_mut(part.wake0, part.wake_len)
                .copy_from(src.as_ref().subrows(part.blade_len, part.wake_len));
        }
    }

    /// Interference: each rotor's stations gain Σ_j K'_ij λ₀_j (own units; §4), for every
    /// column of the block (linear in the states, so the tangent block's directions too).
    fn interfere(&self, width: usize, ws: &mut RotorcraftWorkspace) {
        for i in 0..self.parts.len() {
            if self.parts[i].inflow_from.is_empty() {
                continue;
            }
            ws.inflow[..width].fill(0.0);
            for &(j, k) in &self.parts[i].inflow_from {
                let (row, factor) = self.parts[j]
                    .rotor
                    .mean_inflow_state()
                    .expect("validated: a source of interference has a wake state");
                for c in 0..width {
                    ws.inflow[c] += k * factor * ws.parts[j].x[(row, c)];
                }
            }
            let (inflow, parts) = (&ws.inflow[..width], &mut ws.parts);
            self.parts[i]
                .rotor
                .add_station_inflow(inflow, &mut parts[i].ws);
        }
    }
}

impl PeriodicSystem for Rotorcraft {
    type Workspace = RotorcraftWorkspace;

    fn states(&self) -> usize {
        self.states
    }

    fn controls(&self) -> usize {
        self.controls
    }

    fn trim_integrands(&self) -> usize {
        5 * self.parts.len()
    }

    fn symmetry(&self) -> &BladeShift {
        &self.shift
    }

    fn workspace(&self, width: usize) -> RotorcraftWorkspace {
        RotorcraftWorkspace {
            parts: self
                .parts
                .iter()
                .map(|p| {
                    let n = p.blade_len + p.wake_len;
                    PartWorkspace {
                        ws: p.rotor.workspace(width),
                        x: Mat::zeros(n, width),
                        dx: Mat::zeros(n, width),
                    }
                })
                .collect(),
            inflow: vec![0.0; width],
            t_body_x: vec![Lanes::c(0.0); 2 * self.params.body.len()],
            t_body_dx: vec![Lanes::c(0.0); 2 * self.params.body.len()],
        }
    }

    fn rhs_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut RotorcraftWorkspace,
    ) {
        let width = x.ncols();
        self.gather(x, ws);
        for (part, pw) in self.parts.iter().zip(&mut ws.parts) {
            part.rotor
                .begin_block(part.sigma * t, pw.x.as_ref().subcols(0, width), &mut pw.ws);
        }
        self.interfere(width, ws);
        let nb = self.params.body.len();
        let body = nb > 0;
        let mut body_x = [0.0; 2 * MAX_BODY];
        let mut body_dx = [0.0; 2 * MAX_BODY];
        for j in 0..width {
            for (i, v) in body_x.iter_mut().enumerate().take(2 * nb) {
                *v = x[(self.body0 + i, j)];
            }
            let mut loads = [[0.0; 6]; MAX_ROTORS];
            let mut slopes = [[[0.0; 6]; HUB_COMPONENTS]; MAX_ROTORS];
            for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
                let hub = body.then(|| self.hub_motion(part, &body_x[..2 * nb]));
                let (lr, sr) = (&mut loads[r], &mut slopes[r]);
                part.rotor.blades_column(
                    j,
                    pw.x.as_ref().subcols(0, width),
                    c.subrows(part.control0, part.controls),
                    pw.dx.as_mut().subcols_mut(0, width),
                    h.as_mut().subrows_mut(5 * r, 5),
                    &mut pw.ws,
                    hub.as_ref(),
                    (lr, sr),
                );
            }
            if body {
                let acc = self.body_accelerations(&body_x[..2 * nb], &loads, &slopes, &mut body_dx);
                for i in 0..2 * nb {
                    dx[(self.body0 + i, j)] = body_dx[i];
                }
                for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
                    let col = column_mut(pw.dx.as_mut(), j);
                    part.rotor.add_body_share(col, &pw.ws, &acc[r], &part.moved);
                }
            }
        }
        for (part, pw) in self.parts.iter().zip(&mut ws.parts) {
            part.rotor.wake_block(
                pw.x.as_ref().subcols(0, width),
                pw.dx.as_mut().subcols_mut(0, width),
                &mut pw.ws,
            );
        }
        self.scatter(dx.as_mut(), ws);
    }

    fn fast_unsupported(&self) -> Option<String> {
        self.parts.iter().enumerate().find_map(|(r, p)| {
            p.rotor
                .fast_unsupported()
                .map(|why| format!("rotor {} ({}): {why}", r + 1, self.params.rotors[r].name))
        })
    }

    fn tangent_unsupported(&self) -> Option<String> {
        self.parts.iter().enumerate().find_map(|(r, p)| {
            p.rotor
                .tangent_unsupported()
                .map(|why| format!("rotor {} ({}): {why}", r + 1, self.params.rotors[r].name))
        })
    }

    fn tangent_block(
        &self,
        t: f64,
        x: MatRef<'_, f64>,
        c: MatRef<'_, f64>,
        mut dx: MatMut<'_, f64>,
        mut h: MatMut<'_, f64>,
        ws: &mut RotorcraftWorkspace,
    ) {
        let width = x.ncols();
        self.gather(x, ws);
        let mut lambda_f = [Lanes::c(0.0); MAX_ROTORS];
        for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
            lambda_f[r] = part.rotor.tangent_begin(
                part.sigma * t,
                pw.x.as_ref(),
                c.subrows(part.control0, part.controls),
                &mut pw.ws,
            );
        }
        self.interfere(width, ws);
        let nb = self.params.body.len();
        for (i, v) in ws.t_body_x.iter_mut().enumerate() {
            *v = Lanes::from_row(x, self.body0 + i);
        }
        let zero = Lanes::c(0.0);
        let mut loads = [[zero; 6]; MAX_ROTORS];
        let mut slopes = [[[zero; 6]; HUB_COMPONENTS]; MAX_ROTORS];
        for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
            let hub = (nb > 0).then(|| self.hub_motion(part, &ws.t_body_x));
            crate::rotor::tangent_blades(
                &part.rotor,
                pw.x.as_ref(),
                c.subrows(part.control0, part.controls),
                lambda_f[r],
                pw.dx.as_mut(),
                h.as_mut().subrows_mut(5 * r, 5),
                &mut pw.ws,
                hub.as_ref(),
                &mut loads[r],
                &mut slopes[r],
            );
        }
        if nb > 0 {
            let acc = self.body_accelerations(&ws.t_body_x, &loads, &slopes, &mut ws.t_body_dx);
            for (i, v) in ws.t_body_dx.iter().enumerate() {
                v.write_row(&mut dx, self.body0 + i);
            }
            for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
                part.rotor.add_body_share_tangent(
                    &mut pw.dx.as_mut(),
                    &pw.ws,
                    &acc[r],
                    &part.moved,
                );
            }
        }
        for (r, (part, pw)) in self.parts.iter().zip(&mut ws.parts).enumerate() {
            part.rotor
                .tangent_wake(pw.x.as_ref(), lambda_f[r], pw.dx.as_mut(), &mut pw.ws);
        }
        self.scatter(dx, ws);
    }

    fn trim_error(&self, means: &[f64], c: &[f64], delta: &mut [f64]) {
        for (r, p) in self.parts.iter().enumerate() {
            let k = p.control0..p.control0 + p.controls;
            p.rotor
                .trim_error(&means[5 * r..5 * r + 5], &c[k.clone()], &mut delta[k]);
        }
    }

    fn trim_error_tangent(
        &self,
        means: &[f64],
        c: &[f64],
        dmeans: &[f64],
        dc: &[f64],
        ddelta: &mut [f64],
    ) {
        for (r, p) in self.parts.iter().enumerate() {
            let k = p.control0..p.control0 + p.controls;
            let m = 5 * r..5 * r + 5;
            p.rotor.trim_error_tangent(
                &means[m.clone()],
                &c[k.clone()],
                &dmeans[m],
                &dc[k.clone()],
                &mut ddelta[k],
            );
        }
    }

    fn initial_guess(&self) -> (Vec<f64>, Vec<f64>) {
        let mut x = vec![0.0; self.states];
        let mut c = Vec::with_capacity(self.controls);
        for (p, pl) in self.parts.iter().zip(&self.params.rotors) {
            let (xr, cr) = p.rotor.initial_guess();
            x[p.blade0..p.blade0 + p.blade_len].copy_from_slice(&xr[..p.blade_len]);
            x[p.wake0..p.wake0 + p.wake_len].copy_from_slice(&xr[p.blade_len..]);
            match (pl.start, pl.rotor.trim_mode) {
                (Some(s), TrimMode::Propulsive) => c.extend_from_slice(&s),
                _ => c.extend_from_slice(&cr),
            }
        }
        (x, c)
    }

    fn state_names(&self) -> Vec<String> {
        let mut v = vec![String::new(); self.states];
        for (r, p) in self.parts.iter().enumerate() {
            for (i, name) in p.rotor.state_names().into_iter().enumerate() {
                v[self.own_to_craft(r, i)] = format!("rotor{}.{name}", r + 1);
            }
        }
        for (i, d) in self.params.body.iter().enumerate() {
            v[self.body0 + 2 * i] = format!("body.{}", d.axis.name());
            v[self.body0 + 2 * i + 1] = format!("body.{}'", d.axis.name());
        }
        v
    }

    fn control_names(&self) -> Vec<String> {
        self.prefixed(|r| r.control_names())
    }

    fn trim_integrand_names(&self) -> Vec<String> {
        self.prefixed(|r| r.trim_integrand_names())
    }

    fn trim_equation_names(&self) -> Vec<String> {
        self.prefixed(|r| r.trim_equation_names())
    }

    fn trim_advice(&self, name: &str) -> Option<String> {
        let (rotor, rest) = name.split_once('.')?;
        let r = self.params.rotors.iter().position(|p| p.name == rotor)?;
        self.parts[r].rotor.trim_advice(rest).map(|a| {
            format!(
                "rotor {} ({rotor}): {a} (keys under [[rotors]] {})",
                r + 1,
                r + 1
            )
        })
    }

    fn mode_label(
        &self,
        v: &[faer::c64],
        p: Option<i64>,
        rotating_frequency: f64,
    ) -> Option<String> {
        // The rotor carrying the largest weighted blade displacement names the mode, in
        // its own terms ("rotor 2 lag regressive"); the body its own when it carries it.
        let (mut best, mut best_r) = (0.0, 0);
        for i in self.frequency_states() {
            let a = self.frequency_state_weight(i) * v[i].norm();
            if a > best {
                best = a;
                best_r = self.shift.rotor_of(i).unwrap_or(0);
            }
        }
        let body = self.body_mode(v, best);
        if let Some((name, ratio)) = &body {
            if *ratio > 2.0 {
                return Some(name.clone());
            }
        }
        let part = &self.parts[best_r];
        let own: Vec<faer::c64> = (0..part.blade_len + part.wake_len)
            .map(|i| v[self.own_to_craft(best_r, i)])
            .collect();
        let label = part.rotor.mode_label(&own, p, rotating_frequency)?;
        let blade = format!("rotor {} {label}", best_r + 1);
        Some(match body {
            Some((name, ratio)) if ratio >= 0.5 => format!("{blade} + {name}"),
            _ => blade,
        })
    }

    fn frequency_state_weight(&self, i: usize) -> f64 {
        match self.shift.rotor_of(i) {
            Some(r) => {
                let p = &self.parts[r];
                p.rotor.frequency_state_weight(i - p.blade0)
            }
            None => 1.0,
        }
    }

    fn frequency_states(&self) -> Vec<usize> {
        let mut v = Vec::new();
        for p in &self.parts {
            v.extend(p.rotor.frequency_states().into_iter().map(|i| p.blade0 + i));
        }
        v
    }

    /// Every rotor's blade displacements and wake states, then the body's displacements.
    fn displacement_states(&self) -> Vec<usize> {
        let mut v = Vec::new();
        for (r, p) in self.parts.iter().enumerate() {
            v.extend(
                p.rotor
                    .displacement_states()
                    .into_iter()
                    .map(|i| self.own_to_craft(r, i)),
            );
        }
        v.extend((0..self.params.body.len()).map(|i| self.body0 + 2 * i));
        v.sort_unstable();
        v
    }
}

impl Rotorcraft {
    /// Rotor r's own state i (blades, then wake) in the rotorcraft's state vector.
    fn own_to_craft(&self, r: usize, i: usize) -> usize {
        let p = &self.parts[r];
        if i < p.blade_len {
            p.blade0 + i
        } else {
            p.wake0 + i - p.blade_len
        }
    }

    /// Each rotor's names, prefixed with its name (`upper.collective`).
    fn prefixed(&self, names: impl Fn(&Rotor) -> Vec<String>) -> Vec<String> {
        let mut v = Vec::new();
        for (p, pl) in self.parts.iter().zip(&self.params.rotors) {
            v.extend(
                names(&p.rotor)
                    .into_iter()
                    .map(|n| format!("{}.{n}", pl.name)),
            );
        }
        v
    }

    /// The body coordinate with the mode's largest amplitude weighted by the square root
    /// of its mass (every rotor's blades included), "body x", ..., and its ratio to the
    /// largest blade displacement `blade` (each rotor's blade weighted by √(I_b/(m_b R²))).
    fn body_mode(&self, v: &[faer::c64], blade: f64) -> Option<(String, f64)> {
        if self.params.body.is_empty() {
            return None;
        }
        let blades: f64 = self
            .parts
            .iter()
            .zip(&self.params.rotors)
            .map(|(p, pl)| p.rotor.params().blades as f64 * pl.mass)
            .sum();
        let (mut best, mut name) = (0.0, None);
        for (i, d) in self.params.body.iter().enumerate() {
            let mass = if d.axis.rotation() {
                d.mass
                    + self
                        .parts
                        .iter()
                        .zip(&self.params.rotors)
                        .map(|(p, pl)| {
                            let q = p.rotor.params().blades as f64 * pl.mass;
                            let arm = match d.axis {
                                BodyAxis::Roll => pl.position[1].powi(2) + pl.position[2].powi(2),
                                _ => pl.position[0].powi(2) + pl.position[2].powi(2),
                            };
                            q * (arm + 0.5 * pl.radius * pl.radius / 3.0)
                        })
                        .sum::<f64>()
            } else {
                d.mass + blades
            };
            let a = v[self.body0 + 2 * i].norm() * mass.sqrt();
            if a > best {
                best = a;
                name = Some(format!("body {}", d.axis.name()));
            }
        }
        let blade = blade * (1.0f64 / 3.0).sqrt();
        name.map(|n| {
            (
                n,
                if blade > 0.0 {
                    best / blade
                } else {
                    f64::INFINITY
                },
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotor::elastic::tests::{
        assert_third_order, rigid_limit_params, rigid_limit_support,
    };
    use crate::rotor::BladeModel;

    fn rhs(sys: &Rotorcraft, t: f64, x: &[f64]) -> Vec<f64> {
        let n = sys.states();
        let mut ws = sys.workspace(1);
        let xm = Mat::from_fn(n, 1, |i, _| x[i]);
        let cm = Mat::<f64>::zeros(sys.controls(), 1);
        let mut dx = Mat::zeros(n, 1);
        let mut h = Mat::zeros(sys.trim_integrands(), 1);
        sys.rhs_block(
            t,
            xm.as_ref(),
            cm.as_ref(),
            dx.as_mut(),
            h.as_mut(),
            &mut ws,
        );
        (0..n).map(|i| dx[(i, 0)]).collect()
    }

    /// A rotor whose shaft leans forward by τ, at zero shaft tilt α_s, sees the flight
    /// speed as an isolated rotor at μ cos τ with α_s = τ does (docs/rotorcraft.md §2: the
    /// in-plane μ√(1 − n_x²) and the axial −μ n_x): the same right-hand side, to round-off,
    /// at a state away from the trim; and a clockwise copy of it is its mirror image
    /// (the same own-frame right-hand side).
    #[test]
    fn a_leaning_shaft_is_a_shaft_tilt() {
        let (mu, tau) = (0.25, 0.12f64);
        let own = |alpha_s: f64, mu: f64| RotorParams {
            blades: 3,
            elements: 4,
            aerodynamics: crate::rotor::Aerodynamics::QsLinear,
            inflow: crate::rotor::Inflow::DynamicUniform,
            hinge_offset: 0.05,
            advance_ratio: mu,
            trim_mode: TrimMode::Fixed([0.15, 0.02, -0.05, alpha_s]),
            ..RotorParams::default()
        };
        let craft = |speed: i64| {
            Rotorcraft::try_new(RotorcraftParams {
                rotors: vec![RotorPlacement {
                    name: "leaning".into(),
                    speed: Ratio::int(speed),
                    position: [0.0; 3],
                    shaft: [-tau.sin(), 0.0, tau.cos()],
                    radius: 1.0,
                    mass: 1.0,
                    start: None,
                    rotor: own(0.0, 0.0),
                }],
                advance_ratio: mu,
                body: Vec::new(),
                interference: None,
            })
            .unwrap()
        };
        let alone = Rotor::new(own(tau, mu * tau.cos()));
        let n = alone.states();
        let x: Vec<f64> = (0..n).map(|i| 0.01 * ((i * 7 % 11) as f64 - 5.0)).collect();
        let mut xa = Mat::from_fn(n, 1, |i, _| x[i]);
        xa[(n - 1, 0)] = 0.03;
        let c = Mat::<f64>::zeros(0, 1);
        for speed in [1, -1] {
            let sys = craft(speed);
            let t = 0.7;
            let mut ws = alone.workspace(1);
            let (mut da, mut ha) = (Mat::zeros(n, 1), Mat::zeros(5, 1));
            alone.rhs_block(
                t,
                xa.as_ref(),
                c.as_ref(),
                da.as_mut(),
                ha.as_mut(),
                &mut ws,
            );
            let xc: Vec<f64> = (0..n).map(|i| xa[(i, 0)]).collect();
            let dc = rhs(&sys, t, &xc);
            let scale = (0..n).map(|i| da[(i, 0)].abs()).fold(0.0, f64::max);
            for i in 0..n {
                assert!(
                    (dc[i] - da[(i, 0)]).abs() <= 1e-13 * scale,
                    "speed {speed}, state {i}: {} against {}",
                    dc[i],
                    da[(i, 0)]
                );
            }
        }
    }

    /// The elastic blade in its rigid limit (one linear function per kind, no stiffness,
    /// no torsion: docs/elastic-blade.md E6) on the hubs of a rotorcraft equals the rigid
    /// flap-lag blade, rates and body accelerations alike, to the third order the elastic
    /// blade's second-order kinematics drop (the difference falls eightfold when every
    /// state, the pitch and the inflow are halved): a main rotor off the pivot and a
    /// clockwise tail rotor on a shaft along +Y, whose hub heaves along its shaft (body y,
    /// roll) and turns about it (pitch): between them every one of the six hub components.
    #[test]
    fn the_elastic_blade_is_the_rigid_one_on_every_hub_component() {
        let craft = |blade: BladeModel, eps: f64| {
            let rotor = || RotorParams {
                trim_mode: TrimMode::Fixed([2.0 * eps, 0.7 * eps, -0.9 * eps, 0.0]),
                ..rigid_limit_params(2, blade, eps)
            };
            let place = |name: &str, speed, position, shaft, radius, mass| RotorPlacement {
                name: name.into(),
                speed,
                position,
                shaft,
                radius,
                mass,
                start: None,
                rotor: rotor(),
            };
            Rotorcraft::try_new(RotorcraftParams {
                rotors: vec![
                    place(
                        "main",
                        Ratio::int(1),
                        [0.1, -0.05, 0.3],
                        [0.0, 0.0, 1.0],
                        1.0,
                        1.0,
                    ),
                    place(
                        "tail",
                        Ratio::new(-3, 2).unwrap(),
                        [1.2, 0.1, 0.2],
                        [0.0, 1.0, 0.0],
                        0.5,
                        0.3,
                    ),
                ],
                advance_ratio: 0.3,
                body: rigid_limit_support(),
                interference: None,
            })
            .unwrap()
        };
        let diff = |eps: f64| -> [f64; 6] {
            let rigid = craft(BladeModel::FlapLag, eps);
            let elastic = craft(BladeModel::Elastic, eps);
            // The tail's hub moves in every component but the rate about its own y (body
            // Z: no yaw); the main rotor's tilts about both disk axes.
            assert_eq!(
                elastic.parts[1].moved,
                [true, true, true, true, false, true]
            );
            assert!(elastic.parts[0].moved[4]);
            // Four blades at their own deflections and rates (β, β′, ζ, ζ′).
            let blades = [
                [1.5, 0.4, -0.8, 0.3],
                [-0.6, 0.9, 1.1, -0.7],
                [0.8, -0.5, 0.6, 0.4],
                [-1.2, 0.3, -0.4, 0.9],
            ];
            let body = [0.7, -0.5, 0.4, 0.9, -0.6, 0.3, 0.5, -0.8].map(|v| v * eps);
            let mut worst = [0.0f64; 6];
            for t in [0.0, 0.9, 2.3, 4.1] {
                let (mut xr, mut xe) = (Vec::new(), Vec::new());
                for [b, bd, z, zd] in blades.map(|s| s.map(|v| v * eps)) {
                    xr.extend([b, bd, z, zd]);
                    // q_w = β, q_v = −ζ.
                    xe.extend([b, -z, bd, -zd]);
                }
                xr.extend(body);
                xe.extend(body);
                let (r, e) = (rhs(&rigid, t, &xr), rhs(&elastic, t, &xe));
                for q in 0..4 {
                    worst[0] = worst[0].max((e[4 * q + 2] - r[4 * q + 1]).abs());
                    worst[1] = worst[1].max((-e[4 * q + 3] - r[4 * q + 3]).abs());
                }
                for k in 0..4 {
                    worst[2 + k] = worst[2 + k].max((e[16 + 2 * k + 1] - r[16 + 2 * k + 1]).abs());
                }
            }
            worst
        };
        assert_third_order(&diff(0.02), &diff(0.01));
    }
}
