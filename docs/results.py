"""Make the results tables of README.md and docs/results.md anew from the committed outputs of
``fricjam fit --json`` in docs/results/ (``fricjam.viz.tables``):

    fricjam fit quick --json > docs/results/quick.json     # after a study run
    python docs/results.py
"""

from pathlib import Path

from fricjam.viz.tables import fill

ROOT = Path(__file__).resolve().parent.parent
for doc in (ROOT / "README.md", ROOT / "docs" / "results.md"):
    text = doc.read_text()
    new = fill(text, ROOT / "docs" / "results")
    if new != text:
        doc.write_text(new)
        print(f"updated {doc.relative_to(ROOT)}")
