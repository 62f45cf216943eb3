"""Which harmonics a shape keeps, and how well a linear model predicts: closed forms.

Two tools of the default method (:mod:`teleweld.extrapolation._teleweld`), both for linear
least squares with the design of :func:`~teleweld.extrapolation.line_harmonic_design`:

- :func:`harmonic_variance` and :func:`risk_selected_harmonics`: the harmonics whose
  estimate lowers the expected shape error (Mallows' C_p with the noise spectrum of the
  residual at each harmonic). A coefficient pair (a_h, b_h) estimated with variance v each
  costs 2v of squared error when kept and |c_h|² when dropped; since E|ĉ_h|² = |c_h|² + 2v,
  keeping it pays iff |ĉ_h|² > 4v (``threshold`` = 2 per degree of freedom). The default
  method asks for 3 (:class:`~teleweld.extrapolation.TeleweldParams`): among a dozen
  harmonics tried, those that pass by chance are the ones whose noise happened to be
  large, so a plain C_p keeps too many (a noise-only pair passes with P(χ²₄ > 8) = 9 %
  at 2, 1.7 % at 3). The harmonic just above a strong one (not the fundamental) is no
  blind try, and a plain C_p judges it (``neighbour_threshold``): sharp shapes' spectra
  fall off gradually. A hand's wobble is not white: at 1-3.5 Hz it hides a zigzag's third
  harmonic, above it the fifth stands out; so v comes from the residual's periodogram
  around h·f0, not from one σ².
- :class:`BlockStatistics` and :func:`rolling_origin_sse`: time-series cross-validation
  without refitting sample by sample. The Gram matrix, moments and energy of each block of
  the window are summed once; a fit on every block before an origin and its squared error
  over the blocks after it follow from those sums (XᵀX, Xᵀy, yᵀy of the parts), for every
  origin and every column subset.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

GAP = 0.25
"""Inner edge of the noise bands of :func:`harmonic_variance`, in harmonic spacings."""

__all__ = [
    "BlockStatistics",
    "harmonic_columns",
    "harmonic_variance",
    "risk_selected_harmonics",
    "rolling_origin_sse",
]


def harmonic_columns(harmonics: Sequence[int]) -> np.ndarray:
    """Columns of the line and the given harmonics in :func:`line_harmonic_design`.

    Parameters
    ----------
    harmonics : sequence of int
        Harmonic numbers h ≥ 1.

    Returns
    -------
    ndarray of int
        [0, 1, 2h₁, 2h₁ + 1, 2h₂, 2h₂ + 1, …].
    """
    cols = [0, 1]
    for h in harmonics:
        if h < 1:
            raise ValueError(f"harmonic numbers must be >= 1, got {h!r}")
        cols += [2 * h, 2 * h + 1]
    return np.asarray(cols, dtype=int)


def harmonic_variance(
    residual: np.ndarray, lag: float, harmonics: int, weights: np.ndarray | None = None
) -> np.ndarray:
    """Variance of each least-squares harmonic coefficient, from the residual's spectrum.

    For a weighted least-squares fit of a_h·cos(2πhk/P) + b_h·sin(2πhk/P) to noise of
    (two-sided) power spectral density S(f), smooth near f_h = h/P,

        var(a_h) ≈ var(b_h) ≈ 2·S(f_h)·Σw² / (Σw)²,

    (2σ²/N for white noise and uniform weights). S(f_h) is read from the periodogram
    |R(f)|²/N of the residual between the harmonics: the mean over each side's gap,
    ``GAP`` to 1/2 of the spacing 1/P away from f_h (clear of the harmonic's own leakage
    and of the sidebands a drifting rhythm leaves next to it), the larger of the two sides
    (so a harmonic at the edge of a noise band is judged against its noisy side; for white
    noise this errs upwards, by about a quarter with 3 bins a side, and only makes keeping
    a harmonic harder). With too few periods for a gap, the bin nearest f_h.

    Parameters
    ----------
    residual : ndarray, shape (N,) or (N, m)
        What the full model left, on a uniform grid.
    lag : float
        Period P in samples of that grid.
    harmonics : int
        H, the harmonics wanted.
    weights : ndarray, shape (N,), optional
        The fit's weights (uniform if None).

    Returns
    -------
    ndarray, shape (H, m)
        v for h = 1 … H and each column.
    """
    r = np.asarray(residual, dtype=float)
    r = r[:, None] if r.ndim == 1 else r
    n = r.shape[0]
    if not 2 <= lag <= n:
        raise ValueError(f"lag must be in [2, {n}] samples, got {lag!r}")
    spectrum = np.abs(np.fft.rfft(r, axis=0)) ** 2 / n
    if weights is None:
        factor = 1.0 / n
    else:
        w = np.asarray(weights, dtype=float)
        factor = float(np.sum(w**2) / np.sum(w) ** 2)
    # Band means from prefix sums: the gap of each side, [GAP, 1/2] of the harmonic spacing.
    spacing = n / lag  # bins between harmonics
    prefix = np.vstack([np.zeros((1, r.shape[1])), np.cumsum(spectrum, axis=0)])
    centre = spacing * np.arange(1, harmonics + 1)
    last = spectrum.shape[0] - 1
    sides = []
    for lo, hi in (
        (centre + GAP * spacing, centre + 0.5 * spacing),
        (centre - 0.5 * spacing, centre - GAP * spacing),
    ):
        first = np.clip(np.ceil(lo - 1e-9), 0, last + 1).astype(int)
        stop = np.clip(np.floor(hi + 1e-9), -1, last).astype(int) + 1
        count = np.maximum(stop - first, 0)
        total = prefix[np.maximum(stop, first)] - prefix[first]
        mean = np.where(count[:, None] > 0, total / np.maximum(count, 1)[:, None], -np.inf)
        sides.append(mean)
    density = np.maximum(sides[0], sides[1])
    nearest = spectrum[np.clip(np.round(centre).astype(int), 0, last)]
    density = np.where(np.isfinite(density), density, nearest)  # too few periods for a gap
    out = 2.0 * density * factor
    return out


def risk_selected_harmonics(
    coefficients: np.ndarray,
    variance: np.ndarray,
    threshold: float = 2.0,
    *,
    neighbour_threshold: float | None = None,
    strong: float = 5.0,
) -> tuple[int, ...]:
    """The harmonics whose estimates lower the expected squared error of the shape.

    Harmonic h is kept iff Σ_axes (â_h² + b̂_h²) > ``threshold`` · Σ_axes 2·v_h, i.e. its
    estimated power exceeds ``threshold`` times the variance it brings (C_p: 2, so that
    the unbiased estimate of its power, |ĉ|² − 2v, exceeds the 2v that keeping it costs).
    The fundamental is always kept (a period whose fundamental is absent is a multiple,
    which the period search judges).

    A threshold above 2 guards against the dozen blind tries: among many harmonics with
    no power, some pass a plain C_p by chance. The harmonic just above a *strong* one is
    no blind try: a shape with a strong h-th harmonic (not the fundamental, which every
    shape has) is a sharp one, and the spectra of sharp shapes fall off gradually, so its
    (h+1)-th is likely there too, unless harmonic h − 1 is missing: a shape whose
    alternate harmonics vanish is half-wave symmetric (a zigzag, a triangle), and its
    (h+1)-th is zero by symmetry. With ``neighbour_threshold`` given, harmonic h + 1 is
    judged by it instead when harmonics h − 1 and h ≥ 2 were both kept, h with power at
    least ``strong`` times the variance it brings (2·Σ_axes v_h; 5: noise alone reaches that with
    P(χ²₄ > 20) = 0.05 % on two axes, with v known; estimated, the tail is a little
    heavier). Harmonics are judged in ascending order: the lowered bar carries up a run
    only while each harmonic in it is strong.

    Parameters
    ----------
    coefficients : ndarray, shape (H, m, 2)
        (a_h, b_h) per harmonic and axis.
    variance : ndarray, shape (H, m)
        Their variance (:func:`harmonic_variance`).
    threshold : float, optional
        Power over variance, per degree of freedom, needed to keep a harmonic.
    neighbour_threshold : float or None, optional
        The same for the harmonic just above a strong one (None: ``threshold``).
    strong : float, optional
        Power over variance, per degree of freedom, from which a kept harmonic (not the
        fundamental) counts as strong.

    Returns
    -------
    tuple of int
        The kept harmonic numbers, ascending, starting with 1.
    """
    c = np.asarray(coefficients, dtype=float)
    v = np.asarray(variance, dtype=float)
    if c.ndim != 3 or c.shape[2] != 2 or v.shape != c.shape[:2]:
        raise ValueError(
            f"need coefficients (H, m, 2) and variance (H, m), got {c.shape}, {v.shape}"
        )
    for name, value in (("threshold", threshold), ("strong", strong)):
        if not value >= 0:
            raise ValueError(f"{name} must be >= 0, got {value!r}")
    if neighbour_threshold is None:
        neighbour_threshold = threshold
    elif not neighbour_threshold >= 0:
        raise ValueError(f"neighbour_threshold must be >= 0, got {neighbour_threshold!r}")
    power = np.sum(c**2, axis=(1, 2))
    cost = 2.0 * np.sum(v, axis=1)
    kept = [1]
    for i in range(1, c.shape[0]):  # harmonic i + 1
        below_strong = i >= 2 and kept[-2:] == [i - 1, i] and power[i - 1] >= strong * cost[i - 1]
        if power[i] > (neighbour_threshold if below_strong else threshold) * cost[i]:
            kept.append(i + 1)
    return tuple(kept)


@dataclass(frozen=True)
class BlockStatistics:
    """Per-block sums of a least-squares problem: XᵀWX, XᵀWY and Σ w·|y|².

    Attributes
    ----------
    gram : ndarray, shape (B, p, p)
    moment : ndarray, shape (B, p, m)
    energy : ndarray, shape (B,)
    """

    gram: np.ndarray
    moment: np.ndarray
    energy: np.ndarray

    @classmethod
    def of(
        cls, design: np.ndarray, y: np.ndarray, per_block: int, weights: np.ndarray | None = None
    ) -> BlockStatistics:
        """Sums over consecutive blocks of ``per_block`` rows (the first rows left over).

        Parameters
        ----------
        design : ndarray, shape (M, p)
        y : ndarray, shape (M, m)
        per_block : int
            Rows per block; the last block ends at the last row.
        weights : ndarray, shape (M,), optional
            Row weights (uniform if None).
        """
        m_rows = design.shape[0]
        blocks = m_rows // per_block
        if blocks < 1:
            raise ValueError(f"need at least one block of {per_block} rows, got {m_rows} rows")
        start = m_rows - blocks * per_block
        x, yy = design[start:], y[start:]
        if weights is not None:
            root = np.sqrt(np.asarray(weights, dtype=float)[start:])[:, None]
            x, yy = x * root, yy * root
        xb = x.reshape(blocks, per_block, -1)
        yb = yy.reshape(blocks, per_block, -1)
        gram = np.matmul(xb.transpose(0, 2, 1), xb)
        moment = np.matmul(xb.transpose(0, 2, 1), yb)
        return cls(gram, moment, np.sum(yb**2, axis=(1, 2)))

    @property
    def blocks(self) -> int:
        """B, the number of blocks."""
        return int(self.energy.shape[0])


def rolling_origin_sse(
    train: BlockStatistics,
    test: BlockStatistics,
    columns: np.ndarray,
    origins: Sequence[int],
    horizon: int,
) -> np.ndarray:
    """Squared error of forecasts from several origins, fitted on every block before each.

    For origin o the model (``columns`` of the design) is fitted by least squares on blocks
    0 … o−1 of ``train`` (weighted sums: the weights' scale does not matter, so one set of
    sums relative to the window's end serves every origin) and scored on blocks
    o … o + ``horizon`` − 1 of ``test`` (unweighted): SSE = yᵀy − 2βᵀXᵀy + βᵀXᵀXβ.

    Parameters
    ----------
    train, test : BlockStatistics
        The same blocks, weighted for fitting and plain for scoring.
    columns : ndarray of int
        The model's columns.
    origins : sequence of int
        First test block of each forecast, ``1 <= o <= B - horizon``.
    horizon : int
        Test blocks per forecast.

    Returns
    -------
    ndarray, shape (len(origins),)
        SSE of each forecast.
    """
    o = np.asarray(origins, dtype=int)
    if o.size == 0 or o.min() < 1 or o.max() + horizon > test.blocks or horizon < 1:
        raise ValueError(
            f"origins must lie in [1, {test.blocks - horizon}] with horizon >= 1, "
            f"got {origins!r}, {horizon!r}"
        )
    columns = np.asarray(columns, dtype=int)
    every = np.array_equal(columns, np.arange(train.gram.shape[1]))

    def sub(stats: BlockStatistics) -> tuple[np.ndarray, np.ndarray]:
        if every:  # all columns: no copy by fancy indexing
            return stats.gram, stats.moment
        ix = np.ix_(columns, columns)
        return stats.gram[:, ix[0], ix[1]], stats.moment[:, columns]

    train_gram, train_moment = sub(train)
    # Sums over blocks 0 … o−1 (the fit) and o … o+horizon−1 (the forecast), per origin.
    first = o.min()
    gram_sum = np.cumsum(train_gram[: o.max()], axis=0)[o - 1]
    moment_sum = np.cumsum(train_moment[: o.max()], axis=0)[o - 1]
    coef = np.linalg.solve(gram_sum, moment_sum)
    test_gram, test_moment = sub(test)
    tg = np.cumsum(test_gram[first - 1 :], axis=0)
    tm = np.cumsum(test_moment[first - 1 :], axis=0)
    te = np.cumsum(test.energy[first - 1 :])
    end, start = o + horizon - 1 - (first - 1), o - 1 - (first - 1)
    g, mom, e = tg[end] - tg[start], tm[end] - tm[start], te[end] - te[start]
    cross = np.sum(coef * mom, axis=(1, 2))
    quad = np.sum(coef * np.matmul(g, coef), axis=(1, 2))
    return e - 2.0 * cross + quad
