use std::cell::Cell;
use std::time::Instant;

use afrl_ppo::Collective;
use mpi::collective::SystemOperation;
use mpi::topology::{Communicator, SimpleCommunicator};
use mpi::traits::*;

/// MPI_COMM_WORLD of this job. MPI stays initialized while it lives (one per process).
pub struct MpiWorld {
    // Dropping the universe finalizes MPI; keep it alive with the communicator.
    _universe: mpi::environment::Universe,
    world: SimpleCommunicator,
    seconds: Cell<f64>,
}

impl MpiWorld {
    /// Initializes MPI (a process started without `mpirun` is a job of one). `None` if MPI was
    /// already initialized in this process.
    pub fn init() -> Option<Self> {
        let universe = mpi::initialize()?;
        let world = universe.world();
        Some(Self { _universe: universe, world, seconds: Cell::new(0.0) })
    }

    /// Ends the whole job at once (every rank), as MPI_Abort does, with `code`.
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }

    fn timed<T>(&self, f: impl FnOnce() -> T) -> T {
        let t0 = Instant::now();
        let out = f();
        self.seconds.set(self.seconds.get() + t0.elapsed().as_secs_f64());
        out
    }
}

impl Collective for MpiWorld {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn sum_f32(&self, buf: &mut [f32]) {
        if self.size() > 1 {
            self.timed(|| {
                let send = buf.to_vec();
                self.world.all_reduce_into(&send[..], buf, SystemOperation::sum());
            })
        }
    }

    fn sum_f64(&self, buf: &mut [f64]) {
        if self.size() > 1 {
            self.timed(|| {
                let send = buf.to_vec();
                self.world.all_reduce_into(&send[..], buf, SystemOperation::sum());
            })
        }
    }

    fn broadcast_f32(&self, buf: &mut [f32]) {
        if self.size() > 1 {
            self.timed(|| self.world.process_at_rank(0).broadcast_into(buf))
        }
    }

    fn gather_bytes(&self, bytes: &[u8]) -> Vec<Vec<u8>> {
        self.timed(|| {
            if self.rank() == 0 {
                let mut all = vec![bytes.to_vec()];
                for k in 1..self.world.size() {
                    let (v, _) = self.world.process_at_rank(k).receive_vec::<u8>();
                    all.push(v);
                }
                all
            } else {
                self.world.process_at_rank(0).send(bytes);
                Vec::new()
            }
        })
    }

    fn scatter_bytes(&self, parts: Option<Vec<Vec<u8>>>) -> Vec<u8> {
        self.timed(|| {
            if self.rank() == 0 {
                let mut parts = parts.expect("process 0 passes one part per process");
                assert_eq!(parts.len(), self.size(), "one part per process");
                for (k, p) in parts.iter().enumerate().skip(1) {
                    self.world.process_at_rank(k as i32).send(&p[..]);
                }
                std::mem::take(&mut parts[0])
            } else {
                self.world.process_at_rank(0).receive_vec::<u8>().0
            }
        })
    }

    fn seconds(&self) -> f64 {
        self.seconds.get()
    }
}
