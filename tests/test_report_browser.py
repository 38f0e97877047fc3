"""report.html in a real browser: headless Chromium loads every image and logs no error.

Needs Debian's ``chromium`` and ``chromium-driver`` (``/usr/bin/chromedriver``) and the
``selenium`` package (test extra); skipped with the reason when one is missing. The page is a
``file://`` URL and the browser runs with networking features off, so nothing leaves the
machine. Set ``SWARMPC_BROWSER_SCREENSHOT=/some/file.png`` to keep the screenshot.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

import pytest

from fake_runs import make_fake_run
from swarmpc.io.read import RunData
from swarmpc.report.document import ReportSection, Table, write_report
from swarmpc.viz.figures import run_figure_names, save_run_figures

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="needs Debian's chromium and chromium-driver (apt-get install chromium chromium-driver)",
)


def _driver(profile: Path):  # type: ignore[no-untyped-def]
    webdriver = pytest.importorskip("selenium.webdriver", reason="needs selenium (test extra)")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={profile}", "--window-size=1280,1800"):  # fmt: skip
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    # An explicit driver path: selenium then never looks for (or downloads) one itself.
    service = Service(executable_path=str(CHROMEDRIVER), log_output=os.devnull)
    return webdriver.Chrome(service=service, options=options)


def test_report_html_loads_every_image_without_console_errors(tmp_path: Path) -> None:
    run = RunData.load(make_fake_run(tmp_path, steps=24, zones=True, triggered=True))
    figures = save_run_figures(run, dpi=40)
    assert [p.stem for p in figures] == run_figure_names(run)
    rows = (("steps", run.steps), ("UAVs", len(run.uavs)))
    table = Table("Run size", ("quantity", "value"), rows)
    section = ReportSection("Run", figures=tuple(figures), tables=(table,))
    _, html = write_report(tmp_path / "report", f"Run {run.name}", [section])

    profile = Path(tempfile.mkdtemp(prefix="chromium-profile-", dir=tmp_path))
    driver = _driver(profile)
    try:
        driver.set_page_load_timeout(60)
        driver.get(html.resolve().as_uri())
        state = driver.execute_script("return document.readyState")
        images = driver.execute_script(
            "return Array.from(document.images).map("
            "i => [i.complete, i.naturalWidth, i.naturalHeight, i.alt || i.src.slice(0, 60)])"
        )
        errors = [entry for entry in driver.get_log("browser") if entry["level"] == "SEVERE"]
        screenshot = tmp_path / "report.png"
        assert driver.save_screenshot(str(screenshot))
        title = driver.title
    finally:
        driver.quit()

    assert state == "complete"
    assert len(images) == len(figures), images
    broken = [image for image in images if not (image[0] and image[1] > 0 and image[2] > 0)]
    assert not broken, f"images that did not load: {broken}"
    assert not errors, f"console errors: {errors}"
    assert title and run.name in title
    data = screenshot.read_bytes()
    assert data.startswith(PNG_MAGIC) and len(data) > 10_000
    keep = os.environ.get("SWARMPC_BROWSER_SCREENSHOT")
    if keep:
        shutil.copy(screenshot, keep)
