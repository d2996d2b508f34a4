"""Write ``tests/golden/runs.jsonl`` from the current code (see :mod:`tests.golden.cases`)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from swarmforage import SimConfig, simulate

from .cases import CASES

OUT = Path(__file__).with_name("runs.jsonl")


def golden_line(name: str, profile: str, sections: dict, seed: int, *, check_plugins: bool = False) -> str:
    """The case name and the full result JSON, version neutralised (``check_plugins``: run with
    the engine's output checks compiled in, see :func:`swarmforage.simulate`)."""
    result = simulate(SimConfig.from_profile(profile, **sections), seed, check_plugins=check_plugins)
    d = json.loads(result.to_json())
    d["version"] = "golden"
    return json.dumps({"case": name, "result": d}, sort_keys=True, separators=(",", ":"))


def main() -> None:
    lines = []
    for k, case in enumerate(CASES):
        lines.append(golden_line(*case))
        print(f"{k + 1}/{len(CASES)} {case[0]}", file=sys.stderr)
    OUT.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
