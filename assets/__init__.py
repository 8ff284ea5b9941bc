"""Data shipped with mp_gym: MJCF models and demonstration sets.

Only paths are provided here; nothing is loaded at import time.
"""

from pathlib import Path

__all__ = ["ASSETS_DIR", "asset_path"]

ASSETS_DIR = Path(__file__).resolve().parent


def asset_path(*parts: str) -> Path:
    """Return the absolute path of a shipped asset and fail clearly if it is missing.

    Parameters
    ----------
    *parts : str
        Path components below the assets folder, e.g. ``("demos", "panda_reach.npz")``.
    """
    path = ASSETS_DIR.joinpath(*parts)
    if not path.exists():
        raise FileNotFoundError(f"mp_gym asset {'/'.join(parts)!r} not found at {path}")
    return path
