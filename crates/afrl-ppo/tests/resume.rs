//! Checkpoints resume exactly, are written atomically, and export the actor under rsl_rl names.
use afrl_ppo::envs::PointMass;
use afrl_ppo::{IterationStats, Learner, PolicyConfig, PpoConfig};
use safetensors::SafeTensors;

fn config() -> PpoConfig {
    PpoConfig {
        num_steps_per_env: 16,
        seed: 21,
        policy: PolicyConfig { rnn_hidden_size: 16, actor_hidden_dims: vec![16], critic_hidden_dims: vec![16], ..PolicyConfig::default() },
        ..PpoConfig::default()
    }
}

fn key(s: &IterationStats) -> String {
    // everything but the timings
    format!("{} {:?} {:?} {:?} {} {:?} {}", s.iteration, s.update, s.mean_episode_return, s.mean_episode_length, s.mean_std, s.extras, s.mean_step_reward)
}

#[test]
fn resume_reproduces_straight_run() {
    let dir = std::env::temp_dir().join(format!("afrl-ppo-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ckpt = dir.join("model_2.safetensors");

    let mut env = PointMass::new(32, 40, 5);
    let mut straight = Learner::for_env(config(), &env).unwrap();
    let a: Vec<String> = (0..4).map(|_| key(&straight.iterate(&mut env).unwrap())).collect();

    let mut env = PointMass::new(32, 40, 5);
    let mut first = Learner::for_env(config(), &env).unwrap();
    let mut b: Vec<String> = (0..2).map(|_| key(&first.iterate(&mut env).unwrap())).collect();
    first.save_checkpoint(&ckpt, Some(&env)).unwrap();
    drop(first);

    // a fresh process would start from a different environment and learner
    let mut env = PointMass::new(32, 40, 12345);
    let mut resumed = Learner::for_env(PpoConfig { seed: 999, ..config() }, &env).unwrap();
    resumed.load_checkpoint(&ckpt, Some(&mut env)).unwrap();
    assert_eq!(resumed.iteration, 2);
    b.extend((0..2).map(|_| key(&resumed.iterate(&mut env).unwrap())));
    assert_eq!(a, b, "straight vs save/load at 2");
    assert_eq!(straight.params, resumed.params);
    assert_eq!(straight.adam, resumed.adam);
    assert!(a[0] != a[3], "statistics should change across iterations");

    // no temp files left behind
    let names: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert_eq!(names, vec!["model_2.safetensors".to_string()]);

    // weights only (--init-from): same policy, fresh optimizer
    let env = PointMass::new(32, 40, 5);
    let mut init = Learner::for_env(config(), &env).unwrap();
    let before = init.params.clone();
    init.load_weights(&ckpt).unwrap();
    assert_ne!(before, init.params);
    assert_eq!(init.adam.step, 0);

    // A gzipped checkpoint (as docs/results commits them) gives the same weights.
    let gz = dir.join("model_2.safetensors.gz");
    let mut enc = flate2::write::GzEncoder::new(std::fs::File::create(&gz).unwrap(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &std::fs::read(&ckpt).unwrap()).unwrap();
    enc.finish().unwrap();
    let mut from_gz = Learner::for_env(config(), &env).unwrap();
    from_gz.load_weights(&gz).unwrap();
    assert_eq!(from_gz.params, init.params);
    std::fs::write(&gz, b"not gzip").unwrap();
    let err = Learner::for_env(config(), &env).unwrap().load_weights(&gz).unwrap_err().to_string();
    assert!(err.contains("decompressing"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn export_has_rsl_rl_actor_layout() {
    let dir = std::env::temp_dir().join(format!("afrl-ppo-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("policy.safetensors");
    let dims = afrl_ppo::Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
    let l = Learner::new(PpoConfig::default(), dims, 4).unwrap();
    l.export_actor(&path).unwrap();
    let buf = std::fs::read(&path).unwrap();
    let st = SafeTensors::deserialize(&buf).unwrap();
    let mut names: Vec<(String, Vec<usize>)> = st.tensors().into_iter().map(|(n, t)| (n, t.shape().to_vec())).collect();
    names.sort();
    let want = [
        ("actor.0.bias", vec![32]),
        ("actor.0.weight", vec![32, 64]),
        ("actor.2.bias", vec![12]),
        ("actor.2.weight", vec![12, 32]),
        ("memory.bias_hh_l0", vec![256]),
        ("memory.bias_ih_l0", vec![256]),
        ("memory.weight_hh_l0", vec![256, 64]),
        ("memory.weight_ih_l0", vec![256, 47]),
        ("std", vec![12]),
    ];
    let want: Vec<(String, Vec<usize>)> = want.iter().map(|(n, s)| (n.to_string(), s.clone())).collect();
    assert_eq!(names, want);
    let w = st.tensor("actor.2.weight").unwrap();
    let got: Vec<f32> = w.data().chunks(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    assert_eq!(got, l.spec.slice(&l.params, l.spec.actor.layers[1].weight));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Same seed, same thread count: bit-identical training at G1 network sizes, where every
/// matrix product and element-wise kernel takes its multi-threaded path.
#[test]
fn same_seed_same_numbers_at_g1_width() {
    let run = || {
        let mut env = PointMass::new(1024, 40, 3);
        let mut l = Learner::for_env(PpoConfig { num_steps_per_env: 24, seed: 8, ..PpoConfig::default() }, &env).unwrap();
        let stats: Vec<String> = (0..2).map(|_| key(&l.iterate(&mut env).unwrap())).collect();
        (stats, l.params)
    };
    let (s1, p1) = run();
    let (s2, p2) = run();
    assert_eq!(s1, s2);
    assert!(p1 == p2, "parameters differ between identical runs");
}

/// Recurrent states carry over from one iteration to the next and are zero where an episode
/// has just ended; the next rollout stores exactly that state as its starting point.
#[test]
fn hidden_states_carry_across_iterations_and_reset_at_episode_ends() {
    let mut env = PointMass::new(64, 30, 2);
    let mut l = Learner::for_env(config(), &env).unwrap();
    l.iterate(&mut env).unwrap();
    let (steps, n) = (l.storage.steps, l.num_envs);
    let last_done: Vec<bool> = l.storage.dones[(steps - 1) * n..].to_vec();
    assert!(last_done.iter().any(|&d| d) && last_done.iter().any(|&d| !d), "fixture needs both");
    let ro = l.rollout.clone().unwrap();
    for mem in [ro.mem_a.as_ref().unwrap(), ro.mem_c.as_ref().unwrap()] {
        let hd = mem.hidden;
        for (e, &done) in last_done.iter().enumerate() {
            let h = &mem.h[e * hd..(e + 1) * hd];
            let c = &mem.c[e * hd..(e + 1) * hd];
            if done {
                assert!(h.iter().chain(c).all(|&x| x == 0.0), "env {e} ended its episode: state must be zero");
            } else {
                assert!(h.iter().any(|&x| x != 0.0), "env {e} is mid-episode: state must be carried");
            }
        }
    }
    l.iterate(&mut env).unwrap();
    assert_eq!(l.storage.mem_a0.as_ref(), ro.mem_a.as_ref());
    assert_eq!(l.storage.mem_c0.as_ref(), ro.mem_c.as_ref());
}

/// `--init-from` an exported actor (rsl_rl layout): the actor's weights load, the critic and
/// (when the file has none) the noise std keep their fresh values; a first layer with fewer
/// inputs is widened with zero columns.
#[test]
fn init_from_an_exported_actor_keeps_a_fresh_critic_and_widens_a_narrower_input() {
    let dir = std::env::temp_dir().join(format!("afrl-ppo-init-actor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut env = PointMass::new(32, 40, 5);
    let mut trained = Learner::for_env(config(), &env).unwrap();
    trained.iterate(&mut env).unwrap();
    let actor_file = dir.join("actor.safetensors");
    trained.export_actor(&actor_file).unwrap();

    let fresh = Learner::for_env(PpoConfig { seed: 77, ..config() }, &env).unwrap();
    let mut init = Learner::for_env(PpoConfig { seed: 77, ..config() }, &env).unwrap();
    let report = init.load_weights(&actor_file).unwrap();
    let spec = &init.spec;
    let mut actor = spec.actor_param_indices();
    actor.push(spec.std);
    for (i, p) in spec.params.iter().enumerate() {
        let r = p.offset..p.offset + p.len;
        if actor.contains(&i) {
            assert_eq!(init.params[r.clone()], trained.params[r], "{} comes from the actor file", p.name);
        } else {
            assert_eq!(init.params[r.clone()], fresh.params[r], "{} stays fresh", p.name);
            assert!(report.fresh.contains(&p.name));
        }
    }
    assert!(report.widened.is_empty());

    // The same actor without `std` and with one input column fewer in its first layer.
    let buf = std::fs::read(&actor_file).unwrap();
    let st = SafeTensors::deserialize(&buf).unwrap();
    let mut tensors: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    let first = spec.params.iter().find(|p| p.name == "memory.weight_ih_l0").unwrap().clone();
    let (rows, cols) = (first.shape[0], first.shape[1]);
    for (name, t) in st.tensors() {
        if name == "std" {
            continue;
        }
        let (shape, data) = if name == "memory.weight_ih_l0" {
            let d: Vec<u8> = t.data().chunks(4 * cols).flat_map(|row| row[..4 * (cols - 1)].to_vec()).collect();
            (vec![rows, cols - 1], d)
        } else {
            (t.shape().to_vec(), t.data().to_vec())
        };
        tensors.push((name.to_string(), shape, data));
    }
    let views: Vec<(String, safetensors::tensor::TensorView)> =
        tensors.iter().map(|(n, s, d)| (n.clone(), safetensors::tensor::TensorView::new(safetensors::Dtype::F32, s.clone(), d).unwrap())).collect();
    let narrow = dir.join("narrow.safetensors");
    std::fs::write(&narrow, safetensors::serialize(views, None).unwrap()).unwrap();
    let mut init = Learner::for_env(PpoConfig { seed: 77, ..config() }, &env).unwrap();
    let report = init.load_weights(&narrow).unwrap();
    assert_eq!(report.widened, vec![("memory.weight_ih_l0".to_string(), cols - 1, cols)]);
    assert!(report.fresh.contains(&"std".to_string()));
    let got = &init.params[first.offset..first.offset + first.len];
    let want = &trained.params[first.offset..first.offset + first.len];
    for r in 0..rows {
        assert_eq!(got[r * cols..r * cols + cols - 1], want[r * cols..r * cols + cols - 1]);
        assert_eq!(got[r * cols + cols - 1], 0.0, "the new input starts with zero weight");
    }
    let s = spec.std;
    let sr = spec.params[s].offset..spec.params[s].offset + spec.params[s].len;
    assert_eq!(init.params[sr.clone()], fresh.params[sr]);

    std::fs::remove_dir_all(&dir).unwrap();
}
