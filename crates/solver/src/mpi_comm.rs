//! The MPI transport of distributed runs (cargo feature `mpi`, rsmpi over the system's MPI,
//! Open MPI from Debian here): point-to-point messages as an immediate send with a probed
//! receive, gathers as `MPI_Allgather` of the sizes then `MPI_Allgatherv`.

use mpi::datatype::PartitionMut;
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::Count;

use crate::distributed::Comm;

/// `MPI_COMM_WORLD` of an initialised MPI (finalised when dropped).
pub struct MpiComm {
    world: SimpleCommunicator,
    _universe: Universe,
}

impl MpiComm {
    /// Initialises MPI; `None` if it already was in this process.
    pub fn init() -> Option<Self> {
        let universe = mpi::initialize()?;
        let world = universe.world();
        Some(Self {
            world,
            _universe: universe,
        })
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn send_receive(&self, to: Option<usize>, data: &[u8], from: Option<usize>) -> Option<Vec<u8>> {
        assert!(!data.is_empty(), "point-to-point messages are not empty");
        mpi::request::scope(|scope| {
            let send = to.map(|t| {
                self.world
                    .process_at_rank(t as i32)
                    .immediate_send(scope, data)
            });
            let got = from.map(|f| self.world.process_at_rank(f as i32).receive_vec::<u8>().0);
            if let Some(s) = send {
                s.wait();
            }
            got
        })
    }

    fn all_gather(&self, data: &[u8]) -> Vec<Vec<u8>> {
        // One leading byte, so that no rank passes an empty (dangling) buffer to MPI.
        let mut padded = Vec::with_capacity(data.len() + 1);
        padded.push(0u8);
        padded.extend_from_slice(data);
        let data = &padded[..];
        let n = self.size();
        let mut counts: Vec<Count> = vec![0; n];
        self.world
            .all_gather_into(&(data.len() as Count), &mut counts[..]);
        let displs: Vec<Count> = counts
            .iter()
            .scan(0, |acc, &c| {
                let d = *acc;
                *acc += c;
                Some(d)
            })
            .collect();
        let total = counts.iter().map(|&c| c as usize).sum();
        let mut buf = vec![0u8; total];
        {
            let mut partition = PartitionMut::new(&mut buf[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(data, &mut partition);
        }
        (0..n)
            .map(|r| {
                let s = displs[r] as usize;
                buf[s + 1..s + counts[r] as usize].to_vec()
            })
            .collect()
    }
}
