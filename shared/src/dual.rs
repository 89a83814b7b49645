//! Forward-mode derivatives for the models' tangent right-hand sides
//! (`PeriodicSystem::tangent_block`): a number with L directional derivatives, and the
//! [`Real`] trait a model's scalar code is written against, implemented by `f64` (the
//! plain right-hand side, the same operations and so the same bits) and by [`Dual`].
//!
//! Written here rather than taken from a dual-number crate because the model code needs
//! `f64` to be a `Real` with exactly its own arithmetic (bit-for-bit the right-hand side it
//! had), and the lanes to be a plain `[f64; L]` the compiler vectorizes (num-dual's
//! vector duals keep their derivative in an `Option` of an nalgebra vector).
//!
//! Non-smooth operations (|x|, sign, comparisons, the angle fold) follow the branch the
//! value takes: the derivative is the one-sided derivative of the branch, which is what the
//! discrete shooting map's derivative is almost everywhere.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The scalar operations the models' right-hand sides use.
pub trait Real:
    Copy
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
{
    /// A constant (no derivative).
    fn c(v: f64) -> Self;
    /// The value.
    fn re(self) -> f64;
    /// a − self.
    fn rsub(self, a: f64) -> Self;
    /// a / self.
    fn rdiv(self, a: f64) -> Self;
    fn sin_cos(self) -> (Self, Self);
    /// (sin, cos) by their Taylor series through the 10th power when |value| ≤ 1/4 (the
    /// remainder is below 2e-16), else by the library: the elastic blade's small angles
    /// without a library call.
    fn sin_cos_small(self) -> (Self, Self);
    fn sin(self) -> Self;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn tan(self) -> Self;
    fn atan(self) -> Self;
    /// atan2(self, x).
    fn atan2(self, x: Self) -> Self;
    fn powi(self, n: i32) -> Self;
    /// |self| (the derivative of the branch the value is on; +1 at 0).
    fn abs(self) -> Self;
    /// self + k with k = g(re) − re for a value map g with unit slope (the angle fold):
    /// the value of g, the derivatives of self.
    fn shift_to(self, g_of_re: f64) -> Self;
    /// max(self, floor) by value.
    fn max_c(self, floor: f64) -> Self;
}

impl Real for f64 {
    #[inline(always)]
    fn c(v: f64) -> f64 {
        v
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn rsub(self, a: f64) -> f64 {
        a - self
    }
    #[inline(always)]
    fn rdiv(self, a: f64) -> f64 {
        a / self
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    #[inline]
    fn sin_cos_small(self) -> (f64, f64) {
        let y = self;
        if y.abs() > 0.25 {
            return y.sin_cos();
        }
        let y2 = y * y;
        let s = y
            * (1.0
                - y2 / 6.0
                    * (1.0
                        - y2 / 20.0 * (1.0 - y2 / 42.0 * (1.0 - y2 / 72.0 * (1.0 - y2 / 110.0)))));
        let c = 1.0
            - y2 / 2.0
                * (1.0 - y2 / 12.0 * (1.0 - y2 / 30.0 * (1.0 - y2 / 56.0 * (1.0 - y2 / 90.0))));
        (s, c)
    }
    #[inline(always)]
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    #[inline(always)]
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    #[inline(always)]
    fn tan(self) -> f64 {
        f64::tan(self)
    }
    #[inline(always)]
    fn atan(self) -> f64 {
        f64::atan(self)
    }
    #[inline(always)]
    fn atan2(self, x: f64) -> f64 {
        f64::atan2(self, x)
    }
    #[inline(always)]
    fn powi(self, n: i32) -> f64 {
        f64::powi(self, n)
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline(always)]
    fn shift_to(self, g_of_re: f64) -> f64 {
        g_of_re
    }
    #[inline(always)]
    fn max_c(self, floor: f64) -> f64 {
        self.max(floor)
    }
}

/// A value with L directional derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<const L: usize> {
    pub re: f64,
    pub eps: [f64; L],
}

impl<const L: usize> Dual<L> {
    #[inline(always)]
    pub fn new(re: f64, eps: [f64; L]) -> Self {
        Dual { re, eps }
    }

    /// Row i of a tangent block (column 0 the point, columns 1..=L the directions).
    #[inline(always)]
    pub fn from_row(m: faer::MatRef<'_, f64>, i: usize) -> Self {
        Dual::new(m[(i, 0)], std::array::from_fn(|k| m[(i, k + 1)]))
    }

    /// Writes this number into row i of a tangent block.
    #[inline(always)]
    pub fn write_row(self, m: &mut faer::MatMut<'_, f64>, i: usize) {
        m[(i, 0)] = self.re;
        for (k, d) in self.eps.into_iter().enumerate() {
            m[(i, k + 1)] = d;
        }
    }

    /// f(re) with derivative f'(re) · eps.
    #[inline(always)]
    fn chain(self, f: f64, df: f64) -> Self {
        let mut eps = self.eps;
        for e in eps.iter_mut() {
            *e *= df;
        }
        Dual { re: f, eps }
    }
}

impl<const L: usize> Add for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: Self) -> Self {
        self.re += o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps) {
            *a += b;
        }
        self
    }
}

impl<const L: usize> Sub for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: Self) -> Self {
        self.re -= o.re;
        for (a, b) in self.eps.iter_mut().zip(o.eps) {
            *a -= b;
        }
        self
    }
}

impl<const L: usize> Mul for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let mut eps = [0.0; L];
        for ((e, a), b) in eps.iter_mut().zip(self.eps).zip(o.eps) {
            *e = a * o.re + self.re * b;
        }
        Dual {
            re: self.re * o.re,
            eps,
        }
    }
}

impl<const L: usize> Div for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let re = self.re / o.re;
        let inv = 1.0 / o.re;
        let mut eps = [0.0; L];
        for ((e, a), b) in eps.iter_mut().zip(self.eps).zip(o.eps) {
            *e = (a - re * b) * inv;
        }
        Dual { re, eps }
    }
}

impl<const L: usize> Neg for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(mut self) -> Self {
        self.re = -self.re;
        for e in self.eps.iter_mut() {
            *e = -*e;
        }
        self
    }
}

impl<const L: usize> Add<f64> for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn add(mut self, o: f64) -> Self {
        self.re += o;
        self
    }
}

impl<const L: usize> Sub<f64> for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(mut self, o: f64) -> Self {
        self.re -= o;
        self
    }
}

impl<const L: usize> Mul<f64> for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn mul(mut self, o: f64) -> Self {
        self *= o;
        self
    }
}

impl<const L: usize> Div<f64> for Dual<L> {
    type Output = Self;
    #[inline(always)]
    fn div(mut self, o: f64) -> Self {
        self.re /= o;
        for e in self.eps.iter_mut() {
            *e /= o;
        }
        self
    }
}

impl<const L: usize> AddAssign for Dual<L> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const L: usize> SubAssign for Dual<L> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const L: usize> MulAssign<f64> for Dual<L> {
    #[inline(always)]
    fn mul_assign(&mut self, o: f64) {
        self.re *= o;
        for e in self.eps.iter_mut() {
            *e *= o;
        }
    }
}

impl<const L: usize> Real for Dual<L> {
    #[inline(always)]
    fn c(v: f64) -> Self {
        Dual {
            re: v,
            eps: [0.0; L],
        }
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self.re
    }
    #[inline(always)]
    fn rsub(self, a: f64) -> Self {
        let mut n = -self;
        n.re = a - self.re;
        n
    }
    #[inline(always)]
    fn rdiv(self, a: f64) -> Self {
        let re = a / self.re;
        self.chain(re, -re / self.re)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn sin_cos_small(self) -> (Self, Self) {
        let (s, c) = self.re.sin_cos_small();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline(always)]
    fn sin(self) -> Self {
        self.chain(self.re.sin(), self.re.cos())
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        let r = self.re.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        let e = self.re.exp();
        self.chain(e, e)
    }
    #[inline(always)]
    fn tan(self) -> Self {
        let t = self.re.tan();
        self.chain(t, 1.0 + t * t)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        self.chain(self.re.atan(), 1.0 / (1.0 + self.re * self.re))
    }
    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        // d atan2(y, x) = (x dy − y dx) / (x² + y²)
        let (y0, x0) = (self.re, x.re);
        let r2 = x0 * x0 + y0 * y0;
        let mut eps = [0.0; L];
        for ((e, dy), dx) in eps.iter_mut().zip(self.eps).zip(x.eps) {
            *e = (x0 * dy - y0 * dx) / r2;
        }
        Dual {
            re: y0.atan2(x0),
            eps,
        }
    }
    #[inline(always)]
    fn powi(self, n: i32) -> Self {
        let v = self.re.powi(n);
        self.chain(v, n as f64 * self.re.powi(n - 1))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        if self.re < 0.0 {
            -self
        } else {
            self
        }
    }
    #[inline(always)]
    fn shift_to(mut self, g_of_re: f64) -> Self {
        self.re = g_of_re;
        self
    }
    #[inline(always)]
    fn max_c(self, floor: f64) -> Self {
        if self.re >= floor {
            self
        } else {
            Self::c(floor)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type D = Dual<2>;

    /// Every operation's derivative against a central difference of its f64 form along two
    /// directions, and its value against the f64 form bit for bit.
    #[test]
    fn every_operation_is_its_own_derivative() {
        type F = fn(D, D) -> D;
        let cases: Vec<(&str, F)> = vec![
            ("add", |a, b| a + b),
            ("sub", |a, b| a - b),
            ("mul", |a, b| a * b),
            ("div", |a, b| a / b),
            ("neg", |a, _| -a),
            ("addc", |a, _| a + 0.7),
            ("subc", |a, _| a - 0.7),
            ("mulc", |a, _| a * 0.7),
            ("divc", |a, _| a / 0.7),
            ("rsub", |a, _| a.rsub(0.7)),
            ("rdiv", |a, _| a.rdiv(0.7)),
            ("sin", |a, _| a.sin_cos().0),
            ("cos", |a, _| a.sin_cos().1),
            ("sin alone", |a, _| a.sin()),
            ("small sin", |a, _| (a * 0.5).sin_cos_small().0),
            ("small cos", |a, _| (a * 0.5).sin_cos_small().1),
            ("sqrt", |a, b| (a * a + b).sqrt()),
            ("exp", |a, _| a.exp()),
            ("tan", |a, _| a.tan()),
            ("atan", |a, _| a.atan()),
            ("atan2", |a, b| a.atan2(b)),
            ("atan2 reversed", |a, b| a.atan2(-b)),
            ("powi", |a, _| a.powi(3)),
            ("abs", |a, b| (a - b).abs()),
            ("max_c", |a, _| a.max_c(-5.0)),
            ("fold", |a, _| a.shift_to(a.re - std::f64::consts::PI)),
        ];
        let (x0, y0) = (0.37, 1.21);
        let dirs = [(1.0, 0.0), (0.3, -0.8)];
        for (name, f) in cases {
            let a = D::new(x0, [dirs[0].0, dirs[1].0]);
            let b = D::new(y0, [dirs[0].1, dirs[1].1]);
            let r = f(a, b);
            let plain = f(D::c(x0), D::c(y0)).re;
            assert_eq!(r.re.to_bits(), plain.to_bits(), "{name}: value");
            for (k, (dx, dy)) in dirs.iter().enumerate() {
                let h = 1e-6;
                let fp = f(D::c(x0 + h * dx), D::c(y0 + h * dy)).re;
                let fm = f(D::c(x0 - h * dx), D::c(y0 - h * dy)).re;
                let fd = (fp - fm) / (2.0 * h);
                assert!(
                    (r.eps[k] - fd).abs() <= 1e-8 * fd.abs().max(1.0),
                    "{name} lane {k}: {} vs {fd}",
                    r.eps[k]
                );
            }
        }
    }

    /// `f64` is a `Real` with exactly its own arithmetic.
    #[test]
    fn f64_is_itself() {
        let x = 0.123_f64;
        assert_eq!(Real::sin_cos(x), x.sin_cos());
        assert_eq!(x.rsub(1.0), 1.0 - x);
        assert_eq!(x.rdiv(3.0), 3.0 / x);
        assert_eq!(Real::atan2(x, -0.5), x.atan2(-0.5));
        assert_eq!(x.shift_to(7.0), 7.0);
        assert_eq!(x.max_c(0.5), 0.5);
    }
}
