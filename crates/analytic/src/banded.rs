//! Symmetric banded matrices and their Cholesky factor, for the FE references: a beam's
//! stiffness and mass matrices, with the nodes numbered along the beam, have a half-bandwidth of
//! a few cross-sections' degrees of freedom, so the dense band (n·(b+1) numbers) and the
//! banded factorisation (about n·b²/2 multiply-adds) cost little, and the crate needs no sparse
//! linear-algebra dependency (faer and its matrix-product kernels took minutes of every cold
//! build).

/// A symmetric `n × n` matrix with `A[i][j] = 0` for `|i − j| > b`, its lower band stored by
/// rows: `band[i·(b+1) + (b − (i − j))] = A[i][j]` for `i − b ≤ j ≤ i`.
#[derive(Clone, Debug)]
pub struct SymBand {
    n: usize,
    b: usize,
    band: Vec<f64>,
}

/// The Cholesky factorisation failed: the matrix is not positive definite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite {
    /// The row whose pivot was not positive.
    pub row: usize,
    /// That pivot.
    pub pivot: f64,
}

impl std::fmt::Display for NotPositiveDefinite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the matrix is not positive definite: pivot {:e} at row {}",
            self.pivot, self.row
        )
    }
}

impl SymBand {
    /// The zero matrix of order `n` and half-bandwidth `b`.
    pub fn zeros(n: usize, b: usize) -> Self {
        Self {
            n,
            b,
            band: vec![0.0; n * (b + 1)],
        }
    }

    /// The half-bandwidth of the (i, j) pairs of `entries` (0 when empty).
    pub fn bandwidth_of(entries: impl IntoIterator<Item = (usize, usize)>) -> usize {
        entries
            .into_iter()
            .map(|(i, j)| i.abs_diff(j))
            .max()
            .unwrap_or(0)
    }

    /// Order n.
    pub fn order(&self) -> usize {
        self.n
    }

    #[inline]
    fn at(&self, i: usize, j: usize) -> usize {
        debug_assert!(j <= i && i - j <= self.b);
        i * (self.b + 1) + self.b - (i - j)
    }

    /// Adds `v` to `A[i][j]`, for the lower triangle only (`j ≤ i`): an assembler passes each
    /// symmetric pair once, or skips the upper one. Entries beyond the band are an error of the
    /// caller's bandwidth and panic.
    pub fn add_lower(&mut self, i: usize, j: usize, v: f64) {
        assert!(
            j <= i && i - j <= self.b && i < self.n,
            "({i}, {j}) outside the lower band"
        );
        let k = self.at(i, j);
        self.band[k] += v;
    }

    /// `A[i][j]` for any i, j.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if j <= i { (i, j) } else { (j, i) };
        if i - j > self.b {
            0.0
        } else {
            self.band[self.at(i, j)]
        }
    }

    /// `A x`.
    pub fn mul(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.n];
        for i in 0..self.n {
            let j0 = i.saturating_sub(self.b);
            let mut acc = 0.0;
            for j in j0..i {
                let a = self.band[self.at(i, j)];
                acc += a * x[j];
                y[j] += a * x[i];
            }
            y[i] += acc + self.band[self.at(i, i)] * x[i];
        }
        y
    }

    /// The Cholesky factor `L` (`A = L Lᵀ`), in the same band.
    pub fn cholesky(mut self) -> Result<Cholesky, NotPositiveDefinite> {
        let (n, b) = (self.n, self.b);
        for i in 0..n {
            let j0 = i.saturating_sub(b);
            for j in j0..=i {
                let k0 = j0.max(j.saturating_sub(b));
                let mut s = self.band[self.at(i, j)];
                for k in k0..j {
                    s -= self.band[self.at(i, k)] * self.band[self.at(j, k)];
                }
                let ij = self.at(i, j);
                if i == j {
                    if s <= 0.0 || !s.is_finite() {
                        return Err(NotPositiveDefinite { row: i, pivot: s });
                    }
                    self.band[ij] = s.sqrt();
                } else {
                    self.band[ij] = s / self.band[self.at(j, j)];
                }
            }
        }
        Ok(Cholesky { l: self })
    }
}

/// `A = L Lᵀ` of a [`SymBand`].
#[derive(Clone, Debug)]
pub struct Cholesky {
    l: SymBand,
}

impl Cholesky {
    /// Solves `A x = r`.
    pub fn solve(&self, r: &[f64]) -> Vec<f64> {
        let l = &self.l;
        let (n, b) = (l.n, l.b);
        let mut x = r.to_vec();
        for i in 0..n {
            let mut s = x[i];
            for k in i.saturating_sub(b)..i {
                s -= l.band[l.at(i, k)] * x[k];
            }
            x[i] = s / l.band[l.at(i, i)];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..(i + b + 1).min(n) {
                s -= l.band[l.at(k, i)] * x[k];
            }
            x[i] = s / l.band[l.at(i, i)];
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random-looking SPD band matrix (diagonally dominant), dense beside it.
    fn example(n: usize, b: usize) -> (SymBand, Vec<Vec<f64>>) {
        let mut a = SymBand::zeros(n, b);
        let mut d = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                let v = if i == j {
                    4.0 * b as f64 + 1.0 + (i % 3) as f64
                } else {
                    ((i * 7 + j * 3) % 5) as f64 * 0.5 - 1.0
                };
                a.add_lower(i, j, v);
                d[i][j] = v;
                d[j][i] = v;
            }
        }
        (a, d)
    }

    #[test]
    fn solve_inverts_the_product_and_matches_dense() {
        for (n, b) in [(1, 0), (7, 2), (40, 5), (33, 32)] {
            let (a, d) = example(n, b);
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.1).collect();
            let r = a.mul(&x);
            for i in 0..n {
                let dense: f64 = (0..n).map(|j| d[i][j] * x[j]).sum();
                assert!(
                    (r[i] - dense).abs() < 1e-12 * (1.0 + dense.abs()),
                    "{n} {b} row {i}"
                );
                for j in 0..n {
                    assert_eq!(a.get(i, j), d[i][j]);
                }
            }
            let y = a.clone().cholesky().unwrap().solve(&r);
            for i in 0..n {
                assert!((y[i] - x[i]).abs() < 1e-12, "{n} {b}: {} vs {}", y[i], x[i]);
            }
        }
    }

    #[test]
    fn an_indefinite_matrix_is_refused() {
        let mut a = SymBand::zeros(2, 1);
        a.add_lower(0, 0, 1.0);
        a.add_lower(1, 0, 2.0);
        a.add_lower(1, 1, 1.0);
        let e = a.cholesky().unwrap_err();
        assert_eq!(e.row, 1);
        assert!(e.pivot < 0.0);
        assert_eq!(SymBand::bandwidth_of([(0, 3), (5, 4)]), 3);
    }
}
