# RLlib PPO (new API stack) for python -m training.rllib: one entry per role set, rl-zoo3 style.
# Every key can be overridden from the command line: --set ppo.lr=1e-4 env_runners.num_envs_per_env_runner=4
#
# Entries: "both" (pursuer and evader learn at once, one policy each), "pursuer" and "evader" (that
# role learns, the other is `opponent`, played inside the env). Top level of an entry:
#   opponent      one-role entries only: the other role's registered opponent (pe_env.registered_opponents())
#   n_timesteps   environment steps to train for (RLlib's num_env_steps_sampled_lifetime)
#   env           pe_env.rllib_env.PursuitEvasionMultiAgentEnv arguments: the parallel env's (dt,
#                 max_time, initial_distance, params as GameParams fields), `observation` ("raw":
#                 (dx, dy, vPx, vPy); "features": the fixed scaling of the SB3 agents, 7 floats) and
#                 `shaping` ("line_table": potential-based shaping with the tabulated exact
#                 straight-line value, "nash_table" with the paper's, applied with gamma =
#                 ppo.gamma; "none"). Scores never include shaping.
#   model         RLlib's DefaultModelConfig fields (the PPO RLModule's MLP and Gaussian head)
#   ppo           PPOConfig.training() arguments (lr, gamma, lambda_, clip_param, num_epochs,
#                 minibatch_size, train_batch_size_per_learner, ...)
#   env_runners   PPOConfig.env_runners() arguments; --num-env-runners overrides num_env_runners
#   learners      PPOConfig.learners() arguments; --num-learners overrides num_learners
#   checkpoint    every `freq` training iterations an RLlib checkpoint (algo.save_to_path),
#                 keeping the last `keep`

both:
  n_timesteps: 1000000
  env:
    dt: 0.05
    max_time: 20.0
    initial_distance: [1.0, 5.0]
    observation: features
    shaping: line_table
    params: {pursuer_max_accel: 1.0, pursuer_max_speed: 2.0, evader_max_speed: 0.5, capture_radius: 0.2}
  model: {fcnet_hiddens: [128, 128], fcnet_activation: tanh, vf_share_layers: false}
  ppo:
    lr: 3.0e-4
    gamma: 0.99
    lambda_: 0.95
    clip_param: 0.2
    vf_clip_param: 100.0
    entropy_coeff: 0.0
    num_epochs: 10
    minibatch_size: 512
    train_batch_size_per_learner: 4000
  env_runners: {num_env_runners: 0, num_envs_per_env_runner: 8, rollout_fragment_length: auto}
  learners: {num_learners: 0}
  checkpoint: {freq: 10, keep: 3}

pursuer:
  opponent: paper_open_loop
  n_timesteps: 1000000
  env:
    dt: 0.05
    max_time: 20.0
    initial_distance: [1.0, 5.0]
    observation: features
    shaping: line_table
    params: {pursuer_max_accel: 1.0, pursuer_max_speed: 2.0, evader_max_speed: 0.5, capture_radius: 0.2}
  model: {fcnet_hiddens: [128, 128], fcnet_activation: tanh, vf_share_layers: false}
  ppo:
    lr: 3.0e-4
    gamma: 0.99
    lambda_: 0.95
    clip_param: 0.2
    vf_clip_param: 100.0
    entropy_coeff: 0.0
    num_epochs: 10
    minibatch_size: 512
    train_batch_size_per_learner: 4000
  env_runners: {num_env_runners: 0, num_envs_per_env_runner: 8, rollout_fragment_length: auto}
  learners: {num_learners: 0}
  checkpoint: {freq: 10, keep: 3}

evader:
  opponent: paper_replanned
  n_timesteps: 1000000
  env:
    dt: 0.05
    max_time: 20.0
    observation: features
    shaping: line_table
    params: {pursuer_max_accel: 1.0, pursuer_max_speed: 2.0, evader_max_speed: 0.5, capture_radius: 0.2}
  model: {fcnet_hiddens: [128, 128], fcnet_activation: tanh, vf_share_layers: false}
  ppo:
    lr: 3.0e-4
    gamma: 0.99
    lambda_: 0.95
    clip_param: 0.2
    vf_clip_param: 100.0
    entropy_coeff: 0.0
    num_epochs: 10
    minibatch_size: 512
    train_batch_size_per_learner: 4000
  env_runners: {num_env_runners: 0, num_envs_per_env_runner: 8, rollout_fragment_length: auto}
  learners: {num_learners: 0}
  checkpoint: {freq: 10, keep: 3}
