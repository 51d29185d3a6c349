"""Every benchmark section runs in quick mode and renders its Markdown (figures are not asserted)."""

from __future__ import annotations

import pytest

from swarmplay_rt.commands.bench import sections

QUICK_SECTIONS = sorted(sections())


@pytest.mark.parametrize("name", QUICK_SECTIONS)
def test_section_runs_quick_and_renders(name: str) -> None:
    module = sections()[name]
    result = module.run(quick=True)
    assert isinstance(result, dict) and result
    text = module.markdown(result)
    assert "|" in text  # a table
