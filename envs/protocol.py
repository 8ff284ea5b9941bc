"""The held-out protocol: which seeds train (demonstrations) and which evaluate.

Demonstrations are recorded only with *training seeds* (``reset(seed=s)`` with
``s in TRAIN_SEEDS``: their contexts, physics and start noise); every success table evaluates
on *evaluation seeds* (:func:`eval_seeds`), which never overlap them (``tests/envs`` asserts it
for every shipped demonstration set). DualPandaPanelRotate additionally evaluates on the widths
that no demonstration has (0.35 / 0.45 m against the training 0.30 / 0.40 / 0.50 m).

Next to every success rate the tables report the imitation's *error margin*: the median over
the evaluated episodes of ``final error / tolerance`` per success metric (:func:`error_margin`;
below 1 passes, a value near 1 means the task is tight for the imitation).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

__all__ = [
    "CONTEXT_SEED_START",
    "EVAL_SEED_START",
    "TRAIN_SEEDS",
    "context_seed",
    "error_margin",
    "eval_seeds",
    "train_seeds",
]

TRAIN_SEEDS = range(0, 10_000)
"""Seeds of the demonstrations (contexts, physics, start noise) and of the contexts that
contextual CMA-ES samples for training (``mp_gym.pipeline.refine``)."""
EVAL_SEED_START = 10_000
"""First evaluation seed (``mp_gym.pipeline.HELD_OUT_SEED``); evaluation seeds are
``EVAL_SEED_START + i``."""


CONTEXT_SEED_START = 2**31
"""Seeds derived from a context (:func:`context_seed`) lie in [2**31, 2**31 + 2**30)."""


def context_seed(context: np.ndarray) -> int:
    """A reset seed derived from a context: the episodic envs' physics are fixed per context.

    The episodic env runs ``reset(seed=context_seed(c), options={"context": c})``, so an
    episode is a deterministic function of θ and the context (CMA-ES compares θ on the same
    physics) while different contexts get different randomised physics. The seeds lie outside
    the training and evaluation ranges.
    """
    import hashlib

    digest = hashlib.sha256(np.ascontiguousarray(context, dtype=np.float64).tobytes()).digest()
    return CONTEXT_SEED_START + int.from_bytes(digest[:4], "little") % 2**30


def train_seeds(n: int, start: int = 0) -> list[int]:
    """``n`` training seeds from ``start``; ``ValueError`` if they leave :data:`TRAIN_SEEDS`."""
    seeds = list(range(start, start + n))
    if n < 0 or (seeds and (seeds[0] < TRAIN_SEEDS.start or seeds[-1] >= TRAIN_SEEDS.stop)):
        raise ValueError(f"training seeds must lie in [{TRAIN_SEEDS.start}, {TRAIN_SEEDS.stop}); "
                         f"got start={start}, n={n}")
    return seeds


def eval_seeds(n: int) -> list[int]:
    """The first ``n`` evaluation seeds (disjoint from :data:`TRAIN_SEEDS`)."""
    if n < 0:
        raise ValueError(f"`n` must be >= 0; got {n}")
    return [EVAL_SEED_START + i for i in range(n)]


def error_margin(infos: Iterable[Mapping], tolerances: Mapping[str, float]
                 ) -> dict[str, float]:
    """Median of ``|info[metric]| / tolerance`` over episodes, per metric (missing: inf)."""
    infos = list(infos)
    out = {}
    for name, tol in tolerances.items():
        values: Sequence[float] = [abs(float(i.get(name, np.inf))) / tol for i in infos]
        out[name] = float(np.median(values)) if values else float("nan")
    return out
