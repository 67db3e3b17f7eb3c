//! `cargo run --release -p afrl-ppo --example bench_learner -- [ROBOTS] [STEPS]`
//! (thread count from RAYON_NUM_THREADS). Prints the result as JSON.
/// The sizes of afrl's G1 task (47 actor, 50 critic observations, 12 actions).
const EXAMPLE_DIMS: afrl_ppo::params::Dims = afrl_ppo::params::Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().expect("ROBOTS STEPS as integers"));
    let robots = args.next().unwrap_or(4096);
    let steps = args.next().unwrap_or(24);
    let r = afrl_ppo::bench_learner(EXAMPLE_DIMS, robots, steps).expect("benchmark");
    println!("{}", serde_json::to_string(&r).unwrap());
}
