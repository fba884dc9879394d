# PPO hyperparameters keyed by env id (read with yaml.safe_load; values are plain data, never
# evaluated). policy_kwargs.net_arch and activation_fn are given by name.
RotorDrop-v0:
  n_envs: 16
  policy: MlpPolicy
  n_steps: 128            # x 16 envs = 2048 samples per update
  batch_size: 512
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99             # horizon ~100 steps = 100 ms at the 1 ms control period
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -1.0      # residual mode: start close to the baseline (std 0.37 x 0.2 i_max)
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
RotorLevitate-v0:
  n_envs: 16
  policy: MlpPolicy
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  learning_rate: 3.0e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  log_std_init: -1.0
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
