"""Helpers of the imported-structure tests: the example OpenSeesPy script of the paper's
bridge at a reduced size, and the case keys that import it."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "paper_bridge_opensees.py"


def paper_script(folder: Path, n_spans: int, **consts: float) -> Path:
    """The example script with ``N_SPANS`` (and other module constants) set, in ``folder``."""
    text = EXAMPLE.read_text(encoding="utf-8")
    for name, value in {"N_SPANS": n_spans, **consts}.items():
        text, n = re.subn(rf"^{name} = .*$", f"{name} = {value!r}", text, flags=re.M)
        assert n == 1, name
    path = folder / f"paper_bridge_{n_spans}.py"
    path.write_text(text, encoding="utf-8")
    return path


def paper_import_keys(
    script: Path, n_spans: int, elements: int = 20, pier_elements: int = 4
) -> dict[str, Any]:
    """The ``bridge.model`` and ``bridge.imported`` overrides for the example script."""
    deck = [1000 * (s + 1) + i for s in range(n_spans) for i in range(elements + 1)]
    ground = [1, *(100000 + 100 * j for j in range(1, n_spans)), 2]
    return {
        "bridge.model": "opensees",
        "bridge.imported": {
            "script": str(script),
            "deck_nodes": deck,
            "ground_nodes": ground,
            "pier_top_nodes": [100000 + 100 * j + pier_elements for j in range(1, n_spans)],
        },
    }
