//! Section aerodynamics (rotor-model spec §5): the static NACA-0012-like polar (5.1) and
//! the ONERA EDLin dynamic-stall coefficients (5.2), in rotor time.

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
}

impl Airfoil {
    pub fn new(lift_slope: f64, profile_drag: f64) -> Airfoil {
        Airfoil {
            lift_slope,
            profile_drag,
            stall_angle: 12f64.to_radians(),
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
        }
    }

    /// The folded angle ᾱ ∈ [−π/2, π/2).
    pub fn fold(alpha: f64) -> f64 {
        (alpha + PI / 2.0).rem_euclid(PI) - PI / 2.0
    }

    /// c_l,lin = (a/2) sin 2ᾱ.
    pub fn cl_lin(&self, alpha: f64) -> f64 {
        0.5 * self.lift_slope * (2.0 * Self::fold(alpha)).sin()
    }

    /// Static lift c_ls.
    pub fn cl_static(&self, alpha: f64) -> f64 {
        let ab = Self::fold(alpha);
        let a = ab.abs();
        if a <= self.stall_angle {
            return 0.5 * self.lift_slope * (2.0 * ab).sin();
        }
        let s2 = (2.0 * self.stall_angle).sin();
        let v = self.k_fp * (2.0 * a).sin()
            + (0.5 * self.lift_slope * s2 - self.k_fp * s2)
                * (-(a - self.stall_angle) / self.stall_decay).exp();
        ab.signum() * v
    }

    /// Δc_l = c_l,lin − c_ls.
    pub fn delta_cl(&self, alpha: f64) -> f64 {
        self.cl_lin(alpha) - self.cl_static(alpha)
    }

    /// Δc_d: zero below stall, k_D (sin²A − sin²αss) above.
    pub fn delta_cd(&self, alpha: f64) -> f64 {
        let a = Self::fold(alpha).abs();
        if a <= self.stall_angle {
            0.0
        } else {
            self.k_d * (a.sin().powi(2) - self.stall_angle.sin().powi(2))
        }
    }

    /// Static drag c_ds = c_d0 + Δc_d.
    pub fn cd_static(&self, alpha: f64) -> f64 {
        self.profile_drag + self.delta_cd(alpha)
    }

    /// ONERA rates (5.5)-(5.8) in rotor time for one element, ω = U/b̂; returns c_l, c_d
    /// and writes the five derivatives.
    pub fn onera(&self, alpha: f64, omega: f64, s: &[f64], ds: &mut [f64]) -> (f64, f64) {
        let (x1, y1, y2h, d1, d2) = (s[0], s[1], s[2], s[3], s[4]);
        let cll = self.cl_lin(alpha);
        let dcl = self.delta_cl(alpha);
        let dcd = self.delta_cd(alpha);
        let dcl2 = dcl * dcl;
        let a_l = self.a0 + self.a2 * dcl2;
        let sr = self.r0 + self.r2 * dcl2;
        let r_l = sr * sr;
        let e3 = self.e2 / 3.0 * dcl2 * dcl;
        ds[0] = omega * self.lambda_l * ((1.0 - self.alpha_l) * cll - x1);
        ds[1] = omega * (y2h - e3);
        ds[2] = omega * (-a_l * (y2h - e3) - r_l * (y1 + dcl));
        ds[3] = omega * d2;
        ds[4] = omega * (-a_l * d2 - r_l * (d1 - dcd));
        (x1 + self.alpha_l * cll + y1, self.profile_drag + d1)
    }
}
