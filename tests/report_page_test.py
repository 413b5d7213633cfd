#!/usr/bin/python3
"""Opens a validation report's index.html in headless Chromium: every image must load and the
console must stay free of errors. Writes a screenshot (the README's picture comes from it).

usage: report_page_test.py REPORT_DIR SCREENSHOT.png
"""
import pathlib
import sys
import tempfile

from selenium import webdriver
from selenium.webdriver.chrome.service import Service


def main() -> int:
    report = pathlib.Path(sys.argv[1]).resolve() / "index.html"
    shot = pathlib.Path(sys.argv[2]).resolve()
    if not report.exists():
        print(f"FAIL: {report} does not exist")
        return 1
    opts = webdriver.ChromeOptions()
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1400,1800"):
        opts.add_argument(flag)
    opts.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="shadeval-chromium-"))
    opts.binary_location = "/usr/bin/chromium"
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    failures = []
    try:
        driver.get(report.as_uri())
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]);")
        if not images:
            failures.append("the page has no images")
        for src, complete, width in images:
            if not complete or width == 0:
                failures.append(f"image did not load: {src}")
        for entry in driver.get_log("browser"):
            if entry.get("level") == "SEVERE":
                failures.append(f"console error: {entry.get('message')}")
        rows = driver.execute_script("return document.querySelectorAll('table tr').length;")
        if rows < 2:
            failures.append("the summary table is empty")
        driver.save_screenshot(str(shot))
    finally:
        driver.quit()
    for f in failures:
        print("FAIL:", f)
    print(f"{len(images)} images checked, {len(failures)} failures; screenshot {shot}")
    print(f"{1 if not failures else 0} passed, {1 if failures else 0} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
