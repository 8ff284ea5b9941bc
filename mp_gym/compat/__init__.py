"""Compatibility layers for users of other movement-primitive libraries.

:mod:`mp_gym.compat.movement_primitives` mirrors the module layout of
``movement_primitives`` 0.9.1: replace the import prefix and nothing else changes
(see ``docs/compatibility.md``). Every name is a re-export or a thin adapter of
:mod:`mp_gym.policies`.
"""
