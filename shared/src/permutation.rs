//! The blade permutation P of the paper's Eq. (22), generalized to several rotors.
//!
//! States are rotor-major, blade-major within a rotor (rotor 1's blades 1 … Q₁, rotor 2's
//! blades, …), then the shared states. Rotor r has Q_r identical blades of n_r states and
//! turns at the signed rational speed s_r = p_r/q_r relative to the reference azimuth ψ
//! (negative: the opposite sense of rotation). Then
//!
//! - the classical period T_c is the smallest T > 0 with s_r T/2π an integer for every r;
//! - the fast interval ΔT is the smallest T > 0 with s_r T Q_r/2π = k_r an integer for
//!   every r: over ΔT rotor r's blades move on by k_r places (k_r < 0 the other way);
//! - P = ⊕_r P_r^{k_r} ⊕ I, and on the periodic orbit x(ΔT) = P x(0) (Eq. 21);
//! - K = T_c/ΔT is an integer, and the multipliers over T_c are z̄^K.
//!
//! One rotor at speed 1 is the paper's case: T_c = 2π, ΔT = 2π/Q, k = 1, K = Q.
//!
//! P is never formed as a matrix: it is an index map, and the EFTM Pᵀ Φ11 is a row
//! permutation of Φ11.

/// A reduced fraction p/q with q > 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Ratio {
    pub num: i64,
    pub den: i64,
}

fn gcd(a: i64, b: i64) -> i64 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

fn lcm(a: i64, b: i64) -> i64 {
    if a == 0 || b == 0 {
        0
    } else {
        (a / gcd(a, b) * b).abs()
    }
}

impl Ratio {
    /// p/q reduced; None when q = 0.
    pub fn new(num: i64, den: i64) -> Option<Ratio> {
        if den == 0 {
            return None;
        }
        let g = gcd(num, den).max(1);
        let s = if den < 0 { -1 } else { 1 };
        Some(Ratio {
            num: s * num / g,
            den: s * den / g,
        })
    }

    pub fn int(n: i64) -> Ratio {
        Ratio { num: n, den: 1 }
    }

    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    pub fn is_integer(self) -> bool {
        self.den == 1
    }

    /// self · other, reduced.
    pub fn times(self, o: Ratio) -> Ratio {
        Ratio::new(self.num * o.num, self.den * o.den).expect("nonzero denominators")
    }

    /// The least positive common multiple of positive fractions a/b, c/d:
    /// lcm(a, c)/gcd(b, d).
    fn lcm(self, o: Ratio) -> Ratio {
        Ratio::new(lcm(self.num, o.num), gcd(self.den, o.den)).expect("nonzero")
    }

    /// "p/q", or "p" for an integer.
    pub fn text(self) -> String {
        if self.den == 1 {
            self.num.to_string()
        } else {
            format!("{}/{}", self.num, self.den)
        }
    }

    /// Parses "p", "p/q" or "-p/q".
    pub fn parse(s: &str) -> Option<Ratio> {
        let s = s.trim();
        match s.split_once('/') {
            None => s.parse::<i64>().ok().map(Ratio::int),
            Some((p, q)) => Ratio::new(p.trim().parse().ok()?, q.trim().parse().ok()?),
        }
    }
}

/// One rotor's block of the state vector.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RotorBlock {
    /// First state of the rotor's blade 1.
    pub offset: usize,
    pub blades: usize,
    pub states_per_blade: usize,
    /// s_r, relative to the reference azimuth.
    pub speed: Ratio,
    /// k_r: blade places rotor r moves on over the fast interval ΔT.
    pub shift: i64,
}

impl RotorBlock {
    pub fn states(&self) -> usize {
        self.blades * self.states_per_blade
    }

    /// The state range of this rotor.
    pub fn range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.states()
    }
}

/// The blade symmetry of a state vector of length `states` (see the module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BladeShift {
    rotors: Vec<RotorBlock>,
    states: usize,
    /// ΔT/2π and T_c/2π.
    interval: Ratio,
    period: Ratio,
}

/// Why a multirotor symmetry cannot be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SymmetryError {
    NoRotor,
    ZeroBlades {
        rotor: usize,
    },
    ZeroSpeed {
        rotor: usize,
    },
    TooManyStates {
        needed: usize,
        states: usize,
    },
    /// The fast interval or the period needs numbers beyond what the engine integrates
    /// (T_c/2π above 1000).
    TooLong {
        period: Ratio,
    },
}

impl std::fmt::Display for SymmetryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SymmetryError::NoRotor => write!(f, "at least one rotor"),
            SymmetryError::ZeroBlades { rotor } => write!(f, "rotor {rotor}: at least one blade"),
            SymmetryError::ZeroSpeed { rotor } => {
                write!(f, "rotor {rotor}: the speed must not be 0")
            }
            SymmetryError::TooManyStates { needed, states } => write!(
                f,
                "the rotors' blades need {needed} states, the system has {states}"
            ),
            SymmetryError::TooLong { period } => write!(
                f,
                "the common period is {} revolutions (at most 1000)",
                period.text()
            ),
        }
    }
}

impl std::error::Error for SymmetryError {}

impl BladeShift {
    /// One rotor at speed 1: `blades ≥ 1` blocks of `states_per_blade`, followed by
    /// `states - blades·states_per_blade` shared states. Panics if the blocks do not fit
    /// (callers validate input first).
    pub fn new(blades: usize, states_per_blade: usize, states: usize) -> BladeShift {
        assert!(blades >= 1, "at least one blade");
        assert!(
            blades * states_per_blade <= states,
            "blade blocks exceed the state vector"
        );
        BladeShift::rotors(&[(blades, states_per_blade, Ratio::int(1))], states)
            .expect("one rotor at speed 1")
    }

    /// Several rotors, each (blades, states per blade, speed), in state order.
    pub fn rotors(
        rotors: &[(usize, usize, Ratio)],
        states: usize,
    ) -> Result<BladeShift, SymmetryError> {
        if rotors.is_empty() {
            return Err(SymmetryError::NoRotor);
        }
        let mut period: Option<Ratio> = None;
        let mut interval: Option<Ratio> = None;
        for (r, &(q, _, s)) in rotors.iter().enumerate() {
            if q == 0 {
                return Err(SymmetryError::ZeroBlades { rotor: r + 1 });
            }
            if s.num == 0 {
                return Err(SymmetryError::ZeroSpeed { rotor: r + 1 });
            }
            // s T/2π ∈ Z ⇔ T/2π ∈ (q/|p|) Z; s T Q/2π ∈ Z ⇔ T/2π ∈ (q/(|p| Q)) Z.
            let own_period = Ratio::new(s.den, s.num.abs()).expect("nonzero");
            let own_interval = Ratio::new(s.den, s.num.abs() * q as i64).expect("nonzero");
            period = Some(period.map_or(own_period, |p| p.lcm(own_period)));
            interval = Some(interval.map_or(own_interval, |p| p.lcm(own_interval)));
        }
        let (period, interval) = (period.expect("one rotor"), interval.expect("one rotor"));
        if period.value() > 1000.0 {
            return Err(SymmetryError::TooLong { period });
        }
        let needed: usize = rotors.iter().map(|&(q, n, _)| q * n).sum();
        if needed > states {
            return Err(SymmetryError::TooManyStates { needed, states });
        }
        let mut offset = 0;
        let blocks = rotors
            .iter()
            .map(|&(q, n, s)| {
                let k = s.times(interval).times(Ratio::int(q as i64));
                debug_assert!(k.is_integer());
                let b = RotorBlock {
                    offset,
                    blades: q,
                    states_per_blade: n,
                    speed: s,
                    shift: k.num,
                };
                offset += q * n;
                b
            })
            .collect();
        Ok(BladeShift {
            rotors: blocks,
            states,
            interval,
            period,
        })
    }

    /// No symmetry: Q = 1, P = I.
    pub fn identity(states: usize) -> BladeShift {
        BladeShift::new(1, states, states)
    }

    /// The rotors, in state order.
    pub fn rotor_blocks(&self) -> &[RotorBlock] {
        &self.rotors
    }

    /// Q of a single rotor at speed 1 (the paper's case); for several rotors, the
    /// symmetry order K = T_c/ΔT.
    pub fn blades(&self) -> usize {
        if self.is_single() {
            self.rotors[0].blades
        } else {
            self.order()
        }
    }

    /// One rotor at speed 1.
    pub fn is_single(&self) -> bool {
        self.rotors.len() == 1 && self.rotors[0].speed == Ratio::int(1)
    }

    /// States per blade of the first rotor.
    pub fn states_per_blade(&self) -> usize {
        self.rotors[0].states_per_blade
    }

    pub fn states(&self) -> usize {
        self.states
    }

    /// Number of shared (non-blade) states at the end of the vector.
    pub fn shared_states(&self) -> usize {
        self.states - self.rotors.iter().map(RotorBlock::states).sum::<usize>()
    }

    /// States in blade blocks (all rotors).
    pub fn blade_states(&self) -> usize {
        self.states - self.shared_states()
    }

    /// ΔT/2π and T_c/2π as fractions.
    pub fn interval_revs(&self) -> Ratio {
        self.interval
    }

    pub fn period_revs(&self) -> Ratio {
        self.period
    }

    /// ΔT, the fast theory's shooting interval.
    pub fn fast_interval(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.interval.num as f64 / self.interval.den as f64
    }

    /// T_c, the classical period.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.period.num as f64 / self.period.den as f64
    }

    /// K = T_c/ΔT: the multipliers over T_c are the EFTM eigenvalues to this power.
    pub fn order(&self) -> usize {
        let k = Ratio::new(
            self.period.num * self.interval.den,
            self.period.den * self.interval.num,
        )
        .expect("nonzero");
        debug_assert!(k.is_integer());
        k.num as usize
    }

    /// Steps per 2π must be a multiple of this for a whole number of steps per ΔT (and
    /// then per T_c): the denominator of ΔT/2π (Q for one rotor).
    pub fn step_multiple(&self) -> usize {
        self.interval.den as usize
    }

    /// The rotor whose blades hold state `i` (None for a shared state).
    pub fn rotor_of(&self, i: usize) -> Option<usize> {
        self.rotors.iter().position(|b| b.range().contains(&i))
    }

    /// The source index of entry `r` of `P x`: `(P x)[r] = x[source(r)]`.
    pub fn source(&self, r: usize) -> usize {
        for b in &self.rotors {
            if b.range().contains(&r) {
                let nb = b.states_per_blade;
                if nb == 0 {
                    return r;
                }
                let local = r - b.offset;
                let (q, i) = ((local / nb) as i64, local % nb);
                let to = (q + b.shift).rem_euclid(b.blades as i64) as usize;
                return b.offset + to * nb + i;
            }
        }
        r
    }

    /// `out = P x`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate().take(self.states) {
            *o = x[self.source(r)];
        }
    }

    /// `out = Pᵀ x`.
    pub fn apply_transpose(&self, x: &[f64], out: &mut [f64]) {
        for r in 0..self.states {
            out[self.source(r)] = x[r];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_matches_eq_22_and_is_orthogonal() {
        // Q = 3 blades of 2 states plus one shared state.
        let p = BladeShift::new(3, 2, 7);
        let x = [10.0, 11.0, 20.0, 21.0, 30.0, 31.0, 99.0];
        let mut px = [0.0; 7];
        p.apply(&x, &mut px);
        assert_eq!(px, [20.0, 21.0, 30.0, 31.0, 10.0, 11.0, 99.0]);
        let mut back = [0.0; 7];
        p.apply_transpose(&px, &mut back);
        assert_eq!(back, x);
        // P^Q = I.
        let mut y = x;
        for _ in 0..3 {
            let mut t = [0.0; 7];
            p.apply(&y, &mut t);
            y = t;
        }
        assert_eq!(y, x);
        assert_eq!((p.order(), p.step_multiple(), p.blades()), (3, 3, 3));
        assert!((p.fast_interval() - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-15);
    }

    #[test]
    fn identity_is_identity() {
        let p = BladeShift::identity(4);
        let x = [1.0, 2.0, 3.0, 4.0];
        let mut o = [0.0; 4];
        p.apply(&x, &mut o);
        assert_eq!(o, x);
    }

    /// The configurations: T_c, ΔT, k_r and K worked by hand.
    #[test]
    fn multirotor_intervals_and_shifts() {
        let r = |p, q| Ratio::new(p, q).unwrap();
        // Main Q = 4 at 1, tail Q = 2 at 5: ΔT/2π = lcm(1/4, 1/10) = 1/2, T_c = 2π,
        // k = (2, 5), K = 2.
        let s = BladeShift::rotors(&[(4, 2, r(1, 1)), (2, 2, r(5, 1))], 12).unwrap();
        assert_eq!((s.interval_revs(), s.period_revs()), (r(1, 2), r(1, 1)));
        assert_eq!(
            s.rotor_blocks().iter().map(|b| b.shift).collect::<Vec<_>>(),
            vec![2, 5]
        );
        assert_eq!((s.order(), s.step_multiple()), (2, 2));
        // Tail blade 0 takes blade (0 + 5) mod 2 = 1's states.
        assert_eq!(s.source(8), 10);
        assert_eq!(s.source(0), 4);
        // Tandem, Q = 3 at ±1: ΔT = 2π/3, k = (1, −1).
        let s = BladeShift::rotors(&[(3, 1, r(1, 1)), (3, 1, r(-1, 1))], 7).unwrap();
        assert_eq!(s.interval_revs(), r(1, 3));
        assert_eq!(s.rotor_blocks()[1].shift, -1);
        assert_eq!(s.source(3), 5);
        assert_eq!(s.source(6), 6);
        // Speeds 1 and 3/2 with Q = 3 and 2: ΔT = 2π/3, T_c = 4π, K = 6, k = (1, 1).
        let s = BladeShift::rotors(&[(3, 1, r(1, 1)), (2, 1, r(3, 2))], 5).unwrap();
        assert_eq!(
            (s.interval_revs(), s.period_revs(), s.order()),
            (r(1, 3), r(2, 1), 6)
        );
        assert_eq!(s.rotor_blocks()[1].shift, 1);
        // P^K = I over the common period.
        let x: Vec<f64> = (0..5).map(|i| i as f64).collect();
        let mut y = x.clone();
        for _ in 0..s.order() {
            let mut t = vec![0.0; 5];
            s.apply(&y, &mut t);
            y = t;
        }
        assert_eq!(y, x);
        assert!(BladeShift::rotors(&[(3, 1, r(0, 1))], 3).is_err());
        assert!(BladeShift::rotors(&[(3, 2, r(1, 1))], 5).is_err());
        assert_eq!(Ratio::parse(" -9/6 "), Some(r(-3, 2)));
        assert_eq!(Ratio::parse("4"), Some(r(4, 1)));
        assert_eq!(Ratio::parse("1/0"), None);
    }
}
