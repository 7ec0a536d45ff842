"""The documents hold what the code makes: the README's Python example runs, and its results
tables and those of docs/results.md are the ones made from the committed fit outputs."""

import re
import runpy
from pathlib import Path

from fricjam.viz.tables import fill

ROOT = Path(__file__).resolve().parent.parent


def test_the_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    block = re.search(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S).group(1)
    script = tmp_path / "example.py"
    script.write_text(block)
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(script))
    assert (tmp_path / "packing.png").stat().st_size > 1000
    assert (tmp_path / "n500_mu0.5_p1e-4.h5").exists()
    assert capsys.readouterr().out.startswith("True")


def test_results_tables_are_made_from_the_committed_fits():
    for doc in (ROOT / "README.md", ROOT / "docs" / "results.md"):
        text = doc.read_text()
        assert "<!-- table " in text, doc
        assert fill(text, ROOT / "docs" / "results") == text, \
            f"{doc.name}: run 'python docs/results.py' after changing docs/results/*.json"
