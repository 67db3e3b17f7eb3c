//! afrl-ppo's [`Collective`] over MPI (the `mpi` crate, i.e. Open MPI or MPICH as installed),
//! for `mpirun -n K afrl train ...`. Built only with the `mpi` feature; without it this crate
//! is empty and nothing needs MPI.

#[cfg(feature = "mpi")]
mod world;
#[cfg(feature = "mpi")]
pub use world::MpiWorld;
