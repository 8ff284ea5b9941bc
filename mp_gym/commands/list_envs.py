"""``mp-gym list``: the registered environments and the primitives they pair with."""

from __future__ import annotations

import argparse

NAME = "list"
HELP = "List the registered mp_gym environment ids and the primitives of mp_gym.policies."

__all__ = ["HELP", "NAME", "add_arguments", "registered_ids", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym list``."""
    parser.add_argument("--envs-only", action="store_true", help="only the environment ids")


def registered_ids() -> list[str]:
    """Every Gymnasium id under the ``mp_gym/`` namespace, sorted."""
    from gymnasium.envs.registration import registry

    import mp_gym  # noqa: F401  (registers the ids)

    return sorted(env_id for env_id in registry if env_id.startswith("mp_gym/"))


def run(args: argparse.Namespace) -> int:
    """Print the ids (and the primitives); returns the exit code."""
    from gymnasium.envs.registration import registry

    print("environments (gymnasium.make(id)):")
    for env_id in registered_ids():
        entry = registry[env_id].entry_point
        print(f"  {env_id:<48} {entry if isinstance(entry, str) else entry.__name__}")
    if not args.envs_only:
        import mp_gym.policies as policies

        classes = [n for n in policies.__all__ if isinstance(getattr(policies, n), type)]
        print("primitives and coupling terms (mp_gym.policies):")
        print("  " + ", ".join(sorted(classes)))
    return 0
