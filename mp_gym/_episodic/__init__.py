"""Implementation of :mod:`mp_gym.episodic` (split by topic)."""
