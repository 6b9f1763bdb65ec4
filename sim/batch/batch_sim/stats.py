"""Per-configuration statistics as the thesis reports them (Table 3, eq. 6-1) and the curve fits
of time to complete versus number of agents (power law and cubic)."""
from __future__ import annotations

import itertools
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


@dataclass
class Comparison:
    """Two samples of one quantity (e.g. time to complete by the full stack and by the batch
    simulator): difference of means b - a with its 95 % Welch interval, and a two-sided
    permutation test of the difference of means (exact when the label splits are few)."""
    n_a: int
    n_b: int
    mean_a: float
    mean_b: float
    diff: float          # mean_b - mean_a
    diff_ci95: float     # half-width, Welch-Satterthwaite degrees of freedom
    p_value: float       # share of label permutations with |difference| >= the observed one
    exact: bool          # every permutation enumerated (else a seeded Monte Carlo draw)


def compare(a: list[float], b: list[float], max_exact: int = 20000, draws: int = 20000,
            seed: int = 0) -> Comparison:
    """a, b: finite values, at least two each (None and non-finite are dropped)."""
    xa = np.asarray([v for v in a if v is not None and math.isfinite(v)], dtype=float)
    xb = np.asarray([v for v in b if v is not None and math.isfinite(v)], dtype=float)
    na, nb = len(xa), len(xb)
    if na < 2 or nb < 2:
        raise ValueError(f"compare needs two values on each side, got {na} and {nb}")
    diff = float(xb.mean() - xa.mean())
    va, vb = float(xa.var(ddof=1)) / na, float(xb.var(ddof=1)) / nb
    if va + vb > 0:
        df = (va + vb) ** 2 / (va ** 2 / (na - 1) + vb ** 2 / (nb - 1))
        d = max(1, int(df))  # rounded down: the wider interval
        ci = (_T95[d - 1] if d <= len(_T95) else 1.960) * math.sqrt(va + vb)
    else:
        ci = 0.0
    pooled = np.concatenate([xa, xb])
    total = float(pooled.sum())
    observed = abs(diff) - 1e-9 * max(1.0, abs(diff))  # ties count as "as extreme"

    def extreme(idx) -> bool:
        sa = float(pooled[list(idx)].sum())
        return abs((total - sa) / nb - sa / na) >= observed

    exact = math.comb(na + nb, na) <= max_exact
    if exact:
        hits = sum(extreme(idx) for idx in itertools.combinations(range(na + nb), na))
        p = hits / math.comb(na + nb, na)
    else:
        rng = np.random.default_rng(seed)
        hits = sum(extreme(rng.permutation(na + nb)[:na]) for _ in range(draws))
        p = (hits + 1) / (draws + 1)
    return Comparison(na, nb, float(xa.mean()), float(xb.mean()), diff, ci, p, exact)
