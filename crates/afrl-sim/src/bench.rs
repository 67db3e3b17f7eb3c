//! Throughput of the environment against bare MuJoCo stepping of the same robots.

use crate::config::EnvConfig;
use crate::env::{build_model, thread_pool, EnvError, VecEnv};
use crate::mj;
use crate::model::{DEFAULT_POSE, NUM_DOF};
use crate::robot::{Layout, NUM_ACTIONS};
use rayon::prelude::*;
use std::time::Instant;

#[derive(Clone, Debug, serde::Serialize)]
pub struct EnvBench {
    pub robots: usize,
    pub threads: usize,
    pub sim_dt: f64,
    pub decimation: usize,
    pub policy_steps: usize,
    pub env_transitions_per_s: f64,
    pub raw_physics_transitions_per_s: f64,
    pub raw_physics_steps_per_s: f64,
    pub ratio: f64,
    /// The same bare loop run by MuJoCo's batch API (`mjb_apply` on persistent data), if asked.
    pub mjb_apply_transitions_per_s: Option<f64>,
    /// The same bare loop on rayon with every robot's data made from one shared model (asked
    /// with the batch API): it separates what model sharing buys from what the batch API does.
    pub shared_model_transitions_per_s: Option<f64>,
    pub env_resets: usize,
    pub raw_resets: usize,
}

/// One policy step's worth of bare physics for one robot: reset a fallen (or never started)
/// robot to the default pose, then `decimation` steps of `mj_step` under PD-hold torques.
/// Shared by the rayon loop and the MuJoCo batch-API loop, so both time the same work.
struct BareLoop {
    qadr: [usize; NUM_DOF],
    vadr: [usize; NUM_DOF],
    kp: [f64; NUM_DOF],
    kd: [f64; NUM_DOF],
    spawn: f64,
    decimation: usize,
}

impl BareLoop {
    /// Returns 1 if the robot had fallen and was reset. `m` and `d` must be a valid model and
    /// its data, used by no one else during the call.
    unsafe fn round(&self, m: *const mujoco_rs::mujoco_c::mjModel, d: *mut mujoco_rs::mujoco_c::mjData) -> usize {
        use mujoco_rs::mujoco_c::{mj_resetData, mj_step};
        let (nq, nv, nu) = unsafe { ((*m).nq as usize, (*m).nv as usize, (*m).nu as usize) };
        let (fallen, fresh) = unsafe { (*(*d).qpos.add(2) < 0.5, (*d).time == 0.0) };
        if fallen || fresh {
            unsafe { mj_resetData(m, d) };
            let qpos = unsafe { std::slice::from_raw_parts_mut((*d).qpos, nq) };
            qpos[2] = self.spawn;
            for i in 0..NUM_DOF {
                qpos[self.qadr[i]] = DEFAULT_POSE[i];
            }
        }
        for _ in 0..self.decimation {
            let (qpos, qvel, ctrl) = unsafe {
                (std::slice::from_raw_parts((*d).qpos, nq), std::slice::from_raw_parts((*d).qvel, nv), std::slice::from_raw_parts_mut((*d).ctrl, nu))
            };
            for i in 0..NUM_DOF {
                ctrl[i] = crate::model::pd_torque(i, self.kp[i], self.kd[i], DEFAULT_POSE[i], qpos[self.qadr[i]], qvel[self.vadr[i]]);
            }
            unsafe { mj_step(m, d) };
        }
        usize::from(fallen)
    }
}

/// Transitions/s of the env alone (zero actions), e.g. on a terrain.
pub fn bench_env_only(cfg: EnvConfig, robots: usize, steps: usize, seed: u64) -> Result<f64, EnvError> {
    Ok(bench_env_timed(cfg, robots, steps, seed)?.0)
}

/// CPU seconds used so far by all threads of this process.
fn process_cpu_seconds() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Transitions per wall-clock second and per CPU second of the env alone (zero actions). The
/// second is less sensitive to other processes on the machine than the first (it still feels
/// their use of the shared caches and cores).
pub fn bench_env_timed(cfg: EnvConfig, robots: usize, steps: usize, seed: u64) -> Result<(f64, f64), EnvError> {
    let mut env = VecEnv::new(cfg, robots, seed)?;
    let actions = vec![0.0f32; robots * NUM_ACTIONS];
    for _ in 0..10 {
        env.step(&actions)?;
    }
    let (t0, c0) = (Instant::now(), process_cpu_seconds());
    for _ in 0..steps {
        env.step(&actions)?;
    }
    let n = (robots * steps) as f64;
    Ok((n / t0.elapsed().as_secs_f64(), n / (process_cpu_seconds() - c0)))
}

/// Transitions per wall-clock second and per CPU second of `env.step` alone, with the actions
/// `act` writes for the env's current state (a policy's, so that robots walk as in training
/// instead of tipping over and lying on the ground). `act`'s own time is not counted.
pub fn bench_env_driven(cfg: EnvConfig, robots: usize, steps: usize, seed: u64, act: &mut dyn FnMut(&VecEnv, &mut [f32])) -> Result<DrivenBench, EnvError> {
    let mut env = VecEnv::new(cfg, robots, seed)?;
    let mut actions = vec![0.0f32; robots * NUM_ACTIONS];
    for _ in 0..10 {
        act(&env, &mut actions);
        env.step(&actions)?;
    }
    env.take_physics_seconds();
    let (mut wall, mut cpu) = (0.0, 0.0);
    for _ in 0..steps {
        act(&env, &mut actions);
        let (t0, c0) = (Instant::now(), process_cpu_seconds());
        env.step(&actions)?;
        wall += t0.elapsed().as_secs_f64();
        cpu += process_cpu_seconds() - c0;
    }
    let n = (robots * steps) as f64;
    let physics_thread_seconds = env.take_physics_seconds() * env.num_threads() as f64;
    Ok(DrivenBench { transitions_per_s: n / wall, transitions_per_cpu_s: n / cpu, physics_us_per_transition: physics_thread_seconds / n * 1e6 })
}

/// `bench_env_driven`'s figures: the env's rates over the policy steps (the policy left out),
/// and MuJoCo's own share of them.
#[derive(Clone, Copy, Debug)]
pub struct DrivenBench {
    pub transitions_per_s: f64,
    pub transitions_per_cpu_s: f64,
    /// Time in MuJoCo's stepping (the PD law and `mj_step` over `decimation` physics steps),
    /// clocked around each robot's stepping on its worker thread and summed over the robots
    /// (`VecEnv::take_physics_seconds` times the threads), per transition, in µs: what no change
    /// to afrl's own env code can remove. A thread the OS preempts inside that span counts the
    /// wait too, so on a busy machine this reads high.
    pub physics_us_per_transition: f64,
}

/// Runs `steps` policy steps of the env (zero actions: the PD controller holds the default pose
/// until the robot tips and is reset) and the same number of `decimation`-step rounds of bare
/// `mj_step` on identical per-robot models and data, on the same thread pool. The bare loop
/// writes the same PD-hold torques and resets a robot whose pelvis drops below 0.5 m, so that both
/// simulate the same kind of states (standing, tipping, contacts); everything else the env does
/// (observations, rewards, commands, noise, randomization, contact bookkeeping) is its overhead.
pub fn bench_env(cfg: EnvConfig, robots: usize, steps: usize, seed: u64, with_batch_api: bool) -> Result<EnvBench, EnvError> {
    let decimation = cfg.sim.decimation;
    let mut env = VecEnv::new(cfg.clone(), robots, seed)?;
    let actions = vec![0.0f32; robots * NUM_ACTIONS];
    // Warm-up, so both loops start from the same mix of states.
    for _ in 0..10 {
        env.step(&actions)?;
    }
    let t0 = Instant::now();
    let mut env_resets = 0;
    for _ in 0..steps {
        env.step(&actions)?;
        env_resets += env.dones().iter().filter(|&&d| d).count();
    }
    let env_s = t0.elapsed().as_secs_f64();
    let threads = env.num_threads();
    drop(env);

    let model = build_model(&cfg)?;
    let layout = Layout::new(&model, cfg.rewards.soft_dof_pos_limit)?;
    let pool = thread_pool(cfg.threads)?;
    let bare = BareLoop { qadr: layout.qadr, vadr: layout.vadr, kp: cfg.control.kp, kd: cfg.control.kd, spawn: cfg.init.spawn_height, decimation };
    let mut datas: Vec<mj::Data> = (0..robots).map(|_| mj::Data::new(model.clone().into())).collect();
    let round = |d: &mut mj::Data| -> usize {
        let m: *const mujoco_rs::mujoco_c::mjModel = d.model().ffi();
        unsafe { bare.round(m, d.ffi_mut()) }
    };
    pool.install(|| {
        for _ in 0..10 {
            datas.par_iter_mut().for_each(|d| {
                round(d);
            });
        }
    });
    let t1 = Instant::now();
    let raw_resets: usize = pool.install(|| (0..steps).map(|_| datas.par_iter_mut().map(round).sum::<usize>()).sum());
    let raw_s = t1.elapsed().as_secs_f64();

    let transitions = (robots * steps) as f64;
    let mjb_apply_transitions_per_s = if with_batch_api {
        let mut batch = crate::mjbatch::Batch::new(model.ffi(), robots, pool.current_num_threads()).map_err(|e| EnvError::Threads(threads, e))?;
        let f = |m: *const mujoco_rs::mujoco_c::mjModel, d: *mut mujoco_rs::mujoco_c::mjData| unsafe {
            bare.round(m, d);
        };
        for _ in 0..10 {
            batch.apply(&f);
        }
        let t2 = Instant::now();
        for _ in 0..steps {
            batch.apply(&f);
        }
        Some(transitions / t2.elapsed().as_secs_f64())
    } else {
        None
    };
    let shared_model_transitions_per_s = if with_batch_api {
        use mujoco_rs::mujoco_c::{mjData, mjModel, mj_deleteData, mj_makeData};
        struct Shared(*const mjModel);
        unsafe impl Sync for Shared {}
        impl Shared {
            fn get(&self) -> *const mjModel {
                self.0
            }
        }
        struct Owned(*mut mjData);
        unsafe impl Send for Owned {}
        let shared = Shared(model.ffi() as *const mjModel);
        let mut datas: Vec<Owned> = (0..robots).map(|_| Owned(unsafe { mj_makeData(shared.0) })).collect();
        assert!(datas.iter().all(|d| !d.0.is_null()), "mj_makeData failed (out of memory)");
        let round = |d: &mut Owned| unsafe { bare.round(shared.get(), d.0) };
        pool.install(|| {
            for _ in 0..10 {
                datas.par_iter_mut().for_each(|d| {
                    round(d);
                });
            }
        });
        let t3 = Instant::now();
        pool.install(|| {
            for _ in 0..steps {
                datas.par_iter_mut().for_each(|d| {
                    round(d);
                });
            }
        });
        let tps = transitions / t3.elapsed().as_secs_f64();
        for d in datas {
            unsafe { mj_deleteData(d.0) };
        }
        Some(tps)
    } else {
        None
    };
    let env_tps = transitions / env_s;
    let raw_tps = transitions / raw_s;
    Ok(EnvBench {
        robots,
        threads,
        sim_dt: cfg.sim.dt,
        decimation,
        policy_steps: steps,
        env_transitions_per_s: env_tps,
        raw_physics_transitions_per_s: raw_tps,
        raw_physics_steps_per_s: raw_tps * decimation as f64,
        ratio: env_tps / raw_tps,
        mjb_apply_transitions_per_s,
        shared_model_transitions_per_s,
        env_resets,
        raw_resets,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_driven_bench_times_mujoco_inside_the_env_step() {
        let mut cfg = EnvConfig::default();
        cfg.threads = 1;
        let mut calls = 0;
        let mut act = |_: &VecEnv, out: &mut [f32]| {
            calls += 1;
            out.fill(0.0);
        };
        let r = bench_env_driven(cfg, 3, 4, 5, &mut act).unwrap();
        assert_eq!(calls, 10 + 4, "warm-up and timed steps each ask the policy once");
        // The MuJoCo timer runs inside the timed steps (it is taken once after the warm-up).
        assert!(r.physics_us_per_transition > 0.0 && r.physics_us_per_transition.is_finite());
        assert!(r.transitions_per_s > 0.0 && r.transitions_per_cpu_s > 0.0);
    }
}
