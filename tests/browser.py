"""A report opened in a real headless browser: Chromium from the Debian packages, driven by
Selenium through Debian's chromedriver (no download).  Tests that need it skip where either is
missing, unless ``FRICJAM_REQUIRE_BROWSER`` is set (CI installs both and sets it)."""

import os
import re
import shutil
import tempfile

import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
#: what every image, console message and claim section of a page says, in one script
_PROBE = """
const images = Array.from(document.images).map(i => ({src: i.alt || i.src.slice(0, 40),
    ok: i.complete && i.naturalWidth > 0}));
const sections = Array.from(document.querySelectorAll('section.claim')).map(s => ({
    id: s.id, images: Array.from(s.querySelectorAll('figure img')).map(
        i => i.complete && i.naturalWidth > 0),
    verdict: (s.querySelector('.verdict') || {}).textContent || null,
    caption: (s.querySelector('figcaption') || {}).textContent || null}));
return {images: images, sections: sections, title: document.title};
"""


def available():
    return os.path.exists(CHROMIUM) and os.path.exists(DRIVER)


def require():
    """Skip the calling test where no browser is installed (fail where CI demands one)."""
    if not available():
        if os.environ.get("FRICJAM_REQUIRE_BROWSER"):
            pytest.fail(f"FRICJAM_REQUIRE_BROWSER is set but {CHROMIUM} or {DRIVER} is missing")
        pytest.skip("no chromium and chromedriver (apt-get install chromium chromium-driver)")
    pytest.importorskip("selenium")


def render(path):
    """Open ``path`` (an HTML file) in headless Chromium; returns the probe's answer with the
    browser console's messages of level SEVERE under ``errors``."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    profile = tempfile.mkdtemp(prefix="fricjam-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage",
                 f"--user-data-dir={profile}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(DRIVER), options=options)
    try:
        driver.set_page_load_timeout(120)
        driver.get(f"file://{os.path.abspath(path)}")
        out = driver.execute_script(_PROBE)
        out["errors"] = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        return out
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def check_report(path, fits):
    """The report renders: every image loads, no console error, one section per claim with its
    verdict, and a loaded figure with a caption in every section whose claim has states."""
    from fricjam.analysis.claims import STATEMENTS

    page = render(path)
    assert not page["errors"], page["errors"]
    assert page["images"] and all(i["ok"] for i in page["images"]), \
        [i["src"] for i in page["images"] if not i["ok"]]
    sections = {s["id"]: s for s in page["sections"]}
    assert len(sections) == len([k for k in STATEMENTS if k in fits])
    for key in STATEMENTS:
        if key not in fits:
            continue
        s = sections["claim-" + re.sub(r"[^A-Za-z0-9]+", "-", key).strip("-")]
        assert s["verdict"] == fits[key]["verdict"], (key, s)
        if fits[key].get("states") or key.startswith("z_"):
            assert s["images"] and all(s["images"]), (key, s)
            assert fits[key]["verdict"] in s["caption"], (key, s["caption"])
    return page
