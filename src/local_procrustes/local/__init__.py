"""Local Procrustes Analysis (LPA), Sec. III of Makondo et al. (2015).

A non-linear map between paired source and target data is approximated by a
mixture of local Procrustes maps (Algorithm 1):

1. project both sides to a latent space with PCA (step 2; optional);
2. split the source latent points hierarchically with 2-means while a
   cluster's latent PA error exceeds ``c_min`` and both halves keep at least
   ``n_min`` points (Algorithm 2, eq. 8), restarted ``n_init`` times; the
   restart whose initial mixture has the highest log-likelihood wins
   (``initEM``, step 3);
3. fit a Gaussian mixture (full covariances) on the source latent points from
   that start (``fitGMM``, step 4) and hard-assign every training pair to its
   most responsible component;
4. fit one Procrustes map per component in the original space (steps 5–8);
5. map a new point by the responsibility-weighted sum of the local maps
   (eqs. 9–10).

The package is layered, each module importing only those before it:
``_kernels`` (numba loops) → ``_mixture`` (densities, the vectorised
`GaussianMixture`) → ``_split`` (Algorithm 2, eq. 8) → ``_params`` (checks of
parameters and input), ``_maps`` (the local maps, eq. 10) → ``_incremental``
(``partial_fit``), ``_active`` (support, ``suggest``) → ``_state`` (model
files) → ``estimator`` (:class:`LocalProcrustes`, orchestration only).
"""

from ._active import Support
from .estimator import LocalProcrustes

__all__ = ["LocalProcrustes", "Support"]
