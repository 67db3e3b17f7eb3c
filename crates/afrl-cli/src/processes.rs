//! The processes of a training job: this one alone, or — built with the `mpi` feature and
//! started by `mpirun -n K` (or Slurm's `srun`) — K data-parallel processes over MPI.

use afrl_ppo::{Collective, Solo};
use std::cell::OnceCell;
use std::rc::Rc;

enum World {
    Solo(Rc<Solo>),
    #[cfg(feature = "mpi")]
    Mpi(Rc<afrl_mpi::MpiWorld>),
}

thread_local! {
    // MPI may be initialized once per process; every run of this process (the phases of
    // `afrl pipeline`) shares it.
    static WORLD: OnceCell<World> = const { OnceCell::new() };
}

fn init() -> World {
    #[cfg(feature = "mpi")]
    if let Some(w) = afrl_mpi::MpiWorld::init() {
        return World::Mpi(Rc::new(w));
    }
    World::Solo(Rc::new(Solo))
}

/// This job's processes (initializes MPI on first use when built with it).
pub fn world() -> Rc<dyn Collective> {
    WORLD.with(|w| match w.get_or_init(init) {
        World::Solo(s) => s.clone() as Rc<dyn Collective>,
        #[cfg(feature = "mpi")]
        World::Mpi(m) => m.clone() as Rc<dyn Collective>,
    })
}

/// Ends the process after an error; in a job of several processes, ends all of them (MPI_Abort)
/// so that none waits forever for this one, after saying which process failed.
pub fn fail(message: &str) -> ! {
    WORLD.with(|w| {
        #[cfg(feature = "mpi")]
        if let Some(World::Mpi(m)) = w.get() {
            if m.size() > 1 {
                eprintln!("error in process {} of {}: {message}\nending all {} processes of the job", m.rank(), m.size(), m.size());
                m.abort(1);
            }
        }
        let _ = w;
    });
    eprintln!("error: {message}");
    std::process::exit(1)
}
