//! What synchronous data-parallel PPO needs from its processes. Every process steps its own
//! robots and holds the same weights; per mini-batch the gradients and the KL are averaged, per
//! rollout the advantage statistics are summed, so K processes take the update one process would
//! take on all their robots (DD-PPO, rsl_rl's multi-GPU mode). `Solo` is one process; MPI is in
//! the `afrl-mpi` crate.

pub trait Collective {
    fn rank(&self) -> usize;
    fn size(&self) -> usize;
    /// Element-wise sum over all processes, left on every process.
    fn sum_f32(&self, buf: &mut [f32]);
    fn sum_f64(&self, buf: &mut [f64]);
    /// Process 0's values on every process.
    fn broadcast_f32(&self, buf: &mut [f32]);
    /// Every process's bytes, in rank order, on process 0 (the others get an empty list).
    fn gather_bytes(&self, bytes: &[u8]) -> Vec<Vec<u8>>;
    /// Process 0 passes one part per process (others pass `None`); each gets its own part.
    fn scatter_bytes(&self, parts: Option<Vec<Vec<u8>>>) -> Vec<u8>;
    /// Seconds this process has spent inside the collective calls so far (waiting included).
    fn seconds(&self) -> f64 {
        0.0
    }

    /// Element-wise mean over all processes.
    fn mean_f32(&self, buf: &mut [f32]) {
        if self.size() > 1 {
            self.sum_f32(buf);
            let k = self.size() as f32;
            buf.iter_mut().for_each(|v| *v /= k);
        }
    }

    /// Whether any process says yes (an interrupt seen by one stops all at the same iteration).
    fn any(&self, flag: bool) -> bool {
        let mut v = [flag as u8 as f64];
        self.sum_f64(&mut v);
        v[0] > 0.0
    }
}

/// A single process: every collective is the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Solo;

impl Collective for Solo {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn sum_f32(&self, _: &mut [f32]) {}
    fn sum_f64(&self, _: &mut [f64]) {}
    fn broadcast_f32(&self, _: &mut [f32]) {}
    fn gather_bytes(&self, bytes: &[u8]) -> Vec<Vec<u8>> {
        vec![bytes.to_vec()]
    }
    fn scatter_bytes(&self, parts: Option<Vec<Vec<u8>>>) -> Vec<u8> {
        parts.and_then(|p| p.into_iter().next()).unwrap_or_default()
    }
}
