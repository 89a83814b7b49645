//! Mode shapes: a Floquet mode's right eigenvector read as amplitudes and phases of the
//! displacement states, and, for a rotor of three or more blades, as its multiblade
//! (Coleman) components.
//!
//! The eigenvector x of the (E)FTM is the mode's state at ψ = 0 (the start of the shooting
//! interval). It is scaled by its largest displacement entry, so that entry has amplitude
//! 1 and phase 0; every other entry's amplitude and phase are relative to it (phases in
//! degrees, in (−180, 180]). Blade q (1-based) of a rotor sits at ψ_q = 2π(q − 1)/Q in
//! its own frame at ψ = 0, and the multiblade coordinates of one blade coordinate u_q are
//! (docs/results.md, "Mode shapes"):
//!
//! - collective u₀ = (1/Q) Σ u_q,
//! - cyclic u_nc = (2/Q) Σ u_q cos nψ_q and u_ns = (2/Q) Σ u_q sin nψ_q for
//!   1 ≤ n ≤ (Q − 1)/2,
//! - differential u_d = (1/Q) Σ u_q (−1)^(q−1) for even Q,
//!
//! which is the inverse of u_q = u₀ + Σ_n (u_nc cos nψ_q + u_ns sin nψ_q) + u_d (−1)^(q−1).

use crate::permutation::BladeShift;
use faer::c64;
use std::f64::consts::PI;

/// One displacement state's share of a mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeEntry {
    /// The state's index in the state vector.
    pub state: usize,
    /// |x_i / x_ref|.
    pub amplitude: f64,
    /// arg(x_i / x_ref) in degrees, in (−180, 180].
    pub phase: f64,
}

/// Which multiblade coordinate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MultibladeComponent {
    Collective,
    /// The cosine component of harmonic n ≥ 1.
    Cosine(usize),
    /// The sine component of harmonic n ≥ 1.
    Sine(usize),
    /// (−1)^(q−1), even Q only.
    Differential,
}

impl MultibladeComponent {
    /// "collective", "cosine", "sine", "cosine 2", "sine 2", …, "differential".
    pub fn name(self) -> String {
        match self {
            MultibladeComponent::Collective => "collective".into(),
            MultibladeComponent::Cosine(1) => "cosine".into(),
            MultibladeComponent::Sine(1) => "sine".into(),
            MultibladeComponent::Cosine(n) => format!("cosine {n}"),
            MultibladeComponent::Sine(n) => format!("sine {n}"),
            MultibladeComponent::Differential => "differential".into(),
        }
    }

    /// The components of a Q-bladed rotor, in the order they are reported.
    pub fn of_rotor(blades: usize) -> Vec<MultibladeComponent> {
        let mut v = vec![MultibladeComponent::Collective];
        for n in 1..=(blades.saturating_sub(1)) / 2 {
            v.push(MultibladeComponent::Cosine(n));
            v.push(MultibladeComponent::Sine(n));
        }
        if blades.is_multiple_of(2) {
            v.push(MultibladeComponent::Differential);
        }
        v
    }

    /// Its weight on blade q (0-based) of Q at ψ = 0.
    pub fn weight(self, q: usize, blades: usize) -> f64 {
        let psi = 2.0 * PI * q as f64 / blades as f64;
        let qf = blades as f64;
        match self {
            MultibladeComponent::Collective => 1.0 / qf,
            MultibladeComponent::Cosine(n) => 2.0 / qf * (n as f64 * psi).cos(),
            MultibladeComponent::Sine(n) => 2.0 / qf * (n as f64 * psi).sin(),
            MultibladeComponent::Differential => {
                if q.is_multiple_of(2) {
                    1.0 / qf
                } else {
                    -1.0 / qf
                }
            }
        }
    }
}

/// One blade coordinate's multiblade component.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultibladeEntry {
    /// The rotor (0-based) of a layout with several.
    pub rotor: usize,
    /// The blade coordinate: its state index in the rotor's first blade.
    pub dof: usize,
    pub component: MultibladeComponent,
    pub amplitude: f64,
    /// Degrees, in (−180, 180].
    pub phase: f64,
}

/// A mode's shape.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeShape {
    /// The displacement state the shape is scaled by (amplitude 1, phase 0), None when
    /// the mode has no displacement component.
    pub reference: Option<usize>,
    /// Every displacement state, in state order.
    pub states: Vec<ShapeEntry>,
    /// Every blade displacement of every rotor with Q ≥ 3, per coordinate in
    /// [`MultibladeComponent::of_rotor`] order.
    pub multiblade: Vec<MultibladeEntry>,
}

/// arg z in degrees, in (−180, 180].
fn degrees(z: c64) -> f64 {
    let d = z.im.atan2(z.re).to_degrees();
    if d <= -180.0 {
        d + 360.0
    } else {
        d
    }
}

/// The shape of the mode with right eigenvector `x` over the states `displacement`.
pub fn mode_shape(x: &[c64], displacement: &[usize], blades: &BladeShift) -> ModeShape {
    let reference = displacement
        .iter()
        .copied()
        .filter(|&i| x[i].norm() > 0.0)
        .max_by(|&a, &b| x[a].norm().total_cmp(&x[b].norm()).then(b.cmp(&a)));
    let scale = reference.map_or(c64::new(1.0, 0.0), |r| x[r]);
    let scaled = |i: usize| {
        if Some(i) == reference {
            c64::new(1.0, 0.0)
        } else {
            x[i] / scale
        }
    };
    let states = displacement
        .iter()
        .map(|&i| {
            let z = scaled(i);
            ShapeEntry {
                state: i,
                amplitude: z.norm(),
                phase: degrees(z),
            }
        })
        .collect();
    let mut multiblade = Vec::new();
    for (r, b) in blades.rotor_blocks().iter().enumerate() {
        if b.blades < 3 {
            continue;
        }
        let first = b.offset..b.offset + b.states_per_blade;
        for &dof in displacement.iter().filter(|i| first.contains(i)) {
            for component in MultibladeComponent::of_rotor(b.blades) {
                let mut u = c64::new(0.0, 0.0);
                for q in 0..b.blades {
                    u += scaled(dof + q * b.states_per_blade) * component.weight(q, b.blades);
                }
                multiblade.push(MultibladeEntry {
                    rotor: r,
                    dof,
                    component,
                    amplitude: u.norm(),
                    phase: degrees(u),
                });
            }
        }
    }
    ModeShape {
        reference,
        states,
        multiblade,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blade values from their multiblade coordinates, the transform written the other
    /// way: u_q = u₀ + Σ_n (u_nc cos nψ_q + u_ns sin nψ_q) + u_d (−1)^(q−1).
    fn blades_from(components: &[(MultibladeComponent, c64)], q: usize, blades: usize) -> c64 {
        let psi = 2.0 * PI * q as f64 / blades as f64;
        components
            .iter()
            .map(|&(c, u)| {
                u * match c {
                    MultibladeComponent::Collective => 1.0,
                    MultibladeComponent::Cosine(n) => (n as f64 * psi).cos(),
                    MultibladeComponent::Sine(n) => (n as f64 * psi).sin(),
                    MultibladeComponent::Differential => (-1.0f64).powi(q as i32),
                }
            })
            .sum()
    }

    #[test]
    fn multiblade_coordinates_invert_to_the_blades() {
        for blades in 3..=7 {
            // Two coordinates per blade, the second not a displacement.
            let nb = 2;
            let n = blades * nb + 1;
            let shift = BladeShift::new(blades, nb, n);
            let x: Vec<c64> = (0..n)
                .map(|i| c64::new((0.7 * i as f64).sin() + 0.1, (1.3 * i as f64).cos()))
                .collect();
            let disp: Vec<usize> = (0..blades).map(|q| q * nb).chain([n - 1]).collect();
            let s = mode_shape(&x, &disp, &shift);
            let r = s.reference.unwrap();
            assert_eq!(s.states.len(), disp.len());
            let re = s.states.iter().find(|e| e.state == r).unwrap();
            assert_eq!((re.amplitude, re.phase), (1.0, 0.0));
            let comps = MultibladeComponent::of_rotor(blades);
            assert_eq!(s.multiblade.len(), comps.len());
            assert_eq!(comps.len(), blades, "as many coordinates as blades");
            let cs: Vec<(MultibladeComponent, c64)> = s
                .multiblade
                .iter()
                .map(|e| {
                    (
                        e.component,
                        c64::from_polar(e.amplitude, e.phase.to_radians()),
                    )
                })
                .collect();
            for q in 0..blades {
                let want = x[q * nb] / x[r];
                let got = blades_from(&cs, q, blades);
                assert!((got - want).norm() < 1e-13, "Q = {blades}, blade {q}");
                let e = s.states.iter().find(|e| e.state == q * nb).unwrap();
                assert!((e.amplitude - want.norm()).abs() < 1e-15);
                assert!(e.phase > -180.0 && e.phase <= 180.0);
            }
        }
    }

    #[test]
    fn a_pure_cyclic_mode_has_only_its_cyclic_components() {
        // Blade q of 4 at phase −2πq/4 (a progressive whirl, p = +1): u_q = e^{−iψ_q}, so
        // u_1c = 1 and u_1s = −i, nothing collective or differential.
        let shift = BladeShift::new(4, 1, 4);
        let x: Vec<c64> = (0..4)
            .map(|q| c64::from_polar(1.0, -2.0 * PI * q as f64 / 4.0))
            .collect();
        let s = mode_shape(&x, &[0, 1, 2, 3], &shift);
        let get = |c| s.multiblade.iter().find(|e| e.component == c).unwrap();
        assert!(get(MultibladeComponent::Collective).amplitude < 1e-15);
        assert!(get(MultibladeComponent::Differential).amplitude < 1e-15);
        let (cos, sin) = (
            get(MultibladeComponent::Cosine(1)),
            get(MultibladeComponent::Sine(1)),
        );
        assert!((cos.amplitude - 1.0).abs() < 1e-15 && (sin.amplitude - 1.0).abs() < 1e-15);
        assert!(cos.phase.abs() < 1e-12 && (sin.phase + 90.0).abs() < 1e-12);
        for (q, e) in s.states.iter().enumerate() {
            let want = degrees(c64::from_polar(1.0, -2.0 * PI * q as f64 / 4.0));
            assert!(
                (e.phase - want).abs() < 1e-12,
                "blade {q}: {} vs {want}",
                e.phase
            );
        }
    }

    #[test]
    fn phases_are_in_the_half_open_interval() {
        assert_eq!(degrees(c64::new(-1.0, -0.0)), 180.0);
        assert_eq!(degrees(c64::new(-1.0, 0.0)), 180.0);
        assert_eq!(degrees(c64::new(0.0, -1.0)), -90.0);
    }
}
