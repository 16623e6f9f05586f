//! The transport of a distributed run: the [`Comm`] trait (point-to-point byte messages and
//! all-gathers), its reductions, and [`ThreadComm`], ranks as threads of one process (tests).

use std::sync::mpsc::{channel, Receiver, Sender};

use super::*;

/// What the ranks of a distributed run exchange: point-to-point byte messages and all-gathers.
/// Every rank makes the same calls in the same order.
pub trait Comm {
    /// This rank, `0..size`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Sends `data` (not empty) to rank `to` and receives the message rank `from` sends this
    /// rank (either may be absent; both may be the same rank).
    fn send_receive(&self, to: Option<usize>, data: &[u8], from: Option<usize>) -> Option<Vec<u8>>;
    /// Every rank's `data`, in rank order, on every rank.
    fn all_gather(&self, data: &[u8]) -> Vec<Vec<u8>>;
}

/// The largest `x` over all ranks (exact).
pub fn all_max(comm: &dyn Comm, x: f64) -> f64 {
    all_f64(comm, &[x])
        .iter()
        .map(|v| v[0])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Every rank's values, in rank order.
pub(super) fn all_f64(comm: &dyn Comm, x: &[f64]) -> Vec<Vec<f64>> {
    let mut w = Wire::default();
    w.put_all(x.iter());
    comm.all_gather(&w.0)
        .iter()
        .map(|b| {
            let mut r = WireReader::new(b);
            (0..x.len()).map(|_| r.get()).collect()
        })
        .collect()
}

/// Ranks as threads of one process, exchanging over channels: the distributed driver without an
/// MPI library (the tests run it against the single-process run).
pub struct ThreadComm {
    rank: usize,
    to: Vec<Sender<Vec<u8>>>,
    from: Vec<Receiver<Vec<u8>>>,
}

impl ThreadComm {
    /// `n` connected ranks, one per thread to move to.
    pub fn group(n: usize) -> Vec<ThreadComm> {
        // channels[i][j] carries rank i's messages to rank j.
        let (mut to, mut from): (Vec<Vec<_>>, Vec<Vec<_>>) = (0..n)
            .map(|_| (0..n).map(|_| channel::<Vec<u8>>()).unzip())
            .unzip();
        // Rank j receives from every i: column j of the receivers.
        let mut columns: Vec<Vec<Receiver<Vec<u8>>>> = (0..n).map(|_| Vec::new()).collect();
        for row in &mut from {
            for (j, r) in row.drain(..).enumerate() {
                columns[j].push(r);
            }
        }
        to.drain(..)
            .zip(columns)
            .enumerate()
            .map(|(rank, (to, from))| ThreadComm { rank, to, from })
            .collect()
    }

    fn recv(&self, from: usize) -> Vec<u8> {
        self.from[from]
            .recv()
            .unwrap_or_else(|_| panic!("rank {} lost rank {from}", self.rank))
    }
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.to.len()
    }

    fn send_receive(&self, to: Option<usize>, data: &[u8], from: Option<usize>) -> Option<Vec<u8>> {
        if let Some(t) = to {
            // A peer that already stopped (after an error) no longer listens.
            let _ = self.to[t].send(data.to_vec());
        }
        from.map(|f| self.recv(f))
    }

    fn all_gather(&self, data: &[u8]) -> Vec<Vec<u8>> {
        for (r, t) in self.to.iter().enumerate() {
            if r != self.rank {
                let _ = t.send(data.to_vec());
            }
        }
        (0..self.size())
            .map(|r| {
                if r == self.rank {
                    data.to_vec()
                } else {
                    self.recv(r)
                }
            })
            .collect()
    }
}

/// What a run on thread ranks gives back: rank 0's state image, its diagnostics and the
/// decomposition.
pub type ThreadRun<const D: usize> = (Vec<u8>, Vec<Diagnostics>, Decomposition<D>);

/// Runs `scene` on `ranks` ranks, each a thread with a one-thread rayon pool, exchanging over
/// [`ThreadComm`] (halo depth `halo`, the scheme's own when `None`). An error when the mesh does
/// not split into `ranks` parts, when the run stops (rank 0's error: every rank stops at the same
/// step) or when a rank's thread panics.
pub fn run_on_threads<const D: usize>(
    scene: &ValidScene<D>,
    ranks: usize,
    halo: Option<usize>,
) -> Result<ThreadRun<D>, DistributedError> {
    let handles: Vec<_> = ThreadComm::group(ranks)
        .into_iter()
        .enumerate()
        .map(|(rank, comm)| {
            let scene = scene.clone();
            std::thread::spawn(move || -> Result<Option<ThreadRun<D>>, DistributedError> {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .map_err(|e| DistributedError::Rank {
                        rank,
                        what: format!("its thread pool: {e}"),
                    })?;
                pool.install(|| {
                    let mut d = DistributedSimulation::new(scene, comm, halo)?;
                    d.run(&mut |_| {})
                        .map_err(|source| DistributedError::Run { rank, source })?;
                    let layout = d.decomposition();
                    Ok(d.state_image()
                        .map(|image| (image, d.history().to_vec(), layout)))
                })
            })
        })
        .collect();
    let mut out = None;
    let mut first_error = None;
    for (rank, h) in handles.into_iter().enumerate() {
        match h.join() {
            Ok(Ok(Some(run))) => out = Some(run),
            Ok(Ok(None)) => {}
            Ok(Err(e)) => {
                first_error.get_or_insert(e);
            }
            Err(_) => {
                first_error.get_or_insert(DistributedError::Rank {
                    rank,
                    what: "its thread panicked".into(),
                });
            }
        }
    }
    match (first_error, out) {
        (Some(e), _) => Err(e),
        (None, Some(run)) => Ok(run),
        (None, None) => Err(DistributedError::NoImage),
    }
}
