# Behaviour cloning of the grasp_qp expert on Grasp-v0.
# Collect first:  python -m dexgym.collect --env dexgym/Grasp-v0 --expert grasp_qp --episodes 200 --out datasets/grasp_qp
kind: bc
dataset: datasets/grasp_qp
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
  output_dir: runs/bc_grasp
eval:
  episodes: 50
  seed: 1000
