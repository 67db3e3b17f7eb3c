//! `mpirun -n K afrl-mpi-check [--json]`: one PPO update of one rollout, taken once by a single
//! process on all environments and once by K processes that each hold an equal share of the
//! same rollout (gradients and KL averaged per mini-batch, advantages normalized over all
//! processes). Prints the largest parameter and advantage differences; fails above 1e-5.
//! Built with `--features mpi`; `crates/afrl-cli/tests/mpi.rs` runs it.

use afrl_ppo::envs::PointMass;
use afrl_ppo::ppo::update_with;
use afrl_ppo::{Collective, Learner, PpoConfig, Solo};

const TOLERANCE: f32 = 1e-5;
/// Parameters of the default flat task's G1 LSTM actor-critic (counted in a checkpoint of `afrl train`).
const G1_PARAMETERS: usize = 63_225;

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn main() {
    let world = afrl_mpi::MpiWorld::init().expect("MPI initializes");
    let (rank, k) = (world.rank(), world.size());
    let n = 8 * k;
    // One mini-batch per epoch: the K shares of it are exactly the single process's batch
    // (recurrent mini-batches are contiguous groups of environments).
    let cfg = PpoConfig { num_steps_per_env: 16, num_mini_batches: 1, ..PpoConfig::default() };
    let mut env = PointMass::new(n, 20, 3);
    let mut full = Learner::for_env(cfg.clone(), &env).expect("learner");
    let (mut params, mut adam, mut lr) = (full.params.clone(), full.adam.clone(), full.learning_rate);
    let single_stats = full.iterate(&mut env).expect("single-process update");
    let share = full.storage.share(rank * n / k..(rank + 1) * n / k);
    let mut rng = full.rng.clone();
    let split_stats = update_with(&full.spec, &mut params, &mut adam, &mut lr, &share, &cfg, &full.device, full.lstm_impl, &mut rng, &world).expect("split update");
    let param_diff = max_abs_diff(&params, &full.params);

    // Advantage normalization: the shares normalized together equal the whole normalized alone.
    let (gamma, lam) = (cfg.gamma, cfg.lam);
    let mut whole = full.storage.clone();
    whole.compute_returns_with(&vec![0.5; n], gamma, lam, &Solo);
    let mut mine = share.clone();
    mine.compute_returns_with(&vec![0.5; n / k], gamma, lam, &world);
    let adv_diff = max_abs_diff(&mine.advantages, &whole.share(rank * n / k..(rank + 1) * n / k).advantages);

    let mut worst = [param_diff as f64, adv_diff as f64];
    world.sum_f64(&mut worst);
    let lr_equal = (lr - full.learning_rate).abs() <= f32::EPSILON * full.learning_rate;
    let ok = param_diff <= TOLERANCE && adv_diff <= TOLERANCE && lr_equal;
    let all_ok = !world.any(!ok);
    // The cost of one gradient all-reduce of this size and of the G1 actor-critic's 63,225.
    let time_sum = |len: usize| {
        let mut buf = vec![1.0f32; len];
        world.sum_f32(&mut buf);
        let t0 = std::time::Instant::now();
        let reps = 50;
        for _ in 0..reps {
            world.sum_f32(&mut buf);
        }
        t0.elapsed().as_secs_f64() / reps as f64
    };
    let allreduce_here = time_sum(full.params.len());
    let allreduce_g1 = time_sum(G1_PARAMETERS);
    if rank == 0 {
        println!(
            "{}",
            serde_json::json!({
                "processes": k,
                "environments": n,
                "gradient_steps": split_stats.gradient_steps,
                "max_abs_param_diff_sum_over_processes": worst[0],
                "max_abs_advantage_diff_sum_over_processes": worst[1],
                "kl_single": single_stats.update.kl,
                "kl_split": split_stats.kl,
                "learning_rate_single": full.learning_rate,
                "learning_rate_split": lr,
                "tolerance": TOLERANCE,
                "equal": all_ok,
                "parameters": full.params.len(),
                "allreduce_s": allreduce_here,
                "g1_parameters": G1_PARAMETERS,
                "g1_allreduce_s": allreduce_g1,
            })
        );
    }
    if !all_ok {
        std::process::exit(1);
    }
}
