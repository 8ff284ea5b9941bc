"""``movement_primitives.io``: reading and writing primitives.

``read_pickle`` loads only plain data written by ``write_pickle`` (nothing in a file is
executed); YAML and JSON go through mp_gym's registered-class protocol.
"""

from mp_gym.policies._persistence_files import (
    read_json,
    read_pickle,
    read_yaml,
    write_json,
    write_pickle,
    write_yaml,
)

__all__ = ["read_json", "read_pickle", "read_yaml", "write_json", "write_pickle", "write_yaml"]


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
