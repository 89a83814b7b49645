//! The rigid flap-lag blade with root springs (rotor-model doc §3-4, §7.1): sectional
//! velocities with exact or small-angle kinematics, the blade equations for β″ and ζ″, and
//! the hub loads from four element sums per blade.

use super::{BladeIn, BladeOut, Rotor};

impl Rotor {
    /// One rigid blade's right-hand side.
    pub(super) fn rigid_blade(&self, b: BladeIn<'_>, o: BladeOut<'_>) {
        let p = &self.p;
        let mu = p.advance_ratio;
        let (ga, a) = (p.lock_number, p.lift_slope);
        let sq = p.solidity / p.blades as f64;
        let small = self.small_angle;
        let (sp, cp) = b.azimuth;
        let (th0, th1c, th1s) = b.pitch;
        let (xj, dxj) = (b.x, o.dx);
        let beta = xj[0];
        let beta_d = xj[1];
        let (zeta, zeta_d) = if self.lag { (xj[2], xj[3]) } else { (0.0, 0.0) };
        let (sb, cb, sz, cz) = if small {
            (beta, 1.0, zeta, 1.0)
        } else {
            let ((sb, cb), (sz, cz)) = (beta.sin_cos(), zeta.sin_cos());
            (sb, cb, sz, cz)
        };
        let theta_r = th0 + th1c * cp + th1s * sp;
        // sin 2θ, cos 2θ at the root pitch (ONERA's attached-flow lift).
        let (s2r, c2r) = if self.onera {
            (2.0 * theta_r).sin_cos()
        } else {
            (0.0, 1.0)
        };
        // sin(ψ − ζ), cos(ψ − ζ) by the difference formulas (exact kinematics), once for
        // the blade's elements.
        let pz = if small {
            (0.0, 0.0)
        } else {
            (sp * cz - cp * sz, cp * cz + sp * sz)
        };
        // Σ_k w_k f3, Σ w_k f_L, Σ w_k ρ f3, Σ w_k ρ f_L: the blade's generalized forces and
        // hub loads are linear in them with per-blade coefficients.
        let (mut s_f3, mut s_fl, mut s_rf3, mut s_rfl) = (0.0, 0.0, 0.0, 0.0);
        let el0 = if self.lag { 4 } else { 2 };
        for k in 0..p.elements {
            let (rho, wk, rk) = (self.rho[k], self.w[k], self.r[k]);
            let lam = b.lambda_f + b.inflow[k];
            let theta = theta_r + p.twist * (rk - 0.75);
            let (ut, up) = if small {
                (
                    rk - rho * zeta_d + mu * (sp - zeta * cp),
                    lam + rho * beta_d + mu * beta * cp,
                )
            } else {
                let (s_pz, c_pz) = pz;
                (
                    rho * cb * (1.0 - zeta_d) + p.hinge_offset * cz + mu * s_pz,
                    lam * cb + mu * sb * c_pz + rho * beta_d + p.hinge_offset * sb * sz,
                )
            };
            let (f3, fl) = if self.onera {
                let so = el0 + 5 * k;
                // The root pitch's sin 2θ, cos 2θ rotated by the station's twist.
                let (st, ct) = self.twist_trig[k];
                let twice_theta = (s2r * ct + c2r * st, c2r * ct - s2r * st);
                self.section(
                    ut,
                    up,
                    theta,
                    twice_theta,
                    &xj[so..so + 5],
                    &mut dxj[so..so + 5],
                )
            } else {
                self.section(ut, up, theta, (0.0, 1.0), &[], &mut [])
            };
            s_f3 += wk * f3;
            s_fl += wk * fl;
            s_rf3 += wk * rho * f3;
            s_rfl += wk * rho * fl;
            o.fz[k] = wk * f3 * cb;
        }
        let qb = ga / a * s_rf3;
        let qz = ga / a * cb * s_rfl;
        // Element forces and positions, rotating frame → hub (§7.1), summed over the
        // elements: with F = (−f_L sζ − f3 sβ cζ, −f_L cζ + f3 sβ sζ, f3 cβ) and
        // r = (e + ρ cβ cζ, −ρ cβ sζ, ρ sβ) rotated by ψ, every sum is one of the four above
        // times blade constants (C = cos(ψ − ζ), D = −sin(ψ − ζ)).
        let (cc, dd) = (sz * sp + cz * cp, sz * cp - cz * sp);
        let e0 = p.hinge_offset;
        let fx = -sz * s_fl - sb * cz * s_f3;
        let fy = -cz * s_fl + sb * sz * s_f3;
        let loads = o.loads;
        loads[0] += sq * cb * s_f3;
        loads[1] += sq * (fx * cp - fy * sp);
        loads[2] += sq * (fx * sp + fy * cp);
        let mx = cb * (e0 * sp * s_f3 - cb * dd * s_rf3) - sb * (-cc * s_rfl + sb * dd * s_rf3);
        let my = sb * (-dd * s_rfl - sb * cc * s_rf3) - cb * (e0 * cp * s_f3 + cb * cc * s_rf3);
        loads[3] -= sq * mx;
        loads[4] += sq * my;
        // Blade equations (3.1)-(3.2), solved for β″ and ζ″.
        dxj[0] = beta_d;
        let (sbcb, cb2) = if small {
            (beta, 1.0)
        } else {
            (sb * cb, cb * cb)
        };
        dxj[1] = qb - sbcb * (1.0 - zeta_d).powi(2) - self.eps_s * sb * cz - self.k_beta * beta;
        if self.lag {
            dxj[2] = zeta_d;
            dxj[3] = (qz
                - 2.0 * sbcb * beta_d * (1.0 - zeta_d)
                - self.eps_s * cb * sz
                - self.k_zeta * zeta)
                / cb2;
        }
    }
}
