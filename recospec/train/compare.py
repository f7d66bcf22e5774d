"""Does one reward learn at least as fast as another? Paired seeds, a fixed budget, a test.

Two variants trained on the same seeds (the same scene draws and network initialisations) are
compared on *training* success at a fixed budget: for each seed, the mean of the
``episode/success`` points logged in the window ``(budget - window, budget]`` env steps. One
point is logged at the end of each rollout (at its env-step count) in which some episode
ended, and it is the success rate of the episodes that ended in that rollout; so the figure is
a mean of per-rollout rates, and the window is exact in episodes only when the budget is a
multiple of the rollout size (2 x 512 steps for the ``cpu`` preset; 122,880 is, 300,000 is not:
there the points in the window cover episodes that ended in (282,624, 299,008]). An entry
trained to fewer steps than the budget is left out and named (``short``). The paired differences (B - A per seed) are summarized by their mean, a
paired t statistic with its two-sided p-value (Student's t, n - 1 degrees of freedom), and an
exact one-sided sign-flip permutation p-value for "B is worse than A" (every assignment of the
signs of the differences, equally likely under the null; with n seeds the smallest possible p
is 2^-n). Nothing here is tuned: the budget and window are chosen before the runs are read.
"""

from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import dataclass

from recospec.errors import UsageError
from recospec.train.curves import read_scalars
from recospec.train.library import PolicyLibrary


@dataclass(frozen=True)
class Comparison:
    task: str
    failure: str
    a: str
    b: str
    budget: int
    window: int
    seeds: tuple[int, ...]
    success_a: tuple[float, ...]
    success_b: tuple[float, ...]
    short: tuple[str, ...] = ()  # entries trained to fewer steps than the budget, left out

    @property
    def differences(self) -> tuple[float, ...]:
        return tuple(y - x for x, y in zip(self.success_a, self.success_b))

    @property
    def mean_difference(self) -> float:
        return statistics.fmean(self.differences)

    def t_test(self) -> tuple[float, float]:
        """(t, two-sided p) of the paired differences; (nan, nan) below two seeds."""
        d = self.differences
        if len(d) < 2:
            return math.nan, math.nan
        sd = statistics.stdev(d)
        if sd == 0:
            return (0.0, 1.0) if self.mean_difference == 0 else (math.copysign(math.inf,
                                                                    self.mean_difference), 0.0)
        t = self.mean_difference / (sd / math.sqrt(len(d)))
        return t, 2 * student_t_sf(abs(t), len(d) - 1)

    def permutation_p(self) -> float:
        """Exact one-sided p for 'b worse than a': the share of sign flips with a mean as low."""
        d = self.differences
        observed = sum(d)
        flips = [sum(s * x for s, x in zip(signs, d))
                 for signs in itertools.product((1, -1), repeat=len(d))]
        return sum(1 for f in flips if f <= observed + 1e-12) / len(flips)

    def to_json(self) -> dict:
        t, p = self.t_test()
        return {"task": self.task, "failure": self.failure, "a": self.a, "b": self.b,
                "budget": self.budget, "window": self.window, "seeds": list(self.seeds),
                "success_a": list(self.success_a), "success_b": list(self.success_b),
                "mean_difference": self.mean_difference, "t": _finite(t), "p_two_sided": _finite(p),
                "p_permutation_b_worse": self.permutation_p(), "short": list(self.short)}


def compare(library: PolicyLibrary, task: str, failure: str, a: str, b: str, *, budget: int,
            window: int) -> Comparison:
    """Training success of variants ``a`` and ``b`` at ``budget`` on their common seeds."""
    if budget <= 0 or window <= 0 or window > budget:
        raise UsageError(f"expected 0 < --window <= --budget, found {window} and {budget}")
    found: dict[str, dict[int, float]] = {a: {}, b: {}}
    short: list[str] = []
    for entry in library.entries():
        key = entry.key
        if key.task != task or key.failure != failure or key.variant not in found:
            continue
        if entry.steps < budget:
            short.append(f"{key.label()} ({entry.steps} steps)")
            continue
        points = read_scalars(entry, ("episode/success",))["episode/success"]
        inside = [v for s, v in points if budget - window < s <= budget and math.isfinite(v)]
        if inside:
            found[key.variant][key.seed] = statistics.fmean(inside)
    seeds = tuple(sorted(set(found[a]) & set(found[b])))
    if not seeds:
        raise UsageError(f"expected entries of {task}/{failure} for both {a} and {b} on a common "
                         f"seed with training logs up to {budget} steps, found none"
                         + (f" (trained short of it: {', '.join(short)})" if short else ""))
    return Comparison(task, failure, a, b, budget, window, seeds,
                      tuple(found[a][s] for s in seeds), tuple(found[b][s] for s in seeds),
                      tuple(short))


def student_t_sf(t: float, df: int) -> float:
    """P(T > t) for Student's t with ``df`` degrees of freedom (t >= 0), from the regularized
    incomplete beta function: P(T > t) = I_x(df/2, 1/2) / 2 with x = df / (df + t^2)."""
    x = df / (df + t * t)
    return 0.5 * _betainc(df / 2.0, 0.5, x)


def _betainc(a: float, b: float, x: float) -> float:
    """Regularized incomplete beta I_x(a, b) (Numerical Recipes' continued fraction)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    front = math.exp(math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
                     + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def _betacf(a: float, b: float, x: float) -> float:
    tiny = 1e-300
    c, d = 1.0, 1.0 - (a + b) * x / (a + 1.0)
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 300):
        m2 = 2 * m
        for num in (m * (b - m) * x / ((a + m2 - 1) * (a + m2)),
                    -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1))):
            d = 1.0 + num * d
            d = 1.0 / (d if abs(d) > tiny else tiny)
            c = 1.0 + num / c
            c = c if abs(c) > tiny else tiny
            h *= d * c
        if abs(d * c - 1.0) < 1e-15:
            break
    return h


def _finite(x: float):
    return x if math.isfinite(x) else None
