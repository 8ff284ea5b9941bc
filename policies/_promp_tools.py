"""Operations on ProMPs: conditioning on several via-points and blending two ProMPs.

References
----------
Paraschos, A., Daniel, C., Peters, J., Neumann, G. (2013). Probabilistic movement primitives.
NeurIPS 26 (Sec. 2.2 conditioning, Sec. 2.3 combination and blending).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from mp_gym._checks import check_array

from ._promp import ProMP

__all__ = ["blend_promps", "via_points"]


def via_points(
    promp: ProMP,
    ts: npt.ArrayLike,
    y_cond: npt.ArrayLike,
    y_conditional_cov: npt.ArrayLike | None = None,
) -> ProMP:
    """Condition a ProMP on several via-points, one after the other (Paraschos 2013, 2.2).

    Parameters
    ----------
    promp : ProMP
    ts : array-like, shape (n_points,)
        Phases in [0, 1] (``t_max = 1``).
    y_cond : array-like, shape (n_points, D) or (n_points,) when D == 1
    y_conditional_cov : array-like, optional (default: None = zero)
        Shape (n_points,) (one variance per point, D == 1), (n_points, D) (diagonal variances)
        or (n_points, D, D).

    Returns
    -------
    conditional_promp : ProMP
    """
    ts = check_array(ts, "ts", (None,))
    n, D = ts.shape[0], promp.n_dims
    y = check_array(y_cond, "y_cond")
    if y.shape == (n,) and D == 1:
        y = y[:, None]
    if y.shape != (n, D):
        raise ValueError(f"`y_cond` must have shape ({n}, {D}); got {y.shape}")
    covs = np.zeros((n, D, D))
    if y_conditional_cov is not None:
        c = check_array(y_conditional_cov, "y_conditional_cov")
        if c.shape == (n,) and D == 1:
            covs[:, 0, 0] = c
        elif c.shape == (n, D):
            covs[:, np.arange(D), np.arange(D)] = c
        elif c.shape == (n, D, D):
            covs = c
        else:
            raise ValueError(f"`y_conditional_cov` must have shape ({n},), ({n}, {D}) or "
                             f"({n}, {D}, {D}); got {c.shape}")
    for k in range(n):
        promp = promp.condition_position(y[k], covs[k], t=ts[k], t_max=1.0)
    return promp


def blend_promps(
    promp_a: ProMP, promp_b: ProMP, T: npt.ArrayLike, alpha: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Blend two ProMPs over time (Paraschos 2013, Sec. 2.3).

    The blended state distribution is the weighted product of the two marginals,

    .. math::

        \\Sigma_t = ((1-\\alpha_t) \\Sigma_{a,t}^{-1} + \\alpha_t \\Sigma_{b,t}^{-1})^{-1}
                  = \\Sigma_{b,t} S_t^{-1} \\Sigma_{a,t},\\quad
        S_t = (1-\\alpha_t) \\Sigma_{b,t} + \\alpha_t \\Sigma_{a,t},

        \\mu_t = (1-\\alpha_t) \\Sigma_{b,t} S_t^{-1} \\mu_{a,t}
               + \\alpha_t \\Sigma_{a,t} S_t^{-1} \\mu_{b,t},

    written with :math:`S_t` so that no marginal covariance needs to be inverted.

    Parameters
    ----------
    promp_a, promp_b : ProMP
        Same ``n_dims``.
    T : array-like, shape (n_steps,)
    alpha : array-like, shape (n_steps,)
        Activation of ``promp_b`` in [0, 1]; ``promp_a`` has ``1 - alpha``.

    Returns
    -------
    mean : ndarray, shape (n_steps, D)
    cov : ndarray, shape (n_steps, D, D)
        Per-step covariance of the blended positions.
    """
    if promp_a.n_dims != promp_b.n_dims:
        raise ValueError(f"both ProMPs must have the same `n_dims`; got {promp_a.n_dims} "
                         f"and {promp_b.n_dims}")
    T = check_array(T, "T", (None,))
    n, D = T.shape[0], promp_a.n_dims
    alpha = check_array(alpha, "alpha", (n,))
    if np.any((alpha < 0.0) | (alpha > 1.0)):
        raise ValueError("`alpha` must lie in [0, 1]")
    moments = []
    for p in (promp_a, promp_b):
        full = p.cov_trajectory(T).reshape(D, n, D, n)
        moments.append((p.mean_trajectory(T), full[:, np.arange(n), :, np.arange(n)]))
    (mu_a, cov_a), (mu_b, cov_b) = moments
    a = alpha[:, None, None]
    S = (1.0 - a) * cov_b + a * cov_a
    rhs = np.concatenate([cov_a, mu_a[:, :, None], mu_b[:, :, None]], axis=2)
    try:
        sol = np.linalg.solve(S, rhs)
    except np.linalg.LinAlgError as exc:
        raise ValueError("blending needs (1 - alpha) cov_b + alpha cov_a to be positive "
                         "definite at every step; a marginal covariance is singular") from exc
    cov = cov_b @ sol[:, :, :D]
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
    mean = ((1.0 - alpha)[:, None] * (cov_b @ sol[:, :, D:D + 1])[:, :, 0]
            + alpha[:, None] * (cov_a @ sol[:, :, D + 1:])[:, :, 0])
    return mean, cov
