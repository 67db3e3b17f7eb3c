//! The G1 environment as the learner sees it: afrl-sim's `VecEnv` behind afrl-ppo's trait, with
//! legged_gym-style episode statistics as extras.

use afrl_sim::VecEnv;

pub struct G1Task {
    pub env: VecEnv,
    /// The fuzzy stability supervisor, when `[method.supervisor] enabled = true`.
    pub supervisor: Option<afrl_method::StabilitySupervisor>,
    /// Whether the supervisor's multipliers apply (from `start_iteration` on).
    pub supervise: bool,
    /// The fuzzy terrain controller, when `[method.terrain_controller] enabled = true`. It keeps
    /// no state of its own: the scales it sets live in the env (and its snapshots).
    pub terrain_controller: Option<afrl_method::TerrainController>,
    /// Loading a snapshot forks it into a new run (`train --continue-from`): the reward may then
    /// differ from the snapshot's where the env allows it (`VecEnv::restore_forking_rewards`).
    pub fork: bool,
}

impl G1Task {
    pub fn new(mut env: VecEnv, supervisor: Option<afrl_method::StabilitySupervisor>, mut terrain_controller: Option<afrl_method::TerrainController>) -> Self {
        if let Some(tc) = terrain_controller.as_mut() {
            // The first step already uses the coefficients of each robot's spawn tile.
            tc.update(&mut env).expect("terrain controller scales fit the env");
        }
        Self { env, supervisor, supervise: true, terrain_controller, fork: false }
    }
}

/// The task as a checkpoint saves it: one serde value composed of each component's state
/// (the terrain controller has none: the scales it sets are in the env's).
#[derive(serde::Serialize, serde::Deserialize)]
struct TaskState {
    env: afrl_sim::EnvState,
    supervisor: Option<afrl_method::SupervisorState>,
}

/// Session-4 checkpoints framed a task with a supervisor as this tag, the env snapshot's length
/// (u64 LE), the env snapshot (JSON) and the supervisor's state (JSON); without a supervisor
/// they held the env snapshot alone. Both are still read.
const LEGACY_WITH_SUPERVISOR: &[u8; 8] = b"AFRLSUP1";

fn read_task_state(bytes: &[u8]) -> Result<TaskState, String> {
    // serde_json writes TaskState's fields in order, so this version's snapshot starts with its
    // env; a session-4 one without a supervisor is a bare env snapshot. (Parsed straight into
    // the types: the RNG streams are u128s, which serde_json::Value cannot hold.)
    if let Some(rest) = bytes.strip_prefix(LEGACY_WITH_SUPERVISOR) {
        let len = rest.get(..8).map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize).ok_or("truncated task snapshot")?;
        let env = rest.get(8..8 + len).ok_or("truncated task snapshot")?;
        let env = afrl_sim::EnvState::from_json(env)?;
        let supervisor = serde_json::from_slice(&rest[8 + len..]).map_err(|e| format!("supervisor state: {e}"))?;
        return Ok(TaskState { env, supervisor: Some(supervisor) });
    }
    if bytes.starts_with(b"{\"env\":") {
        serde_json::from_slice(bytes).map_err(|e| format!("not an afrl task snapshot: {e}"))
    } else {
        Ok(TaskState { env: afrl_sim::EnvState::from_json(bytes)?, supervisor: None })
    }
}

impl afrl_ppo::VecEnv for G1Task {
    fn num_envs(&self) -> usize {
        self.env.num_robots()
    }
    fn num_obs(&self) -> usize {
        self.env.num_obs()
    }
    fn num_critic_obs(&self) -> usize {
        self.env.num_critic_obs()
    }
    fn num_actions(&self) -> usize {
        afrl_sim::NUM_ACTIONS
    }

    fn mirror(&self) -> Option<afrl_ppo::MirrorMaps> {
        Some(mirror_maps(self.env.config()))
    }

    fn reset(&mut self) -> afrl_ppo::Observations {
        self.env.reset_all();
        afrl_ppo::Observations { obs: self.env.obs().to_vec(), critic_obs: self.env.critic_obs().to_vec() }
    }

    fn step(&mut self, actions: &[f32]) -> afrl_ppo::StepResult {
        // The learner always passes num_envs x 12 actions; a mismatch is a programming error.
        self.env.step(actions).expect("learner passed actions of the env's shape");
        if let Some(sup) = self.supervisor.as_mut() {
            // Multiplier counts and values were checked when the supervisor was built.
            sup.update(&mut self.env, self.supervise).expect("supervisor multipliers fit the env");
        }
        if let Some(tc) = self.terrain_controller.as_mut() {
            // Finite coefficients for every robot, checked by the controller.
            tc.update(&mut self.env).expect("terrain controller scales fit the env");
        }
        let mut extras = Vec::new();
        // Each robot's grid column, read once for the per-kind scalars below (none off the grid).
        let grid = &self.env.config().terrain.generator.columns;
        let columns = (self.env.config().terrain.spec == "grid").then(|| self.env.terrain_columns());
        let eps = self.env.finished_episodes();
        if !eps.is_empty() {
            let n = eps.len() as f32;
            let len_s = self.env.config().episode_length_s as f32;
            // legged_gym's Episode/rew_<term>: the episode sum per second of the maximum length.
            for (k, name) in VecEnv::term_names().iter().enumerate() {
                let mean = eps.iter().map(|e| e.term_sums[k] as f32).sum::<f32>() / n;
                extras.push((format!("Episode/rew_{name}"), mean / len_s));
            }
            extras.push(("Episode/fall_rate".into(), eps.iter().filter(|e| e.fell).count() as f32 / n));
            extras.push(("Episode/time_out_rate".into(), eps.iter().filter(|e| e.time_out).count() as f32 / n));
            let steps: u32 = eps.iter().map(|e| e.length).sum();
            let clipped: u32 = eps.iter().map(|e| e.clipped_steps).sum();
            extras.push(("Episode/clipped_step_fraction".into(), clipped as f32 / steps.max(1) as f32));
            // Which kind of tile the falls happen on: the randomization (pushes, friction) fells
            // robots on flat tiles too, and only the rest is the terrain's doing.
            if let Some(columns) = &columns {
                let fell: Vec<usize> = eps.iter().map(|e| e.fell as usize).collect();
                let cols: Vec<usize> = eps.iter().map(|e| columns[e.robot]).collect();
                for (kind, rate) in mean_by_kind(&fell, &cols, grid) {
                    extras.push((format!("Episode/fall_rate/{kind}"), rate));
                }
            }
        }
        if self.env.ground().terrain.is_some() {
            let levels = self.env.terrain_levels();
            extras.push(("Episode/terrain_level".into(), levels.iter().sum::<usize>() as f32 / levels.len() as f32));
            // The mean over all columns hides the one that matters: flat and slope rows rise
            // long before the stairs rows do, so each kind's mean row is logged as well.
            if let Some(columns) = &columns {
                for (kind, mean) in mean_by_kind(&levels, columns, grid) {
                    extras.push((format!("Episode/terrain_level/{kind}"), mean));
                }
            }
        }
        extras.push(("Env/fault_resets".into(), self.env.fault_resets() as f32));
        if let Some(sup) = &self.supervisor {
            let (s, m) = sup.means();
            extras.push(("Method/stability_index".into(), s as f32));
            extras.push(("Method/penalty_multiplier".into(), m as f32));
            let (v_mean, _) = sup.vibration_means();
            extras.push(("Method/vibration".into(), v_mean as f32));
            for (name, v) in ["p10", "p50", "p90"].iter().zip(sup.multiplier_percentiles([0.1, 0.5, 0.9])) {
                extras.push((format!("Method/penalty_multiplier_{name}"), v as f32));
            }
        }
        if let Some(tc) = &self.terrain_controller {
            for (name, (mean, sd)) in afrl_fuzzy::controllers::TERRAIN_OUTPUTS.iter().zip(tc.stats()) {
                extras.push((format!("Method/terrain_{name}_mean"), mean as f32));
                extras.push((format!("Method/terrain_{name}_std"), sd as f32));
            }
        }
        afrl_ppo::StepResult {
            obs: self.env.obs().to_vec(),
            critic_obs: self.env.critic_obs().to_vec(),
            rewards: self.env.rewards().to_vec(),
            dones: self.env.dones().to_vec(),
            time_outs: self.env.time_outs().to_vec(),
            extras,
        }
    }

    fn save_state(&self) -> Option<Vec<u8>> {
        let state = TaskState { env: self.env.state(), supervisor: self.supervisor.as_ref().map(|s| s.state()) };
        Some(serde_json::to_vec(&state).expect("task state serializes"))
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let state = read_task_state(bytes)?;
        let fork = self.fork;
        let restore_env = |env: &mut VecEnv| -> Result<(), String> {
            if !fork {
                return env.restore(&state.env);
            }
            for d in env.restore_forking_rewards(&state.env)? {
                eprintln!("note: the fork changes the reward: {d}");
            }
            Ok(())
        };
        match (self.supervisor.as_mut(), &state.supervisor) {
            (None, None) => restore_env(&mut self.env),
            (Some(sup), Some(s)) => {
                restore_env(&mut self.env)?;
                sup.restore(s)
            }
            // Switching the supervisor on at a resume forks a fixed-weight run into an AF-RL
            // one from the same optimizer, curriculum and robots: the supervisor starts fresh.
            (Some(_), None) => {
                eprintln!("note: the checkpoint was trained without [method.supervisor]; the supervisor starts fresh at this iteration");
                restore_env(&mut self.env)
            }
            // Switching it off forks an AF-RL run into one with fixed weights from the same state;
            // the multipliers go back to 1 (a fresh env holds them so), and the note says so.
            (None, Some(_)) => {
                eprintln!("note: the checkpoint was trained with [method.supervisor] and this config disables it; its state is dropped and every penalty multiplier is 1 from this iteration");
                restore_env(&mut self.env)?;
                let ones = vec![1.0; self.env.num_robots()];
                self.env.set_penalty_multipliers(&ones).map_err(|e| e.to_string())
            }
        }
    }
}

/// Mean of a per-robot count (terrain row, 0/1 fall) per column kind, in the grid's column order
/// (columns of the same kind are pooled).
fn mean_by_kind(values: &[usize], columns: &[usize], grid: &[afrl_terrain::GridColumn]) -> Vec<(String, f32)> {
    let mut sums: Vec<(String, usize, usize)> = Vec::new();
    for (&value, &col) in values.iter().zip(columns) {
        let Some(c) = grid.get(col) else { continue };
        match sums.iter_mut().find(|(k, _, _)| *k == c.kind) {
            Some(e) => {
                e.1 += value;
                e.2 += 1;
            }
            None => sums.push((c.kind.clone(), value, 1)),
        }
    }
    sums.into_iter().map(|(k, sum, n)| (k, sum as f32 / n as f32)).collect()
}

#[cfg(test)]
mod level_tests {
    use super::*;

    #[test]
    fn rows_are_averaged_per_kind_and_columns_of_one_kind_are_pooled() {
        let grid: Vec<afrl_terrain::GridColumn> = ["stairs", "flat", "stairs"]
            .iter()
            .map(|k| afrl_terrain::GridColumn { kind: k.to_string(), range: [0.0, 0.1] })
            .collect();
        let got = mean_by_kind(&[0, 4, 2, 9, 1], &[0, 1, 2, 1, 0], &grid);
        assert_eq!(got, vec![("stairs".to_string(), 1.0), ("flat".to_string(), 6.5)]);
    }
}

/// The G1's left-right mirror maps for an env config (its observation layout), as the learner
/// takes them.
pub fn mirror_maps(cfg: &afrl_sim::EnvConfig) -> afrl_ppo::MirrorMaps {
    let m = afrl_sim::symmetry::Mirror::for_config(cfg);
    let map = |p: afrl_sim::symmetry::SignedPermutation| afrl_ppo::SignedMap { index: p.index, sign: p.sign };
    afrl_ppo::MirrorMaps { obs: map(m.actor_obs), critic_obs: map(m.critic_obs), actions: map(m.actions) }
}

#[cfg(test)]
mod fork_tests {
    use super::*;
    use afrl_ppo::VecEnv as _;

    #[test]
    fn a_resume_without_the_supervisor_sets_every_multiplier_to_one() {
        let mut cfg = afrl_sim::config::EnvConfig::default();
        cfg.threads = 1;
        let env = VecEnv::new(cfg.clone(), 4, 1).unwrap();
        let sup_cfg = afrl_method::SupervisorConfig { enabled: true, ..Default::default() };
        let sup = afrl_method::StabilitySupervisor::new(sup_cfg, &env).unwrap();
        let mut supervised = G1Task::new(env, Some(sup), None);
        for _ in 0..5 {
            supervised.step(&[0.0; 4 * afrl_sim::NUM_ACTIONS]);
        }
        assert!((0..4).all(|r| supervised.env.penalty_multiplier(r) != 1.0), "the supervisor moved every multiplier");
        let state = supervised.save_state().unwrap();
        let mut plain = G1Task::new(VecEnv::new(cfg, 4, 1).unwrap(), None, None);
        plain.load_state(&state).unwrap();
        assert!((0..4).all(|r| plain.env.penalty_multiplier(r) == 1.0));
        assert_eq!(plain.env.dof_pos(0), supervised.env.dof_pos(0), "the robots are restored");
    }
}
