# PPO hyperparameters, rl-zoo3 style: one entry per environment id (= role). Every key can be
# overridden from the command line: python -m training.train --role pursuer --set ppo.gamma=0.99
#
# Top level of an entry:
#   opponent      the other role's policy: a registered name (pe_env.registered_opponents()), a PPO
#                 checkpoint path (.zip), or a list of names (each env of the batch gets one, in turn)
#   n_envs        games played at once (one batched pe_env SB3 VecEnv; one opponent call per step)
#   n_timesteps   environment steps to train for (summed over the envs)
#   shaping       potential-based shaping gamma*Phi(s') - Phi(s) with Phi = -V at point capture:
#                 "line_table" interpolates the exact straight-line value from a table built at
#                 start (about 1 s), "line_value" solves it every step (much slower training);
#                 "nash_table" / "nash_value" the same with the paper's value (bang-coast
#                 pursuers); "hji_table": the feedback game's value W from the shipped HJI grid
#                 (it knows the dodge); "none": the raw -dt reward. Scores never include shaping.
#   curriculum    capture radius annealed linearly from `start` to `end` over the first `fraction`
#                 of training (null: the env's radius throughout)
#   env_kwargs    pe_env role-env arguments for training (params: GameParams fields)
#   policy        "mlp" (SB3's MlpPolicy on GameFeatures; the default) or "line_of_sight"
#                 (training/networks.py: acts in the line-of-sight frame, equivariant by construction)
#   features      the features' scales (fixed input scaling, stored in the checkpoint)
#   ppo           stable_baselines3.PPO arguments ("lin_X": learning rate decaying linearly from X to 0)
#   eval          the validation callback: every `freq` steps, `n_states` states drawn with `seed`
#                 (distinct from the evaluation set's seed) at the final capture radius, at `dt`,
#                 from the evaluation's start distribution (distance in `initial_distance`, default
#                 [1, 10], whatever env_kwargs.initial_distance the training envs draw from);
#                 best.zip: the pursuer checkpoint with the lowest mean T/V among those capturing
#                 >= `capture_target` (default 0.99) of the states; the evader's highest mean T/V
#   checkpoint    every `freq` steps an atomic ckpt_<timesteps>.zip, keeping the last `keep`
#   self_play     --self-play only: `mix` = fraction of the envs that play the other role's frozen
#                 latest policy; the rest play `opponent` (1.0: the frozen policy only);
#                 `overrides`: settings (dotted keys, as --set takes them) self-play applies over
#                 the entry (the command line's --set wins); `pool` (default 1): how many of the
#                 other role's latest rounds share the frozen envs (a league of past opponents);
#                 `keep`: "last" (default), "best" (the round's best validated checkpoint goes
#                 on to the next round) or "improved" (the same, the model the round started
#                 from validated too: a round that validates worse hands on what it was given);
#                 `validate`: "frozen" (default; the other role's latest policy), "configured"
#                 (the first configured opponent) or a list of opponents ("frozen" among them),
#                 the games against all of them pooled into one set of scores
#   pretrain      null, or fit a fresh model to a teacher policy before PPO (training/imitation.py,
#                 DAgger): {teacher: expert, rounds: 3, samples: 100000, noise: 0.3, epochs: 20,
#                 batch_size: 1024, learning_rate: 1.0e-3} (each key optional)

pe_env/Pursuer-v1:
  # the shipped pursuer: seed 2 of --set n_timesteps=8192 'opponent=[expert, side_step,
  # straight_line_open_loop]' policy=line_of_sight 'policy_kwargs.net_arch={pi: [256, 256],
  # vf: [256, 256]}' 'pretrain={samples: 100000, rounds: 5, epochs: 20}' eval.n_states=64 (the
  # fitted policy; docs/training.md, "Kick-started agents"). The entry below trains from scratch.
  # no "straight" (a memoryless pursuer cannot tell a random line's heading from the
  # state) and starts at 1-5 m (the close-range states carry the mean T/V; validation still draws
  # from the evaluation's 1-10 m): mean T/V 1.064-1.073 on four seeds (1.074-1.133 before)
  opponent: [paper_open_loop, pure_evasion, paper_open_loop]
  n_envs: 64
  n_timesteps: 2000000
  shaping: line_table
  curriculum: null   # the game's own radius throughout (a curriculum ending below 0.125 would
                     # train in a game without a finite feedback value)
  env_kwargs:
    dt: 0.05   # training only: 5x fewer decisions per episode; the policy acts at any dt
    max_time: 20.0
    initial_distance: [1.0, 5.0]   # training starts only; eval.initial_distance is [1, 10]
    params: {pursuer_max_accel: 1.0, pursuer_max_speed: 2.0, evader_max_speed: 0.5, capture_radius: 0.2}
  features: {position_scale: 5.0, speed_scale: 2.0}
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [128, 128]}
    log_std_init: -1.5
  ppo:
    learning_rate: lin_3e-4
    n_steps: 128
    batch_size: 2048
    n_epochs: 10
    gamma: 1.0
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    use_sde: true
    sde_sample_freq: 8
  # 256 validation states: the mean T/V is carried by the ~5% of close-range states where the
  # pursuer passes the evader and comes back; 64 states hold about 3 of them
  eval: {freq: 100000, n_states: 256, seed: 20261, max_time: 20.0, dt: 0.01}
  checkpoint: {freq: 100000, keep: 3}
  # self-play from scratch (docs/training.md, "Self-play"): the frozen evader in a quarter of the
  # envs, side_step among the rest (a dodger: the self-play evader does not learn to dodge), the
  # radius annealed from 0.6 over the first 40% of all rounds
  self_play:
    mix: 0.25
    pool: 3           # the evader's latest 3 rounds
    keep: improved    # a round hands on its best checkpoint, or the model it was given
    validate: [frozen, side_step, expert]
    overrides:
      opponent: [side_step, pure_evasion, paper_open_loop]
      curriculum: {start: 0.6, end: 0.2, fraction: 0.4}
      policy: line_of_sight
      eval.n_states: 64
      eval.freq: 50000
  pretrain: null

pe_env/Evader-v1:
  # the shipped evader: seed 2 of --set n_timesteps=200000 'opponent=[expert, paper_replanned]'
  # 'pretrain={samples: 64000, rounds: 3, epochs: 15}' ppo.learning_rate=lin_5e-5 (its best.zip,
  # at 100k steps; docs/training.md, "Kick-started agents")
  opponent: paper_replanned
  n_envs: 64
  n_timesteps: 2000000
  shaping: line_table
  curriculum: null
  env_kwargs:
    dt: 0.01
    max_time: 20.0
    params: {pursuer_max_accel: 1.0, pursuer_max_speed: 2.0, evader_max_speed: 0.5, capture_radius: 0.2}
  features: {position_scale: 5.0, speed_scale: 2.0}
  policy_kwargs:
    net_arch: {pi: [128, 128], vf: [128, 128]}
    log_std_init: -1.0
  ppo:
    learning_rate: lin_3e-4
    n_steps: 128
    batch_size: 2048
    n_epochs: 5
    gamma: 0.999
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
    vf_coef: 0.5
    max_grad_norm: 0.5
    use_sde: true
    sde_sample_freq: 8
  eval: {freq: 100000, n_states: 64, seed: 20261, max_time: 20.0, dt: 0.01}
  checkpoint: {freq: 100000, keep: 3}
  # self-play: the radius annealed up from 0.1, below the side-step radius (0.125), where a
  # dodge always works: the evader learns to dodge, which the pursuer must then learn to catch
  self_play:
    mix: 0.5
    pool: 3
    keep: improved
    validate: [frozen, paper_replanned, expert]
    overrides:
      policy: line_of_sight
      shaping: hji_table
      curriculum: {start: 0.1, end: 0.2, fraction: 0.4}
      eval.freq: 50000
  pretrain: null
