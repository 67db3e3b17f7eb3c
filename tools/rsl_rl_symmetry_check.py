#!/usr/bin/env python3
"""Does rsl_rl accept symmetry augmentation with afrl's default policy (LSTM actor and critic)?

afrl's default G1 config trains with mirrored twins in the PPO update (`ppo.symmetry =
"augment"`). The end-to-end comparison with the Python stack (tools/e2e-vs-python-stack.sh) could
only be like for like if rsl_rl ran the same update. This builds rsl_rl's own PPO with the
network of tools/python_g1_stack.py and a symmetry config, and prints what rsl_rl says.

    runs/rsl-venv/bin/python tools/rsl_rl_symmetry_check.py   # the venv of e2e-vs-python-stack.sh
"""
import importlib.metadata as md

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.models import RNNModel
from tensordict import TensorDict

torch.set_num_threads(1)
# The G1 flat task's sizes: 47 actor and 50 critic observations, 12 actions.
obs = TensorDict({"policy": torch.zeros(4, 47), "critic": torch.zeros(4, 50)}, batch_size=[4])
groups = {"actor": ["policy"], "critic": ["critic"]}
rnn = dict(hidden_dims=[32], activation="elu", obs_normalization=False, rnn_type="lstm", rnn_hidden_dim=64, rnn_num_layers=1)
actor = RNNModel(obs, groups, "actor", 12, distribution_cfg={"class_name": "GaussianDistribution", "init_std": 0.8, "std_type": "scalar"}, **rnn)
critic = RNNModel(obs, groups, "critic", 1, **rnn)
symmetry = {"use_data_augmentation": True, "use_mirror_loss": False, "data_augmentation_func": lambda **kw: None}
try:
    PPO(actor, critic, storage=None, symmetry_cfg=symmetry)
    verdict = "accepted"
except ValueError as e:
    verdict = f"refused: {e}"
print(f"rsl-rl-lib {md.version('rsl-rl-lib')}, torch {torch.__version__}: LSTM actor-critic with symmetry augmentation {verdict}")
