"""Reinforcement-learning refinement with stable-baselines3 (internals of :mod:`mp_gym.rl`)."""
