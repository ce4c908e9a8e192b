# BenchMARL task cable_envs/mixed: two gantries and one mobile base around the L payload,
# two groups ("gantry", "mobile") with their own parameters. Each key is an option of
# cable_envs.multi.transport_v0.vector_env (but normalize_obs, the task's own), as the shipped mixed_ma_shared_bc policy's
# (training/configs/mixed_ma_shared_bc.toml).
# standardise observations by fixed statistics of a random-action episode (as SB3's
# VecNormalize does for the SB3 policies): validation mean TF 0.564 against 0.487 without,
# MAPPO, 60,000 frames (docs/experiments.md)
normalize_obs: true
scenario: mixed
obs_mode: local
trajectory_length: 60
dt: 0.1
v_max: 0.5
horizon: 20
obs_include: [pose, path, q, cables, tf, probe, ahead]
action_mode: velocity
payload_max_speed: [0.3, 1.2]
payload_max_turn_rate: [0.6, 1.2]
payload_tempo: [1.0, 2.5]
