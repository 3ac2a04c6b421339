# Behaviour cloning of the sensitivity_planner expert on Translate-v0 (in-hand, rolling contacts).
# Collect first:  python -m dexgym.collect --env dexgym/Translate-v0 --expert sensitivity_planner --episodes 200 --out datasets/sensitivity_planner_translate
# The recipe that works for these closed-loop tasks (DART + the previous action) is in benchmarks/learning.py.
kind: bc
dataset: datasets/sensitivity_planner_translate
model:
  hidden: [256, 256]
  activation: relu
  use_tactile: true
  # the set-point's lead over the observed posture, standardised: absolute set-points (tanh head over each
  # joint's whole range) lose the grasp within ~10 steps, the in-hand squeeze being a sliver of that range
  action_head: mean_std
  action_reference: joint_pos
training:
  epochs: 60
  batch_size: 256
  lr: 1.0e-3
  val_fraction: 0.1
  seed: 0
  output_dir: runs/bc_translate
eval:
  episodes: 50
  seed: 1000
