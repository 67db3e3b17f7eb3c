//! Phase timings of one PPO gradient step at G1 sizes (development aid):
//! `RAYON_NUM_THREADS=2 cargo run --release -p afrl-ppo --example profile_update -- 4096`
use std::time::Instant;

use afrl_ppo::bench::G1_DIMS;
use afrl_ppo::graph::{ppo_loss, Graph};
use afrl_ppo::inference::Memory;
use afrl_ppo::lstm;
use afrl_ppo::ppo::clip_grad_norm;
use afrl_ppo::{Learner, PpoConfig};
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;

fn main() {
    let robots: usize = std::env::args().nth(1).map(|a| a.parse().unwrap()).unwrap_or(4096);
    let mut l = Learner::new(PpoConfig::default(), G1_DIMS, robots).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let s = &mut l.storage;
    for x in s.obs.iter_mut().chain(s.critic_obs.iter_mut()).chain(s.actions.iter_mut()) {
        *x = rng.sample(StandardNormal);
    }
    for i in 0..s.dones.len() {
        s.dones[i] = rng.random_bool(1.0 / 500.0);
        s.log_prob[i] = -10.0;
    }
    s.sigma.fill(0.8);
    s.mem_a0 = Some(Memory::zeros(robots, 64));
    s.mem_c0 = Some(Memory::zeros(robots, 64));
    s.compute_returns(&vec![0.0; robots], 0.99, 0.95);
    {
        use afrl_ppo::linalg::matmul;
        let (rows, n) = (25776usize, 1074usize);
        let x = vec![0.5f32; rows * 64];
        let w = vec![0.01f32; 256 * 64];
        let mut g = vec![0.0f32; rows * 256];
        for _ in 0..2 {
            let t = Instant::now();
            matmul(&mut g, &x, &w, rows, 47, 256, false, true, true);
            let a = t.elapsed();
            let t = Instant::now();
            for s in 0..24 {
                matmul(&mut g[s * n * 256..(s + 1) * n * 256], &x[..n * 64], &w, n, 64, 256, false, true, true);
            }
            let b = t.elapsed();
            let mut dh = vec![0.0f32; n * 64];
            let t = Instant::now();
            for s in 0..24 {
                matmul(&mut dh, &g[s * n * 256..(s + 1) * n * 256], &w, n, 256, 64, false, false, false);
            }
            let c = t.elapsed();
            let mut dw = vec![0.0f32; 256 * 64];
            let t = Instant::now();
            matmul(&mut dw, &g, &x, 256, rows, 64, true, false, true);
            let d = t.elapsed();
            let gf = |flop: f64, t: std::time::Duration| flop / t.as_secs_f64() / 1e9;
            println!("x@Wih {:?} ({:.0} GF/s) | 24× h@Whh {:?} ({:.0}) | 24× dG@Whh {:?} ({:.0}) | dG^T@H {:?} ({:.0})",
                a, gf(2.0 * (rows * 47 * 256) as f64, a), b, gf(2.0 * (24 * n * 64 * 256) as f64, b), c, gf(2.0 * (24 * n * 64 * 256) as f64, c), d, gf(2.0 * (rows * 64 * 256) as f64, d));
        }
    }
    let t = Instant::now();
    let mb = l.storage.recurrent_batch(0..robots / 4);
    println!("batch build {:?} (n_seq {})", t.elapsed(), mb.n_seq);
    let spec = &l.spec;
    for _ in 0..3 {
        let t0 = Instant::now();
        let g = Graph::with_lstm(spec, &l.params, &l.device, true, l.lstm_impl);
        let t1 = Instant::now();
        let loss = ppo_loss(&g, spec, &mb, &l.cfg);
        let t2 = Instant::now();
        let mut grads = g.gradients(spec, &loss.total);
        let t3 = Instant::now();
        clip_grad_norm(&mut grads, 1.0);
        l.adam.update(&mut l.params, &grads, 1e-3);
        let t4 = Instant::now();
        let tape = lstm::forward(spec, &l.params, spec.actor.lstm.as_ref().unwrap(), &mb.obs, mb.t_len, mb.n_seq, None, None);
        let t5 = Instant::now();
        let d = vec![1e-3f32; tape.output().len()];
        let mut gg = vec![0.0; spec.total];
        lstm::backward(spec, &l.params, spec.actor.lstm.as_ref().unwrap(), &tape, &mb.obs, &d, &mut gg);
        let t6 = Instant::now();
        println!("graph {:?} loss(fwd) {:?} backward {:?} adam {:?} | actor lstm fwd {:?} bwd {:?}", t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5);
    }
}

#[allow(dead_code)]
fn gemm_probe() {}
