"""Write a generated document, or check that the committed one is current (--check)."""

import sys
from pathlib import Path


def write_or_check(output: Path, text: str, *, check: bool, root: Path, command: str) -> int:
    """With ``check``: 0 if ``output`` holds ``text``, else 1 with a line naming ``command``.
    Without: write ``text`` to ``output``. Returns the exit code."""
    if check:
        current = output.read_text() if output.is_file() else ""
        if current != text:
            print(f"{output} is stale: run {command}", file=sys.stderr)
            return 1
        return 0
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(text)
    print(f"wrote {output.relative_to(root)}")
    return 0
