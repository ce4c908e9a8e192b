# BenchMARL task cable_envs/paper: the paper's four gantries (Zhou, Tang and Krovi),
# one agent per gantry, grouped as "gantry". Each key is an option of
# cable_envs.multi.transport_v0.vector_env (but normalize_obs, the task's own); these are the shipped ma_shared policy's, so
# a BenchMARL run compares with it (training/configs/ma_shared.toml).
# standardise observations by fixed statistics of a random-action episode (as SB3's
# VecNormalize does for the SB3 policies): validation mean TF 0.564 against 0.487 without,
# MAPPO, 60,000 frames (docs/experiments.md)
normalize_obs: true
scenario: paper
obs_mode: local              # each robot sees itself and the path; "neighbours: k" adds k robots
trajectory_length: 60        # an episode is the payload's path: 59 steps of dt
dt: 0.1
v_max: 0.5
horizon: 10
obs_include: [pose, path, q, cables, tf, probe]
action_mode: velocity
payload_max_speed: [0.3, 1.2]
payload_max_turn_rate: [0.6, 1.2]
payload_tempo: [1.0, 2.5]
