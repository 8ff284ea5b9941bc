"""Implementation of :mod:`mp_gym.specs`: the task specs (one module per task) and the run spec."""
