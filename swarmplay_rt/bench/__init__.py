"""The sections of `swarmplay bench`: each module has `TITLE`, `run(quick) -> Figures` and
`markdown(result) -> str` (commands/bench.py finds them)."""

from __future__ import annotations

from typing import Any

# A section's figures: one JSON object (printed by `bench --json`, read back by `markdown`). Its
# values are numbers, strings and nested objects and lists whose shape differs per section and is
# fixed by BENCHMARKS.md, so a value is typed Any where it is read back by key.
Figures = dict[str, Any]
