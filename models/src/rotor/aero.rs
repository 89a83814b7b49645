//! Section aerodynamics of one station (rotor-model doc §4-5), shared by the rigid and the
//! elastic blade: from the section's tangential and perpendicular air velocities and its
//! pitch to the normal and in-plane loads, with the ONERA rates when that model is on.

use super::airfoil::Airfoil;
use super::blade::SectionAero;
use super::Aerodynamics;
use floquet_shared::dual::Real;
use std::f64::consts::PI;

impl SectionAero {
    /// (f₃, f_L) per ρc(ΩR)² at a station with velocities (U_T, U_P) and pitch θ.
    /// `twice_theta` = (sin 2θ, cos 2θ) (read by ONERA's attached-flow shortcut only);
    /// `s`, `ds` are the station's five ONERA states and their rates (empty otherwise).
    #[inline(always)]
    pub(super) fn loads<D: Real>(
        &self,
        ut: D,
        up: D,
        theta: D,
        twice_theta: (D, D),
        s: &[D],
        ds: &mut [D],
    ) -> (D, D) {
        let a = self.lift_slope;
        if self.model == Aerodynamics::Classical {
            return (
                (ut * ut * theta - ut * up) * (0.5 * a),
                ((ut * up * theta - up * up) * a + ut * self.profile_drag * ut) * 0.5,
            );
        }
        let u = (ut * ut + up * up).sqrt();
        let alpha = || theta - up.atan2(ut);
        let (cl, cd) = match self.model {
            Aerodynamics::QsLinear => {
                let at = if ut.re() != 0.0 {
                    theta - (up / ut).atan()
                } else {
                    theta - up.re().signum() * PI / 2.0
                };
                (at * a, D::c(self.profile_drag))
            }
            Aerodynamics::QsLinearPi => (self.airfoil.cl_lin(alpha()), D::c(self.profile_drag)),
            Aerodynamics::QsStatic => {
                let alpha = alpha();
                (self.airfoil.cl_static(alpha), self.airfoil.cd_static(alpha))
            }
            Aerodynamics::Onera => {
                let st = [s[0], s[1], s[2], s[3], s[4]];
                let mut rates = [D::c(0.0); 5];
                // sin 2α and cos 2α from θ and the inflow angle φ, whose (cos φ, sin φ) =
                // (U_T, U_P)/U: no library call in attached flow (cos 2α ≥ cos 2αss), one
                // atan2 above stall; the angle form only at U = 0.
                let omega = u * self.inv_semichord;
                let r = match Airfoil::twice_alpha(twice_theta, ut, up) {
                    Some((s2a, c2a)) if self.airfoil.is_attached(c2a) => {
                        let z = D::c(0.0);
                        let cll = s2a * (0.5 * self.airfoil.lift_slope);
                        self.airfoil.onera_rates(cll, z, z, omega, &st, &mut rates)
                    }
                    Some(twice_alpha) => {
                        self.airfoil
                            .onera_stalled(twice_alpha, omega, &st, &mut rates)
                    }
                    None => self.airfoil.onera(alpha(), omega, &st, &mut rates),
                };
                ds[..5].copy_from_slice(&rates);
                r
            }
            Aerodynamics::Classical => unreachable!(),
        };
        (u * 0.5 * (cl * ut - cd * up), u * 0.5 * (cl * up + cd * ut))
    }
}
