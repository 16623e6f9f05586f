//! A 3×3 matrix over any [`Real`] scalar, with just the operations the constitutive laws need.

use crate::dual::Real;

/// Row-major 3×3 matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct M3<T>(pub [[T; 3]; 3]);

impl<T: Real> M3<T> {
    /// The identity.
    pub fn identity() -> Self {
        let (o, z) = (T::cst(1.0), T::cst(0.0));
        M3([[o, z, z], [z, o, z], [z, z, o]])
    }
    /// Entry (i, j).
    pub fn at(&self, i: usize, j: usize) -> T {
        self.0[i][j]
    }
    /// Product A B.
    pub fn mul(&self, b: &Self) -> Self {
        let mut out = [[T::cst(0.0); 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let mut s = T::cst(0.0);
                for k in 0..3 {
                    s = s + self.0[i][k] * b.0[k][j];
                }
                out[i][j] = s;
            }
        }
        M3(out)
    }
    /// Transpose.
    pub fn t(&self) -> Self {
        let mut out = self.0;
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = self.0[j][i];
            }
        }
        M3(out)
    }
    /// Entry-wise map.
    pub fn map(&self, f: impl Fn(T) -> T) -> Self {
        M3(self.0.map(|r| r.map(&f)))
    }
    /// A + B.
    pub fn add(&self, b: &Self) -> Self {
        let mut out = self.0;
        for i in 0..3 {
            for j in 0..3 {
                out[i][j] = self.0[i][j] + b.0[i][j];
            }
        }
        M3(out)
    }
    /// A − B.
    pub fn sub(&self, b: &Self) -> Self {
        self.add(&b.map(|x| -x))
    }
    /// s A.
    pub fn scale(&self, s: T) -> Self {
        self.map(|x| x * s)
    }
    /// Trace.
    pub fn trace(&self) -> T {
        self.0[0][0] + self.0[1][1] + self.0[2][2]
    }
    /// Determinant.
    pub fn det(&self) -> T {
        let a = &self.0;
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    }
    /// Inverse (adjugate over determinant).
    pub fn inverse(&self) -> Self {
        let a = &self.0;
        let d = self.det();
        let c = |i: usize, j: usize| {
            let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
            let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
            a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]
        };
        let mut out = [[T::cst(0.0); 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                out[j][i] = c(i, j) / d;
            }
        }
        M3(out)
    }
    /// Values (drops derivative parts).
    pub fn values(&self) -> [[f64; 3]; 3] {
        self.0.map(|r| r.map(|x| x.value()))
    }
}

#[cfg(test)]
mod tests {
    use super::M3;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let a = M3([[2.0, 0.3, -0.1], [0.2, 1.5, 0.4], [-0.3, 0.1, 0.9]]);
        let p = a.mul(&a.inverse());
        for i in 0..3 {
            for j in 0..3 {
                assert!((p.0[i][j] - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
