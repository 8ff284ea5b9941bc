"""Contextual ProMP: a Gaussian mixture over [context, weights], conditioned on a context.

Each demonstration ``k`` with context :math:`c_k` gives ProMP weights :math:`w_k` by ridge
regression (:meth:`ProMP.weights`). A :class:`GaussianMixture` is fitted to the joint samples
:math:`[c_k, w_k]`; a new context :math:`c` gives the conditional mixture
:math:`p(w \\mid c)` by Gaussian mixture regression, and its moment-matched Gaussian is a
:class:`ProMP`. With one component this is a linear-Gaussian model of the weights in the
context (it interpolates between demonstrated contexts).

References
----------
Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement primitives.
NeurIPS 26 (context through conditioning). Calinon, S. (2016). A tutorial on task-parameterized
movement learning and retrieval. Intelligent Service Robotics 9 (GMR).
"""

from __future__ import annotations

from typing import Any, Self

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array, check_int, check_positive
from mp_gym.errors import NotImitatedError

from ._gmm import GaussianMixture
from ._persistence import Persistent, register_persistent
from ._promp import ProMP
from ._promp_basis import split_demos

__all__ = ["ContextualProMP"]


@register_persistent
class ContextualProMP(Persistent):
    """ProMP whose weight distribution depends on a context vector.

    Parameters
    ----------
    n_dims : int
    n_weights_per_dim : int, optional (default: 10)
    n_context_dims : int, optional (default: 1)
    n_components : int, optional (default: 1)
        Components of the mixture over [context, weights].
    reg_covar : float, optional (default: 1e-6)
        Diagonal regularisation of each component's covariance (see :class:`GaussianMixture`);
        it keeps the covariance positive definite with fewer demonstrations than weights.
    lmbda : float, optional (default: 1e-12)
        Ridge coefficient of the per-demonstration weights.
    random_state : int, optional (default: 0)
        Seed of the mixture's k-means++ initialisation.

    Attributes
    ----------
    gmm_ : GaussianMixture
        Fitted mixture over ``n_context_dims + n_dims * n_weights_per_dim`` features.

    Examples
    --------
    >>> import numpy as np
    >>> from mp_gym.policies import ContextualProMP
    >>> T = np.linspace(0.0, 1.0, 21)
    >>> widths = np.array([[0.3], [0.4], [0.5]])
    >>> Ys = np.stack([w * np.sin(np.pi * T)[:, None] for w in widths[:, 0]])
    >>> cpromp = ContextualProMP(1, 5).imitate(T, Ys, widths)
    >>> promp = cpromp.condition_context([0.45])
    >>> bool(abs(promp.mean_trajectory(T)[10, 0] - 0.45) < 0.01)  # basis fit error
    True
    """

    def __init__(self, n_dims: int, n_weights_per_dim: int = 10, n_context_dims: int = 1,
                 n_components: int = 1, reg_covar: float = 1e-6, lmbda: float = 1e-12,
                 random_state: int = 0) -> None:
        self.n_dims = check_int(n_dims, "n_dims", minimum=1)
        self.n_weights_per_dim = check_int(n_weights_per_dim, "n_weights_per_dim", minimum=1)
        self.n_context_dims = check_int(n_context_dims, "n_context_dims", minimum=1)
        self.n_components = check_int(n_components, "n_components", minimum=1)
        self.reg_covar = check_positive(reg_covar, "reg_covar")
        self.lmbda = check_positive(lmbda, "lmbda", allow_zero=True)
        self.random_state = check_int(random_state, "random_state", minimum=0)

    def _promp(self) -> ProMP:
        return ProMP(self.n_dims, self.n_weights_per_dim)

    def imitate(self, Ts: npt.ArrayLike, Ys: npt.ArrayLike, contexts: npt.ArrayLike) -> Self:
        """Fit the mixture to demonstrations and their contexts.

        Parameters
        ----------
        Ts : array-like, shape (n_demos, n_steps) or (n_steps,)
        Ys : array-like, shape (n_demos, n_steps, n_dims) or list of (n_steps_k, n_dims)
        contexts : array-like, shape (n_demos, n_context_dims)

        Returns
        -------
        self : ContextualProMP
        """
        times, demos = split_demos(Ts, Ys, self.n_dims)
        C = check_array(contexts, "contexts", (len(demos), self.n_context_dims),
                        hint="(n_demos, n_context_dims)")
        promp = self._promp()
        W = np.stack([promp.weights(s, Y, self.lmbda) for s, Y in zip(times, demos,
                                                                       strict=True)])
        self.gmm_ = GaussianMixture(self.n_components, reg_covar=self.reg_covar,
                                    random_state=self.random_state).fit(np.hstack([C, W]))
        return self

    def conditional_mixture(self, context: npt.ArrayLike) -> GaussianMixture:
        """Mixture over the weights given ``context`` (GMR), shape (n_context_dims,)."""
        if not hasattr(self, "gmm_"):
            raise NotImitatedError("This ContextualProMP is not fitted: call `imitate` first")
        c = check_array(context, "context", (self.n_context_dims,))
        return self.gmm_.condition(np.arange(self.n_context_dims), c)

    def condition_context(self, context: npt.ArrayLike) -> ProMP:
        """ProMP for ``context``: the moment-matched Gaussian of :meth:`conditional_mixture`."""
        mean, cov = self.conditional_mixture(context).to_mvn()
        return self._promp().from_weight_distribution(mean, cov)

    # --- persistence ---------------------------------------------------------------------
    def _constructor_args(self) -> dict[str, Any]:
        return {"n_dims": self.n_dims, "n_weights_per_dim": self.n_weights_per_dim,
                "n_context_dims": self.n_context_dims, "n_components": self.n_components,
                "reg_covar": self.reg_covar, "lmbda": self.lmbda,
                "random_state": self.random_state}

    def _state(self) -> dict[str, Any]:
        return {"gmm_": self.gmm_._state()} if hasattr(self, "gmm_") else {}

    def _restore_state(self, state: dict[str, Any]) -> None:
        if not state:
            return
        if set(state) != {"gmm_"} or not isinstance(state["gmm_"], dict):
            raise ValueError("`state` of a ContextualProMP must be {'gmm_': {...}}")
        gmm = GaussianMixture(self.n_components, reg_covar=self.reg_covar,
                              random_state=self.random_state)
        gmm._restore_state(state["gmm_"])
        n_features = self.n_context_dims + self.n_dims * self.n_weights_per_dim
        if gmm.means_.shape[1] != n_features:
            raise ValueError(f"`gmm_.means_` must have {n_features} features; got "
                             f"{gmm.means_.shape[1]}")
        self.gmm_ = gmm

    def _rollout(self) -> np.ndarray:
        return self.condition_context(np.full(self.n_context_dims, 0.4)).mean_trajectory(
            np.linspace(0.0, 1.0, 11))

    @classmethod
    def _example(cls, rng: np.random.Generator) -> ContextualProMP:
        T = np.linspace(0.0, 1.0, 21)
        widths = rng.uniform(0.3, 0.5, (6, 1))
        Ys = widths[:, :, None] * np.sin(np.pi * T)[None, :, None] * np.ones((1, 1, 2))
        return cls(2, 4).imitate(T, Ys, widths)
