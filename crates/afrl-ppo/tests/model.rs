//! The recurrent forward: padded/masked batches vs segments alone; plain-Rust rollout path vs
//! the burn graph; PyTorch names and shapes.
mod common;

use afrl_ppo::graph::{tensor2, to_vec, Graph};
use afrl_ppo::inference::{net_step, Memory};
use afrl_ppo::storage::segments;
use afrl_ppo::{Arch, Dims, ModelSpec, PolicyConfig};
use burn::tensor::{Device, Int, Tensor, TensorData};
use common::*;
use rand::SeedableRng;
use rand_pcg::Pcg64;

fn close(a: &[f32], b: &[f32], tol: f32, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol * (1.0 + x.abs()), "{what}[{i}]: {x} vs {y}");
    }
}

#[test]
fn segments_split_at_episode_ends() {
    let (steps, envs) = (6, 3);
    let mut dones = vec![false; steps * envs];
    dones[envs + 1] = true; // env 1 ends after step 1
    dones[3 * envs + 1] = true; // and after step 3
    dones[5 * envs + 2] = true; // env 2 ends at the last step
    let s = segments(&dones, steps, envs, 0..3);
    let got: Vec<(usize, usize, usize)> = s.iter().map(|g| (g.env, g.start, g.len)).collect();
    assert_eq!(got, vec![(0, 0, 6), (1, 0, 2), (1, 2, 2), (1, 4, 2), (2, 0, 6)]);
}

/// The padded, masked mini-batch gives every real transition exactly the output of running its
/// segment alone from the segment's initial state (stored state at t = 0, zeros after a reset).
#[test]
fn padded_batch_equals_each_segment_alone() {
    let spec = ModelSpec::new(DIMS, &tiny_policy(Arch::Lstm)).unwrap();
    let mut rng = Pcg64::seed_from_u64(9);
    let params = spec.init(&mut rng);
    let (steps, envs) = (7, 4);
    let storage = filled_storage(&spec, &params, steps, envs, 2);
    // robots 1 and 2: an offset mini-batch with resets inside it
    let mb = storage.padded_batch(1..3);
    let dev = Device::flex();
    let g = Graph::new(&spec, &params, &dev, false);
    let rows: Tensor<1, Int> = Tensor::from_data(TensorData::new(mb.rows.clone(), [mb.len()]), &dev);
    let (h0, c0) = mb.mem_a.clone().unwrap();
    let hd = spec.actor.hidden();
    let x = tensor2(&dev, &mb.obs, mb.t_len * mb.n_seq, DIMS.num_obs);
    let mem = Some((tensor2(&dev, &h0, mb.n_seq, hd), tensor2(&dev, &c0, mb.n_seq, hd)));
    let batched = to_vec(g.net(&spec, &spec.actor, x, mb.t_len, mb.n_seq, mem, &mb.resets).select(0, rows));

    let a = DIMS.num_actions;
    let mut alone = vec![0.0f32; mb.len() * a];
    let m0 = storage.mem_a0.as_ref().unwrap();
    let segs = segments(&storage.dones, steps, envs, 1..3);
    assert_eq!(segs.len(), mb.n_seq);
    assert!(segs.iter().any(|s| s.start > 0), "fixture must contain resets");
    for seg in segs {
        let mut mem = Memory::zeros(1, hd);
        if seg.start == 0 {
            mem.h.copy_from_slice(&m0.h[seg.env * hd..(seg.env + 1) * hd]);
            mem.c.copy_from_slice(&m0.c[seg.env * hd..(seg.env + 1) * hd]);
        }
        for t in seg.start..seg.start + seg.len {
            let o = &storage.obs[(t * envs + seg.env) * DIMS.num_obs..][..DIMS.num_obs];
            let y = net_step(&spec, &params, &spec.actor, o, 1, Some(&mut mem));
            let k = t * 2 + (seg.env - 1); // (t, e) order of the mini-batch
            alone[k * a..(k + 1) * a].copy_from_slice(&y);
        }
    }
    close(&batched, &alone, 1e-5, "padded vs alone");
}

/// The rollout's plain-Rust step equals the burn graph over a sequence, for both families.
#[test]
fn plain_forward_equals_burn_forward() {
    for arch in [Arch::Lstm, Arch::Mlp] {
        let policy = PolicyConfig { arch, ..PolicyConfig::default() };
        let dims = Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 };
        let spec = ModelSpec::new(dims, &policy).unwrap();
        let mut rng = Pcg64::seed_from_u64(1);
        let params = spec.init(&mut rng);
        let (n, steps) = (37, 5);
        let dev = Device::flex();
        let g = Graph::new(&spec, &params, &dev, false);
        for net in [&spec.actor, &spec.critic] {
            let x = rand_vec(&mut rng, steps * n * net.input, 2.0);
            let burn = to_vec(g.net(&spec, net, tensor2(&dev, &x, steps * n, net.input), steps, n, None, &[]));
            let mut mem = Memory::zeros(n, net.hidden());
            let mut plain = Vec::new();
            for t in 0..steps {
                let xt = &x[t * n * net.input..(t + 1) * n * net.input];
                plain.extend(net_step(&spec, &params, net, xt, n, (arch == Arch::Lstm).then_some(&mut mem)));
            }
            close(&burn, &plain, 1e-5, &format!("{arch:?} {}", net.output));
        }
    }
}

#[test]
fn g1_parameter_names_and_shapes_match_pytorch() {
    let spec = ModelSpec::new(Dims { num_obs: 47, num_critic_obs: 50, num_actions: 12 }, &PolicyConfig::default()).unwrap();
    let got: Vec<(&str, Vec<usize>)> = spec.params.iter().map(|p| (p.name.as_str(), p.shape.clone())).collect();
    let want: Vec<(&str, Vec<usize>)> = vec![
        ("memory.weight_ih_l0", vec![256, 47]),
        ("memory.weight_hh_l0", vec![256, 64]),
        ("memory.bias_ih_l0", vec![256]),
        ("memory.bias_hh_l0", vec![256]),
        ("actor.0.weight", vec![32, 64]),
        ("actor.0.bias", vec![32]),
        ("actor.2.weight", vec![12, 32]),
        ("actor.2.bias", vec![12]),
        ("memory_c.weight_ih_l0", vec![256, 50]),
        ("memory_c.weight_hh_l0", vec![256, 64]),
        ("memory_c.bias_ih_l0", vec![256]),
        ("memory_c.bias_hh_l0", vec![256]),
        ("critic.0.weight", vec![32, 64]),
        ("critic.0.bias", vec![32]),
        ("critic.2.weight", vec![1, 32]),
        ("critic.2.bias", vec![1]),
        ("std", vec![12]),
    ];
    assert_eq!(got, want);
}

/// Gate order i, f, g, o: with all weights zero, the only bias that opens the input gate is in
/// the first quarter, the cell candidate in the third, the output gate in the fourth.
#[test]
fn lstm_gate_order_is_pytorch() {
    let policy = PolicyConfig { rnn_hidden_size: 1, actor_hidden_dims: vec![], ..PolicyConfig::default() };
    let spec = ModelSpec::new(Dims { num_obs: 1, num_critic_obs: 1, num_actions: 1 }, &policy).unwrap();
    let mut p = vec![0.0f32; spec.total];
    let l = spec.actor.lstm.as_ref().unwrap();
    let b = spec.params[l.b_ih].offset;
    // i = σ(10) ≈ 1, f = σ(-10) ≈ 0, g = tanh(10) ≈ 1, o = σ(10) ≈ 1  ⇒  c ≈ 1, h ≈ tanh(1)
    p[b] = 10.0;
    p[b + 1] = -10.0;
    p[b + 2] = 10.0;
    p[b + 3] = 10.0;
    let mut mem = Memory::zeros(1, 1);
    mem.c[0] = 5.0; // forgotten because f ≈ 0
    net_step(&spec, &p, &spec.actor, &[0.0], 1, Some(&mut mem));
    assert!((mem.c[0] - 1.0).abs() < 1e-3, "c = {}", mem.c[0]);
    assert!((mem.h[0] - 1.0f32.tanh()).abs() < 1e-3, "h = {}", mem.h[0]);
}
