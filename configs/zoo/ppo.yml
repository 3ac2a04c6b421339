# rl-baselines3-zoo hyperparameters for PPO on dexgym (rl_zoo3 >= 2.9, in the learn extra).
#   python -m rl_zoo3.train --algo ppo --env dexgym/Grasp-v0 --gym-packages dexgym --conf-file configs/zoo/ppo.yml
#   python -m dexgym.evaluate --env dexgym/Grasp-v0 --model logs/ppo/dexgym-Grasp-v0_1/dexgym-Grasp-v0.zip --algo ppo \
#       --set quality_info=false
# dexgym observations are a Dict (joints, object, tactile grid, ...): zoo's default MlpPolicy cannot read
# them, MultiInputPolicy can (one MLP over the concatenated, flattened keys). The same hyperparameters as
# configs/sb3/ppo_{grasp,hold_force}.yaml (train.py); quality_info off: the grasp-quality info costs ~1.2 ms
# a step and no policy reads it. No `normalize`: then dexgym.evaluate (which applies no VecNormalize)
# scores the saved model as trained.
dexgym/Grasp-v0:
  policy: 'MultiInputPolicy'
  env_kwargs:
    quality_info: false
  n_envs: 2
  n_timesteps: !!float 2e5
  n_steps: 1024
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.0)"

dexgym/HoldForce-v0:
  policy: 'MultiInputPolicy'
  env_kwargs:
    quality_info: false
    start_cache: 512
  n_envs: 2
  n_timesteps: !!float 2e5
  n_steps: 1000
  batch_size: 250
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[256, 256], log_std_init=-1.0)"
