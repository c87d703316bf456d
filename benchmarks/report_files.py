"""Writing a benchmark's results: the Markdown printed, then ``NAME.json`` and ``NAME.md`` in the output directory."""
from __future__ import annotations

import json
from pathlib import Path

from torso_planner.files import write_text_atomic


def publish(out_dir, name: str, result: dict, markdown: str) -> tuple[Path, Path]:
    """Print ``markdown`` and write ``out_dir/name.json`` and ``out_dir/name.md`` atomically."""
    print(markdown)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    j = write_text_atomic(out / f"{name}.json", json.dumps(result, indent=2, default=str) + "\n")
    m = write_text_atomic(out / f"{name}.md", markdown + "\n")
    return j, m
