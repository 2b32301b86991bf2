"""What the data say about the fitted values: the covariance from the weighted Jacobian at
the solution, standard errors, 95 % intervals, correlations, and identifiability.

With the residuals weighted by the given sigmas, cov = (J^T J)^-1 (scaled quantities; the
sigmas are taken as known, so the covariance is not rescaled by the residual variance).
Intervals: value ± 1.96 std. A quantity at a bound is flagged and its interval is one-sided:
from the bound inward by 1.645 std (a one-sided 95 % interval), not two-sided.
Identifiability: the SVD of J with unit-norm columns; its condition number, the singular
values, and the right singular vectors of singular values below IDENTIFIABLE · the largest
(flat directions: combinations of the scaled quantities — relative changes, as each
parameter's scale is |start| — that the data do not see).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
Z95, Z95_ONE_SIDED = 1.959963984540054, 1.6448536269514722
CORRELATED = 0.99          # |correlation| above this: a warning
IDENTIFIABLE = 1e-3        # relative singular value below this: a flat direction


@dataclass
class Estimate:
    name: str
    value: float
    std: float
    ci95: tuple[float, float]
    start: float
    at_bound: str | None     # "lower", "upper" or None


@dataclass
class Statistics:
    estimates: list[Estimate]
    correlation: FloatArray
    condition_number: float
    singular_values: list[float]
    flat_directions: list[dict[str, float]]
    warnings: list[str] = field(default_factory=list)


def _direction(names: list[str], vector: FloatArray) -> str:
    order = np.argsort(-np.abs(vector))
    terms = [(vector[i], names[i]) for i in order if abs(vector[i]) >= 0.05][:4]
    if terms and terms[0][0] < 0:
        terms = [(-c, n) for c, n in terms]
    text = ""
    for k, (c, n) in enumerate(terms):
        sign = "−" if c < 0 else ("+" if k else "")
        text += (f" {sign} " if k else sign) + f"{abs(c):.2f}·{n}"
    return text


def analyse(names: list[str], values: FloatArray, scales: FloatArray, starts: FloatArray,
            lower: FloatArray, upper: FloatArray, jacobian: FloatArray) -> Statistics:
    """Covariance, intervals and identifiability of the scaled Jacobian at the solution."""
    n = len(names)
    column_norms = np.linalg.norm(jacobian, axis=0)
    safe = np.where(column_norms > 0, column_norms, 1.0)
    normalised = jacobian / safe
    singular = np.linalg.svd(normalised, compute_uv=False) if n else np.zeros(0)
    _, s_full, vt = np.linalg.svd(jacobian, full_matrices=False)
    tiny = s_full.max(initial=0.0) * max(jacobian.shape) * np.finfo(float).eps
    inverse = np.where(s_full > tiny, 1.0 / np.where(s_full > tiny, s_full, 1.0), np.inf)
    with np.errstate(invalid="ignore"):
        covariance = (vt.T * inverse**2) @ vt
    variance = np.diag(covariance).copy()
    std_scaled = np.sqrt(np.where(np.isfinite(variance) & (variance >= 0), variance, np.inf))
    std_scaled[column_norms == 0] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        correlation = covariance / np.outer(std_scaled, std_scaled)
    correlation[~np.isfinite(correlation)] = np.nan
    np.fill_diagonal(correlation, 1.0)
    warnings: list[str] = []
    estimates = []
    for i, name in enumerate(names):
        value, std = float(values[i]), float(std_scaled[i] * scales[i])
        span = upper[i] - lower[i]
        edge = 1e-9 * (span if np.isfinite(span) else max(1.0, abs(value)))
        at_bound = ("lower" if value - lower[i] <= edge else
                    "upper" if upper[i] - value <= edge else None)
        if at_bound == "lower":
            ci = (float(lower[i]), value + Z95_ONE_SIDED * std)
        elif at_bound == "upper":
            ci = (value - Z95_ONE_SIDED * std, float(upper[i]))
        else:
            ci = (value - Z95 * std, value + Z95 * std)
        if at_bound:
            warnings.append(f"{name} is at its {at_bound} bound ({value:.6g}): its interval "
                            "is one-sided; widen the bound or fix the parameter")
        estimates.append(Estimate(name, value, std, ci, float(starts[i]), at_bound))
    for i in range(n):
        for j in range(i + 1, n):
            c = correlation[i, j]
            if np.isfinite(c) and abs(c) > CORRELATED:
                warnings.append(f"{names[i]} and {names[j]} are correlated {c:.3f} in these "
                                "data: fix one, or add an experiment that separates them")
    flats: list[dict[str, float]] = []
    if n:
        _, s_norm, vt_norm = np.linalg.svd(normalised, full_matrices=False)
        for k, s in enumerate(s_norm):
            if s < IDENTIFIABLE * s_norm[0]:
                vector = vt_norm[k] / safe          # in the scaled (relative) quantities
                vector = vector / np.linalg.norm(vector)
                flats.append({names[i]: float(vector[i]) for i in range(n)})
                worst = names[int(np.argmax(np.abs(vector)))]
                warnings.append(f"{worst} is not identifiable from these experiments "
                                f"(singular direction {_direction(names, vector)}, relative "
                                f"singular value {s / s_norm[0]:.1e})")
    in_flat = {n for f in flats for n, c in f.items() if abs(c) > 0.1}
    for e in estimates:
        if e.name not in in_flat and np.isfinite(e.std) and e.value != 0 \
                and e.std > abs(e.value):
            warnings.append(f"{e.name} is poorly determined: its standard error "
                            f"{e.std:.3g} exceeds its value")
    condition = float(singular[0] / singular[-1]) if n and singular[-1] > 0 else float("inf")
    return Statistics(estimates, correlation, condition, [float(s) for s in singular], flats,
                      warnings)
