#!/usr/bin/env python3
"""Time one PPO update of rsl_rl (rsl-rl-lib 5.5.1, torch CPU) at the sizes of `afrl bench learner`.

Same network and batch as afrl's G1 defaults (crates/afrl-ppo/src/config.rs): separate LSTM actor
and critic (hidden 64, one layer) with ELU MLP heads [32], 47/50 observations, 12 actions, a
state-independent scalar std of 0.8, and PPO with 5 epochs x 4 mini-batches, adaptive lr. The
rollout goes through rsl_rl's own `act` / `process_env_step` / `compute_returns`, so the storage
holds observations, hidden states and masks exactly as rsl_rl's runner would leave them.

Run with the venv that has rsl-rl-lib installed, e.g.
    runs/rsl-venv/bin/python tools/rsl_rl_update_bench.py --robots 4096 --steps 24 --threads 2 --json
"""

import argparse
import json
import time
from importlib.metadata import version

import torch
from tensordict import TensorDict

from rsl_rl.algorithms import PPO
from rsl_rl.models import RNNModel
from rsl_rl.storage import RolloutStorage

NUM_OBS, NUM_CRITIC_OBS, NUM_ACTIONS = 47, 50, 12  # afrl_sim::NUM_OBS, NUM_CRITIC_OBS, NUM_ACTIONS
DONE_PROB = 1.0 / 500.0  # G1-like episode ends, as afrl's bench


def random_obs(n):
    # rsl_rl 5.x takes observations as a TensorDict of groups; "policy" feeds the actor, "critic" the critic.
    return TensorDict(
        {"policy": torch.randn(n, NUM_OBS), "critic": torch.randn(n, NUM_CRITIC_OBS)},
        batch_size=[n],
    )


def build(n, steps):
    obs = random_obs(n)
    obs_groups = {"actor": ["policy"], "critic": ["critic"]}
    # One RNNModel each: rsl_rl 5.x has no shared ActorCriticRecurrent any more, so actor and critic
    # carry their own LSTM, as afrl's do.
    lstm = dict(hidden_dims=[32], activation="elu", obs_normalization=False, rnn_type="lstm", rnn_hidden_dim=64, rnn_num_layers=1)
    actor = RNNModel(
        obs,
        obs_groups,
        "actor",
        NUM_ACTIONS,
        # "scalar" learns the std itself (not its log), like afrl and rsl_rl v1.0.2.
        distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.8, "std_type": "scalar"},
        **lstm,
    )
    critic = RNNModel(obs, obs_groups, "critic", 1, distribution_cfg=None, **lstm)
    storage = RolloutStorage("rl", n, steps, obs, [NUM_ACTIONS], device="cpu")
    alg = PPO(
        actor,
        critic,
        storage,
        num_learning_epochs=5,
        num_mini_batches=4,
        clip_param=0.2,
        gamma=0.99,
        lam=0.95,
        value_loss_coef=1.0,
        entropy_coef=0.01,
        learning_rate=1e-3,
        max_grad_norm=1.0,
        optimizer="adam",
        use_clipped_value_loss=True,
        schedule="adaptive",
        desired_kl=0.01,
        # Whole-batch advantage normalisation, as afrl (and rsl_rl v1.0.2).
        normalize_advantage_per_mini_batch=False,
        device="cpu",
    )
    alg.train_mode()
    return alg, obs


def rollout(alg, obs, n, steps):
    """One iteration's rollout as OnPolicyRunner.learn does it (under inference_mode); returns the
    seconds spent in alg.act (policy + value inference) and the last observations."""
    act_seconds = 0.0
    with torch.inference_mode():
        for _ in range(steps):
            t0 = time.perf_counter()
            alg.act(obs)
            act_seconds += time.perf_counter() - t0
            obs = random_obs(n)
            rewards = torch.rand(n) * 0.1
            # IsaacLab's wrapper hands dones over as long; no "time_outs" in extras, so no
            # timeout bootstrapping (afrl's bench has none either).
            dones = (torch.rand(n) < DONE_PROB).long()
            alg.process_env_step(obs, rewards, dones, {})
        alg.compute_returns(obs)
    return act_seconds, obs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=4096)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if a.robots % 4:
        ap.error("--robots must be a multiple of num_mini_batches (4)")
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)

    alg, obs = build(a.robots, a.steps)
    # The first rollout starts from hidden state None, so rsl_rl stores zeros for its first step.
    # A second rollout starts from a carried-over state, as every later training iteration (and
    # afrl's bench, whose stored initial state is the one after its inference loop) does; its act
    # time is also past torch's one-off warm-up.
    rollout(alg, obs, a.robots, a.steps)
    alg.storage.clear()
    inference_seconds, obs = rollout(alg, obs, a.robots, a.steps)

    # update() ends with storage.clear(), which only rewinds the write cursor, so the second
    # update reuses the same transitions (with the parameters the first one left), like afrl's
    # bench. The first pays for allocator warm-up; the second is the figure.
    times, cpu = [], None
    for _ in range(2):
        c0, t0 = time.process_time(), time.perf_counter()
        alg.update()
        times.append(time.perf_counter() - t0)
        cpu = time.process_time() - c0

    r = {
        "impl": f"rsl_rl {version('rsl-rl-lib')}",
        "torch": torch.__version__,
        "robots": a.robots,
        "steps": a.steps,
        "threads": torch.get_num_threads(),
        "update_seconds": times[1],
        "first_update_seconds": times[0],
        "update_cpu_seconds": cpu,
        "inference_seconds_per_iteration": inference_seconds,
    }
    if a.json:
        print(json.dumps(r))
    else:
        print(
            f"{r['impl']} (torch {r['torch']}): {a.robots} robots x {a.steps} steps, {r['threads']} threads: "
            f"PPO update {times[1]:.3f} s (first {times[0]:.3f} s), policy inference {inference_seconds:.3f} s per iteration"
        )


if __name__ == "__main__":
    main()
