use afrl_policy::{write_f32_safetensors, Actor, BatchPolicy, Linear, Lstm, PolicyError};

fn sig(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// 1 input, 1 hidden unit; each gate gets a different bias so a wrong gate order shows.
fn tiny_actor() -> Actor {
    Actor {
        memory: Some(Lstm {
            weight_ih: vec![0.5, -0.25, 1.0, 0.75], // i, f, g, o
            weight_hh: vec![0.1, 0.2, -0.3, 0.4],
            bias_ih: vec![0.3, -0.2, 0.7, 1.1],
            bias_hh: vec![0.05, 0.0, -0.1, 0.0],
            inputs: 1,
            hidden: 1,
        }),
        layers: vec![
            Linear { weight: vec![2.0, -1.0], bias: vec![-1.0, 0.5], inputs: 1, outputs: 2 },
            Linear { weight: vec![1.0, 3.0], bias: vec![0.25], inputs: 2, outputs: 1 },
        ],
    }
}

/// The same network written out with PyTorch's LSTM equations, in f64.
fn reference(xs: &[f64]) -> Vec<f64> {
    let (wi, wh) = ([0.5, -0.25, 1.0, 0.75], [0.1, 0.2, -0.3, 0.4]);
    let b = [0.3 + 0.05, -0.2, 0.7 - 0.1, 1.1];
    let elu = |v: f64| if v > 0.0 { v } else { v.exp() - 1.0 };
    let (mut h, mut c) = (0.0f64, 0.0f64);
    xs.iter()
        .map(|&x| {
            let g: Vec<f64> = (0..4).map(|k| wi[k] * x + wh[k] * h + b[k]).collect();
            let (i, f, gg, o) = (sig(g[0]), sig(g[1]), g[2].tanh(), sig(g[3]));
            c = f * c + i * gg;
            h = o * c.tanh();
            let l1 = [elu(2.0 * h - 1.0), elu(-h + 0.5)];
            l1[0] + 3.0 * l1[1] + 0.25
        })
        .collect()
}

#[test]
fn lstm_and_mlp_follow_pytorch_equations() {
    let xs = [0.4, -1.2, 2.0, 0.0, 0.7];
    let want = reference(&xs);
    let mut p = BatchPolicy::new(tiny_actor(), 1);
    for (x, w) in xs.iter().zip(&want) {
        let mut a = [0.0f32];
        p.act(&[*x as f32], &mut a).unwrap();
        assert!((a[0] as f64 - w).abs() < 1e-5, "got {} want {w}", a[0]);
    }
}

#[test]
fn robots_keep_separate_memory_and_reset_zeroes_it() {
    let mut p = BatchPolicy::new(tiny_actor(), 2);
    let mut a = [0.0f32; 2];
    p.act(&[0.4, 0.4], &mut a).unwrap();
    p.act(&[-1.2, 0.4], &mut a).unwrap();
    let want = reference(&[0.4, -1.2]);
    let want_b = reference(&[0.4, 0.4]);
    assert!((a[0] as f64 - want[1]).abs() < 1e-5);
    assert!((a[1] as f64 - want_b[1]).abs() < 1e-5);
    p.reset(&[true, false]);
    p.act(&[0.4, 0.4], &mut a).unwrap();
    assert!((a[0] as f64 - reference(&[0.4])[0]).abs() < 1e-5, "reset robot starts fresh");
    assert!((a[1] as f64 - reference(&[0.4, 0.4, 0.4])[2]).abs() < 1e-5, "other robot keeps memory");
}

#[test]
fn safetensors_round_trip_keeps_every_weight() {
    let a = tiny_actor();
    let bytes = a.to_safetensors();
    let b = Actor::from_bytes(&bytes, "mem").unwrap();
    assert_eq!(a, b);
    // A gzipped file loads the same actor.
    let gz = std::env::temp_dir().join(format!("afrl-policy-{}.safetensors.gz", std::process::id()));
    let mut enc = flate2::write::GzEncoder::new(std::fs::File::create(&gz).unwrap(), flate2::Compression::fast());
    std::io::Write::write_all(&mut enc, &bytes).unwrap();
    enc.finish().unwrap();
    assert_eq!(Actor::load(&gz).unwrap(), a);
    std::fs::remove_file(&gz).unwrap();
}

fn g1_shaped(skip: &str, bad_shape: &str) -> Vec<u8> {
    let spec: Vec<(&str, Vec<usize>)> = vec![
        ("memory.weight_ih_l0", vec![256, 47]),
        ("memory.weight_hh_l0", vec![256, 64]),
        ("memory.bias_ih_l0", vec![256]),
        ("memory.bias_hh_l0", vec![256]),
        ("actor.0.weight", vec![32, 64]),
        ("actor.0.bias", vec![32]),
        ("actor.2.weight", vec![12, 32]),
        ("actor.2.bias", vec![12]),
    ];
    let data: Vec<(String, Vec<usize>, Vec<f32>)> = spec
        .into_iter()
        .filter(|(n, _)| *n != skip)
        .map(|(n, mut s)| {
            if n == bad_shape {
                s[0] += 1;
            }
            let len = s.iter().product();
            (n.to_string(), s, (0..len).map(|i| (i as f32 * 0.37).sin() * 0.1).collect())
        })
        .collect();
    let refs: Vec<(String, Vec<usize>, &[f32])> = data.iter().map(|(n, s, d)| (n.clone(), s.clone(), d.as_slice())).collect();
    write_f32_safetensors(&refs)
}

#[test]
fn g1_actor_loads_with_the_sheet_dimensions() {
    let a = Actor::from_bytes(&g1_shaped("", ""), "g1").unwrap();
    assert_eq!((a.num_obs(), a.hidden_size(), a.num_actions()), (47, 64, 12));
    let mut p = BatchPolicy::new(a, 3);
    let mut act = vec![0.0; 36];
    p.act(&vec![0.1; 3 * 47], &mut act).unwrap();
    assert!(act.iter().all(|v| v.is_finite()));
    assert!(matches!(p.act(&[0.0; 10], &mut act), Err(PolicyError::ObsSize { .. })));
}

#[test]
fn missing_or_misshapen_tensors_are_named() {
    let e = Actor::from_bytes(&g1_shaped("memory.bias_hh_l0", ""), "f").unwrap_err().to_string();
    assert!(e.contains("memory.bias_hh_l0") && e.contains("missing"), "{e}");
    let e = Actor::from_bytes(&g1_shaped("", "actor.2.bias"), "f").unwrap_err().to_string();
    assert!(e.contains("actor.2.bias") && e.contains("shape"), "{e}");
    let e = Actor::from_bytes(&g1_shaped("", "memory.weight_hh_l0"), "f").unwrap_err().to_string();
    assert!(e.contains("memory.weight_hh_l0"), "{e}");
    let e = Actor::from_bytes(b"definitely not safetensors", "junk.safetensors").unwrap_err().to_string();
    assert!(e.contains("junk.safetensors") && e.contains("not a valid safetensors"), "{e}");
    let e = Actor::load(std::path::Path::new("/nonexistent/policy.safetensors")).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/policy.safetensors"), "{e}");
}

#[test]
fn half_precision_weights_load_as_their_f32_values() {
    // Each weight stored in half precision must come back as that half value, widened exactly.
    let a = tiny_actor();
    for dtype in [safetensors::Dtype::F16, safetensors::Dtype::BF16] {
        let tensors: Vec<(String, Vec<usize>, Vec<u8>)> = [
            ("memory.weight_ih_l0", vec![4, 1], &a.memory.as_ref().unwrap().weight_ih),
            ("memory.weight_hh_l0", vec![4, 1], &a.memory.as_ref().unwrap().weight_hh),
            ("memory.bias_ih_l0", vec![4], &a.memory.as_ref().unwrap().bias_ih),
            ("memory.bias_hh_l0", vec![4], &a.memory.as_ref().unwrap().bias_hh),
            ("actor.0.weight", vec![2, 1], &a.layers[0].weight),
            ("actor.0.bias", vec![2], &a.layers[0].bias),
            ("actor.2.weight", vec![1, 2], &a.layers[1].weight),
            ("actor.2.bias", vec![1], &a.layers[1].bias),
        ]
        .into_iter()
        .map(|(n, s, v)| {
            let bytes = v
                .iter()
                .flat_map(|&x| match dtype {
                    safetensors::Dtype::F16 => half::f16::from_f32(x).to_le_bytes(),
                    _ => half::bf16::from_f32(x).to_le_bytes(),
                })
                .collect();
            (n.to_string(), s, bytes)
        })
        .collect();
        let views: Vec<(&str, safetensors::tensor::TensorView<'_>)> =
            tensors.iter().map(|(n, s, b)| (n.as_str(), safetensors::tensor::TensorView::new(dtype, s.clone(), b).unwrap())).collect();
        let bytes = safetensors::serialize(views, None).unwrap();
        let loaded = Actor::from_bytes(&bytes, "half.safetensors").unwrap();
        let round = |x: f32| match dtype {
            safetensors::Dtype::F16 => half::f16::from_f32(x).to_f32(),
            _ => half::bf16::from_f32(x).to_f32(),
        };
        let mut expected = a.clone();
        let m = expected.memory.as_mut().unwrap();
        for v in [&mut m.weight_ih, &mut m.weight_hh, &mut m.bias_ih, &mut m.bias_hh] {
            v.iter_mut().for_each(|x| *x = round(*x));
        }
        for l in expected.layers.iter_mut() {
            l.weight.iter_mut().chain(l.bias.iter_mut()).for_each(|x| *x = round(*x));
        }
        assert_eq!(loaded, expected, "{dtype:?}");
        assert!((round(0.3) - 0.3).abs() < 1e-3, "values stay close to the f32 ones");
    }
}
