"""Sub-commands of the ``mp-gym`` command line (one module each, see :mod:`mp_gym.cli`)."""
