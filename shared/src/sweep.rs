//! Mode tracking across a parameter sweep: modes of consecutive points are matched by the
//! modal assurance criterion of their eigenvectors, MAC(a, b) = |aᴴb|² / (|a|²|b|²), with
//! frequency and damping as a tie-breaker, by an optimal (minimum-cost) assignment rather
//! than greedily, so two closely spaced modes cannot swap. Each track keeps one id; its
//! label is the majority label of its points; a change of sign of its damping is a
//! crossing located by linear interpolation in the parameter.
//!
//! Eigenvectors of different points are compared on the states the two points share by
//! name (a sweep over the wake harmonics changes the wake states, not the blade ones).
//! Which states those are is the caller's choice; [`shape`] gives a system's frequency
//! states (a rotor's blade displacements) weighted as the system weighs them - on all
//! states a rotor's ONERA components, 30-50 times the displacements in a blade mode and
//! quick to change with stall, would decide the match.

use crate::stability::Verdict;
use faer::c64;
use std::collections::HashMap;

/// The part of an eigenvector tracking compares, with its state names: the system's
/// frequency states, each component times its `frequency_state_weight`.
pub fn shape<S: crate::system::PeriodicSystem>(
    system: &S,
    names: &[String],
    vector: &[c64],
) -> (Vec<String>, Vec<c64>) {
    system
        .frequency_states()
        .into_iter()
        .map(|i| {
            (
                names[i].clone(),
                vector[i] * system.frequency_state_weight(i),
            )
        })
        .unzip()
}

/// The modes of an analysis as the tracker takes them, with the names of the states they
/// are compared on ([`shape`]).
pub fn point_modes<S: crate::system::PeriodicSystem>(
    system: &S,
    analysis: &crate::analysis::Analysis,
) -> (Vec<String>, Vec<PointMode>) {
    let names = system.state_names();
    let shape_names = system
        .frequency_states()
        .into_iter()
        .map(|i| names[i].clone())
        .collect();
    let modes = analysis
        .modes
        .iter()
        .zip(&analysis.labels)
        .map(|(m, l)| PointMode {
            damping: m.damping,
            // An unconverged Krylov pair's σ is not a damping: no bound, so neutral, and
            // no crossing is drawn from it.
            damping_tolerance: if m.converged {
                m.damping_tolerance
            } else {
                f64::INFINITY
            },
            frequency: m.frequency,
            frame_frequency: m.frame_frequency,
            primary: m.primary,
            multiplier: m.multiplier,
            label: l.clone(),
            vector: shape(system, &names, &m.vector).1,
        })
        .collect();
    (shape_names, modes)
}

/// MAC of two vectors (0 when either is zero).
pub fn mac(a: &[c64], b: &[c64]) -> f64 {
    let mut ab = c64::new(0.0, 0.0);
    let (mut aa, mut bb) = (0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += x.conj() * y;
        aa += x.norm_sqr();
        bb += y.norm_sqr();
    }
    if aa == 0.0 || bb == 0.0 {
        0.0
    } else {
        ab.norm_sqr() / (aa * bb)
    }
}

/// Minimum-cost assignment of rows to distinct columns (rows ≤ columns): `out[i]` is row
/// i's column. The Hungarian method with potentials, O(rows² · columns).
pub fn assignment(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    if n == 0 {
        return Vec::new();
    }
    let m = cost[0].len();
    assert!(n <= m, "assignment needs rows ≤ columns");
    // 1-based arrays of the classical formulation; column 0 is a virtual start.
    let (mut u, mut v) = (vec![0.0; n + 1], vec![0.0; m + 1]);
    let mut owner = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        owner[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = owner[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[owner[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if owner[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            owner[j0] = owner[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![0; n];
    for j in 1..=m {
        if owner[j] > 0 {
            out[owner[j] - 1] = j - 1;
        }
    }
    out
}

/// One mode of one sweep point, as the tracker sees it.
#[derive(Clone, Debug)]
pub struct PointMode {
    pub damping: f64,
    /// The damping's error bound ([`crate::stability::damping_tolerance`]).
    pub damping_tolerance: f64,
    /// Per rev (the member's own frequency in the theory's frame).
    pub frequency: f64,
    /// The physical mode's frequencies in both frames.
    pub frame_frequency: crate::stability::FrameFrequency,
    /// The member of its conjugate pair that is tracked (every real eigenvalue is).
    pub primary: bool,
    pub multiplier: c64,
    pub label: Option<String>,
    pub vector: Vec<c64>,
}

/// A mode placed on a track.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    pub track: usize,
    pub damping: f64,
    pub damping_tolerance: f64,
    pub verdict: Verdict,
    pub frequency: f64,
    pub frame_frequency: crate::stability::FrameFrequency,
    pub multiplier: c64,
    pub label: Option<String>,
    /// MAC with the track's mode at the previous point (None at a track's first point).
    pub mac: Option<f64>,
}

/// A track across the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    pub id: usize,
    /// The majority label of its points.
    pub label: Option<String>,
    /// Every point on the track.
    pub points: Vec<TrackPoint>,
    /// Parameter values where the damping crosses zero between a stable and an unstable
    /// point (linear interpolation between the two): a damping inside its neutral band
    /// (|σ| ≤ tolerance) is no crossing.
    pub crossings: Vec<f64>,
    /// Parameter intervals over which the track is unstable (σ above its tolerance), as
    /// [from, to]: from a crossing or the first unstable point to a crossing or the last
    /// unstable point.
    pub unstable_between: Vec<[f64; 2]>,
}

/// One point of a track.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackPoint {
    /// The sweep point's index.
    pub point: usize,
    pub damping: f64,
    pub damping_tolerance: f64,
    /// The physical mode's frequencies (rotating ≥ 0, nonrotating = rotating + p).
    pub frame_frequency: crate::stability::FrameFrequency,
}

impl TrackPoint {
    pub fn verdict(&self) -> Verdict {
        Verdict::of(self.damping, self.damping_tolerance)
    }
}

/// Follows modes from point to point (see the module docs).
#[derive(Default)]
pub struct Tracker {
    /// The previous point: (track, mode, state names).
    last: Option<(Vec<usize>, Vec<PointMode>, Vec<String>)>,
    labels: Vec<Vec<Option<String>>>,
    points: Vec<Vec<TrackPoint>>,
    values: Vec<f64>,
}

/// Weight of the frequency and damping distance against 1 − MAC in the assignment cost.
const TIE_BREAK: f64 = 0.05;

impl Tracker {
    pub fn new() -> Tracker {
        Tracker::default()
    }

    /// Places the modes of the point at parameter `value` (state names `names`) on tracks.
    /// Only one member of each complex-conjugate pair is tracked, the primary one (rotating
    /// frequency ≥ 0; every real eigenvalue): the other carries the same damping. Which
    /// member that is may change between points, so the vectors are compared up to
    /// conjugation, max(MAC(a, b), MAC(a, b̄)).
    pub fn push(&mut self, value: f64, names: &[String], modes: &[PointMode]) -> Vec<Tracked> {
        let point = self.values.len();
        self.values.push(value);
        let modes: Vec<PointMode> = modes.iter().filter(|m| m.primary).cloned().collect();
        let mut tracks = vec![usize::MAX; modes.len()];
        let mut macs = vec![None; modes.len()];
        if let Some((prev_tracks, prev, prev_names)) = &self.last {
            // The shared states by name.
            let here: HashMap<&str, usize> = names
                .iter()
                .enumerate()
                .map(|(i, s)| (s.as_str(), i))
                .collect();
            let common: Vec<(usize, usize)> = prev_names
                .iter()
                .enumerate()
                .filter_map(|(i, s)| here.get(s.as_str()).map(|&j| (i, j)))
                .collect();
            let pick = |v: &[c64], first: bool| -> Vec<c64> {
                common
                    .iter()
                    .map(|&(i, j)| v[if first { i } else { j }])
                    .collect()
            };
            let a: Vec<Vec<c64>> = prev.iter().map(|m| pick(&m.vector, true)).collect();
            let b: Vec<Vec<c64>> = modes.iter().map(|m| pick(&m.vector, false)).collect();
            let (rows, cols, transposed) = if a.len() <= b.len() {
                (a.len(), b.len(), false)
            } else {
                (b.len(), a.len(), true)
            };
            let mut cost = vec![vec![0.0; cols]; rows];
            let mut macm = vec![vec![0.0; cols]; rows];
            for (r, row) in cost.iter_mut().enumerate() {
                for (c, x) in row.iter_mut().enumerate() {
                    let (i, j) = if transposed { (c, r) } else { (r, c) };
                    let bc: Vec<c64> = b[j].iter().map(|z| z.conj()).collect();
                    let mc = mac(&a[i], &b[j]).max(mac(&a[i], &bc));
                    let (p, q) = (&prev[i], &modes[j]);
                    let df = (p.frequency - q.frequency).abs() / (1.0 + p.frequency.abs());
                    let dd = (p.damping - q.damping).abs() / (0.01 + p.damping.abs());
                    *x = (1.0 - mc) + TIE_BREAK * (df.min(1.0) + dd.min(1.0));
                    macm[r][c] = mc;
                }
            }
            for (r, c) in assignment(&cost).into_iter().enumerate() {
                let (i, j) = if transposed { (c, r) } else { (r, c) };
                tracks[j] = prev_tracks[i];
                macs[j] = Some(macm[r][c]);
            }
        }
        for t in tracks.iter_mut() {
            if *t == usize::MAX {
                *t = self.labels.len();
                self.labels.push(Vec::new());
                self.points.push(Vec::new());
            }
        }
        let out: Vec<Tracked> = modes
            .iter()
            .zip(&tracks)
            .zip(&macs)
            .map(|((m, &t), &mc)| {
                self.labels[t].push(m.label.clone());
                self.points[t].push(TrackPoint {
                    point,
                    damping: m.damping,
                    damping_tolerance: m.damping_tolerance,
                    frame_frequency: m.frame_frequency,
                });
                Tracked {
                    track: t,
                    damping: m.damping,
                    damping_tolerance: m.damping_tolerance,
                    verdict: Verdict::of(m.damping, m.damping_tolerance),
                    frequency: m.frequency,
                    frame_frequency: m.frame_frequency,
                    multiplier: m.multiplier,
                    label: m.label.clone(),
                    mac: mc,
                }
            })
            .collect();
        self.last = Some((tracks, modes, names.to_vec()));
        out
    }

    /// The tracks so far, with majority labels and damping crossings.
    pub fn tracks(&self) -> Vec<Track> {
        (0..self.labels.len())
            .map(|id| {
                let mut count: HashMap<&Option<String>, usize> = HashMap::new();
                for l in &self.labels[id] {
                    *count.entry(l).or_default() += 1;
                }
                // Majority; ties go to the label seen first.
                let mut best: Option<(&Option<String>, usize)> = None;
                for l in &self.labels[id] {
                    let c = count[l];
                    if best.is_none_or(|(_, bc)| c > bc) {
                        best = Some((l, c));
                    }
                }
                let pts = self.points[id].clone();
                let (crossings, unstable) = crossings(&pts, &self.values);
                Track {
                    id,
                    label: best.and_then(|(l, _)| l.clone()),
                    points: pts,
                    crossings,
                    unstable_between: unstable,
                }
            })
            .collect()
    }
}

/// The crossings of a track and its unstable intervals (see [`Track`]): neutral points
/// (|σ| ≤ tolerance) decide nothing; a crossing lies between a stable point and the next
/// unstable one, or an unstable point and the next stable one.
fn crossings(pts: &[TrackPoint], values: &[f64]) -> (Vec<f64>, Vec<[f64; 2]>) {
    let mut crossings = Vec::new();
    let mut unstable = Vec::new();
    // The last decided point: (value, damping, verdict), and where the open unstable
    // interval began.
    let mut last: Option<(f64, f64, Verdict)> = None;
    let mut open: Option<f64> = None;
    let mut last_unstable = None;
    for p in pts {
        let x = values[p.point];
        let v = p.verdict();
        if v == Verdict::Neutral {
            continue;
        }
        match (last, v) {
            (None, Verdict::Unstable) => open = Some(x),
            (Some((xp, dp, vp)), _) if vp != v => {
                let xc = xp + (x - xp) * dp / (dp - p.damping);
                crossings.push(xc);
                if v == Verdict::Unstable {
                    open = Some(xc);
                } else if let Some(a) = open.take() {
                    unstable.push([a, xc]);
                }
            }
            _ => {}
        }
        if v == Verdict::Unstable {
            last_unstable = Some(x);
        }
        last = Some((x, p.damping, v));
    }
    if let (Some(a), Some(b)) = (open, last_unstable) {
        unstable.push([a, b]);
    }
    (crossings, unstable)
}

/// The start of the next point's Newton iteration from the trims before it: the last
/// trim, or the secant through the last two (in the parameter) when both exist.
pub fn extrapolate(history: &[(f64, Vec<f64>)], value: f64) -> Option<Vec<f64>> {
    match history {
        [] => None,
        [.., (_, s)] if history.len() == 1 => Some(s.clone()),
        [.., (v0, s0), (v1, s1)] => {
            if s0.len() != s1.len() || v1 == v0 {
                return Some(s1.clone());
            }
            let t = (value - v1) / (v1 - v0);
            Some(s1.iter().zip(s0).map(|(b, a)| b + t * (b - a)).collect())
        }
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_is_optimal_not_greedy() {
        // Greedy takes (0, 0) = 1 and must then pay 100; the optimum pays 2 + 2.
        let cost = vec![vec![1.0, 2.0], vec![2.0, 100.0]];
        assert_eq!(assignment(&cost), vec![1, 0]);
        // Against brute force on random 5 × 6 problems.
        let mut seed = 7u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..50 {
            let cost: Vec<Vec<f64>> = (0..5).map(|_| (0..6).map(|_| rand()).collect()).collect();
            let a = assignment(&cost);
            let got: f64 = a.iter().enumerate().map(|(i, &j)| cost[i][j]).sum();
            let mut best = f64::INFINITY;
            let mut perm = vec![0usize; 5];
            fn rec(
                k: usize,
                used: &mut [bool],
                perm: &mut [usize],
                c: &[Vec<f64>],
                best: &mut f64,
            ) {
                if k == perm.len() {
                    let s: f64 = perm.iter().enumerate().map(|(i, &j)| c[i][j]).sum();
                    *best = best.min(s);
                    return;
                }
                for j in 0..used.len() {
                    if !used[j] {
                        used[j] = true;
                        perm[k] = j;
                        rec(k + 1, used, perm, c, best);
                        used[j] = false;
                    }
                }
            }
            rec(0, &mut [false; 6], &mut perm, &cost, &mut best);
            assert!((got - best).abs() < 1e-12, "{got} vs {best}");
        }
    }

    #[test]
    fn mac_of_parallel_and_orthogonal_vectors() {
        let a = [c64::new(1.0, 0.0), c64::new(0.0, 2.0)];
        let b = [c64::new(0.0, 3.0), c64::new(-6.0, 0.0)];
        assert!((mac(&a, &b) - 1.0).abs() < 1e-15);
        let c = [c64::new(0.0, 2.0), c64::new(1.0, 0.0)];
        assert!(mac(&a, &c) < 1e-15);
    }

    fn one_mode(d: f64, tol: f64) -> PointMode {
        PointMode {
            damping: d,
            damping_tolerance: tol,
            frequency: 1.0,
            frame_frequency: crate::stability::FrameFrequency {
                rotating: 1.0,
                nonrotating: 1.0,
                nominal: false,
            },
            primary: true,
            multiplier: c64::new(0.5, 0.5),
            label: Some("m".into()),
            vector: vec![c64::new(1.0, 0.0)],
        }
    }

    fn track_of(points: &[(f64, f64, f64)]) -> Track {
        let mut t = Tracker::new();
        let names = vec!["x".to_string()];
        for &(v, d, tol) in points {
            t.push(v, &names, &[one_mode(d, tol)]);
        }
        let mut tr = t.tracks();
        assert_eq!(tr.len(), 1);
        tr.remove(0)
    }

    #[test]
    fn crossings_are_interpolated() {
        let tr = track_of(&[
            (0.0, -0.2, 0.0),
            (1.0, 0.2, 0.0),
            (2.0, 0.1, 0.0),
            (3.0, -0.1, 0.0),
        ]);
        assert_eq!(tr.crossings, vec![0.5, 2.5]);
        assert_eq!(tr.unstable_between, vec![[0.5, 2.5]]);
    }

    /// Round-off around zero (a neutral mode) is no crossing and no instability; a track
    /// that leaves the band does cross, interpolated between the decided points.
    #[test]
    fn the_neutral_band_decides_nothing() {
        let tr = track_of(&[
            (5.0, 3e-15, 1e-13),
            (6.0, -2e-15, 1e-13),
            (7.0, 4e-15, 1e-13),
        ]);
        assert!(
            tr.crossings.is_empty() && tr.unstable_between.is_empty(),
            "{tr:?}"
        );
        let tr = track_of(&[(0.0, -0.2, 1e-3), (1.0, 1e-4, 1e-3), (2.0, 0.2, 1e-3)]);
        assert_eq!(tr.crossings, vec![1.0]);
        assert_eq!(tr.unstable_between, vec![[1.0, 2.0]]);
        // Unstable from the start, then neutral: unstable over the unstable points only.
        let tr = track_of(&[(0.0, 0.2, 1e-3), (1.0, 0.1, 1e-3), (2.0, 1e-5, 1e-3)]);
        assert!(tr.crossings.is_empty());
        assert_eq!(tr.unstable_between, vec![[0.0, 1.0]]);
    }
}

#[cfg(test)]
mod crossing {
    use super::*;

    /// Two undamped-alike oscillators, one at 1/rev and one swept through it (equal
    /// damping, no coupling): the tracks follow the eigenvectors through the crossing, so
    /// the fixed oscillator keeps its track while the frequency order changes.
    #[test]
    fn tracks_follow_eigenvectors_through_a_frequency_crossing() {
        let mut t = Tracker::new();
        let names: Vec<String> = ["x1", "x2", "v1", "v2"].map(String::from).to_vec();
        let mut fixed_track = None;
        for w2 in [0.8, 0.9, 0.97, 0.995, 1.005, 1.03, 1.1, 1.2] {
            let c = 0.02;
            let a = faer::mat![
                [0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
                [-1.0, 0.0, -c, 0.0],
                [0.0, -w2 * w2, 0.0, -c],
            ];
            let evd = a.eigen().unwrap();
            let s = evd.S().column_vector();
            let u = evd.U();
            let modes: Vec<PointMode> = (0..4)
                .map(|k| {
                    let z = s[k];
                    let mult = (z * 2.0 * std::f64::consts::PI).exp();
                    PointMode {
                        damping: z.re,
                        damping_tolerance: 1e-12,
                        frequency: z.im,
                        frame_frequency: crate::stability::FrameFrequency {
                            rotating: z.im.abs(),
                            nonrotating: z.im.abs(),
                            nominal: false,
                        },
                        // One member of each pair: the one with the positive frequency.
                        primary: z.im > 0.0,
                        multiplier: c64::new(mult.re, z.im),
                        label: None,
                        vector: (0..4).map(|i| u[(i, k)]).collect(),
                    }
                })
                .collect();
            let placed = t.push(w2, &names, &modes);
            assert_eq!(placed.len(), 2, "one member per conjugate pair");
            // The mode of oscillator 1: its x1 component dominates.
            let one = modes
                .iter()
                .filter(|m| m.frequency > 0.0)
                .position(|m| m.vector[0].norm() > m.vector[1].norm())
                .unwrap();
            let id = placed[one].track;
            assert!((placed[one].frequency - (1.0 - c * c / 4.0).sqrt()).abs() < 1e-9);
            match fixed_track {
                None => fixed_track = Some(id),
                Some(f) => assert_eq!(id, f, "at ω2 = {w2} the fixed oscillator changed track"),
            }
            if let Some(m) = placed[one].mac {
                assert!(m > 1.0 - 1e-9, "MAC {m}");
            }
        }
    }
}
