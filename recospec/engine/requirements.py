"""What a bound expression reads from a state: the keys an adapter must fill, and nothing else."""

from __future__ import annotations

from dataclasses import dataclass

# A state key: ("pos", e) | ("angle", e) | ("grasp", g, o) | ("contact", a, b), a < b
Key = tuple


@dataclass(frozen=True)
class Requirements:
    """Exactly what a bound expression reads from a state; adapters compute nothing else."""

    keys: frozenset[Key] = frozenset()

    def __or__(self, other: Requirements) -> Requirements:
        return Requirements(self.keys | other.keys)

    def _select(self, channel: str) -> tuple:
        items = sorted(k[1:] for k in self.keys if k[0] == channel)
        return tuple(i[0] if len(i) == 1 else i for i in items)

    @property
    def pos(self) -> tuple[str, ...]:
        return self._select("pos")

    @property
    def angle(self) -> tuple[str, ...]:
        return self._select("angle")

    @property
    def grasp(self) -> tuple[tuple[str, str], ...]:
        return self._select("grasp")

    @property
    def contact(self) -> tuple[tuple[str, str], ...]:
        return self._select("contact")

    @property
    def entities(self) -> tuple[str, ...]:
        return tuple(sorted({e for k in self.keys for e in k[1:]}))

    def to_json(self) -> dict:
        return {
            "pos": list(self.pos),
            "angle": list(self.angle),
            "grasp": [list(p) for p in self.grasp],
            "contact": [list(p) for p in self.contact],
        }


NO_REQUIREMENTS = Requirements()
