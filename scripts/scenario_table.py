"""Write the table of every scenario field into docs/guide/scenario-file.md (between
its markers): ``python scripts/scenario_table.py [PAGE]``, after a field is added or
its unit, bounds or doc changed (tests/test_scenario_file.py says when)."""

from __future__ import annotations

import sys
from pathlib import Path

from gripwalk.scenario import Scenario
from gripwalk.scenario_file import with_table

PAGE = Path(__file__).resolve().parent.parent / "docs" / "guide" / "scenario-file.md"


def main(argv: list[str]) -> int:
    page = Path(argv[0]) if argv else PAGE
    page.write_text(with_table(page.read_text(), Scenario))
    print(f"wrote the table of {len(Scenario.__dataclass_fields__)} fields into {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
