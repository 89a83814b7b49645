//! The rigid flap-lag blade with root springs (rotor-model doc §3-4, §7.1): sectional
//! velocities with exact or small-angle kinematics, the blade equations for β″ and ζ″, and
//! the hub loads from four element sums per blade.

use super::blade::{Blade, BladeAero, BladeIn, BladeOut};
use floquet_shared::dual::Real;

/// The rigid flap-lag blade: hinge offset, root springs, and the choice of kinematics.
#[derive(Clone, Debug)]
pub(crate) struct RigidBlade {
    pub aero: BladeAero,
    /// e, the hinge offset (per radius).
    pub hinge_offset: f64,
    /// ε_s = 3e / 2(1 − e), the hinge offset's centrifugal stiffening (§3).
    pub centrifugal_offset: f64,
    /// K_β = ν_β² − 1 − ε_s and K_ζ = ν_ζ² − ε_s: the root springs that give the flap and
    /// lag frequencies ν_β, ν_ζ per rev.
    pub flap_spring: f64,
    pub lag_spring: f64,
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
        // Σ_k w_k f3, Σ w_k f_L, Σ w_k ρ f3, Σ w_k ρ f_L: the blade's generalized forces and
        // hub loads are linear in them with per-blade coefficients.
        let zero = D::c(0.0);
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
        dxj[0] = beta_d;
        let (sbcb, cb2) = if small {
            (beta, one)
        } else {
            (sb * cb, cb * cb)
        };
        dxj[1] = qb
            - sbcb * zeta_d.rsub(1.0).powi(2)
            - sb * self.centrifugal_offset * cz
            - beta * self.flap_spring;
        if self.lag {
            dxj[2] = zeta_d;
            dxj[3] = (qz
                - sbcb * 2.0 * beta_d * zeta_d.rsub(1.0)
                - cb * self.centrifugal_offset * sz
                - zeta * self.lag_spring)
                / cb2;
        }
    }
}
