//! The rigid flap-lag blade with root springs and dampers (rotor-model doc §3-4, §7.1):
//! sectional velocities with exact or small-angle kinematics, the blade equations for β″
//! and ζ″, and the hub loads from four element sums per blade; on a moving support
//! (docs/rotor-body.md §3) the body's motion in the sectional velocities, the inertial
//! generalized forces it adds, and the blade's total hub loads.

use super::blade::{Blade, BladeAero, BladeIn, BladeOut};
use super::body::{
    add, basis_to_body, constant, cross, cross_c, dot, scale, scale_c, to_blade, to_body, HubAccel,
};
use super::body::{BodyOut, HubMotion};
use floquet_shared::dual::Real;

/// One blade's root springs and dampers (dissimilar blades differ here).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RigidStructure {
    /// K_β = ν_β² − 1 − ε_s and K_ζ = ν_ζ² − ε_s: the root springs that give the flap and
    /// lag frequencies ν_β, ν_ζ per rev.
    pub flap_spring: f64,
    pub lag_spring: f64,
    /// η_β = C_β/(I_b Ω), η_ζ = C_ζ/(I_b Ω): the hinge dampers (rotor-model Eqs. 3.1-3.2).
    pub flap_damping: f64,
    pub lag_damping: f64,
}

/// The rigid flap-lag blade: hinge offset, root springs, and the choice of kinematics.
#[derive(Clone, Debug)]
pub(crate) struct RigidBlade {
    pub aero: BladeAero,
    /// e, the hinge offset (per radius).
    pub hinge_offset: f64,
    /// ε_s = 3e / 2(1 − e), the hinge offset's centrifugal stiffening (§3).
    pub centrifugal_offset: f64,
    /// Each blade's springs and dampers, blade 1 first.
    pub structure: Vec<RigidStructure>,
    /// The uniform blade's mass moments about the hinge: S_b/(m_b R) = (1 − e)/2,
    /// I_b/(m_b R²) = (1 − e)²/3 (docs/rotor-body.md §1).
    pub first_moment: f64,
    pub inertia: f64,
    /// Whether the blade lags (flap-lag) or only flaps.
    pub lag: bool,
    /// Small-angle kinematics (and the classical aerodynamics, which assumes them).
    pub small_angle: bool,
}

impl Blade for RigidBlade {
    /// One rigid blade's right-hand side, in `f64` or (the tangent right-hand side) with
    /// directional derivatives: the same operations in the same order either way.
    #[inline(always)]
    fn rates<D: Real>(&self, b: BladeIn<'_, D>, o: BladeOut<'_, D>) {
        let air = &self.aero;
        let section = &air.section;
        let stations = &air.stations;
        let mu = b.advance_ratio;
        let (ga, a) = (air.lock_number, section.lift_slope);
        let sq = air.solidity_share;
        let onera = section.onera();
        let small = self.small_angle;
        let (sp, cp) = b.azimuth;
        let (th0, th1c, th1s) = b.pitch;
        let (xj, dxj) = (b.x, o.dx);
        let beta = xj[0];
        let beta_d = xj[1];
        let (zeta, zeta_d) = if self.lag {
            (xj[2], xj[3])
        } else {
            (D::c(0.0), D::c(0.0))
        };
        let one = D::c(1.0);
        let (sb, cb, sz, cz) = if small {
            (beta, one, zeta, one)
        } else {
            let ((sb, cb), (sz, cz)) = (beta.sin_cos(), zeta.sin_cos());
            (sb, cb, sz, cz)
        };
        let theta_r = th0 + th1c * cp + th1s * sp;
        // sin 2θ, cos 2θ at the root pitch (ONERA's attached-flow lift).
        let (s2r, c2r) = if onera {
            (theta_r * 2.0).sin_cos()
        } else {
            (D::c(0.0), one)
        };
        // sin(ψ − ζ), cos(ψ − ζ) by the difference formulas (exact kinematics), once for
        // the blade's elements.
        let pz = if small {
            (D::c(0.0), D::c(0.0))
        } else {
            (cz * sp - sz * cp, cz * cp + sz * sp)
        };
        // On a moving support: the blade's axis u, section normal n = ∂u/∂β, chord t and
        // ∂u/∂ζ (rotating axes), and the body's share of the air velocity at distance ρ from
        // the hinge, A0 + ρ A1, seen along t and n (docs/rotor-body.md §3.1).
        let zero = D::c(0.0);
        let axes = BladeAxes {
            u: [cb * cz, -(cb * sz), sb],
            n: [-(sb * cz), sb * sz, cb],
            t: [sz, cz, zero],
            u_z: [-(cb * sz), -(cb * cz), zero],
        };
        let hub = match b.hub {
            Some(hub) => {
                let az = (sp, cp);
                let rate = to_blade(hub.rate, az);
                let free = [D::c(mu * cp), D::c(-mu * sp), -b.lambda_f];
                let a0 = add(
                    add(
                        to_blade(hub.velocity, az),
                        cross_c([-self.hinge_offset, 0.0, 0.0], rate),
                    ),
                    cross(to_blade(hub.attitude, az), free),
                );
                let a1 = cross(rate, axes.u);
                let along = (
                    dot(a0, axes.t),
                    dot(a1, axes.t),
                    dot(a0, axes.n),
                    dot(a1, axes.n),
                );
                Some((hub, rate, along))
            }
            None => None,
        };
        // Σ_k w_k f3, Σ w_k f_L, Σ w_k ρ f3, Σ w_k ρ f_L: the blade's generalized forces and
        // hub loads are linear in them with per-blade coefficients.
        let (mut s_f3, mut s_fl, mut s_rf3, mut s_rfl) = (zero, zero, zero, zero);
        let el0 = if self.lag { 4 } else { 2 };
        for k in 0..stations.radius.len() {
            let (rho, wk, rk) = (
                stations.from_hinge[k],
                stations.weight[k],
                stations.radius[k],
            );
            let lam = b.lambda_f + b.inflow[k];
            let theta = theta_r + air.twist * (rk - 0.75);
            let (ut, up) = if small {
                (
                    (zeta_d * rho).rsub(rk) + (zeta * cp).rsub(sp) * mu,
                    lam + beta_d * rho + beta * mu * cp,
                )
            } else {
                let (s_pz, c_pz) = pz;
                (
                    cb * rho * zeta_d.rsub(1.0) + cz * self.hinge_offset + s_pz * mu,
                    lam * cb + sb * mu * c_pz + beta_d * rho + sb * self.hinge_offset * sz,
                )
            };
            let (ut, up) = match &hub {
                Some((_, _, (t0, t1, n0, n1))) => (ut + *t0 + *t1 * rho, up + *n0 + *n1 * rho),
                None => (ut, up),
            };
            let (f3, fl) = if onera {
                let so = el0 + 5 * k;
                // The root pitch's sin 2θ, cos 2θ rotated by the station's twist.
                let (st, ct) = stations.twice_twist[k];
                let twice_theta = (s2r * ct + c2r * st, c2r * ct - s2r * st);
                section.loads(
                    ut,
                    up,
                    theta,
                    twice_theta,
                    &xj[so..so + 5],
                    &mut dxj[so..so + 5],
                )
            } else {
                section.loads(ut, up, theta, (zero, one), &[], &mut [])
            };
            s_f3 += f3 * wk;
            s_fl += fl * wk;
            s_rf3 += f3 * (wk * rho);
            s_rfl += fl * (wk * rho);
            o.fz[k] = f3 * wk * cb;
        }
        let qb = s_rf3 * (ga / a);
        let qz = cb * (ga / a) * s_rfl;
        // Element forces and positions, rotating frame → hub (§7.1), summed over the
        // elements: with F = (−f_L sζ − f3 sβ cζ, −f_L cζ + f3 sβ sζ, f3 cβ) and
        // r = (e + ρ cβ cζ, −ρ cβ sζ, ρ sβ) rotated by ψ, every sum is one of the four above
        // times blade constants (C = cos(ψ − ζ), D = −sin(ψ − ζ)).
        let (cc, dd) = (sz * sp + cz * cp, sz * cp - cz * sp);
        let e0 = self.hinge_offset;
        let fx = (-sz) * s_fl - sb * cz * s_f3;
        let fy = (-cz) * s_fl + sb * sz * s_f3;
        let loads = o.loads;
        loads[0] += cb * sq * s_f3;
        loads[1] += (fx * cp - fy * sp) * sq;
        loads[2] += (fx * sp + fy * cp) * sq;
        let mx = cb * (s_f3 * (e0 * sp) - cb * dd * s_rf3) - sb * ((-cc) * s_rfl + sb * dd * s_rf3);
        let my = sb * ((-dd) * s_rfl - sb * cc * s_rf3) - cb * (s_f3 * (e0 * cp) + cb * cc * s_rf3);
        loads[3] -= mx * sq;
        loads[4] += my * sq;
        // Blade equations (3.1)-(3.2), solved for β″ and ζ″.
        let st = &self.structure[b.index];
        dxj[0] = beta_d;
        let (sbcb, cb2) = if small {
            (beta, one)
        } else {
            (sb * cb, cb * cb)
        };
        let mut beta_dd = qb
            - sbcb * zeta_d.rsub(1.0).powi(2)
            - sb * self.centrifugal_offset * cz
            - beta * st.flap_spring;
        if st.flap_damping != 0.0 {
            beta_dd -= beta_d * st.flap_damping;
        }
        let mut zeta_num = zero;
        if self.lag {
            zeta_num = qz
                - sbcb * 2.0 * beta_d * zeta_d.rsub(1.0)
                - cb * self.centrifugal_offset * sz
                - zeta * st.lag_spring;
            if st.lag_damping != 0.0 {
                zeta_num -= zeta_d * st.lag_damping;
            }
        }
        let Some((hub, rate, _)) = hub else {
            dxj[1] = beta_dd;
            if self.lag {
                dxj[2] = zeta_d;
                dxj[3] = zeta_num / cb2;
            }
            return;
        };
        let body = o
            .body
            .expect("a blade on a moving support returns its body loads");
        self.on_support(
            SupportTerms {
                hub,
                rate,
                azimuth: (sp, cp),
                axes,
                trig: (sb, cb, sz, cz),
                rates: (beta_d, zeta_d),
                accel: (beta_dd, zeta_num, cb2),
                sums: [s_f3, s_fl, s_rf3, s_rfl],
                lock_over_slope: ga / a,
            },
            dxj,
            body,
        );
    }
}

impl RigidBlade {
    /// The blade on a moving support (docs/rotor-body.md §3): the generalized inertial
    /// forces of the body's rate, the rates, the blade's hub loads and their slopes per
    /// body acceleration. `s` holds the fixed-hub part of the blade's right-hand side.
    #[inline(always)]
    fn on_support<D: Real>(&self, s: SupportTerms<'_, D>, dxj: &mut [D], mut body: BodyOut<'_, D>) {
        let zero = D::c(0.0);
        let e0 = self.hinge_offset;
        let (hub, rate, az) = (s.hub, s.rate, s.azimuth);
        let (sb, cb, sz, cz) = s.trig;
        let (beta_d, zeta_d) = s.rates;
        let (mut beta_dd, mut zeta_num, cb2) = s.accel;
        let [s_f3, s_fl, s_rf3, s_rfl] = s.sums;
        let (sigma, am, jm) = (
            self.first_moment / self.inertia,
            self.first_moment,
            self.inertia,
        );
        let BladeAxes { u, n, t, u_z } = s.axes;
        // The velocity relative to the body at ρ: e ŷ + ρ w_v, w_v = u′ + ẑ × u.
        let u_dot = add(scale(n, beta_d), scale(u_z, zeta_d));
        let w_v = add(u_dot, z_cross(u));
        // The Coriolis share of the body's rate, 2ω × (e ŷ + ρ w_v), in (ρ⁰, ρ¹) parts.
        let cor0 = cross_c([0.0, -2.0 * e0, 0.0], rate);
        let cor1 = scale_c(cross(rate, w_v), 2.0);
        // −∫ρ u_k · (X0 + ρ X1) dm / I_b: the generalized inertial force of an acceleration
        // field X0 + ρ X1 (§3.2).
        beta_dd += generalized(n, cor0, cor1, sigma);
        if self.lag {
            zeta_num += generalized(u_z, cor0, cor1, sigma);
        }
        let zeta_dd = if self.lag { zeta_num / cb2 } else { zero };
        dxj[1] = beta_dd;
        if self.lag {
            dxj[2] = zeta_d;
            dxj[3] = zeta_dd;
        }
        let mass = (e0, am, jm);
        // The blade's own acceleration relative to the body at ρ: ρ w_v′ + ẑ × (e ŷ + ρ w_v),
        // with w_v′ = u″ + ẑ × u′ (β″, ζ″ at b̈ = 0 here; their slopes below).
        let u_bb = scale_c(u, -1.0);
        let u_bz = [sb * sz, sb * cz, zero];
        let u_zz = [-(cb * cz), cb * sz, zero];
        let u_dd = add(
            add(scale(n, beta_dd), scale(u_z, zeta_dd)),
            add(
                add(
                    scale(u_bb, beta_d * beta_d),
                    scale(u_bz, beta_d * zeta_d * 2.0),
                ),
                scale(u_zz, zeta_d * zeta_d),
            ),
        );
        let x0 = add(cor0, constant([-e0, 0.0, 0.0]));
        let x1 = add(add(cor1, add(u_dd, z_cross(u_dot))), z_cross(w_v));
        let (fi, mi) = inertial(x0, x1, u, mass);
        // The aerodynamic force and moment about the hub centre (F = Σ w (f3 n − f_L t)),
        // per m_b RΩ²: the element sums times (γ/a) I_b/(m_b R²).
        let k_air = s.lock_over_slope * jm;
        let fa = add(scale(n, s_f3), scale(t, -s_fl));
        let fa_rho = add(scale(n, s_rf3), scale(t, -s_rfl));
        let ma = add(cross_c([e0, 0.0, 0.0], fa), cross(u, fa_rho));
        let f = to_body(add(scale_c(fa, k_air), scale_c(fi, -1.0)), az);
        let m = to_body(add(scale_c(ma, k_air), scale_c(mi, -1.0)), az);
        for i in 0..3 {
            body.loads[i] += f[i];
            body.loads[3 + i] += m[i];
        }
        // The slopes per unit hub acceleration (§5), first along the blade's own x and y
        // (a_h = x̂, ŷ; α = x̂, ŷ: X₀ = a_h + α × e x̂ is a constant, so every product with
        // it is a component), then turned into body X and Y. With u × n = −t and
        // u × u_ζ = −cβ n: β″ slope −(σ n·X₀ − t·α), ζ″ slope −(σ u_ζ·X₀ − cβ n·α)/cβ²; the
        // inertial force X₀ + a(α × u + n β″ + u_ζ ζ″) and moment e x̂ × X₀
        // + a(e x̂ × (α × u) − X₀ × u) + j u × (α × u) + m_n β″ + m_ζ ζ″ (§3.3).
        let (u_n, u_uz) = (scale_c(t, -1.0), scale(n, -cb));
        let ex = |v: [D; 3]| [zero, v[2] * -e0, v[1] * e0]; // e x̂ × v
        let m_n = add(scale_c(ex(n), am), scale_c(u_n, jm));
        let m_z = add(scale_c(ex(u_z), am), scale_c(u_uz, jm));
        let inv_cb2 = cb2.rdiv(1.0);
        let lag = self.lag;
        // (β″, ζ″, force, moment) per unit component, from the two slopes and the parts of
        // the force and moment without them.
        let finish = |sb: D, sz: D, f0: [D; 3], m0: [D; 3]| -> Slope<D> {
            let sz = if lag { sz } else { zero };
            Slope {
                accel: [sb, sz],
                force: add(f0, scale_c(add(scale(n, sb), scale(u_z, sz)), am)),
                moment: add(m0, add(scale(m_n, sb), scale(m_z, sz))),
            }
        };
        let uu = dot(u, u);
        let one = D::c(1.0);
        let mut out = |k: [HubAccel; 2], (x, y): (Slope<D>, Slope<D>)| {
            let (kx, ky) = (k[0] as usize, k[1] as usize);
            let (bx, by) = basis_to_body(x.accel[0], y.accel[0], az);
            body.accel_slope[0][kx] = bx;
            body.accel_slope[0][ky] = by;
            if lag {
                let (zx, zy) = basis_to_body(x.accel[1], y.accel[1], az);
                body.accel_slope[1][kx] = zx;
                body.accel_slope[1][ky] = zy;
            }
            body.subtract_reaction(k, az, [(x.force, x.moment), (y.force, y.moment)]);
        };
        if hub.translates {
            // a_h = x̂: X₀ = x̂; a_h = ŷ: X₀ = ŷ.
            let tx = finish(
                n[0] * -sigma,
                u_z[0] * inv_cb2 * -sigma,
                [one, zero, zero],
                [zero, u[2] * am, u[1] * -am],
            );
            let ty = finish(
                n[1] * -sigma,
                u_z[1] * inv_cb2 * -sigma,
                [zero, one, zero],
                [u[2] * -am, zero, u[0] * am + e0],
            );
            out([HubAccel::X, HubAccel::Y], (tx, ty));
        }
        if hub.rotates {
            // α = x̂: X₀ = 0; α = ŷ: X₀ = (0, 0, −e).
            let rx = finish(
                t[0],
                cb * n[0] * inv_cb2,
                [zero, u[2] * -am, u[1] * am],
                [
                    (uu - u[0] * u[0]) * jm,
                    u[1] * (-am * e0) - u[0] * u[1] * jm,
                    u[2] * (-am * e0) - u[0] * u[2] * jm,
                ],
            );
            let ry = finish(
                n[2] * (sigma * e0) + t[1],
                cb * n[1] * inv_cb2,
                [u[2] * am, zero, u[0] * -am - e0],
                [
                    u[1] * (-am * e0) - u[0] * u[1] * jm,
                    u[0] * (2.0 * am * e0) + (uu - u[1] * u[1]) * jm + e0 * e0,
                    u[1] * u[2] * -jm,
                ],
            );
            out([HubAccel::RotX, HubAccel::RotY], (rx, ry));
        }
        // The shaft components (a rotor of a rotorcraft, docs/rotorcraft.md §3), whose blade
        // axis z is the hub's (no turn): a_h = ẑ gives X₀ = ẑ, β″ slope −σ n_z (ζ″: u_ζ has
        // no z); α = ẑ gives X₀ = ẑ × e x̂ = e ŷ, β″ slope −σ e n_y, ζ″ slope
        // −(σ e u_ζ,y − cβ n_z)/cβ²; force and moment as above.
        let mut axial = |k: HubAccel, s: Slope<D>| {
            body.accel_slope[0][k as usize] = s.accel[0];
            if lag {
                body.accel_slope[1][k as usize] = s.accel[1];
            }
            body.subtract_axial_reaction(k, az, (s.force, s.moment));
        };
        if hub.heaves {
            let tz = finish(
                n[2] * -sigma,
                zero,
                [zero, zero, one],
                [u[1] * am, u[0] * -am - e0, zero],
            );
            axial(HubAccel::Z, tz);
        }
        if hub.yaws {
            let rz = finish(
                n[1] * -(sigma * e0),
                (u_z[1] * -(sigma * e0) + cb * n[2]) * inv_cb2,
                [u[1] * -am, u[0] * am + e0, zero],
                [
                    u[2] * (-am * e0) - u[0] * u[2] * jm,
                    u[1] * u[2] * -jm,
                    u[0] * (2.0 * am * e0) + (uu - u[2] * u[2]) * jm + e0 * e0,
                ],
            );
            axial(HubAccel::RotZ, rz);
        }
    }
}

/// A rigid blade's response per unit hub acceleration component: (β″, ζ″) and the inertial
/// force and moment, blade axes.
struct Slope<D> {
    accel: [D; 2],
    force: [D; 3],
    moment: [D; 3],
}

/// The fixed-hub part of a rigid blade's right-hand side that the support part uses.
struct SupportTerms<'h, D> {
    hub: &'h HubMotion<D>,
    /// The body's angular velocity in blade axes.
    rate: [D; 3],
    /// (sin ψ_q, cos ψ_q).
    azimuth: (f64, f64),
    axes: BladeAxes<D>,
    /// (sβ, cβ, sζ, cζ), exact or small-angle.
    trig: (D, D, D, D),
    /// (β′, ζ′).
    rates: (D, D),
    /// β″, the numerator of ζ″ and its divisor cβ², of the fixed hub.
    accel: (D, D, D),
    /// Σ w f3, Σ w f_L, Σ w ρ f3, Σ w ρ f_L.
    sums: [D; 4],
    /// γ / a.
    lock_over_slope: f64,
}

/// −∫ρ u_k·(X0 + ρ X1) dm / I_b: the generalized inertial force of an acceleration field
/// X0 + ρ X1 along the virtual displacement ρ u_k (docs/rotor-body.md §3.2).
#[inline(always)]
fn generalized<D: Real>(uk: [D; 3], x0: [D; 3], x1: [D; 3], sigma: f64) -> D {
    -(dot(uk, x0) * sigma + dot(uk, x1))
}

/// ∫(X0 + ρ X1) dm / m_b and ∫(e x̂ + ρ u) × (X0 + ρ X1) dm / m_b R over the uniform blade
/// (§3.3), with `mass` = (e, S_b/(m_b R), I_b/(m_b R²)).
#[inline(always)]
fn inertial<D: Real>(
    x0: [D; 3],
    x1: [D; 3],
    u: [D; 3],
    (e, am, jm): (f64, f64, f64),
) -> ([D; 3], [D; 3]) {
    let hinge = [e, 0.0, 0.0];
    let f = add(x0, scale_c(x1, am));
    let m = add(
        add(
            cross_c(hinge, x0),
            scale_c(add(cross_c(hinge, x1), cross(u, x0)), am),
        ),
        scale_c(cross(u, x1), jm),
    );
    (f, m)
}

/// ẑ × v.
#[inline(always)]
fn z_cross<D: Real>(v: [D; 3]) -> [D; 3] {
    [-v[1], v[0], D::c(0.0)]
}

/// A rigid blade's axes in its rotating frame (exact or small-angle sines and cosines).
struct BladeAxes<D> {
    /// The blade axis (cβ cζ, −cβ sζ, sβ).
    u: [D; 3],
    /// The section normal ∂u/∂β = (−sβ cζ, sβ sζ, cβ).
    n: [D; 3],
    /// The chord, towards the leading edge, (sζ, cζ, 0).
    t: [D; 3],
    /// ∂u/∂ζ = (−cβ sζ, −cβ cζ, 0).
    u_z: [D; 3],
}
