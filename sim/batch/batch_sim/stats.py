"""Statistics of a study, with scipy and lifelines doing the arithmetic.

- Table 3 (min, max, mean, sd, CV, 95 % interval, skew eq. 6-1) over the runs that completed;
- time to complete as survival data: a run that hits the time limit is a censored observation
  (it would have completed later, or never), never dropped: completion rate, Kaplan-Meier median
  with its interval, and the restricted mean (the mean of min(T, limit));
- fits of time against agents: power law and cubic through the completed runs' means (they say
  so), and accelerated-failure-time regressions (Weibull, log-normal) on log N over every run,
  censored ones included;
- `compare`: two samples, Welch interval and permutation test.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats as ss


def _finite(values) -> np.ndarray:
    return np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)


@dataclass
class Summary:
    n: int
    min: float
    max: float
    mean: float
    sd: float
    cv: float            # sd / mean
    ci95: float          # half-width of the 95 % Student interval of the mean
    skew: float          # eq. 6-1, the adjusted Fisher-Pearson coefficient (n >= 3; nan otherwise)
    rejected: list[int]  # indices of runs more than 50 % away from the mean


def summarise(values: list[float]) -> Summary:
    """Table 3 over the finite values (None, as for runs that did not complete, is left out:
    report the censored count beside it, and `survival` for the honest picture)."""
    x = _finite(values)
    n = len(x)
    if n == 0:
        nan = float("nan")
        return Summary(0, nan, nan, nan, nan, nan, nan, nan, [])
    mean = float(np.mean(x))
    sd = float(np.std(x, ddof=1)) if n > 1 else 0.0
    ci = float(ss.t.ppf(0.975, n - 1) * sd / math.sqrt(n)) if n > 1 else float("nan")
    skew = float(ss.skew(x, bias=False)) if n >= 3 and sd > 0 else float("nan")
    rejected = [i for i, v in enumerate(values) if v is not None and mean and abs(v - mean) > 0.5 * abs(mean)]
    return Summary(n, float(x.min()), float(x.max()), mean, sd, sd / mean if mean else float("nan"),
                   ci, skew, rejected)


@dataclass
class Survival:
    """Time to complete with censoring. Times in mission s; None where a quantity is not reached
    (a median when fewer than half the runs completed, an interval end beyond the data)."""
    runs: int
    completed: int
    censored: int
    completion_rate: float
    completion_ci95: tuple[float, float]     # Wilson score interval
    km_median: float | None
    km_median_ci95: tuple[float | None, float | None]
    limit: float                             # restriction time: the study's time limit
    rmst: float                              # restricted mean time to complete, E[min(T, limit)]
    rmst_ci95: float                         # half-width


def _or_none(v) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


def survival(times: list[float], completed: list[bool], limit: float) -> Survival:
    """times: per run, the time to complete, or for a run that did not complete the mission time
    it was stopped at (the limit). Under censoring at the limit only (a batch study's case)
    the restricted mean is the mean of min(T, limit), and its interval the Student one."""
    from lifelines import KaplanMeierFitter
    from lifelines.utils import median_survival_times

    t = np.asarray(times, dtype=float)
    e = np.asarray(completed, dtype=bool)
    if len(t) == 0 or len(t) != len(e) or not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError("survival needs one finite time >= 0 and one completed flag per run")
    if np.any(t[~e] < limit - 1e-9) or np.any(t > limit + 1e-9):
        raise ValueError("every censored run must be stopped at the time limit, and no run after it")
    n, k = len(t), int(e.sum())
    with warnings.catch_warnings():    # quad's IntegrationWarning on a step function: harmless here
        warnings.simplefilter("ignore")
        kmf = KaplanMeierFitter().fit(t, event_observed=e, alpha=0.05)
        lo_hi = median_survival_times(kmf.confidence_interval_).iloc[0]
    # Censored only at the limit (checked above), the Kaplan-Meier curve is the empirical one: the
    # restricted mean and the variance of min(T, limit) are the sample's own, what lifelines'
    # restricted_mean_survival_time integrates numerically (with quad, ~10 s a call on a busy machine).
    rmst, var = float(t.mean()), float(t.var())
    # var is the variance of min(T, limit) itself; the mean of n runs has var / (n - 1)
    # with the unbiased estimate, and a Student quantile on n - 1 degrees of freedom.
    half = float(ss.t.ppf(0.975, n - 1) * math.sqrt(max(float(var), 0.0) / (n - 1))) if n > 1 else float("nan")
    ci = ss.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    return Survival(n, k, n - k, k / n, (float(ci.low), float(ci.high)), _or_none(kmf.median_survival_time_),
                    (_or_none(lo_hi.iloc[0]), _or_none(lo_hi.iloc[1])), float(limit), float(rmst), half)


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
    """y = a x^b by least squares in log-log space (x, y > 0). Through means of completed runs,
    it ignores the censored ones: `fit_aft` uses them."""
    r = ss.linregress(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)))
    f = Fit("power", [float(math.exp(r.intercept)), float(r.slope)], 0.0)
    f.r2 = _r2(y, f(x))
    return f


def fit_cubic(x, y) -> Fit:
    deg = min(3, len(set(x)) - 1)
    c = np.polyfit(np.asarray(x, float), np.asarray(y, float), deg)
    f = Fit("cubic", [float(v) for v in c], 0.0)
    f.r2 = _r2(y, f(x))
    return f


@dataclass
class AftFit:
    """log T = log a + b log N + sigma W, fitted by maximum likelihood over every run (censored
    runs contribute "T > limit"). The median time is then a * N^b times a constant, so
    `median(N)` is a power law in N."""
    kind: str                      # "weibull" or "lognormal"
    n: int
    censored: int
    a: float                       # median time at N = 1, mission s
    b: float                       # exponent of N
    b_ci95: tuple[float, float]
    aic: float

    def median(self, x):
        return self.a * np.asarray(x, dtype=float) ** self.b

    def describe(self) -> str:
        return (f"median t = {self.a:.4g} * N^{self.b:.3f} (exponent 95 % CI {self.b_ci95[0]:.3f} to "
                f"{self.b_ci95[1]:.3f}; {self.kind} AFT on {self.n} runs, {self.censored} censored; AIC {self.aic:.1f})")


def fit_aft(robots, times, completed, kind: str = "weibull") -> AftFit:
    """robots, times, completed: one entry per run (times as for `survival`). Needs two robot
    counts and two completed runs; raises ValueError when the fit is impossible or diverges."""
    import pandas as pd
    from lifelines import LogNormalAFTFitter, WeibullAFTFitter
    from lifelines.exceptions import ConvergenceError

    n_ = np.asarray(robots, dtype=float)
    e = np.asarray(completed, dtype=bool)
    if len(set(n_[e].tolist())) < 2:
        # With completions at one robot count only the exponent is not determined (the
        # likelihood keeps rising as b runs off to infinity).
        raise ValueError("an AFT fit needs completed runs at two robot counts or more")
    fitter, scale = {"weibull": (WeibullAFTFitter, "lambda_"), "lognormal": (LogNormalAFTFitter, "mu_")}[kind]
    df = pd.DataFrame({"T": np.asarray(times, dtype=float), "E": e, "logN": np.log(n_)})
    try:
        with warnings.catch_warnings():     # lifelines warns of a poor fit; checked below
            warnings.simplefilter("ignore")
            f = fitter().fit(df, duration_col="T", event_col="E")
            b = float(f.params_[(scale, "logN")])
            lo, hi = (float(v) for v in f.confidence_intervals_.loc[(scale, "logN")])
            a = float(f.predict_median(pd.DataFrame({"logN": [0.0]})).iloc[0])
    except (ConvergenceError, ValueError, np.linalg.LinAlgError) as err:
        raise ValueError(f"{kind} AFT fit did not converge: {err}") from None
    if not all(math.isfinite(v) for v in (a, b, lo, hi)):
        raise ValueError(f"{kind} AFT fit did not converge (non-finite estimate or interval)")
    if hi - lo > 10.0:
        raise ValueError(f"{kind} AFT fit: the data do not determine the exponent (95 % CI {lo:.3g} to {hi:.3g})")
    return AftFit(kind, len(df), int((~e).sum()), a, b, (lo, hi), float(f.AIC_))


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
    xa, xb = _finite(a), _finite(b)
    na, nb = len(xa), len(xb)
    if na < 2 or nb < 2:
        raise ValueError(f"compare needs two values on each side, got {na} and {nb}")
    diff = float(xb.mean() - xa.mean())
    if xa.var() + xb.var() > 0:
        ci = ss.ttest_ind(xb, xa, equal_var=False).confidence_interval(0.95)
        half = float(ci.high - ci.low) / 2
    else:
        half = 0.0
    exact = math.comb(na + nb, na) <= max_exact
    # |difference of means| with alternative "greater": the share of splits at least as extreme
    # in either direction (scipy's own two-sided rule doubles one tail instead).
    res = ss.permutation_test(
        (xa, xb), lambda x, y, axis: np.abs(np.mean(y, axis=axis) - np.mean(x, axis=axis)),
        permutation_type="independent", alternative="greater", vectorized=True,
        n_resamples=np.inf if exact else min(draws, math.comb(na + nb, na) - 1),
        rng=np.random.default_rng(seed))
    return Comparison(na, nb, float(xa.mean()), float(xb.mean()), diff, half, float(res.pvalue), exact)
