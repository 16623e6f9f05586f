//! Forward-mode dual numbers `a + b ε` (ε² = 0), nestable (`Dual<Dual<f64>>`) for exact second
//! derivatives. Our own small type rather than a crate: the manufactured solutions need only the
//! field operations and a handful of elementary functions, and a generic [`Real`] trait lets one
//! motion map be written once for `f64`, `Dual<f64>` and `Dual<Dual<f64>>`.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The scalar operations exact solutions are written with.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + PartialOrd
    + std::fmt::Debug
{
    /// A constant.
    fn cst(x: f64) -> Self;
    /// The real (value) part, all the way down.
    fn value(self) -> f64;
    /// sin.
    fn sin(self) -> Self;
    /// cos.
    fn cos(self) -> Self;
    /// exp.
    fn exp(self) -> Self;
    /// Natural logarithm.
    fn ln(self) -> Self;
    /// Square root.
    fn sqrt(self) -> Self;
    /// Integer power.
    fn powi(self, n: i32) -> Self {
        let mut r = Self::cst(1.0);
        let (mut b, mut e) = (
            if n < 0 { Self::cst(1.0) / self } else { self },
            n.unsigned_abs(),
        );
        while e > 0 {
            if e & 1 == 1 {
                r = r * b;
            }
            b = b * b;
            e >>= 1;
        }
        r
    }
}

impl Real for f64 {
    fn cst(x: f64) -> Self {
        x
    }
    fn value(self) -> f64 {
        self
    }
    fn sin(self) -> Self {
        f64::sin(self)
    }
    fn cos(self) -> Self {
        f64::cos(self)
    }
    fn exp(self) -> Self {
        f64::exp(self)
    }
    fn ln(self) -> Self {
        f64::ln(self)
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}

/// A dual number `re + eps ε`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<T> {
    /// Value.
    pub re: T,
    /// Derivative part.
    pub eps: T,
}

impl<T: Real> Dual<T> {
    /// A variable: value `x`, derivative 1.
    pub fn var(x: T) -> Self {
        Self {
            re: x,
            eps: T::cst(1.0),
        }
    }
    /// A constant: derivative 0.
    pub fn constant(x: T) -> Self {
        Self {
            re: x,
            eps: T::cst(0.0),
        }
    }
}

impl<T: Real> Add for Dual<T> {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            re: self.re + o.re,
            eps: self.eps + o.eps,
        }
    }
}
impl<T: Real> Sub for Dual<T> {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self {
            re: self.re - o.re,
            eps: self.eps - o.eps,
        }
    }
}
impl<T: Real> Mul for Dual<T> {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self {
            re: self.re * o.re,
            eps: self.re * o.eps + self.eps * o.re,
        }
    }
}
impl<T: Real> Div for Dual<T> {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        Self {
            re: self.re / o.re,
            eps: (self.eps * o.re - self.re * o.eps) / (o.re * o.re),
        }
    }
}
impl<T: Real> Neg for Dual<T> {
    type Output = Self;
    fn neg(self) -> Self {
        Self {
            re: -self.re,
            eps: -self.eps,
        }
    }
}
impl<T: Real> PartialOrd for Dual<T> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        self.re.partial_cmp(&o.re)
    }
}

impl<T: Real> Real for Dual<T> {
    fn cst(x: f64) -> Self {
        Self::constant(T::cst(x))
    }
    fn value(self) -> f64 {
        self.re.value()
    }
    fn sin(self) -> Self {
        Self {
            re: self.re.sin(),
            eps: self.eps * self.re.cos(),
        }
    }
    fn cos(self) -> Self {
        Self {
            re: self.re.cos(),
            eps: -(self.eps * self.re.sin()),
        }
    }
    fn exp(self) -> Self {
        let e = self.re.exp();
        Self {
            re: e,
            eps: self.eps * e,
        }
    }
    fn ln(self) -> Self {
        Self {
            re: self.re.ln(),
            eps: self.eps / self.re,
        }
    }
    fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Self {
            re: s,
            eps: self.eps / (T::cst(2.0) * s),
        }
    }
}

/// First and second derivative of a scalar function at x, exactly (nested duals).
pub fn derivatives2(f: impl Fn(Dual<Dual<f64>>) -> Dual<Dual<f64>>, x: f64) -> (f64, f64, f64) {
    let xd = Dual {
        re: Dual::var(x),
        eps: Dual::constant(1.0),
    };
    let y = f(xd);
    (y.re.re, y.re.eps, y.eps.eps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_duals_give_exact_second_derivatives() {
        // f = sin(x) exp(x) / sqrt(x) + ln(x) x³: compare with central differences.
        fn f<T: Real>(x: T) -> T {
            x.sin() * x.exp() / x.sqrt() + x.ln() * x.powi(3)
        }
        let x = 1.3;
        let (v, d1, d2) = derivatives2(f, x);
        let h = 1e-4;
        let fd1 = (f(x + h) - f(x - h)) / (2.0 * h);
        let fd2 = (f(x + h) - 2.0 * f(x) + f(x - h)) / (h * h);
        assert_eq!(v, f(x));
        assert!((d1 - fd1).abs() < 1e-7 * d1.abs());
        assert!((d2 - fd2).abs() < 1e-5 * d2.abs());
        assert_eq!(Real::powi(2.0_f64, -2), 0.25);
    }
}
