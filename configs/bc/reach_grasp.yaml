# Behaviour cloning of the nf_reach_grasp expert on ReachGrasp-v0 (default kwargs: the cylinder, position control).
# Collect first:  python -m dexgym.collect --env dexgym/ReachGrasp-v0 --expert nf_reach_grasp --episodes 200 --out datasets/nf_reach_grasp
# The clone at 0.92 x the expert (DART at sigma 0.001/0.002 and one DAgger round on top of this config's
# defaults): python benchmarks/reach_grasp.py --parts learning (benchmarks/README.md, reach-to-grasp)
kind: bc
dataset: datasets/nf_reach_grasp
model:
  hidden: [512, 512]
  activation: relu
  use_tactile: true
  # no previous action as an input: with it the clone copies its own last command and drifts (10 % against
  # 55 % without, 20 episodes each, the same DART data; benchmarks/README.md)
  use_prev_action: false
  # the set-point's lead over the observed posture, standardised (as the in-hand clones): with absolute targets
  # over each joint's range the clone's errors were the size of the NF law's per-step increments
  action_head: mean_std
  action_reference: joint_pos
training:
  epochs: 80
  batch_size: 256
  lr: 1.0e-3
  val_fraction: 0.1
  seed: 0
  output_dir: runs/bc_reach_grasp
eval:
  episodes: 50
  seed: 1000
