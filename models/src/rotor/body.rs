//! The rotor on a moving support (docs/rotor-body.md): the body's degrees of freedom x, y,
//! roll and pitch, what each blade is told of the hub's motion ([`HubMotion`]), what it
//! returns to the body ([`BodyOut`]: its hub loads and how they and its accelerations
//! depend on the body's accelerations), and the body's equations (§4), solved together
//! with the blades' through that dependence (§5).
//!
//! Vectors are 3-arrays in body axes (X aft, Y starboard, Z up; the hub frame of
//! docs/rotor-model.md) or in a blade's rotating axes (x outboard at zero lag, y in the sense
//! of rotation, z up); [`to_blade`] and [`to_body`] turn one into the other by the blade's
//! azimuth.

use floquet_shared::dual::Real;

/// A body degree of freedom, in the order its states follow the wake.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyAxis {
    /// Translation along X (aft).
    X,
    /// Translation along Y (starboard).
    Y,
    /// Rotation about an axis through the pivot parallel to X, right-handed.
    Roll,
    /// Rotation about an axis through the pivot parallel to Y, right-handed.
    Pitch,
}

impl BodyAxis {
    pub const ALL: [BodyAxis; 4] = [BodyAxis::X, BodyAxis::Y, BodyAxis::Roll, BodyAxis::Pitch];

    /// The case key and state name (`body.x`, `body.roll`, ...).
    pub fn name(self) -> &'static str {
        match self {
            BodyAxis::X => "x",
            BodyAxis::Y => "y",
            BodyAxis::Roll => "roll",
            BodyAxis::Pitch => "pitch",
        }
    }

    /// The slot of this axis in the fixed-size arrays of [`BodyOut`].
    pub fn slot(self) -> usize {
        self as usize
    }

    /// Whether it is a rotation (its size is an inertia, not a mass).
    pub fn rotation(self) -> bool {
        matches!(self, BodyAxis::Roll | BodyAxis::Pitch)
    }

    /// The hub's acceleration and the body's angular acceleration per unit acceleration of
    /// this coordinate, as the components of [`HubAccel`], for a hub at `p` from the pivot
    /// (body axes, §2; docs/rotorcraft.md §3): a_h = (x″, y″, 0) + α × p.
    pub(crate) fn unit_acceleration_at(self, p: [f64; 3]) -> [f64; HUB_COMPONENTS] {
        match self {
            BodyAxis::X => [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            BodyAxis::Y => [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            // X × p, Y × p.
            BodyAxis::Roll => [0.0, -p[2], p[1], 1.0, 0.0, 0.0],
            BodyAxis::Pitch => [p[2], 0.0, -p[0], 0.0, 1.0, 0.0],
        }
    }

    /// [`Self::unit_acceleration_at`] for the hub `height` above the pivot: the hub moves
    /// with (x + hθ, y − hφ, 0).
    fn unit_acceleration(self, height: f64) -> [f64; HUB_COMPONENTS] {
        self.unit_acceleration_at([0.0, 0.0, height])
    }
}

/// The components of the hub's acceleration a_h and the body's angular acceleration α that
/// a blade responds to (the rotor's hub axes: x, y in the disk plane, z along the shaft):
/// the blades' slopes are per unit of each (docs/rotor-body.md §5), the body turns its own
/// accelerations into them. A rotor on its own support moves in its disk plane only (X, Y,
/// RotX, RotY); a rotor of a rotorcraft can also heave along its shaft and turn about it
/// (docs/rotorcraft.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum HubAccel {
    /// a_h along X.
    X = 0,
    /// a_h along Y.
    Y = 1,
    /// a_h along the shaft Z.
    Z = 2,
    /// α about X.
    RotX = 3,
    /// α about Y.
    RotY = 4,
    /// α about the shaft Z.
    RotZ = 5,
}

/// The number of [`HubAccel`] components.
pub const HUB_COMPONENTS: usize = 6;

/// One body degree of freedom: the support alone is a mass (or inertia) on a spring and
/// a damper to ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyDof {
    pub axis: BodyAxis,
    /// M / m_b (x, y) or I / (m_b R²) (roll, pitch): blades excluded.
    pub mass: f64,
    /// √(K/M) / Ω, per rev.
    pub frequency: f64,
    /// C / (2√(KM)).
    pub damping: f64,
}

impl BodyDof {
    /// Its size, frequency and damping, each named by its case key (`body.x.mass`).
    pub(crate) fn validate(&self) -> Result<(), crate::ParamError> {
        use crate::check;
        let key = |k: &str| format!("body.{}.{k}", self.axis.name());
        let size = if self.axis.rotation() {
            "inertia"
        } else {
            "mass"
        };
        check::positive(&key(size), self.mass)?;
        check::within(&key(size), self.mass, 0.0, true, 1e6, size)?;
        check::within(
            &key("frequency"),
            self.frequency,
            0.0,
            true,
            100.0,
            "ω per rev",
        )?;
        check::within(&key("damping"), self.damping, 0.0, false, 10.0, "ζ")?;
        Ok(())
    }
}

/// `[body]`: the support's degrees of freedom (in [`BodyAxis`] order) and the pivot.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyParams {
    /// h / R: the roll and pitch pivot is this far below the hub centre.
    pub height: f64,
    pub dofs: Vec<BodyDof>,
}

/// Most body degrees of freedom (x, y, roll, pitch).
pub const MAX_BODY: usize = 4;

/// What a blade is told of the body's motion (body axes, per R and per Ω; §2-3).
#[derive(Clone, Copy, Debug)]
pub(crate) struct HubMotion<D> {
    /// The hub centre's velocity (ẋ + hθ̇, ẏ − hφ̇, 0).
    pub velocity: [D; 3],
    /// The body's angular velocity (φ̇, θ̇, 0).
    pub rate: [D; 3],
    /// The body's attitude (φ, θ, 0): it turns the free stream seen in body axes.
    pub attitude: [D; 3],
    /// Whether the hub translates in its disk plane (a_X or a_Y can be nonzero), heaves
    /// along its shaft (a_Z), tilts (α_X or α_Y) or turns about its shaft (α_Z): a blade
    /// computes the slopes of each only when it is needed.
    pub translates: bool,
    pub heaves: bool,
    pub rotates: bool,
    pub yaws: bool,
}

/// A blade's loads on the hub and its accelerations as functions of the hub's
/// accelerations: value at a_h = α = 0 plus a slope per [`HubAccel`] component.
pub(crate) struct BodyOut<'a, D> {
    /// Per structural coordinate of the blade, d(q̈)/d(component), by [`HubAccel`].
    pub accel_slope: &'a mut [[D; HUB_COMPONENTS]],
    /// Σ over the blades so far of the force and the moment about the hub centre on the
    /// hub (body axes; force per m_b RΩ², moment per m_b R²Ω²) at a_h = α = 0.
    pub loads: &'a mut [D; 6],
    /// Their slopes per [`HubAccel`] component.
    pub load_slope: &'a mut [[D; 6]; HUB_COMPONENTS],
}

impl<D: Real> BodyOut<'_, D> {
    /// Subtracts a blade's inertial reaction (force, moment; blade axes) per unit of the
    /// components `k` = (along body X, along body Y), given it per unit along the blade's
    /// x and y, from the load slopes.
    #[inline(always)]
    pub(crate) fn subtract_reaction(
        &mut self,
        k: [HubAccel; 2],
        az: (f64, f64),
        [(fx, mx), (fy, my)]: [([D; 3], [D; 3]); 2],
    ) {
        let turn = |a: [D; 3], b: [D; 3]| {
            let (mut p, mut q) = (a, b);
            for i in 0..3 {
                (p[i], q[i]) = basis_to_body(a[i], b[i], az);
            }
            (to_body(p, az), to_body(q, az))
        };
        let (f_x, f_y) = turn(fx, fy);
        let (m_x, m_y) = turn(mx, my);
        let (kx, ky) = (k[0] as usize, k[1] as usize);
        for i in 0..3 {
            self.load_slope[kx][i] -= f_x[i];
            self.load_slope[kx][3 + i] -= m_x[i];
            self.load_slope[ky][i] -= f_y[i];
            self.load_slope[ky][3 + i] -= m_y[i];
        }
    }

    /// Subtracts a blade's inertial reaction (force, moment; blade axes) per unit of the
    /// shaft component `k` (Z or RotZ: the blade's z is the hub's) from the load slopes.
    #[inline(always)]
    pub(crate) fn subtract_axial_reaction(
        &mut self,
        k: HubAccel,
        az: (f64, f64),
        (f, m): ([D; 3], [D; 3]),
    ) {
        let (f, m) = (to_body(f, az), to_body(m, az));
        let k = k as usize;
        for i in 0..3 {
            self.load_slope[k][i] -= f[i];
            self.load_slope[k][3 + i] -= m[i];
        }
    }
}

/// A slope per unit (a_h, α) along the blade's x and y axes, `(x, y)`, turned into the
/// slopes per unit along body X and Y, for a blade at azimuth (sin ψ, cos ψ): body X is
/// (cos ψ, −sin ψ) in blade axes, body Y is (sin ψ, cos ψ).
#[inline(always)]
pub(crate) fn basis_to_body<D: Real>(x: D, y: D, (s, c): (f64, f64)) -> (D, D) {
    (x * c - y * s, x * s + y * c)
}

#[inline(always)]
pub(crate) fn dot<D: Real>(a: [D; 3], b: [D; 3]) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub(crate) fn cross<D: Real>(a: [D; 3], b: [D; 3]) -> [D; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// a × b with a constant.
#[inline(always)]
pub(crate) fn cross_c<D: Real>(a: [f64; 3], b: [D; 3]) -> [D; 3] {
    [
        b[2] * a[1] - b[1] * a[2],
        b[0] * a[2] - b[2] * a[0],
        b[1] * a[0] - b[0] * a[1],
    ]
}

#[inline(always)]
pub(crate) fn add<D: Real>(a: [D; 3], b: [D; 3]) -> [D; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub(crate) fn scale<D: Real>(a: [D; 3], s: D) -> [D; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a s with s constant.
#[inline(always)]
pub(crate) fn scale_c<D: Real>(a: [D; 3], s: f64) -> [D; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
pub(crate) fn constant<D: Real>(a: [f64; 3]) -> [D; 3] {
    [D::c(a[0]), D::c(a[1]), D::c(a[2])]
}

/// Body axes → the rotating axes of a blade at azimuth ψ, given (sin ψ, cos ψ).
#[inline(always)]
pub(crate) fn to_blade<D: Real>(v: [D; 3], (s, c): (f64, f64)) -> [D; 3] {
    [v[0] * c + v[1] * s, v[1] * c - v[0] * s, v[2]]
}

/// A blade's rotating axes → body axes.
#[inline(always)]
pub(crate) fn to_body<D: Real>(v: [D; 3], (s, c): (f64, f64)) -> [D; 3] {
    [v[0] * c - v[1] * s, v[0] * s + v[1] * c, v[2]]
}

impl BodyParams {
    /// The degree of freedom on this axis, if the body has it.
    pub fn dof(&self, axis: BodyAxis) -> Option<&BodyDof> {
        self.dofs.iter().find(|d| d.axis == axis)
    }

    /// The hub's motion from the body's states (x, ẋ, y, ẏ, φ, φ̇, θ, θ̇ of the present
    /// degrees of freedom, in that order).
    #[inline(always)]
    pub(crate) fn hub_motion<D: Real>(&self, states: &[D]) -> HubMotion<D> {
        let zero = D::c(0.0);
        let mut pos = [zero; MAX_BODY];
        let mut vel = [zero; MAX_BODY];
        let mut present = [false; MAX_BODY];
        for (i, d) in self.dofs.iter().enumerate() {
            pos[d.axis.slot()] = states[2 * i];
            vel[d.axis.slot()] = states[2 * i + 1];
            present[d.axis.slot()] = true;
        }
        let h = self.height;
        let [_, _, phi, theta] = pos;
        let [xd, yd, phid, thetad] = vel;
        let rotates = present[BodyAxis::Roll.slot()] || present[BodyAxis::Pitch.slot()];
        HubMotion {
            velocity: [xd + thetad * h, yd - phid * h, zero],
            rate: [phid, thetad, zero],
            attitude: [phi, theta, zero],
            translates: present[BodyAxis::X.slot()]
                || present[BodyAxis::Y.slot()]
                || (rotates && h != 0.0),
            heaves: false,
            rotates,
            yaws: false,
        }
    }

    /// Which [`HubAccel`] components the body's degrees of freedom can move.
    pub(crate) fn hub_components(&self) -> [bool; HUB_COMPONENTS] {
        let mut moved = [false; HUB_COMPONENTS];
        for d in &self.dofs {
            for (m, u) in moved.iter_mut().zip(d.axis.unit_acceleration(self.height)) {
                *m |= u != 0.0;
            }
        }
        moved
    }

    /// The body's equations (docs/rotor-body.md §4) solved with the blades' (§5): from the
    /// body states and the blades' summed hub loads and slopes per [`HubAccel`] component,
    /// the body accelerations b̈. `rates[2i] = ẋ_i`, `rates[2i + 1] = ẍ_i` for the present
    /// degrees of freedom; returns the hub's accelerations by [`HubAccel`].
    #[inline(always)]
    pub(crate) fn accelerations<D: Real>(
        &self,
        states: &[D],
        loads: &[D; 6],
        slope: &[[D; 6]; HUB_COMPONENTS],
        rates: &mut [D],
    ) -> [D; HUB_COMPONENTS] {
        let h = self.height;
        let zero = D::c(0.0);
        let hub = self.hub_motion(states);
        let att = hub.attitude;
        // Force and moment about the pivot, body axes: M_P = M + (0, 0, h) × F.
        let about_pivot = |l: &[D; 6]| -> ([D; 3], [D; 3]) {
            let f = [l[0], l[1], l[2]];
            let m = [l[3] - l[1] * h, l[4] + l[0] * h, l[5]];
            (f, m)
        };
        // To first order in the body angles, a body-axis vector v is v + Θ × v in the
        // ground's axes; the slopes' share of that is second order (angle × b̈), dropped.
        let (f0, m0) = about_pivot(loads);
        let (f0, m0) = (add(f0, cross(att, f0)), add(m0, cross(att, m0)));
        let mut g = [zero; MAX_BODY];
        let mut lam = [[zero; MAX_BODY]; MAX_BODY];
        for (i, d) in self.dofs.iter().enumerate() {
            g[i] = generalized(d.axis, f0, m0);
            for (j, e) in self.dofs.iter().enumerate() {
                // The loads' slope per unit b̈_j: Σ_k (unit component k) × slope_k.
                let unit = e.axis.unit_acceleration(h);
                let mut l = [zero; 6];
                for (k, s) in slope.iter().enumerate() {
                    if unit[k] != 0.0 {
                        for (li, si) in l.iter_mut().zip(s) {
                            *li += *si * unit[k];
                        }
                    }
                }
                let (fj, mj) = about_pivot(&l);
                lam[i][j] = generalized(d.axis, fj, mj);
            }
        }
        let sol = solve_dofs(&self.dofs, states, &g, &lam, rates);
        let mut out = [zero; HUB_COMPONENTS];
        for (i, d) in self.dofs.iter().enumerate() {
            for (o, u) in out.iter_mut().zip(d.axis.unit_acceleration(h)) {
                if u != 0.0 {
                    *o += sol[i] * u;
                }
            }
        }
        out
    }
}

/// The generalized force of a body degree of freedom from the force and the moment about
/// the pivot (body axes; virtual work: x → F_X, y → F_Y, roll → M_X, pitch → M_Y).
#[inline(always)]
pub(crate) fn generalized<D: Real>(axis: BodyAxis, f: [D; 3], m: [D; 3]) -> D {
    match axis {
        BodyAxis::X => f[0],
        BodyAxis::Y => f[1],
        BodyAxis::Roll => m[0],
        BodyAxis::Pitch => m[1],
    }
}

/// The body's equations (docs/rotor-body.md §4) with the blades' reaction:
/// (diag(m) − Λ) b̈ = G − m (2ζω ẋ + ω² x) over the degrees of freedom `dofs` (states
/// x, ẋ of each in order), G the generalized forces of the loads at b̈ = 0 and Λ_ij the
/// generalized force i of the loads' slope per unit b̈_j. Writes `rates` (ẋ, ẍ of each)
/// and returns b̈.
#[inline(always)]
pub(crate) fn solve_dofs<D: Real>(
    dofs: &[BodyDof],
    states: &[D],
    g: &[D; MAX_BODY],
    lam: &[[D; MAX_BODY]; MAX_BODY],
    rates: &mut [D],
) -> [D; MAX_BODY] {
    let zero = D::c(0.0);
    let n = dofs.len();
    let mut a = [[zero; MAX_BODY]; MAX_BODY];
    let mut rhs = [zero; MAX_BODY];
    for (i, d) in dofs.iter().enumerate() {
        let (x, xd) = (states[2 * i], states[2 * i + 1]);
        let w = d.frequency;
        rhs[i] = g[i] - (xd * (2.0 * d.damping * w) + x * (w * w)) * d.mass;
        for j in 0..n {
            a[i][j] = -lam[i][j];
        }
        a[i][i] += D::c(d.mass);
    }
    let sol = solve_small(&mut a, &mut rhs, n);
    for i in 0..n {
        rates[2 * i] = states[2 * i + 1];
        rates[2 * i + 1] = sol[i];
    }
    sol
}

/// Gaussian elimination with partial pivoting (by value) on the leading n × n block: the
/// same pivots for a value and its derivatives.
#[inline(always)]
fn solve_small<D: Real>(
    a: &mut [[D; MAX_BODY]; MAX_BODY],
    b: &mut [D; MAX_BODY],
    n: usize,
) -> [D; MAX_BODY] {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i][k].re().abs().total_cmp(&a[j][k].re().abs()))
            .unwrap_or(k);
        a.swap(k, p);
        b.swap(k, p);
        let pivot = a[k];
        for i in k + 1..n {
            let f = a[i][k] / pivot[k];
            for (aij, &akj) in a[i][k..n].iter_mut().zip(&pivot[k..n]) {
                *aij -= f * akj;
            }
            let v = b[k];
            b[i] -= f * v;
        }
    }
    let mut x = [D::c(0.0); MAX_BODY];
    for k in (0..n).rev() {
        let mut s = b[k];
        for j in k + 1..n {
            s -= a[k][j] * x[j];
        }
        x[k] = s / a[k][k];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_small_solve_inverts_a_dense_system() {
        let mut a = [
            [4.0, 1.0, -2.0, 0.5],
            [1.0, -3.0, 0.7, 2.0],
            [0.2, 5.0, 1.0, -1.0],
            [3.0, 0.1, 0.3, 2.5],
        ];
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut b = [0.0; 4];
        for i in 0..4 {
            b[i] = (0..4).map(|j| a[i][j] * x[j]).sum();
        }
        let y = solve_small(&mut a, &mut b, 4);
        for i in 0..4 {
            assert!((y[i] - x[i]).abs() < 1e-14, "{y:?}");
        }
    }

    #[test]
    fn blade_and_body_axes_are_inverse_rotations() {
        let v = [0.3, -1.2, 0.7];
        let az = (0.4f64.sin(), 0.4f64.cos());
        let back = to_body(to_blade(v, az), az);
        for i in 0..3 {
            assert!((back[i] - v[i]).abs() < 1e-15);
        }
        // At ψ = 90° the blade's x axis is body +Y.
        let r = to_body([1.0, 0.0, 0.0], (1.0, 0.0));
        assert!((r[1] - 1.0).abs() < 1e-15 && r[0].abs() < 1e-15);
    }
}
