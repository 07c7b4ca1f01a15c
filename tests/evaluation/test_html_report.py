import shutil
from pathlib import Path

import pytest

from evar.cli.main import main

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--no-first-run", "--disable-sync"]


@pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium is not installed "
                    "(make test installs it when run as root)")
def test_report_opens_in_headless_chromium(tiny, tmp_path):
    playwright = pytest.importorskip("playwright.sync_api")
    root, checkpoint, episodes = tiny
    results = root / "html-results.json"
    assert main(["eval", "--episodes", str(episodes), "--agents", "single-view,fixation",
                 "--recognizer-checkpoint", str(checkpoint), "--json", str(results)]) == 0
    report = tmp_path / "report"
    assert main(["report", str(results), "--out", str(report), "--filmstrips", "1"]) == 0
    html = (report / "index.html").read_text()
    assert "http://" not in html and "https://" not in html  # nothing external
    errors: list[str] = []
    with playwright.sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=CHROMIUM, headless=True, args=ARGS)
        page = context.new_page()
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto((report / "index.html").as_uri())
        page.wait_for_load_state("load")
        images = page.evaluate("Array.from(document.images).map("
                               "i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])")
        page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
        context.close()
    assert len(images) >= 5 + 1  # five figures and at least one filmstrip
    assert all(ok for _, ok in images), [src for src, ok in images if not ok]
    assert errors == []
    assert (tmp_path / "report.png").stat().st_size > 10_000
