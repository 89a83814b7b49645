//! Section aerodynamics (rotor-model spec §5): the static NACA-0012-like polar (5.1) and
//! the ONERA EDLin dynamic-stall coefficients (5.2), in rotor time.

use floquet_shared::dual::Real;
use std::f64::consts::PI;

/// Static polar and ONERA constants (spec defaults).
#[derive(Clone, Debug, PartialEq)]
pub struct Airfoil {
    pub lift_slope: f64,
    pub profile_drag: f64,
    /// Static-stall angle αss (rad).
    pub stall_angle: f64,
    /// Post-stall decay δs (rad).
    pub stall_decay: f64,
    pub k_fp: f64,
    pub k_d: f64,
    pub lambda_l: f64,
    pub alpha_l: f64,
    pub a0: f64,
    pub a2: f64,
    pub r0: f64,
    pub r2: f64,
    pub e2: f64,
    /// cos 2αss, of the stall angle set by `new` (the shortcut of `attached_lift`).
    cos_twice_stall: f64,
    /// sin 2αss and sin² αss, the static polar's constants above stall.
    sin_twice_stall: f64,
    sin_stall_sq: f64,
}

impl Airfoil {
    pub fn new(lift_slope: f64, profile_drag: f64) -> Airfoil {
        let stall_angle = 12f64.to_radians();
        Airfoil {
            lift_slope,
            profile_drag,
            stall_angle,
            stall_decay: 4f64.to_radians(),
            k_fp: 1.1,
            k_d: 2.0,
            lambda_l: 0.17,
            alpha_l: 0.53,
            a0: 0.25,
            a2: 0.10,
            r0: 0.20,
            r2: 0.10,
            e2: -0.60,
            cos_twice_stall: (2.0 * stall_angle).cos(),
            sin_twice_stall: (2.0 * stall_angle).sin(),
            sin_stall_sq: stall_angle.sin().powi(2),
        }
    }

    /// The folded angle ᾱ ∈ [−π/2, π/2).
    pub fn fold(alpha: f64) -> f64 {
        (alpha + PI / 2.0).rem_euclid(PI) - PI / 2.0
    }

    /// The fold of a [`Real`]: its value folded, its derivatives unchanged (slope 1).
    #[inline(always)]
    fn fold_r<D: Real>(alpha: D) -> D {
        alpha.shift_to(Self::fold(alpha.re()))
    }

    /// c_l,lin = (a/2) sin 2ᾱ.
    pub fn cl_lin<D: Real>(&self, alpha: D) -> D {
        (Self::fold_r(alpha) * 2.0).sin() * (0.5 * self.lift_slope)
    }

    /// Static lift c_ls.
    pub fn cl_static<D: Real>(&self, alpha: D) -> D {
        let ab = Self::fold_r(alpha);
        let a = ab.abs();
        if a.re() <= self.stall_angle {
            return (ab * 2.0).sin() * (0.5 * self.lift_slope);
        }
        self.stall_lift(ab, (a * 2.0).sin())
    }

    /// c_ls above stall from the folded angle ᾱ and sin 2|ᾱ|.
    fn stall_lift<D: Real>(&self, ab: D, sin_twice_a: D) -> D {
        let a = ab.abs();
        let s2 = self.sin_twice_stall;
        let v = sin_twice_a * self.k_fp
            + ((-(a - self.stall_angle)) / self.stall_decay).exp()
                * (0.5 * self.lift_slope * s2 - self.k_fp * s2);
        v * ab.re().signum()
    }

    /// Δc_l = c_l,lin − c_ls.
    pub fn delta_cl<D: Real>(&self, alpha: D) -> D {
        self.cl_lin(alpha) - self.cl_static(alpha)
    }

    /// Δc_d: zero below stall, k_D (sin²A − sin²αss) above.
    pub fn delta_cd<D: Real>(&self, alpha: D) -> D {
        let a = Self::fold_r(alpha).abs();
        if a.re() <= self.stall_angle {
            D::c(0.0)
        } else {
            (a.sin().powi(2) - self.sin_stall_sq) * self.k_d
        }
    }

    /// Static drag c_ds = c_d0 + Δc_d.
    pub fn cd_static<D: Real>(&self, alpha: D) -> D {
        self.delta_cd(alpha) + self.profile_drag
    }

    /// ONERA rates (5.5)-(5.8) in rotor time for one element, ω = U/b̂; returns c_l, c_d
    /// and writes the five derivatives.
    pub fn onera<D: Real>(&self, alpha: D, omega: D, s: &[D], ds: &mut [D]) -> (D, D) {
        // cl_lin, delta_cl and delta_cd with one fold and one sine: below stall the static
        // polar is the linear one, so Δc_l = Δc_d = 0 exactly.
        let ab = Self::fold_r(alpha);
        let s2ab = (ab * 2.0).sin();
        let cll = s2ab * (0.5 * self.lift_slope);
        let (dcl, dcd) = if ab.re().abs() <= self.stall_angle {
            (D::c(0.0), D::c(0.0))
        } else {
            // sin 2|ᾱ| = |sin 2ᾱ| (the sine is odd), so the static polar needs no sine of
            // its own.
            let a = ab.abs();
            (
                cll - self.stall_lift(ab, s2ab.abs()),
                (a.sin().powi(2) - self.sin_stall_sq) * self.k_d,
            )
        };
        self.onera_rates(cll, dcl, dcd, omega, s, ds)
    }

    /// c_l,lin = (a/2) sin 2α for α = θ − atan2(U_P, U_T) when the section is below static
    /// stall (|ᾱ| ≤ αss), else None; from (sin 2θ, cos 2θ) and the inflow angle's
    /// (cos φ, sin φ) = (U_T, U_P)/U without atan2 or a sine: sin 2α = sin 2θ cos 2φ −
    /// cos 2θ sin 2φ, and |ᾱ| ≤ αss exactly when cos 2α ≥ cos 2αss (2ᾱ ∈ [−π, π)).
    pub fn attached_lift<D: Real>(&self, twice_theta: (D, D), ut: D, up: D) -> Option<D> {
        let (s2a, c2a) = Self::twice_alpha(twice_theta, ut, up)?;
        self.is_attached(c2a)
            .then_some(s2a * (0.5 * self.lift_slope))
    }

    /// (sin 2α, cos 2α) of α = θ − atan2(U_P, U_T) from (sin 2θ, cos 2θ) and the inflow
    /// angle's (cos φ, sin φ) = (U_T, U_P)/U, without a library call; None when U = 0.
    #[inline(always)]
    pub fn twice_alpha<D: Real>(twice_theta: (D, D), ut: D, up: D) -> Option<(D, D)> {
        let (s2t, c2t) = twice_theta;
        let u2 = ut * ut + up * up;
        if u2.re() <= 0.0 {
            return None;
        }
        let inv = u2.rdiv(1.0);
        let (c2f, s2f) = ((ut * ut - up * up) * inv, ut * 2.0 * up * inv);
        Some((s2t * c2f - c2t * s2f, c2t * c2f + s2t * s2f))
    }

    /// |ᾱ| ≤ αss exactly when cos 2α ≥ cos 2αss (2ᾱ ∈ [−π, π)).
    #[inline(always)]
    pub fn is_attached<D: Real>(&self, c2a: D) -> bool {
        c2a.re() >= self.cos_twice_stall
    }

    /// [`Airfoil::onera`] above static stall from (sin 2α, cos 2α) instead of α: sin 2ᾱ =
    /// sin 2α (the fold shifts α by whole π), sin² |ᾱ| = (1 − cos 2α)/2, and
    /// |ᾱ| = ½ atan2(|sin 2α|, cos 2α) ∈ [0, π/2] with the sign of sin 2α: one library call
    /// (the atan2) where the angle form needs an atan2, a fold and a sine.
    pub fn onera_stalled<D: Real>(
        &self,
        twice_alpha: (D, D),
        omega: D,
        s: &[D],
        ds: &mut [D],
    ) -> (D, D) {
        let (s2a, c2a) = twice_alpha;
        let cll = s2a * (0.5 * self.lift_slope);
        let a = s2a.abs().atan2(c2a) * 0.5;
        let ab = if s2a.re() < 0.0 { -a } else { a };
        let dcl = cll - self.stall_lift(ab, s2a.abs());
        let dcd = (c2a.rsub(1.0) * 0.5 - self.sin_stall_sq) * self.k_d;
        self.onera_rates(cll, dcl, dcd, omega, s, ds)
    }

    /// The ONERA rates from c_l,lin, Δc_l and Δc_d (see [`Airfoil::onera`]).
    pub fn onera_rates<D: Real>(
        &self,
        cll: D,
        dcl: D,
        dcd: D,
        omega: D,
        s: &[D],
        ds: &mut [D],
    ) -> (D, D) {
        let (x1, y1, y2h, d1, d2) = (s[0], s[1], s[2], s[3], s[4]);
        let dcl2 = dcl * dcl;
        let a_l = dcl2 * self.a2 + self.a0;
        let sr = dcl2 * self.r2 + self.r0;
        let r_l = sr * sr;
        let e3 = dcl2 * (self.e2 / 3.0) * dcl;
        ds[0] = (omega * self.lambda_l) * (cll * (1.0 - self.alpha_l) - x1);
        ds[1] = omega * (y2h - e3);
        ds[2] = omega * ((-a_l) * (y2h - e3) - r_l * (y1 + dcl));
        ds[3] = omega * d2;
        ds[4] = omega * ((-a_l) * d2 - r_l * (d1 - dcd));
        (x1 + cll * self.alpha_l + y1, d1 + self.profile_drag)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The attached-flow shortcut against c_l,lin at α = θ − atan2(U_P, U_T), over pitch,
    /// inflow angles on both sides of stall and reversed flow.
    #[test]
    fn attached_lift_is_cl_lin_below_stall_and_none_above() {
        let air = Airfoil::new(6.28, 0.0079);
        let mut seen = (0, 0);
        for i in 0..4000 {
            let f = i as f64;
            let theta = 0.6 * (0.37 * f).sin();
            let ut = 1.2 * (0.11 * f).cos();
            let up = 0.5 * (0.071 * f + 0.3).sin();
            let alpha = theta - up.atan2(ut);
            let attached = Airfoil::fold(alpha).abs() <= air.stall_angle;
            match air.attached_lift((2.0 * theta).sin_cos(), ut, up) {
                Some(cl) => {
                    assert!(attached || (Airfoil::fold(alpha).abs() - air.stall_angle) < 1e-12);
                    assert!(
                        (cl - air.cl_lin(alpha)).abs() < 1e-14,
                        "{i}: {cl} {}",
                        air.cl_lin(alpha)
                    );
                    seen.0 += 1;
                }
                None => {
                    assert!(!attached || (air.stall_angle - Airfoil::fold(alpha).abs()) < 1e-12);
                    seen.1 += 1;
                }
            }
        }
        assert!(seen.0 > 500 && seen.1 > 500, "{seen:?}");
        assert_eq!(air.attached_lift((0.0, 1.0), 0.0, 0.0), None);
    }

    /// The stall path from (sin 2α, cos 2α) against the angle form: the same rates to
    /// round-off of the angle, over both signs, reversed flow and deep stall, and the
    /// attached test is the angle form's |ᾱ| ≤ αss.
    #[test]
    fn the_stall_path_from_twice_alpha_is_the_angle_form() {
        let air = Airfoil::new(6.28, 0.0079);
        let s = [0.1, -0.2, 0.05, 0.01, -0.03];
        let mut stalled = 0;
        for i in 0..20000 {
            let f = i as f64;
            let theta = 0.9 * (0.37 * f).sin();
            let ut = 1.2 * (0.11 * f).cos();
            let up = 0.9 * (0.071 * f + 0.3).sin();
            let alpha = theta - up.atan2(ut);
            let (s2a, c2a) = Airfoil::twice_alpha((2.0 * theta).sin_cos(), ut, up).unwrap();
            let attached = Airfoil::fold(alpha).abs() <= air.stall_angle;
            if air.is_attached(c2a) != attached {
                // Only at the boundary itself, to round-off.
                assert!((Airfoil::fold(alpha).abs() - air.stall_angle).abs() < 1e-12);
                continue;
            }
            if attached {
                continue;
            }
            stalled += 1;
            let (mut d1, mut d2) = ([0.0; 5], [0.0; 5]);
            let (cl1, cd1) = air.onera(alpha, 1.3, &s, &mut d1);
            let (cl2, cd2) = air.onera_stalled((s2a, c2a), 1.3, &s, &mut d2);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-13 * a.abs().max(1.0);
            assert!(
                close(cl1, cl2) && close(cd1, cd2),
                "{i}: {cl1} {cl2} {cd1} {cd2}"
            );
            for k in 0..5 {
                assert!(close(d1[k], d2[k]), "{i} rate {k}: {} {}", d1[k], d2[k]);
            }
        }
        assert!(stalled > 3000, "{stalled}");
    }

    /// The ONERA stall path's shared sine gives the static polar's values bit for bit
    /// (sin 2|ᾱ| = |sin 2ᾱ| exactly: the library's sine is odd), over both signs, reversed
    /// flow and deep stall.
    #[test]
    fn onera_stall_parts_are_the_static_polar() {
        let air = Airfoil::new(6.28, 0.0079);
        let s = [0.1, -0.2, 0.05, 0.01, -0.03];
        for i in -4000..=4000 {
            let alpha = 3.2 * i as f64 / 4000.0;
            let ab = Airfoil::fold(alpha);
            assert_eq!((2.0 * ab.abs()).sin(), (2.0 * ab).sin().abs(), "{alpha}");
            let mut ds = [0.0; 5];
            let mut expect = [0.0; 5];
            air.onera(alpha, 1.3, &s, &mut ds);
            let cll = air.cl_lin(alpha);
            let (dcl, dcd) = if ab.abs() <= air.stall_angle {
                (0.0, 0.0)
            } else {
                (cll - air.cl_static(alpha), air.delta_cd(alpha))
            };
            air.onera_rates(cll, dcl, dcd, 1.3, &s, &mut expect);
            assert_eq!(ds, expect, "{alpha}");
        }
    }
}
