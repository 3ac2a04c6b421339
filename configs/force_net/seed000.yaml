# The seed-000 network: 18-50-12 MLP learning the force QP's optimal contact forces from the
# grasp state, on patterns of the four-finger hand carrying the cylinder along a 3-D sinusoid.
kind: force_net
episodes: 40
hidden: 50
max_iter: 2000
seed: 0
output_dir: runs/force_net
