//! Trains the point-mass task and prints every iteration's statistics as JSON lines — a minimal
//! example of driving the `Learner` (and a way to see collect vs update time at any robot count):
//! `RAYON_NUM_THREADS=2 cargo run --release -p afrl-ppo --example train_point_mass -- [ROBOTS] [ITERATIONS]`
use afrl_ppo::envs::PointMass;
use afrl_ppo::{Learner, PpoConfig};

fn main() {
    let mut args = std::env::args().skip(1).map(|a| a.parse::<usize>().expect("ROBOTS ITERATIONS as integers"));
    let robots = args.next().unwrap_or(256);
    let iterations = args.next().unwrap_or(50);
    let mut env = PointMass::new(robots, 50, 1);
    let mut learner = Learner::for_env(PpoConfig::default(), &env).expect("config");
    for _ in 0..iterations {
        let s = learner.iterate(&mut env).expect("iteration");
        println!("{}", serde_json::to_string(&s).unwrap());
    }
}
