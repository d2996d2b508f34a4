"""Fit the sound model of SPEC §4 to (distance, intensity) samples (SPEC §8 ``comm-fit``).

Model of a heard term (SPEC §4)::

    A(d) = A0 · exp(−α · d) + Ae,          B = A · (1 − ε),  ε ~ N(0, σ²)

``A0``, ``α`` and ``Ae`` are fitted by non-linear least squares on the raw samples
(``scipy.optimize.curve_fit``, unweighted), with 95 % confidence intervals
``θ̂ ± t_{0.975, n−p} · SE(θ̂)`` from the covariance of the estimate. ``Ae`` can instead be
held at a measured ambient level (``ae=...``), which is how the authors fitted (their
MATLAB ``developSoundModel.m`` fixes ``Ae = 48.1824`` and fits ``A0`` and ``α``).

Relative noise: under the model ``y/A − 1 = −ε``, so the relative residual
``r = y / Â(d) − 1`` has standard deviation σ. Samples are binned by distance
(``bin_width`` m); per bin the mean and std of ``r`` are reported, and σ is estimated by
the pooled within-bin std ``sqrt(Σ_b (n_b − 1)·s_b² / Σ_b (n_b − 1))``, which leaves out
the bin-to-bin misfit of the curve (``noise_rel_total``, the std of ``r`` over all samples,
keeps it).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..config import ConfigError

__all__ = [
    "STUDY_PARAMETERS",
    "INTENSITY_COLUMNS",
    "SoundFit",
    "sound_model",
    "load_sound_samples",
    "fit_sound_model",
    "plot_fit",
]

#: The study's published values (SPEC §4, paper profile) and the authors' code (original).
STUDY_PARAMETERS = {"A0": 299.18, "alpha": 0.12, "Ae": 48.18, "alpha_original": 0.1039, "noise_rel": 0.06}
#: Accepted names of the intensity column (case-insensitive); the distance column is ``distance``.
INTENSITY_COLUMNS = ("intensity", "soundintensity", "sound_intensity")


def sound_model(d, a0: float, alpha: float, ae: float):
    """``A = A0·exp(−α·d) + Ae`` (SPEC §4); d in m, A in the samples' amplitude units."""
    return a0 * np.exp(-alpha * np.asarray(d, dtype=float)) + ae


@dataclass(frozen=True, eq=False)
class SoundFit:
    """Result of :func:`fit_sound_model`.

    Attributes
    ----------
    a0, alpha, ae : estimates (amplitude units, 1/m, amplitude units).
    ci95 : ``{"A0": (lo, hi), "alpha": (lo, hi), "Ae": (lo, hi)}``; a fixed ``Ae`` has
        ``(Ae, Ae)``.
    ae_fixed : whether ``Ae`` was held, not fitted.
    n, distinct_distances : samples used and distinct distance values.
    rmse : root mean square residual, amplitude units.
    noise_rel : pooled within-bin std of ``y/Â − 1`` (estimate of σ in ``B = A(1 − ε)``).
    noise_rel_total : std of ``y/Â − 1`` over all samples (includes curve misfit).
    bin_width : m.
    bins : rows ``(d_lo, d_hi, count, mean_rel_residual, std_rel_residual)``.
    """

    a0: float
    alpha: float
    ae: float
    ci95: dict[str, tuple[float, float]]
    ae_fixed: bool
    n: int
    distinct_distances: int
    rmse: float
    noise_rel: float
    noise_rel_total: float
    bin_width: float
    bins: tuple[tuple[float, float, int, float, float], ...]

    def predict(self, d):
        return sound_model(d, self.a0, self.alpha, self.ae)

    def to_dict(self) -> dict[str, Any]:
        def f(x):
            return None if not math.isfinite(x) else float(x)

        return {
            "A0": self.a0, "alpha": self.alpha, "Ae": self.ae,
            "ci95": {k: [f(lo), f(hi)] for k, (lo, hi) in self.ci95.items()},
            "ae_fixed": self.ae_fixed, "n": self.n, "distinct_distances": self.distinct_distances,
            "rmse": self.rmse, "noise_rel": f(self.noise_rel), "noise_rel_total": f(self.noise_rel_total),
            "bin_width": self.bin_width,
            "bins": [{"d_lo": lo, "d_hi": hi, "count": c, "mean_rel": f(m), "std_rel": f(s)} for lo, hi, c, m, s in self.bins],
            "study": dict(STUDY_PARAMETERS),
        }


def load_sound_samples(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read ``distance,intensity`` rows (header required; ``soundIntensity`` accepted).

    Returns ``(distance (n,) m, intensity (n,))``. Raises :class:`ConfigError` for an
    unreadable file, missing columns, a non-numeric or non-finite cell (naming the line)
    and a negative distance.
    """
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("sound file", str(path), f"must be a readable CSV file ({exc})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ConfigError("sound file", str(path), "must hold a header distance,intensity and data rows")
    header = [c.strip().lower() for c in rows[0]]
    if "distance" not in header or not any(c in header for c in INTENSITY_COLUMNS):
        raise ConfigError("sound file columns", ",".join(rows[0]),
                          "must include distance and intensity (or soundIntensity)")
    i_d = header.index("distance")
    i_a = next(header.index(c) for c in INTENSITY_COLUMNS if c in header)
    d, a = [], []
    for line, row in enumerate(rows[1:], start=2):
        try:
            x, y = float(row[i_d]), float(row[i_a])
        except (ValueError, IndexError):
            cells = ",".join(row)
            raise ConfigError(f"{p.name} line {line}", cells, "distance and intensity must be numbers") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ConfigError(f"{p.name} line {line}", ",".join(row), "distance and intensity must be finite numbers")
        if x < 0:
            raise ConfigError(f"{p.name} line {line} distance", x, "must be >= 0 m")
        d.append(x)
        a.append(y)
    return np.asarray(d, dtype=float), np.asarray(a, dtype=float)


def _initial_guess(d: np.ndarray, y: np.ndarray, ae: float | None) -> list[float]:
    order = np.argsort(d)
    tenth = max(1, d.size // 10)
    near, far = y[order[:tenth]].mean(), y[order[-tenth:]].mean()
    ae0 = far * 0.5 if ae is None else ae
    a0 = max(near - ae0, 1e-6)
    span = max(float(d.max() - d.min()), 1e-9)
    alpha0 = 2.0 / span  # the curve falls by about e² over the range
    return [a0, alpha0] if ae is not None else [a0, alpha0, ae0]


def _check_decays(d: np.ndarray, y: np.ndarray) -> None:
    """Refuse samples the model cannot describe: a negative intensity, or intensities that do
    not fall with distance (Spearman rank correlation ``ρ(d, A) >= 0``: rising or constant).
    ``A = A0·exp(−α·d) + Ae`` with ``A0, α >= 0`` only falls, so such a fit would sit at its
    bounds and print confidence intervals of zero width."""
    if (y < 0).any():
        raise ConfigError("intensity", float(y[y < 0][0]), "must be >= 0 (a sound intensity)")

    def ranks(v: np.ndarray) -> np.ndarray:
        return np.argsort(np.argsort(v, kind="stable"), kind="stable").astype(float)

    rd, ry = ranks(d), ranks(y)
    if np.ptp(y) == 0:
        raise ConfigError("intensity", f"constant {float(y[0]):g}", "must fall with distance to fit A0·exp(-alpha·d) + Ae")
    rho = float(np.corrcoef(rd, ry)[0, 1])
    if not rho < 0:
        raise ConfigError("intensity", f"rank correlation with distance {rho:+.3f}",
                          "must fall with distance (correlation < 0) to fit A0·exp(-alpha·d) + Ae")


def _check_meaningful(popt: np.ndarray, se: np.ndarray, names: tuple[str, ...]) -> None:
    """Refuse a fit whose estimates sit on a bound (A0 or alpha = 0) or whose standard errors
    are zero or not finite: its 95 % intervals would mean nothing."""
    for name, value, s in zip(names, popt, se):
        if name in ("A0", "alpha") and value <= 1e-12:
            raise ConfigError(name, float(value), "fitted at its bound 0: the samples do not decay with distance")
        if not (math.isfinite(s) and s > 0):
            raise ConfigError(name, float(value), f"has standard error {s:g}: the samples cannot determine it")


def _noise_bins(d, rel, bin_width):
    idx = np.floor(d / bin_width).astype(np.int64)
    rows = []
    ss, dof = 0.0, 0
    for b in np.unique(idx):
        r = rel[idx == b]
        s = float(np.std(r, ddof=1)) if r.size > 1 else math.nan
        rows.append((float(b * bin_width), float((b + 1) * bin_width), int(r.size), float(r.mean()), s))
        if r.size > 1:
            ss += (r.size - 1) * s * s
            dof += r.size - 1
    return tuple(rows), (math.sqrt(ss / dof) if dof else math.nan)


def fit_sound_model(distance, intensity, ae: float | None = None, bin_width: float = 1.0) -> SoundFit:
    """Least-squares fit of ``A = A0·exp(−α·d) + Ae`` with 95 % confidence intervals.

    Parameters
    ----------
    distance : (n,) m, ≥ 0, at least 3 distinct values.
    intensity : (n,) amplitude units.
    ae : hold ``Ae`` at this value (the ambient level) instead of fitting it.
    bin_width : m, distance bins for the relative-noise estimate.
    """
    from scipy import optimize, special  # scipy.stats would add seconds of import time

    d = np.asarray(distance, dtype=float).ravel()
    y = np.asarray(intensity, dtype=float).ravel()
    if d.shape != y.shape:
        raise ConfigError("intensity", f"{y.size} values", f"must match distance ({d.size} values)")
    if not (np.isfinite(d).all() and np.isfinite(y).all()):
        raise ConfigError("samples", "non-finite values", "distance and intensity must be finite")
    if (d < 0).any():
        raise ConfigError("distance", float(d[d < 0][0]), "must be >= 0 m")
    n_distinct = int(np.unique(d).size)
    if n_distinct < 3:
        raise ConfigError("distance", f"{n_distinct} distinct values", "needs at least 3 distinct distances to fit A0, alpha and Ae")
    if ae is not None and not (isinstance(ae, (int, float)) and math.isfinite(ae)):
        raise ConfigError("Ae", ae, "must be a finite number")
    if not (isinstance(bin_width, (int, float)) and math.isfinite(bin_width) and bin_width > 0):
        raise ConfigError("bin_width", bin_width, "must be > 0 m")
    n_par = 2 if ae is not None else 3
    if d.size <= n_par:
        raise ConfigError("samples", d.size, f"needs more than {n_par} samples")
    _check_decays(d, y)

    model: Callable[..., Any]
    if ae is None:
        model = sound_model
        bounds = ([0.0, 0.0, -np.inf], [np.inf, np.inf, np.inf])
    else:
        def model(x, a0, alpha):
            return sound_model(x, a0, alpha, ae)
        bounds = ([0.0, 0.0], [np.inf, np.inf])
    p0 = _initial_guess(d, y, ae)
    try:
        popt, pcov = optimize.curve_fit(model, d, y, p0=p0, bounds=bounds, maxfev=20_000)
    except (RuntimeError, ValueError) as exc:  # no convergence, or inputs curve_fit refuses
        raise ConfigError("samples", f"{d.size} rows", f"the model could not be fitted ({exc})") from None
    se = np.sqrt(np.clip(np.diag(pcov), 0.0, np.inf))
    _check_meaningful(popt, se, names=("A0", "alpha", "Ae")[:n_par])
    tq = float(special.stdtrit(d.size - n_par, 0.975))  # Student t quantile
    names = ("A0", "alpha", "Ae")[:n_par]
    ci = {k: (float(v - tq * s), float(v + tq * s)) for k, v, s in zip(names, popt, se)}
    a0, alpha = float(popt[0]), float(popt[1])
    ae_hat = float(popt[2]) if ae is None else float(ae)
    if ae is not None:
        ci["Ae"] = (ae_hat, ae_hat)
    pred = sound_model(d, a0, alpha, ae_hat)
    resid = y - pred
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = y / pred - 1.0
    ok = np.isfinite(rel)
    bins, pooled = _noise_bins(d[ok], rel[ok], float(bin_width))
    return SoundFit(
        a0=a0, alpha=alpha, ae=ae_hat, ci95=ci, ae_fixed=ae is not None, n=int(d.size),
        distinct_distances=n_distinct, rmse=float(np.sqrt(np.mean(resid**2))),
        noise_rel=pooled, noise_rel_total=float(np.std(rel[ok], ddof=1)) if ok.sum() > 1 else math.nan,
        bin_width=float(bin_width), bins=bins,
    )


def plot_fit(fit: SoundFit, distance, intensity, ax=None, max_points: int = 3000, seed: int = 0):
    """Samples (a fixed-seed subsample of ``max_points``), per-bin means, the fit and the study's curves.

    Returns the Axes; creates a new ``matplotlib.figure.Figure`` when ``ax`` is None.
    """
    if ax is None:
        from matplotlib.figure import Figure  # no pyplot: no global backend state is touched

        ax = Figure(figsize=(7.0, 4.5)).subplots()
    d = np.asarray(distance, dtype=float)
    y = np.asarray(intensity, dtype=float)
    if d.size > max_points:
        pick = np.random.default_rng(seed).choice(d.size, max_points, replace=False)
        ds, ys = d[pick], y[pick]
    else:
        ds, ys = d, y
    ax.scatter(ds, ys, s=4, alpha=0.3, color="0.5", label=f"samples ({ds.size} of {d.size})")
    centres = [0.5 * (lo + hi) for lo, hi, *_ in fit.bins]
    means = [float(np.mean(y[(d >= lo) & (d < hi)])) if ((d >= lo) & (d < hi)).any() else np.nan for lo, hi, *_ in fit.bins]
    ax.plot(centres, means, "ko", ms=4, label=f"mean per {fit.bin_width:g} m bin")
    x = np.linspace(0.0, float(d.max()), 200)
    ax.plot(x, fit.predict(x), "C0-", lw=2,
            label=f"fit: {fit.a0:.1f}·exp(−{fit.alpha:.4f}·d) + {fit.ae:.1f}" + (" (Ae fixed)" if fit.ae_fixed else ""))
    s = STUDY_PARAMETERS
    ax.plot(x, sound_model(x, s["A0"], s["alpha"], s["Ae"]), "C3--", label="study (paper): α = 0.12")
    ax.plot(x, sound_model(x, s["A0"], s["alpha_original"], s["Ae"]), "C2:", label="study (code): α = 0.1039")
    ax.set_xlabel("distance (m)")
    ax.set_ylabel("intensity (amplitude units)")
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=7)
    return ax
