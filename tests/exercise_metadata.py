"""Development helper: tag COPIES of chapters with the exercise-cell metadata of BOOK_CONVENTIONS.

The committed chapters gain ``"boolrl": {"exercise": "N.k", "role": ...}`` on their own
branch; until then ``python tests/exercise_metadata.py OUT`` writes tagged copies of
book/*.ipynb into OUT, recognising today's pattern: an ``answer_N_k = ...`` cell, then a cell
calling ``ex.check_*(… answer_N_k …)``, then a solution cell with a ``# Solution N.k`` line.
It never writes into book/.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

BOOK = Path(__file__).resolve().parents[1] / "book"
ANSWER = re.compile(r"^answer_(\d+)_(\d+)\w* = \.\.\.", re.M)
SOLUTION = re.compile(r"^# Solution (\d+)\.(\d+)\b", re.M)


def tag(nb: dict) -> int:
    """Add the metadata in place; return the number of exercises tagged."""
    cells = nb["cells"]
    count = 0
    for i, cell in enumerate(cells):
        source = "".join(cell["source"])
        if cell["cell_type"] != "code" or not (m := ANSWER.search(source)):
            continue
        number = f"{m[1]}.{m[2]}"
        check = next(j for j in range(i + 1, len(cells)) if "ex.check_" in "".join(cells[j]["source"]))
        solution = next(j for j in range(check + 1, len(cells))
                        if (s := SOLUTION.search("".join(cells[j]["source"]))) and f"{s[1]}.{s[2]}" == number)
        for j, role in ((i, "answer"), (check, "check"), (solution, "solution")):
            cells[j].setdefault("metadata", {})["boolrl"] = {"exercise": number, "role": role}
        count += 1
    return count


def tag_copies(out: Path, book: Path = BOOK) -> list[Path]:
    """Write tagged copies of every notebook of ``book`` into ``out``; return their paths."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for path in sorted(book.glob("*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8"))
        tag(nb)
        target = out / path.name
        target.write_text(json.dumps(nb, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        written.append(target)
    return written


if __name__ == "__main__":
    for p in tag_copies(Path(sys.argv[1])):
        print(p)
