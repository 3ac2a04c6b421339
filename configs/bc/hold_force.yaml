# Behaviour cloning of the hold_qp expert on HoldForce-v0.
# Collect first:  python -m dexgym.collect --env dexgym/HoldForce-v0 --expert hold_qp --episodes 200 --out datasets/hold_qp
kind: bc
dataset: datasets/hold_qp
model:
  hidden: [256, 256]
  activation: relu
  use_tactile: true
training:
  epochs: 60
  batch_size: 256
  lr: 1.0e-3
  val_fraction: 0.1
  seed: 0
  output_dir: runs/bc_hold_force
eval:
  episodes: 50
  seed: 1000
