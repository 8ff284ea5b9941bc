"""The module layout of ``movement_primitives`` 0.9.1 served by :mod:`mp_gym.policies`.

``from mp_gym.compat.movement_primitives.dmp import DMP`` works where
``from movement_primitives.dmp import DMP`` did. Sub-modules: ``dmp``, ``promp``, ``io``,
``spring_damper``, ``minimum_jerk_trajectory``, ``dmp_potential_field``, ``data``,
``utils``, ``base`` and ``dmp_to_state_space_distribution``. Only re-exports and thin
adapters live here; the implementation is :mod:`mp_gym.policies`.
"""

__version__ = "0.9.1"
