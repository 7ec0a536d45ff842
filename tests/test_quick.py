"""The main job answers (issue 27): the quick preset, run as the README runs it, resolves the
claims it is sized for (not checked for their values) and writes a report that renders."""

import json
import subprocess
import sys

import pytest

from browser import check_report, require


@pytest.mark.slow
def test_the_quick_preset_resolves_what_it_is_sized_for(tmp_path):
    from fricjam.studies.study import QUICK_ANSWERS

    root = tmp_path / "quick"
    run = subprocess.run([sys.executable, "-m", "fricjam", "study", "run", "--preset", "quick",
                          "--out", str(root), "--quiet"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    fits = json.loads((root / "fits.json").read_text())
    verdicts = {key: (fits[key]["verdict"], fits[key].get("reason")) for key in QUICK_ANSWERS}
    assert all(v in ("consistent", "inconsistent") for v, _ in verdicts.values()), verdicts
    require()
    check_report(root / "report.html", fits)
