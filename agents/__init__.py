"""Learning on dexgym: behaviour cloning, SB3 agents from configs, the seed-000 force network.

Needs the learning extra (torch, stable-baselines3, lerobot); ``import dexgym`` does not import it.
"""
