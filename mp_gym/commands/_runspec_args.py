"""Command-line options <-> :class:`~mp_gym.specs.RunSpec` (shared by optimize and train-rl).

A run is described by a spec: ``--config run.yaml`` reads one (the file ``config.yaml`` of
every run folder is such a spec), ``--resume`` without ``--config`` reads the run folder's
own ``config.yaml`` when there is one, and every option given on the command line overrides
the spec's field. Options left out keep the spec's value, or the spec's default.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["add_run_arguments", "spec_from_args"]


def add_run_arguments(parser: argparse.ArgumentParser, *, output: str, files: str) -> None:
    """``--config FILE`` (a run spec, YAML or JSON), ``--output DIR`` (default ``output``,
    holding ``files``) and ``--resume``."""
    parser.add_argument("--config", type=Path, default=None,
                        help="run spec file (YAML or JSON, e.g. a run folder's config.yaml); "
                        "options given on the command line override its fields")
    parser.add_argument("--output", type=Path, default=Path(output),
                        help=f"folder for {files} and config.yaml (default: %(default)s)")
    parser.add_argument("--resume", action="store_true",
                        help="continue from the checkpoint in --output (the run spec: "
                        "--config, else the folder's config.yaml, else the options)")


def spec_from_args(args: argparse.Namespace, method: str, overrides: dict[str, Any]) -> Any:
    """The run spec of a command line.

    Parameters
    ----------
    args : Namespace
        With ``env_id`` (may be None with ``--config``), ``config``, ``resume``, ``output``.
    method : {"cmaes", "rl"}
    overrides : dict
        Spec field -> value given on the command line (``None``: not given).

    Raises
    ------
    ValueError
        Naming the option (and the spec key) of a bad value, or the key of a bad file.
    """
    try:
        return _spec(args, method, overrides)
    except ValueError as exc:  # name the option the user typed, not only the spec key
        message = str(exc)
        for key, value in overrides.items():
            if value is not None:
                flag = "--" + _FLAGS.get((method, key), key).replace("_", "-")
                message = message.replace(f"key `{key}`", f"{flag} (key `{key}`)")
        raise ValueError(message) from None


_FLAGS = {("rl", "rl_mode"): "mode", ("rl", "mode"): "context_mode",
          ("cmaes", "env_kwargs"): "episode_duration", ("rl", "env_kwargs"): "episode_duration"}
"""(method, spec key) -> option name where they differ."""


def _spec(args: argparse.Namespace, method: str, overrides: dict[str, Any]) -> Any:
    from mp_gym.specs import RunSpec

    base_path = args.config
    if base_path is None and getattr(args, "resume", False):
        saved = Path(args.output) / "config.yaml"
        base_path = saved if saved.is_file() else None
    given = {k: v for k, v in overrides.items() if v is not None}
    if args.env_id is not None:
        given["env_id"] = args.env_id
    if base_path is None:
        if "env_id" not in given:
            raise ValueError("give the task id (e.g. mp_gym/PandaReach-v0) or --config FILE")
        return RunSpec(method=method, **given)
    base = RunSpec.read(base_path)
    if base.method != method:
        raise ValueError(f"{base_path} is a run spec of method {base.method!r}; this command "
                         f"runs {method!r}")
    if "env_kwargs" in given:  # an env option on the command line adds to the spec's
        given["env_kwargs"] = {**base.env_kwargs, **given["env_kwargs"]}
    document = {**base.to_json(), **given}
    if "env_id" in given and given["env_id"] != base.env_id and "primitive" not in given:
        document.pop("primitive")  # another task: its own default primitive
    return RunSpec.from_json(document, source=str(base_path))
