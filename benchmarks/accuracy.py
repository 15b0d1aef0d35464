"""Arrival accuracy: the paper's method vs ours, on the same scenarios and seeds (see vinum_bt/bench/accuracy.py).

    .venv/bin/python benchmarks/accuracy.py --seeds 5 --out runs/accuracy
    .venv/bin/python benchmarks/accuracy.py --quick

The same as ``vinum bench accuracy``; prints the Markdown table and writes
accuracy.md, accuracy.json and accuracy.png.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from vinum_bt.cli import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main(["bench", "accuracy", *sys.argv[1:]]))
