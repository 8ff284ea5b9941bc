"""``movement_primitives.io``: reading and writing primitives.

``read_pickle`` loads only plain data written by ``write_pickle`` (nothing in a file is
executed); YAML and JSON go through mp_gym's registered-class protocol.
"""

from mp_gym.policies import _persistence_files
from mp_gym.policies._persistence_files import *  # noqa: F403 - the readers and writers

__all__ = [name for name in _persistence_files.__all__ if name.startswith(("read_", "write_"))]


def _dict_to_object(export: dict) -> object:
    """Rebuild an object from its dictionary (the peer's private helper, used by its users).

    Raises
    ------
    ImportError
        "cannot import name ..." when the class is not one mp_gym can rebuild (the peer's
        exception and words), before anything is constructed.
    """
    from mp_gym.policies._persistence import from_dict, registered_classes

    name = export.get("class") if isinstance(export, dict) else None
    if name not in registered_classes():
        module = export.get("module") if isinstance(export, dict) else None
        known = ", ".join(sorted(registered_classes()))
        raise ImportError(f"cannot import name {name!r} from {module!r} "
                          f"(mp_gym rebuilds only: {known})")
    return from_dict(export)
