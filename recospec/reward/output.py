"""What one evaluation of a compiled reward returns: the total, each term, each penalty."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

PENALTIES = ("residual", "smoothness", "action_delta", "sign_flip")


TERM_FIELDS = ("phi", "next_phi", "delta", "gate", "contribution")


@dataclass
class TermValue:
    """One term of one evaluation: potentials before/after, gate, and what it added."""

    phi: Any
    next_phi: Any
    delta: Any
    gate: Any
    contribution: Any


class RewardOutput:
    """One evaluation. ``stage`` is the tracked stage the step was scored in, ``next_stage``
    the one the recovery is in after it (names for a single state, indices into
    ``CompiledReward.stage_names`` for a batch; None when no stage is tracked);
    ``stage_reward`` is what the stage machine paid in the step: in M4 the ``pays`` of every
    stage completed, in the potential variant its stage part gamma * rank(u') - rank(u).

    The reward builds it packed (one list per field, no per-term objects): ``terms`` and
    ``penalties`` are dictionaries made on first use, and :meth:`as_info` reads the lists.
    """

    __slots__ = ("_fields", "_names", "_penalties", "_penalty_values", "_terms", "next_stage",
                 "potential", "stage", "stage_reward", "total")

    def __init__(self, total: Any, terms: dict[str, TermValue] | None = None,
                 penalties: dict[str, Any] | None = None, stage: Any = None,
                 next_stage: Any = None, stage_reward: Any = 0.0, potential: Any = None):
        self.total = total
        self.stage = stage
        self.next_stage = next_stage
        self.stage_reward = stage_reward
        self.potential = potential  # potential variant: (Phi(s, u), Phi(s', u')), else None
        self._terms = dict(terms or {})
        self._names = tuple(self._terms)
        self._fields = None
        self._penalties = dict(penalties or {})
        self._penalty_values = None

    @classmethod
    def packed(cls, total, names: tuple[str, ...], phis, next_phis, gates, contributions,
               penalty_values, stage, next_stage, stage_reward, potential) -> RewardOutput:
        """An output from per-term lists (in ``names`` order) and the penalties in
        :data:`PENALTIES` order (None: no action, no penalties)."""
        out = cls.__new__(cls)
        out.total, out.stage, out.next_stage = total, stage, next_stage
        out.stage_reward, out.potential = stage_reward, potential
        out._names = names
        out._fields = (phis, next_phis, gates, contributions)
        out._terms = None
        out._penalty_values = () if penalty_values is None else penalty_values
        out._penalties = None
        return out

    def map_arrays(self, fn) -> RewardOutput:
        """The same evaluation with every per-row value passed through ``fn`` (the reward gives
        CPU tensors back this way when numpy computed them, reward/compiled.py)."""
        phis, nphis, gates, contributions = self._fields if self._fields is not None else (
            [getattr(t, k) for t in self._terms.values()]
            for k in ("phi", "next_phi", "gate", "contribution"))
        values = self._penalty_values
        if values is None:
            values = tuple(self._penalties.values())
        potential = self.potential
        return RewardOutput.packed(
            fn(self.total), self._names, [fn(x) for x in phis], [fn(x) for x in nphis],
            [fn(x) for x in gates], [fn(x) for x in contributions], tuple(fn(x) for x in values),
            fn(self.stage), fn(self.next_stage), fn(self.stage_reward),
            None if potential is None else tuple(fn(x) for x in potential))

    @property
    def terms(self) -> dict[str, TermValue]:
        if self._terms is None:
            phis, nphis, gates, contributions = self._fields
            self._terms = {n: TermValue(p, q, q - p, g, c)
                           for n, p, q, g, c in zip(self._names, phis, nphis, gates, contributions)}
        return self._terms

    @property
    def penalties(self) -> dict[str, Any]:
        if self._penalties is None:
            self._penalties = dict(zip(PENALTIES, self._penalty_values))
        return self._penalties

    def as_info(self, prefix: str = "reco") -> dict[str, Any]:
        """Flat keys for a Gymnasium ``info`` dict (and TensorBoard): ``<prefix>/total``, per
        term ``<prefix>/term/<k>/delta``, ``gate`` and ``contribution``, ``<prefix>/penalty/<name>``
        and, when a stage is tracked, ``<prefix>/stage`` and ``<prefix>/stage_reward``.

        Cheap enough for every step: the dictionary is built by a function made once per prefix
        and set of terms and penalties (one dictionary display with constant keys)."""
        staged = self.next_stage is not None
        if self._fields is None:
            terms = self._terms
            fields = ([t.phi for t in terms.values()], [t.next_phi for t in terms.values()],
                      [t.gate for t in terms.values()], [t.contribution for t in terms.values()])
            penalties, names = tuple(self._penalties.values()), tuple(self._penalties)
        else:
            fields, penalties = self._fields, self._penalty_values
            names = PENALTIES[: len(penalties)]
        build = _info_builder(prefix, self._names, names, staged)
        return build(self.total, *fields, penalties, self.next_stage, self.stage_reward)

    def to_json(self) -> dict:
        def plain(x):
            return x.tolist() if hasattr(x, "tolist") else x

        return {
            "total": plain(self.total),
            "terms": {
                n: {k: plain(getattr(t, k)) for k in TERM_FIELDS} for n, t in self.terms.items()
            },
            "penalties": {k: plain(v) for k, v in self.penalties.items()},
            "stage": plain(self.stage),
            "next_stage": plain(self.next_stage),
            "stage_reward": plain(self.stage_reward),
        }

    def __repr__(self) -> str:
        return (f"RewardOutput(total={self.total!r}, terms={self.terms!r}, "
                f"penalties={self.penalties!r}, stage={self.stage!r}, "
                f"next_stage={self.next_stage!r}, stage_reward={self.stage_reward!r})")


@functools.lru_cache(maxsize=256)
def _info_builder(prefix: str, terms: tuple[str, ...], penalties: tuple[str, ...],
                  staged: bool):
    """``build(total, phis, next_phis, gates, contributions, penalties, stage, stage_reward)``
    returning the info dictionary; its keys are literals of the generated function."""
    n, k = len(terms), len(penalties)
    # the keys are passed in as globals K0, K1, ... so no text from a spec enters the source
    pairs = [(f"{prefix}/total", "total")]
    for i, name in enumerate(terms):
        pairs += [(f"{prefix}/term/{name}/delta", f"q{i} - p{i}"),
                  (f"{prefix}/term/{name}/gate", f"g{i}"),
                  (f"{prefix}/term/{name}/contribution", f"c{i}")]
    pairs += [(f"{prefix}/penalty/{name}", f"e{i}") for i, name in enumerate(penalties)]
    if staged:
        pairs += [(f"{prefix}/stage", "stage"), (f"{prefix}/stage_reward", "stage_reward")]
    items = [f"K{j}: {expr}" for j, (_, expr) in enumerate(pairs)]

    def unpack(letter: str, count: int, source: str) -> str:
        names = "".join(f"{letter}{i}, " for i in range(count))
        return f"    {names}= {source}\n" if count else ""

    source = ("def build(total, phis, next_phis, gates, contributions, penalties, stage, "
              "stage_reward):\n"
              + unpack("p", n, "phis") + unpack("q", n, "next_phis") + unpack("g", n, "gates")
              + unpack("c", n, "contributions") + unpack("e", k, "penalties")
              + "    return {" + ", ".join(items) + "}\n")
    namespace: dict = {f"K{j}": key for j, (key, _) in enumerate(pairs)}
    exec(compile(source, "<recospec info>", "exec"), namespace)  # noqa: S102 - our own code
    return namespace["build"]
