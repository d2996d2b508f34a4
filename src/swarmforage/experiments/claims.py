"""The study's claims, checked against measured tables.

Each experiment lists ``claims``: functions ``claim(table) -> Claim`` stating one of the
study's findings in words and whether the measured table supports it (``held``), with the
numbers that decided it. ``held`` is ``None`` when the table lacks the data (e.g. an
algorithm was not run).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

__all__ = ["Claim", "per_world_values"]


@dataclass(frozen=True)
class Claim:
    statement: str
    held: bool | None
    measured: str

    @classmethod
    def unmeasured(cls, statement: str, why: str = "not measured (no runs for it in the store)") -> "Claim":
        return cls(statement, None, why)

    @property
    def verdict(self) -> str:
        return {True: "held", False: "not held", None: "not measured"}[self.held]


def per_world_values(table: Any, part: str, algorithm: str, column: str, **match: Any) -> dict[str, float]:
    """``{world: row[column]}`` of ``algorithm``'s rows (finite values only; extra label filters in ``match``)."""
    out = {}
    for row in table.part(part).rows:
        if row.get("algorithm") != algorithm or any(row.get(k) != v for k, v in match.items()):
            continue
        v = row.get(column)
        if isinstance(v, (int, float)) and math.isfinite(v):
            out[row["world"]] = float(v)
    return out
