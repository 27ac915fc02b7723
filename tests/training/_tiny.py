"""The tiny training configuration of the training tests."""

# 8 envs, 5 s episodes, validation on 6 states every 1024 steps.
TINY = [
    "n_envs=8",
    "n_timesteps=3072",
    "env_kwargs.max_time=5.0",
    "ppo.n_steps=128",
    "ppo.batch_size=256",
    "ppo.n_epochs=1",
    "eval.freq=1024",
    "eval.n_states=6",
    "eval.max_time=5.0",
    "checkpoint.freq=1024",
    "checkpoint.keep=2",
]
