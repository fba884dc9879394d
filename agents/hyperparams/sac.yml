# SAC hyperparameters keyed by env id (yaml.safe_load; plain data only).
RotorDrop-v0:
  n_envs: 4
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 4
  gradient_steps: 2
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: relu
RotorLevitate-v0:
  n_envs: 4
  policy: MlpPolicy
  learning_rate: 3.0e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  train_freq: 4
  gradient_steps: 2
  policy_kwargs:
    net_arch: [128, 128]
    activation_fn: relu
