"""Unpaired: pair two clouds of rows from their shapes, then refine with a mapping.

No shared signal at all: the source log and the target log are two clouds
of rows in different spaces. The pairing has two steps.

1. **Shape.** Gromov–Wasserstein optimal transport (POT, ``ot.gromov``)
   couples the two clouds so that distances within one cloud match distances
   within the other. GW costs O(n² m + n m²) a step and O(n² + m²) memory, so
   it runs on ``n_anchors`` k-means centres of each cloud (weighted by their
   cluster sizes), never on the rows: with 300 anchors a run takes well under
   a second whatever the size of the logs. GW is not convex, and on the
   paper's arms its lowest-cost coupling is often a wrong one; it starts
   from the independent coupling and from exact OT couplings of the clouds'
   principal coordinates under every order and sign of the first three axes
   (48 guesses: axes of similar variance come in either order, and an axis
   has no sign).
2. **Mapping.** Each start's anchor coupling gives pairs (a source anchor and
   the barycentre of its coupled target anchors); a mapping is fitted on them,
   every source row is mapped, matched again to the nearest target row in the
   mapped space, and the mapping is refitted on the new matches, until the
   matches stop changing or a round barely lowers the residual (``tol``; an
   ICP-style alternation; each nearest-neighbour step is O(n log n) with a
   k-d tree). The stages run in turn (default PA,
   then LPA), each from the previous stage's matches. The guesses, then the GW
   couplings, are screened by five rounds of the first stage on at most 1500
   rows a side; GW runs from the four best guesses and the three best starts
   are refined on at most 3000 rows a side, the best of each basin first (a
   start whose map lies within 0.25 target standard deviations, RMS a column,
   of a better one's is taken only if too few others are left). The refined
   alignment whose first stage leaves the smallest symmetric residual (mean
   squared distance of every mapped source row to its nearest target row and of
   every target row to its nearest mapped source row) is kept (``alignment``
   picks another) and goes on to all rows.

What it cannot resolve. Two unpaired logs are two independent clouds: their law
depends on each robot's distribution of rows, never on which row corresponds to which.
Every map that carries the source cloud's distribution onto the target's is therefore as
consistent with the data as the robots' correspondence, and no method fed only the two
clouds can tell them apart (BENCHMARKS.md, "Unpaired: identifiability"):

- *Exact symmetries*: a workspace with a mirror plane, a rotation, a joint range
  symmetric about its middle has several alignments that fit equally well. On the
  paper's 3-DoF arms (θ1 in [-π/2, π/2]) the mirror image θ1 -> -θ1 fits within 5 % of
  the truth and is the one kept in 3 of 20 paper-scale runs (6 of 10 on other seeds).
  The alignments refined in the first stage are screened to differ from one another,
  so such a tie shows: ``info['ambiguous']`` names the other one (in every 3-DoF run,
  never on the 2-link arms), and ``alignment`` continues from it.
- *Continuous families*: any re-parametrisation of the sampled region that keeps its
  density. A joint box sampled uniformly always has them (swirls: flows of
  divergence-free fields tangent to its faces), and no residual or flag can see them.
  On the paper's 2-link arms one that moves the joints by 0.012–0.05 rad on average
  already puts a map 2x the oracle matching's error (below) out of reach in one of the
  two worlds it makes indistinguishable; the alternation stops 0.05–0.11 rad off. Only
  outside information pins it down: columns known to mean the same on both robots are a
  shared signal for :func:`~local_procrustes.correspondence.pair_by_task_space` (the
  2-link joint angles paired that way fit 0.6–1.4x the oracle's error).
- *What follows for the refinement*: the residual it lowers does not identify the true
  map once the mapping is flexible: an LPA fitted on true pairs of the 2-link arms
  (1000 rows a cloud) leaves 0.015 (standardised units), a map 12 cm off only 0.010. A
  GP-corrected last stage (:class:`~local_procrustes.mappings.LocalGPMapping` on a PA
  base) or :class:`~local_procrustes.mappings.AutoMapping` overlays the clouds more
  closely (residual 10–60 % lower) and leaves the mapping error within ±10 %, whether
  fitted on every match, on mutual nearest neighbours only (``fit_matches='mutual'``) or
  on annealed soft matches, at 3–8x the time; so it is not a default stage.
- *Others*: clouds that sample different parts of the two workspaces (one robot explored
  a corner the other never visited) bias the alignment towards matching densities rather
  than robots. The alternation is a local search (like ICP): a wrong match on a row of
  high leverage can bend the map just enough to keep itself wrong; fits leave out matches
  more than 3x the median distance away, which removes gross mismatches but not these.
  And with independent samples no matching pairs a row with its true partner, only with
  a nearby row: the best hard matching (each source row with the target row nearest its
  true image, the "oracle") is as far as any pairing can go.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from sklearn.base import clone
from sklearn.utils import check_random_state

from .._validation import as_2d_float, as_generator, check_choice, check_int, check_real
from ._gromov import Anchors, gromov, starting_couplings
from ._refinement import (
    Alternation,
    Cloud,
    Matcher,
    Refined,
    RefineOptions,
    predict_rows,
    refine,
    subsample,
)
from ._result import Correspondences

__all__ = ["pair_unpaired"]

# Screening of the GW starts: rows a side, rounds of the first stage, starts kept for the
# full refinement. 5 rounds of PA separate the right basin from the wrong ones by a factor
# of 2 or more in residual on the paper's arms (bench/bench_correspondence.py).
_SCREEN_ROWS = 1500
# The `_KEEP` starts are refined on at most this many rows a side, and only the one kept
# goes on to all rows: a 9-column nearest-neighbour query of 10 000 rows costs 0.1 s here,
# and three full refinements of 20 rounds were a third of a 10 000 x 10 000 UR5 -> UR10
# pairing. Up to this size every start is refined on all rows, as before.
_CANDIDATE_ROWS = 3000
_SCREEN_ITER = 5
_KEEP = 3
_GW_STARTS = 4
# An alignment not kept whose residual is within this fraction of the kept one's and whose
# map puts rows this many standard deviations (RMS a column) away makes the choice a coin
# toss between different correspondences: info["ambiguous"] (BENCHMARKS.md, "Unpaired:
# identifiability").
_AMBIGUOUS_RESIDUAL = 0.10
_AMBIGUOUS_SPREAD = 0.5
# Residuals this small (squared standardised units: rows 3e-5 standard deviations apart)
# are exact fits: two of them tie whatever their ratio of rounding errors.
_EXACT_RESIDUAL = 1e-9


def _as_stages(mappings, rng, n_fit: int) -> list:
    if mappings is None:
        from .. import LocalProcrustes, Procrustes

        # A coarse LPA (clusters of a tenth of the fitted rows or more): finer ones fit the
        # matching noise and drift (measured on the paper's arms, bench_correspondence.py).
        mappings = [Procrustes(), LocalProcrustes(n_min=max(10, n_fit // 10))]
    elif hasattr(mappings, "fit"):
        mappings = [mappings]
    elif not isinstance(mappings, Sequence) or len(mappings) == 0:
        raise TypeError(
            "mappings must be an estimator with fit(X_source, X_target) and predict, or a "
            f"non-empty sequence of them; got {type(mappings).__name__}"
        )
    stages = []
    for est in mappings:
        if not (hasattr(est, "fit") and hasattr(est, "predict")):
            raise TypeError(
                f"every mapping needs fit(X_source, X_target) and predict; got {type(est).__name__}"
            )
        est = clone(est)
        params = est.get_params() if hasattr(est, "get_params") else {}
        if params.get("random_state", 0) is None:
            est.set_params(random_state=int(rng.integers(2**31 - 1)))
        stages.append(est)
    return stages


def _distinct_best(scored: list[tuple[float, np.ndarray]], k: int) -> list[int]:
    """Indices of `k` of the screened maps ``(residual, images)``: the best of each basin first.

    In order of residual, a map is taken if its images are at least half `_AMBIGUOUS_SPREAD`
    (RMS a column) from those of every map taken; the places left are filled with the best
    of the rest. Several starts often reach one basin, and keeping only its best maps would
    leave a second, as good basin (a mirror image) out of the refinement, and out of
    ``info['alternatives']``.
    """
    order = sorted(range(len(scored)), key=lambda i: scored[i][0])
    taken: list[int] = []
    for i in order:
        if len(taken) == k:
            break
        if all(
            np.sqrt(np.mean((scored[i][1] - scored[t][1]) ** 2)) >= 0.5 * _AMBIGUOUS_SPREAD
            for t in taken
        ):
            taken.append(i)
    taken += [i for i in order if i not in taken][: k - len(taken)]
    return taken


def _alternatives(
    refined: list[tuple[Refined, int]],
    by_residual: list[int],
    kept: int,
    X_check: np.ndarray,
    target: Cloud,
) -> list[dict]:
    """How the refined first-stage maps that were not kept compare with the one kept.

    `refined`: ``(result, start)`` of every refined start. ``alignment``: the value of
    `alignment` that keeps it; ``residual_ratio``: its residual over the kept one's;
    ``disagreement``: the RMS, per target column in the target's standard deviations, of
    the distance between the two maps' images of the `X_check` rows (0: the same map;
    about 1.4: unrelated).
    """
    width = target.X.shape[1]
    best = refined[kept][0]
    Y_kept = target.standardise(predict_rows(best.estimator, X_check, width))
    out = []
    for rank, i in enumerate(by_residual):
        if i == kept:
            continue
        result, start = refined[i]
        Y = target.standardise(predict_rows(result.estimator, X_check, width))
        out.append(
            {
                "alignment": rank,
                "start": int(start),
                "residual": float(result.residual),
                "residual_ratio": float(result.residual / max(best.residual, 1e-300)),
                "disagreement": float(np.sqrt(np.mean((Y - Y_kept) ** 2))),
            }
        )
    return out


def _generator(random_state) -> np.random.Generator:
    """The run's generator, seeded by one draw from `random_state`.

    An int, a RandomState or None goes through scikit-learn's ``check_random_state`` (the
    numbers of every earlier release); a NumPy Generator is drawn from once, so the same
    Generator state gives the same pairs.
    """
    if isinstance(random_state, np.random.Generator):
        return np.random.default_rng(int(as_generator(random_state).integers(2**31 - 1)))
    return np.random.default_rng(check_random_state(random_state).randint(2**31 - 1))


def _check_parameters(
    *,
    n_anchors,
    n_axes,
    matching,
    soft,
    n_neighbors,
    max_iter,
    tol,
    max_fit_rows,
    gw_max_iter,
    fit_matches,
    alignment,
    n_jobs,
) -> int:
    """Raise on a bad parameter of :func:`pair_unpaired`; the threads of the k-d tree queries."""
    check_int(n_anchors, "n_anchors", low=2)
    check_int(n_axes, "n_axes", low=0)
    check_choice(matching, "matching", ("nearest", "assignment"))
    check_int(n_neighbors, "n_neighbors", low=1)
    check_int(max_iter, "max_iter", low=1)
    check_real(tol, "tol", low=0.0)
    check_int(max_fit_rows, "max_fit_rows", low=2, allow_none=True)
    check_int(gw_max_iter, "gw_max_iter", low=1)
    check_choice(fit_matches, "fit_matches", ("all", "mutual"))
    check_int(alignment, "alignment", low=0)
    if alignment >= _KEEP:
        raise ValueError(
            f"alignment must be 0 to {_KEEP - 1} ({_KEEP} are refined); got {alignment}"
        )
    check_int(n_jobs, "n_jobs", low=-1, allow_none=True)
    if n_jobs == 0:
        raise ValueError(
            "n_jobs must be None, -1 (every core) or a positive number of threads; got 0"
        )
    if not isinstance(soft, bool | np.bool_):
        raise TypeError(f"soft must be True or False; got {soft!r}")
    return 1 if n_jobs is None else n_jobs


def _screened_starts(
    first_stage,
    source: Cloud,
    target: Cloud,
    anchors: Anchors,
    rng: np.random.Generator,
    *,
    n_axes: int,
    gw_max_iter: int,
    tol: float,
    workers: int,
) -> tuple[list, list[int], list[float], int]:
    """Starting pairs from the shape, and the `_KEEP` of them to refine.

    Starting guesses -> anchor pairs -> screened by a few rounds of the first stage on a
    subsample of rows; GW runs from the best guesses only (a GW solve on 300 anchors costs
    ~0.4 s, 49 of them would dominate); GW results and guesses are screened together.
    Returns the starts, the indices of those to refine, the GW distances and the number
    of guesses (with the independent coupling).
    """
    small_s, small_t = subsample(source, rng, _SCREEN_ROWS), subsample(target, rng, _SCREEN_ROWS)
    small = Alternation(
        small_s,
        small_t,
        Matcher(small_t, "nearest", small_s.X.shape[0], workers),
        np.arange(small_s.X.shape[0]),
    )
    screening = RefineOptions(max_iter=_SCREEN_ITER, tol=tol)
    width = target.X.shape[1]

    def screen(pairs) -> tuple[float, np.ndarray]:
        result = refine(clone(first_stage), small, screening, first_pairs=pairs)
        Y = small_t.standardise(predict_rows(result.estimator, small_s.X, width))
        return result.residual, Y

    guesses = starting_couplings(anchors.As, anchors.ps, anchors.At, anchors.pt, n_axes)
    independent, guesses = guesses[0], guesses[1:]
    picked = _distinct_best([screen(anchors.pairs(G)) for G in guesses], _GW_STARTS)
    gw_from = [independent] + [guesses[k] for k in picked]
    starts = [anchors.pairs(guesses[k]) for k in picked]
    gw_distances = []
    for G0 in gw_from:
        G, gw = gromov(anchors.As, anchors.ps, anchors.At, anchors.pt, G0, gw_max_iter)
        gw_distances.append(gw)
        starts.append(anchors.pairs(G))
    screened = _distinct_best([screen(pairs) for pairs in starts], _KEEP)
    return starts, screened, gw_distances, len(guesses) + 1


def _refined_starts(
    first_stage,
    whole: Alternation,
    starts: list,
    screened: list[int],
    rng: np.random.Generator,
    options: RefineOptions,
    *,
    matching: str,
    workers: int,
) -> tuple[list[tuple[Refined, int]], bool]:
    """The first stage refined from each screened start on at most `_CANDIDATE_ROWS` rows a
    side; ``(result, start)`` each, and whether those were all the rows."""
    cand_s = subsample(whole.source, rng, _CANDIDATE_ROWS)
    cand_t = subsample(whole.target, rng, _CANDIDATE_ROWS)
    on_all = cand_s is whole.source and cand_t is whole.target
    if on_all:
        problem = whole
    else:
        problem = Alternation(
            cand_s,
            cand_t,
            Matcher(cand_t, matching, cand_s.X.shape[0], workers),
            np.arange(cand_s.X.shape[0]),
        )
    refined = [
        (refine(clone(first_stage), problem, options, first_pairs=starts[k]), k) for k in screened
    ]
    return refined, on_all


def _kept_alignment(
    refined: list[tuple[Refined, int]], alignment: int, X_check: np.ndarray, target: Cloud
) -> tuple[int, list[dict], list[int]]:
    """The refined alignment ranked `alignment` in residual, the others, the ambiguous ones."""
    by_residual = sorted(range(len(refined)), key=lambda i: refined[i][0].residual)
    if alignment >= len(by_residual):
        raise ValueError(
            f"alignment={alignment} asks for the alignment ranked {alignment + 1} in residual, "
            f"but only {len(by_residual)} were refined (alignment is 0 to "
            f"{len(by_residual) - 1})"
        )
    kept = by_residual[alignment]
    residual = refined[kept][0].residual
    alternatives = _alternatives(refined, by_residual, kept, X_check, target)
    ambiguous = [
        alt["alignment"]
        for alt in alternatives
        if alt["residual"] <= (1.0 + _AMBIGUOUS_RESIDUAL) * residual + _EXACT_RESIDUAL
        and alt["disagreement"] >= _AMBIGUOUS_SPREAD
    ]
    return kept, alternatives, ambiguous


def _stage_info(result: Refined, n_iter: int) -> dict:
    return {
        "mapping": type(result.estimator).__name__,
        "iterations": n_iter,
        "converged": result.converged,
        "residual": result.residual,
    }


def _final_pairs(
    est,
    matches,
    Xs: np.ndarray,
    target: Cloud,
    *,
    n_neighbors: int,
    soft: bool,
    matching: str,
    workers: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Source rows, target rows and confidences of the pairs in the final mapped space."""
    n_s = Xs.shape[0]
    Y = target.standardise(predict_rows(est, Xs, target.X.shape[1]))
    k = min(n_neighbors, target.X.shape[0])
    d, nn = target.tree.query(Y, k=k, workers=workers)
    d, nn = d.reshape(n_s, k), nn.reshape(n_s, k)
    sigma2 = max(float(np.median(d[:, 0] ** 2)), 1e-300)
    logits = -0.5 * d**2 / sigma2
    weights = np.exp(logits - logits.max(axis=1, keepdims=True))
    weights /= weights.sum(axis=1, keepdims=True)
    if soft:
        return np.repeat(np.arange(n_s), k), nn.ravel(), weights.ravel()
    if matching == "assignment":
        j = matches[0]
        src = np.flatnonzero(j >= 0)
        tgt = j[src]
        hit = nn[src] == tgt[:, None]
        conf = np.where(hit.any(axis=1), (weights[src] * hit).sum(axis=1), 0.0)
        return src, tgt, conf
    return np.arange(n_s), nn[:, 0], weights[:, 0]


def pair_unpaired(
    X_source,
    X_target,
    *,
    mappings=None,
    n_anchors: int = 300,
    n_axes: int = 3,
    matching: str = "nearest",
    soft: bool = False,
    n_neighbors: int = 5,
    max_iter: int = 20,
    tol: float = 1e-3,
    max_fit_rows: int | None = 2000,
    gw_max_iter: int = 200,
    fit_matches: str = "all",
    alignment: int = 0,
    n_jobs: int | None = None,
    random_state=None,
) -> Correspondences:
    """Pair the rows of two unpaired clouds: Gromov–Wasserstein, then mapping refinement.

    See the module docstring for the method and for what it cannot resolve.

    Parameters
    ----------
    X_source : array-like of shape (n_source, d_source)
    X_target : array-like of shape (n_target, d_target)
        The two logs; widths may differ. Each is standardised per column
        (its own mean and standard deviation) for every distance.
    mappings : estimator or sequence of estimators, optional
        The refinement mapping(s), each with ``fit(X_source, X_target)`` and
        ``predict(X_source)``, run as successive stages (each is cloned; an
        unset ``random_state`` is drawn from `random_state`). Default:
        ``[Procrustes(), LocalProcrustes(n_min=max(10, n_fit // 10))]`` with
        ``n_fit`` the rows of a fit (see `max_fit_rows`). Pass an LPA configured for your
        data (``latent_dim``, ``n_min``, ``c_min``) for a better second stage.
    n_anchors : int, default=300
        k-means centres of each cloud on which GW runs (bounds its cost).
    n_axes : int, default=3
        GW also starts from the principal-axis alignments under every order
        and sign of the first `n_axes` axes (``n_axes! 2**n_axes`` extra
        starts, 48 at 3); 0: only the independent coupling.
    matching : {'nearest', 'assignment'}, default='nearest'
        Re-matching in the mapped space: each source row to its nearest
        target row (many source rows may share one), or an optimal
        one-to-one assignment (SciPy's ``linear_sum_assignment``; at most
        25 million cells).
    soft : bool, default=False
        False: one pair a source row. True: each source row pairs with its
        `n_neighbors` nearest target rows (in the final mapped space), the
        confidences (posterior weights) of its pairs summing to 1.
    n_neighbors : int, default=5
        Neighbours over which the confidence is computed.
    max_iter : int, default=20
        Fit/re-match rounds per stage, at most.
    tol : float, default=1e-3
        A stage also stops when a round lowers its residual by less than this
        fraction (0: only when the matches stop changing, or after `max_iter`).
        On the paper's arms at 1000 rows a cloud the PA stage stops after 7–20
        rounds and the LPA stage after 3–8, the pairs as close to the true
        partners as after 20 rounds each or closer (2-link 0–16 %, 3-DoF
        -5 to +0.1 %); UR5 -> UR10 at 10 000 rows a cloud
        pairs in 16–26 s instead of 40–59 s (with the starts refined on 3000
        rows a side: module docstring).
    max_fit_rows : int or None, default=2000
        Source rows (a fixed random subset) whose matches each fit uses, plus
        the reverse matches of every target row; matching always uses all
        rows. Bounds the cost of a fit (an LPA fit on 10 000 pairs takes
        seconds). None: all rows.
    gw_max_iter : int, default=200
        Iterations of each GW solve.
    fit_matches : {'all', 'mutual'}, default='all'
        What the stages after the first fit on. 'all': the trimmed forward
        matches plus the reverse matches. 'mutual': only the forward matches
        that are mutual nearest neighbours (a source row whose target row's
        nearest mapped source row is itself: the surest matches), so that a
        flexible last stage (e.g. a GP) is not fitted on the matches most
        likely wrong. Measured no better on the paper's arms
        (BENCHMARKS.md, "Correspondences").
    alignment : int, default=0
        Which of the refined first-stage alignments the later stages continue from,
        in order of residual: 0 the lowest. They are screened to differ from one
        another where the starts allow (``info['alternatives']``). When
        ``info['ambiguous']`` names others, each fits as well and maps the rows
        differently (on the 3-DoF arms, the mirror image): which one is the robots'
        correspondence only outside knowledge can say, e.g. a few poses paired by hand.
    n_jobs : int or None, default=None
        Threads of the nearest-neighbour queries (SciPy's ``cKDTree.query``
        ``workers``), two thirds of the time of a 10 000 x 10 000 pairing;
        None: 1, -1: every core. The results do not depend on it.
    random_state : int, RandomState, Generator or None

    Returns
    -------
    Correspondences
        ``method='unpaired'``. ``confidence``: the posterior weight of the
        pair among the source row's `n_neighbors` nearest target rows in the
        final mapped space, ``exp(-d²/2σ²)`` normalised, with σ² the median
        squared matching distance: near 1 when one target row is much closer
        than the rest, ``1 / n_neighbors`` when they are all alike. The
        confidence says how sure the match is *given* the alignment, never
        whether the alignment is the robots' correspondence (see
        ``ambiguous``). ``info``: per stage ``iterations``, ``converged`` and
        ``residual``; ``gw_distances`` of every start, the chosen ``start``;
        ``alternatives``: the other refined first-stage alignments, each with
        its ``residual``, ``residual_ratio`` (over the kept one's) and
        ``disagreement`` (RMS distance between the two maps' images of the
        source rows, per target column in target standard deviations: 0 the
        same map, about 1.4 unrelated ones) and the ``alignment`` value that
        keeps it; ``ambiguous``: the ``alignment`` values of those that fit
        within 10 % of the kept residual with a disagreement of 0.5 or more
        (the two clouds cannot choose between these correspondences; empty when
        none); ``seconds``.
    """
    t0 = time.perf_counter()
    Xs = as_2d_float(X_source, "X_source", min_rows=2)
    Xt = as_2d_float(X_target, "X_target", min_rows=2)
    workers = _check_parameters(
        n_anchors=n_anchors,
        n_axes=n_axes,
        matching=matching,
        soft=soft,
        n_neighbors=n_neighbors,
        max_iter=max_iter,
        tol=tol,
        max_fit_rows=max_fit_rows,
        gw_max_iter=gw_max_iter,
        fit_matches=fit_matches,
        alignment=alignment,
        n_jobs=n_jobs,
    )
    # The draws from `rng` come in a fixed order (fit rows, stage seeds, anchors, the
    # screening subsamples, the candidate subsamples): the same seed, the same pairs.
    rng = _generator(random_state)
    source, target = Cloud(Xs), Cloud(Xt)
    n_s = Xs.shape[0]
    if max_fit_rows is None or max_fit_rows >= n_s:
        fit_rows = np.arange(n_s)
    else:
        fit_rows = np.sort(rng.choice(n_s, size=max_fit_rows, replace=False))
    whole = Alternation(source, target, Matcher(target, matching, n_s, workers), fit_rows)
    stages = _as_stages(mappings, rng, fit_rows.size)
    anchors = Anchors.of(source, target, n_anchors, int(rng.integers(2**31 - 1)))
    t_anchor = time.perf_counter()

    starts, screened, gw_distances, n_guesses = _screened_starts(
        stages[0],
        source,
        target,
        anchors,
        rng,
        n_axes=n_axes,
        gw_max_iter=gw_max_iter,
        tol=tol,
        workers=workers,
    )
    options = RefineOptions(max_iter=max_iter, tol=tol)
    refined, on_all = _refined_starts(
        stages[0], whole, starts, screened, rng, options, matching=matching, workers=workers
    )
    kept, alternatives, ambiguous = _kept_alignment(refined, alignment, Xs[fit_rows], target)
    result, start = refined[kept]
    n_iter = result.n_iter
    if not on_all:
        # The kept alignment goes on from its map on all rows.
        Y = target.standardise(predict_rows(result.estimator, Xs, Xt.shape[1]))
        j, d2 = whole.matcher.forward(Y)
        rev_i, r2 = whole.matcher.reverse(Y)
        result = refine(clone(stages[0]), whole, options, matches=(j, rev_i, d2, r2))
        n_iter += result.n_iter
    t_first = time.perf_counter()
    stage_info = [_stage_info(result, n_iter)]
    later = RefineOptions(max_iter=max_iter, tol=tol, mutual=fit_matches == "mutual")
    for stage in stages[1:]:
        result = refine(stage, whole, later, matches=result.matches)
        stage_info.append(_stage_info(result, result.n_iter))

    src, tgt, conf = _final_pairs(
        result.estimator,
        result.matches,
        Xs,
        target,
        n_neighbors=n_neighbors,
        soft=soft,
        matching=matching,
        workers=workers,
    )
    info = {
        "stages": stage_info,
        "alternatives": alternatives,
        "ambiguous": ambiguous,
        "gw_distances": gw_distances,
        "n_guesses": n_guesses,
        "start": int(start),
        "n_anchors": (int(anchors.As.shape[0]), int(anchors.At.shape[0])),
        "seconds": {
            "anchors": t_anchor - t0,
            "gw_and_first_stage": t_first - t_anchor,
            "total": time.perf_counter() - t0,
        },
    }
    return Correspondences(src, tgt, conf, n_s, Xt.shape[0], "unpaired", info)
