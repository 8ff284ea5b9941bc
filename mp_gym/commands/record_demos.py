"""``mp-gym record-demos``: write a task's demonstrations as a Minari dataset.

By default the scripted demonstrator runs on the contexts of ``reset(seed=S + i)``, i < N
(training seeds, below the held-out seeds); ``--shipped`` writes the demonstration set shipped
in ``assets/demos`` instead (executed again in the task). Needs the ``minari`` extra.
"""

from __future__ import annotations

import argparse
from pathlib import Path

NAME = "record-demos"
HELP = "Record a task's scripted demonstrations (or export the shipped set) as a Minari dataset."

__all__ = ["HELP", "NAME", "add_arguments", "run"]

EPILOG = """\
examples:
  mp-gym record-demos mp_gym/PandaReach-v0 --n 20 --output datasets
      20 scripted demonstrations -> datasets/mp_gym/PandaReach/scripted-v0
  mp-gym fit mp_gym/PandaReach-v0 --dataset datasets/mp_gym/PandaReach/scripted-v0
  MINARI_DATASETS_PATH=datasets mp-gym fit mp_gym/PandaReach-v0 \\
      --dataset mp_gym/PandaReach/scripted-v0
  python -c "import minari, mp_gym; d = minari.load_dataset('mp_gym/PandaReach/scripted-v0'); \\
      env = d.recover_environment()"     (with MINARI_DATASETS_PATH=datasets)

Nothing is downloaded: --output is used as Minari's dataset root (MINARI_DATASETS_PATH).
Needs the minari extra: pip install "mp_gym[minari]".
"""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``mp-gym record-demos``."""
    from mp_gym._minari import DEFAULT_FIRST_SEED

    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("env_id", help="step-based task id, e.g. mp_gym/PandaReach-v0")
    parser.add_argument("--n", type=int, default=10,
                        help="demonstrations (contexts) to record (default %(default)s)")
    parser.add_argument("--first-seed", type=int, default=DEFAULT_FIRST_SEED,
                        help="reset seed of the first context (default %(default)s; seeds "
                        "must stay below the held-out seeds, 10000)")
    parser.add_argument("--output", type=Path, required=True, metavar="DIR",
                        help="Minari dataset root; the dataset goes to OUTPUT/<dataset id>")
    parser.add_argument("--dataset-id", default=None,
                        help="default mp_gym/<Task>/scripted-v0 (mp_gym/<Task>/shipped-v0 "
                        "with --shipped)")
    parser.add_argument("--shipped", action="store_true",
                        help="export the shipped demonstration set instead (--n, --first-seed "
                        "do not apply)")


def run(args: argparse.Namespace) -> int:
    """Record (or export) and print where the dataset went; returns the exit code."""
    from mp_gym._minari import dataset_id_for, record_demonstrations
    from mp_gym._minari_shipped import export_demo_set

    if args.shipped:
        dataset_id = args.dataset_id or dataset_id_for(args.env_id, "shipped")
        dataset = export_demo_set(args.env_id, args.output, dataset_id=dataset_id)
    else:
        dataset_id = args.dataset_id or dataset_id_for(args.env_id)
        dataset = record_demonstrations(args.env_id, args.n, args.output,
                                        first_seed=args.first_seed, dataset_id=dataset_id)
    successes = sum(bool(ep.infos["is_success"][-1]) for ep in dataset.iterate_episodes())
    print(f"{args.env_id}: {dataset.total_episodes} episodes ({dataset.total_steps} steps, "
          f"{successes} successful) -> Minari dataset {dataset_id!r} in "
          f"{args.output / dataset_id}")
    return 0
