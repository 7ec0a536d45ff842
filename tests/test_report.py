"""The report in a real browser (issue 27): it renders, every image loads, no console error, and
each claim has a section with its figure, caption and verdict."""

import json
import shutil

from browser import check_report, require


def test_the_report_renders_in_a_headless_browser(tiny_study, tmp_path):
    require()
    from fricjam.studies.results import collect
    from fricjam.viz.report import write_report

    root = tmp_path / "tiny"
    shutil.copytree(tiny_study, root)
    path = write_report(collect(root))
    fits = json.loads((root / "fits.json").read_text())
    page = check_report(path, fits)
    assert page["title"] == "fricjam study tiny"
