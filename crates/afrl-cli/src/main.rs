fn main() { println!("mujoco {}", afrl_sim::model::version()); }
