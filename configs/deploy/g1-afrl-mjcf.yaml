# afrl's deploy settings for `afrl sim2sim`, in the format of Unitree's deploy_mujoco YAML:
# afrl's own G1 MJCF (`afrl:g1`, the model `afrl model --out FILE` writes; --xml runs another),
# the public G1 gains and scales, Unitree's sim-to-sim timing (0.002 s x 10 = 50 Hz). Relative
# paths are read from this file's folder.
policy_path: "../../docs/results/flat-walk/policy.safetensors"
xml_path: "afrl:g1"
simulation_duration: 20.0
simulation_dt: 0.002
control_decimation: 10
kps: [100, 100, 100, 150, 40, 40, 100, 100, 100, 150, 40, 40]
kds: [2, 2, 2, 4, 2, 2, 2, 2, 2, 4, 2, 2]
default_angles: [-0.1, 0.0, 0.0, 0.3, -0.2, 0.0, -0.1, 0.0, 0.0, 0.3, -0.2, 0.0]
ang_vel_scale: 0.25
dof_pos_scale: 1.0
dof_vel_scale: 0.05
action_scale: 0.25
cmd_scale: [2.0, 2.0, 0.25]
num_actions: 12
num_obs: 47
cmd_init: [0.5, 0, 0]
