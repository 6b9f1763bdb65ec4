"""Per-configuration statistics as the thesis reports them (Table 3, eq. 6-1) and the curve fits
of time to complete versus number of agents (power law and cubic)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Two-sided 95 % Student t quantiles for n-1 degrees of freedom (n = 2..31); normal beyond.
_T95 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042]


@dataclass
class Summary:
    n: int
    min: float
    max: float
    mean: float
    sd: float
    cv: float            # sd / mean
    ci95: float          # half-width of the 95 % confidence interval of the mean
    skew: float          # eq. 6-1 (needs n >= 3; nan otherwise)
    rejected: list[int]  # indices of runs more than 50 % away from the mean


def summarise(values: list[float]) -> Summary:
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = len(x)
    if n == 0:
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, nan, nan, nan, [])
    mean = float(x.mean())
    sd = float(x.std(ddof=1)) if n > 1 else 0.0
    t = _T95[n - 2] if 2 <= n <= 31 else 1.960
    ci = t * sd / math.sqrt(n) if n > 1 else float("nan")
    if n >= 3 and sd > 0:
        skew = n / ((n - 1) * (n - 2)) * float((((x - mean) / sd) ** 3).sum())
    else:
        skew = float("nan")
    rejected = [i for i, v in enumerate(values) if v is not None and mean and abs(v - mean) > 0.5 * abs(mean)]
    return Summary(n, float(x.min()), float(x.max()), mean, sd, sd / mean if mean else float("nan"),
                   ci, skew, rejected)


@dataclass
class Fit:
    kind: str
    coeffs: list[float]
    r2: float

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        if self.kind == "power":
            return self.coeffs[0] * x ** self.coeffs[1]
        return np.polyval(self.coeffs, x)

    def describe(self) -> str:
        if self.kind == "power":
            return f"t = {self.coeffs[0]:.4g} * N^{self.coeffs[1]:.3f} (R^2 {self.r2:.3f})"
        terms = " + ".join(f"{c:.4g} N^{len(self.coeffs) - 1 - i}" for i, c in enumerate(self.coeffs))
        return f"t = {terms} (R^2 {self.r2:.3f})"


def _r2(y, yhat) -> float:
    y = np.asarray(y, dtype=float)
    ss_res = float(((y - yhat) ** 2).sum())
    ss_tot = float(((y - y.mean()) ** 2).sum())
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def fit_power(x, y) -> Fit:
    """y = a x^b by least squares in log-log space (x, y > 0)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    b, la = np.polyfit(lx, ly, 1)
    f = Fit("power", [float(math.exp(la)), float(b)], 0.0)
    f.r2 = _r2(y, f(x))
    return f


def fit_cubic(x, y) -> Fit:
    deg = min(3, len(set(x)) - 1)
    c = np.polyfit(np.asarray(x, float), np.asarray(y, float), deg)
    f = Fit("cubic", [float(v) for v in c], 0.0)
    f.r2 = _r2(y, f(x))
    return f
