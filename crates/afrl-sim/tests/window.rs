//! The heightfield window must be invisible to the physics (issue 8): a robot walking across
//! many window moves follows the same trajectory as on a window so large it never moves, and a
//! walking policy walks on a flat heightfield as it does on MuJoCo's plane.
use afrl_sim::config::*;
use afrl_sim::VecEnv;
use std::path::PathBuf;

/// The flat walker trained in session 1 (committed with its results).
fn walker() -> afrl_policy::Actor {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/results/flat-walk/policy.safetensors");
    afrl_policy::Actor::load(&p).expect("the committed flat-walk policy")
}

fn nominal(spec: &str) -> EnvConfig {
    let mut c = EnvConfig::default().for_evaluation();
    c.init.joint_scale = [1.0, 1.0];
    c.init.base_velocity = 0.0;
    c.terrain.spec = spec.into();
    c.terrain.spawn_xy_noise = 0.0;
    c.threads = 1;
    c
}

/// Base positions every policy step while the policy walks with `cmd`, and the step at which
/// the first episode ended (if one did).
fn walk(cfg: EnvConfig, robots: usize, cmd: [f64; 3], steps: usize) -> (Vec<Vec<[f64; 3]>>, Vec<Option<usize>>) {
    let (p, e, _) = walk_with_windows(cfg, robots, cmd, steps);
    (p, e)
}

/// As `walk`, plus the steps at which robot 0's heightfield window moved.
fn walk_with_windows(cfg: EnvConfig, robots: usize, cmd: [f64; 3], steps: usize) -> (Vec<Vec<[f64; 3]>>, Vec<Option<usize>>, Vec<usize>) {
    let mut env = VecEnv::new(cfg, robots, 0).unwrap();
    env.set_fixed_command(Some(cmd));
    let mut policy = afrl_policy::BatchPolicy::new(walker(), robots);
    let mut actions = vec![0.0f32; robots * afrl_sim::NUM_ACTIONS];
    let mut path = vec![Vec::with_capacity(steps); robots];
    let mut ended = vec![None; robots];
    let mut moves = Vec::new();
    let mut centre = env.window_centre(0);
    for k in 0..steps {
        policy.act(env.obs(), &mut actions).unwrap();
        env.step(&actions).unwrap();
        policy.reset(env.dones());
        if env.window_centre(0) != centre {
            moves.push(k);
            centre = env.window_centre(0);
        }
        for i in 0..robots {
            if ended[i].is_none() && env.dones()[i] {
                ended[i] = Some(k);
            }
            if ended[i].is_none() {
                path[i].push(env.base_state(i).pos);
            }
        }
    }
    (path, ended, moves)
}

/// Largest per-coordinate distance between two base paths.
fn worst_gap(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (0..3).map(|k| (p[k] - q[k]).abs()).fold(0.0, f64::max)).fold(0.0, f64::max)
}

#[test]
fn a_walk_across_window_moves_equals_the_walk_on_a_window_that_never_moves() {
    // An 8 m window moves when the base is 1 m from its centre; a 60 m window never moves on
    // these walks. The two runs differ only in where MuJoCo's heightfield frame sits, so each
    // move changes the contacts by round-off (MPR's tolerance, about 1e-9 m here), which the
    // walk's contacts then amplify (measured: ~1e-7 m after 300 steps in most directions, mm
    // after a contact event amplifies it, in some; the diagonal walk's gap grows smoothly through
    // its moves and jumps from 1e-5 to 1e-3 m at a foot touch-down 12 steps after one). So the
    // paths must agree to 1e-5 m until just after the second move, and still end within 2 cm; a
    // window that dropped contacts or carried the wrong heights differs by centimetres at its
    // first move (the robot falls through or trips).
    let steps = 300;
    for (spec, cmd) in [
        ("flat", [0.6, 0.0, 0.0]),
        ("flat", [-0.6, 0.0, 0.0]),
        ("flat", [0.0, 0.6, 0.0]),
        ("flat", [0.0, -0.6, 0.0]),
        ("flat", [0.45, 0.45, 0.0]),
        ("flat", [-0.45, -0.45, 0.0]),
        ("random:0.02", [0.45, -0.4, 0.0]),
    ] {
        let mut moving = nominal(spec);
        moving.terrain.generator.border = 8.0;
        moving.terrain.window_size = 8.0;
        moving.episode_length_s = 30.0;
        let mut fixed = moving.clone();
        fixed.terrain.window_size = 60.0;
        walks_alike(moving, fixed, cmd, steps, spec);
    }
}

/// The walk on `moving` (whose window moves at least twice) follows the walk on `fixed` (whose
/// window never moves) to 1e-5 m until just after the second move, and ends within 2 cm.
fn walks_alike(moving: EnvConfig, fixed: EnvConfig, cmd: [f64; 3], steps: usize, what: &str) {
    let (a, ea, moves) = walk_with_windows(moving, 1, cmd, steps);
    let (b, eb, fixed_moves) = walk_with_windows(fixed, 1, cmd, steps);
    assert_eq!(ea[0], None, "{what} {cmd:?}: the walker fell or left the terrain at step {:?}", ea[0]);
    assert_eq!(eb[0], None, "{what} {cmd:?}: on the big window the walker fell at step {:?}", eb[0]);
    assert!(fixed_moves.is_empty(), "the 60 m window moved: {fixed_moves:?}");
    assert!(moves.len() >= 2, "{what} {cmd:?}: the window moved only at steps {moves:?}");
    let until = (moves[1] + 2).min(steps);
    let early = worst_gap(&a[0][..until], &b[0][..until]);
    let end = worst_gap(&a[0][steps - 1..], &b[0][steps - 1..]);
    eprintln!("{what} {cmd:?}: moves at {moves:?}, gap {early:e} m until step {until}, {end:e} m at the end");
    assert!(early < 1e-5, "{what} {cmd:?}: paths differ by {early:e} m before step {until}");
    assert!(end < 0.02, "{what} {cmd:?}: paths end {end:e} m apart");
}

#[test]
fn the_walker_walks_on_a_flat_heightfield_as_on_the_plane() {
    let (robots, steps, cmd) = (4, 1000, [0.5, 0.0, 0.0]);
    let mut hf = nominal("flat");
    hf.terrain.generator.border = 12.0;
    hf.episode_length_s = 30.0;
    let mut plane = nominal("plane");
    plane.episode_length_s = 30.0;
    let (a, ea) = walk(hf, robots, cmd, steps);
    let (b, eb) = walk(plane, robots, cmd, steps);
    assert!(eb.iter().all(|e| e.is_none()), "on the plane the walker walks 20 s: {eb:?}");
    assert!(ea.iter().all(|e| e.is_none()), "on the heightfield too: {ea:?}");
    let dist = |p: &Vec<Vec<[f64; 3]>>| p.iter().map(|r| r[r.len() - 1][0] - r[0][0]).sum::<f64>() / p.len() as f64;
    let (da, db) = (dist(&a), dist(&b));
    assert!(db > 6.0, "plane walk {db:.2} m");
    assert!((da - db).abs() < 0.03 * db, "heightfield {da:.2} m against plane {db:.2} m");
}

#[test]
fn on_the_grids_easiest_row_the_walker_stands_and_walks_as_on_single_tiles() {
    // Two robots per column (stairs, stairs-down, slope, flat), all on row 0 (0.05 m steps,
    // 0.1 m slope); on each of those single tiles the walker stands 5 s and walks 2 s.
    let mut cfg = nominal("grid");
    // The game curriculum starts every robot at or below max_init_level; episodes outlast the
    // test, so nobody is promoted.
    cfg.terrain.max_init_level = 0;
    cfg.terrain.curriculum = CurriculumMode::Game;
    cfg.episode_length_s = 30.0;
    let (_, stand) = walk(cfg.clone(), 8, [0.0, 0.0, 0.0], 250);
    assert!(stand.iter().all(|e| e.is_none()), "standing 5 s on the grid's first row: {stand:?}");
    let (_, walking) = walk(cfg, 8, [0.5, 0.0, 0.0], 100);
    assert!(walking.iter().all(|e| e.is_none()), "walking 2 s on the grid's first row: {walking:?}");
}

/// A window sized to the heights inside it (`terrain.tight_window`) is as invisible: each move
/// rescales the heightfield to the new window's range, and the walk still follows the walk on a
/// window that never moves, to the same bounds as above. (An 8 m window spans these single
/// tiles' whole range, so it stores the samples as the full-range window does; on the grid a
/// tight window spans less, and there it changes contacts: `docs/terrain.md`.)
#[test]
fn a_tight_window_moves_as_invisibly() {
    let steps = 300;
    for (spec, cmd) in [("random:0.02", [0.45, -0.4, 0.0]), ("slope:0.1", [0.6, 0.0, 0.0])] {
        let mut moving = nominal(spec);
        moving.terrain.generator.border = 8.0;
        moving.terrain.window_size = 8.0;
        moving.terrain.tight_window = true;
        moving.episode_length_s = 30.0;
        let mut fixed = moving.clone();
        fixed.terrain.window_size = 60.0;
        fixed.terrain.tight_window = false;
        walks_alike(moving, fixed, cmd, steps, &format!("tight {spec}"));
    }
}
