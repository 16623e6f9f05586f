//! Deterministic parallel reductions: partial results over fixed-size chunks, combined in
//! order, so that sums are bitwise identical for any number of threads.

use rayon::prelude::*;

/// Chunk length of every reduction; fixed so results do not depend on the thread count.
pub const CHUNK: usize = 1024;

/// `Σ_{i<n} f(i)` summed per fixed chunk in parallel, then across chunks sequentially.
pub fn sum<T, F>(n: usize, f: F) -> T
where
    T: Send + Copy + std::ops::Add<Output = T> + Default,
    F: Fn(usize) -> T + Sync,
{
    let chunks = n.div_ceil(CHUNK);
    let partial: Vec<T> = (0..chunks)
        .into_par_iter()
        .map(|c| {
            let mut acc = T::default();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                acc = acc + f(i);
            }
            acc
        })
        .collect();
    partial.into_iter().fold(T::default(), |a, b| a + b)
}

/// `max_{i<n} f(i)` (max is exact and order-independent; NaN propagates as NaN).
pub fn max<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    (0..n).into_par_iter().map(&f).reduce(
        || f64::NEG_INFINITY,
        |a, b| {
            if a.is_nan() || b.is_nan() {
                f64::NAN
            } else {
                a.max(b)
            }
        },
    )
}

/// `min_{i<n} f(i)`.
pub fn min<F>(n: usize, f: F) -> f64
where
    F: Fn(usize) -> f64 + Sync,
{
    -max(n, |i| -f(i))
}

#[cfg(test)]
mod tests {
    #[test]
    fn chunked_sum_is_thread_count_independent() {
        let f = |i: usize| ((i as f64) * 0.37).sin() * 1e-3 + 1.0 / (i as f64 + 1.0);
        let n = 100_003;
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| super::sum(n, f));
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| super::sum(n, f));
        assert_eq!(one.to_bits(), two.to_bits());
        let serial: f64 = (0..n).map(f).sum();
        assert!((one - serial).abs() < 1e-9 * serial.abs());
    }
}
