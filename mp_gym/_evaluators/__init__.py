"""Implementation of :mod:`mp_gym.evaluators` (one engine per module)."""
