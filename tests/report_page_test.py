#!/usr/bin/python3
"""The validation report page in headless Chromium, opened from disk (file://, no network).

Makes a small report first: phong-lobe and plane-shadows with the reference and POV-Ray, and a
baseline for phong-lobe rendered at 4 spp (so that its baseline row fails and its pixels differ
visibly from the reference; plane-shadows has no baseline: "new"). Then checks
  - every image loads and the console stays free of errors, after every step;
  - the overview matrix: one row per scene, failures first; the status filter 'fail' shows
    exactly the scenes with a failing result and hides the passing ones; the renderer and
    text filters;
  - the viewer: flicker (holding F, clicking), the wipe slider, exposure and gamma change the
    canvas to the values the float data gives (A = reference, B = the render, each pixel
    checked against the sRGB / gamma curve of the EXR's value); zoom keeps nearest pixels;
  - the pixel inspector shows the reference's and the render's values that the EXR files
    hold (read with OpenImageIO's Python bindings), their difference, and the mask class that
    the aux file's edge rule gives;
  - the region statistic (a dragged rectangle) gives the max and mean |render - reference|
    of the EXRs inside it;
  - the translation record and the named differences are on the scene's panel.
Writes a screenshot (SCREENSHOT.png); with --docs DIR, the README's pictures of the
overview and the viewer (DIR/report-overview.png, DIR/report-viewer.png) from REPORT_DIR
as it is (run it on a report of the suite).

usage: report_page_test.py --shadeval BIN --source SRC --work DIR SCREENSHOT.png
       report_page_test.py --report REPORT_DIR --docs DIR
"""
import argparse
import base64
import json
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time

import OpenImageIO as oiio
from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By

SEVERITY = {"fail": 0, "error": 1, "difference": 2, "new": 3, "skipped": 4, "pass": 5}
failures = []


def check(ok, message):
    if not ok:
        failures.append(message)
    return ok


def make_report(shadeval, source, work):
    """The small report the checks run on (renders cached in WORK/report between runs)."""
    work.mkdir(parents=True, exist_ok=True)
    base = work / "baseline"
    shutil.rmtree(base, ignore_errors=True)
    base.mkdir()
    scenes = [source / "scenes" / "phong-lobe.json", source / "scenes" / "plane-shadows.json"]
    subprocess.run([shadeval, "render", str(scenes[0]), "--spp", "4", "-o", str(base / "phong-lobe.exr")],
                   check=True, stdout=subprocess.DEVNULL)
    (base / "phong-lobe.aux.exr").unlink(missing_ok=True)
    # A bench and a stress folder of the shape `shadeval bench` / `shadeval stress` write
    # (their own tests run them; here only the page's links and sections matter).
    bench, stress = work / "bench", work / "stress"
    for d in (bench, stress):
        d.mkdir(exist_ok=True)
    (bench / "bench-section.html").write_text("<h2 id=bench>Run time against error</h2><img src=bench.svg alt=plot>\n")
    (bench / "bench.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><rect width="40" height="20" fill="#ccc"/></svg>\n')
    (stress / "stress.json").write_text(json.dumps({
        "seed": 7, "cases": 1234, "nan": 0, "inf": 0, "acne_fraction": 0.001, "pass": False,
        "bounds": [{"name": "max_ulps.float.phong_cosine", "value": 9, "limit": 8, "pass": False, "what": "w"}],
        "external": {"povray": {"scenes": [{"verdict": "pass"}, {"verdict": "difference"}]}}}))
    (stress / "index.html").write_text("<!doctype html><title>stress</title><h1>shadeval stress</h1>\n")
    out = work / "report"
    r = subprocess.run([shadeval, "validate", *map(str, scenes), "--renderers", "reference,povray",
                        "--baseline", str(base), "--bench", str(bench), "--stress", str(stress), "--out", str(out)],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(r.stdout[-2000:])
    if r.returncode != 1:  # the baseline fails: exit 1
        failures.append(f"validate exited {r.returncode}, expected 1 (the baseline row fails)")
    return out


def browser(width=1400, height=1800):
    opts = webdriver.ChromeOptions()
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--window-size={width},{height}",
                 "--force-device-scale-factor=1"):
        opts.add_argument(flag)
    opts.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="shadeval-chromium-"))
    opts.binary_location = "/usr/bin/chromium"
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)


def console_errors(driver, step):
    for entry in driver.get_log("browser"):
        if entry.get("level") == "SEVERE":
            failures.append(f"{step}: console error: {entry.get('message')}")


def broken_images(driver, step):
    images = driver.execute_script(
        "return Array.from(document.images).map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]);")
    for src, complete, width in images:
        check(complete and width > 0, f"{step}: image did not load: {src}")
    return len(images)


def open_scene(driver, scene, renderer):
    driver.execute_script("location.hash = arguments[0];", f"scene={scene}&renderer={renderer}")
    for _ in range(100):
        ready = driver.execute_script(
            "const r = document.getElementById('viewer-root');"
            "const v = document.getElementById('scene-view');"
            "return v.dataset.scene === arguments[0] && v.dataset.renderer === arguments[1] && r ? (r.dataset.ready || '') : '';",
            scene, renderer)
        if ready:
            return ready
        time.sleep(0.05)
    return "timeout"


def canvas_pixels(driver):
    """The viewer canvas's RGB bytes (its own pixels, W x H, whatever the zoom)."""
    w, h, text = driver.execute_script(
        "const c = document.querySelector('canvas.view');"
        "const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;"
        "let s = ''; for (let i = 0; i < d.length; i += 4) s += String.fromCharCode(d[i], d[i+1], d[i+2]);"
        "return [c.width, c.height, btoa(s)];")
    return w, h, base64.b64decode(text)


def set_control(driver, name, value):
    driver.execute_script(
        "const el = document.querySelector('[data-c=' + arguments[0] + ']');"
        "if (el.type === 'checkbox') el.checked = arguments[1]; else el.value = arguments[1];"
        "el.dispatchEvent(new Event(el.type === 'checkbox' || el.tagName === 'SELECT' ? 'change' : 'input', {bubbles: true}));",
        name, value)


def srgb(v):
    return 12.92 * v if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055


def shown(v, ev=0.0, gamma=None):
    """The byte the page shows for linear value v (sRGB curve, or 1/gamma)."""
    v *= 2.0 ** ev
    if v <= 0:
        return 0
    t = srgb(v) if gamma is None else v ** (1 / gamma)
    return 255 if t >= 1 else round(t * 255)


class Exr:
    def __init__(self, path):
        self.buf = oiio.ImageBuf(str(path))
        if self.buf.has_error:
            raise SystemExit(f"FAIL: cannot read {path}: {self.buf.geterror()}")
        self.width, self.height = self.buf.spec().width, self.buf.spec().height

    def at(self, x, y):
        return self.buf.getpixel(x, y)


def mask_class(aux, x, y):
    """The spec's edge rule on the aux file: border, or a 3x3 neighbour differing in id,
    face or shadow bits, or mixed."""
    if x == 0 or y == 0 or x == aux.width - 1 or y == aux.height - 1:
        return "edge"
    names = aux.buf.spec().channelnames
    here = aux.at(x, y)
    if "mixed" in names and here[names.index("mixed")] != 0:
        return "edge"
    keys = [i for i, n in enumerate(names) if n != "mixed"]
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            there = aux.at(x + dx, y + dy)
            if any(there[i] != here[i] for i in keys):
                return "edge"
    return "interior"


def pointer_to(driver, canvas, x, y, zoom):
    """An ActionChains at the centre of canvas pixel (x, y) (offsets from the element's centre)."""
    w, h = canvas.size["width"], canvas.size["height"]
    return ActionChains(driver, duration=0).move_to_element_with_offset(
        canvas, int((x + 0.5) * zoom - w / 2), int((y + 0.5) * zoom - h / 2))


def check_overview(driver, report, out):
    step = "overview"
    n_images = broken_images(driver, step)
    check(n_images >= 2 * len(report["scenes"]), f"{step}: only {n_images} images")
    rows = driver.execute_script("return Array.from(document.querySelectorAll('#matrix tr.row')).map(r => r.dataset.scene);")
    check(sorted(rows) == sorted(s["name"] for s in report["scenes"]), f"{step}: matrix rows {rows}")
    worst = {s["name"]: min(SEVERITY.get(r["status"], 5) for r in s["results"]) for s in report["scenes"]}
    check([worst[r] for r in rows] == sorted(worst[r] for r in rows), f"{step}: failures are not first: {rows}")
    counts = driver.execute_script("return document.getElementById('summary').innerText;")
    for status, n in report["summary"]["by_status"].items():
        check(f"{n} {status}" in counts.replace("\n", " "), f"{step}: summary lacks '{n} {status}': {counts!r}")

    def visible():
        return driver.execute_script(
            "return Array.from(document.querySelectorAll('#matrix tr.row')).filter(r => r.offsetParent !== null).map(r => r.dataset.scene);")

    failing = sorted(s["name"] for s in report["scenes"] if any(r["status"] in ("fail", "error") for r in s["results"]))
    passing = sorted(s["name"] for s in report["scenes"] if s["name"] not in failing)
    check(failing and passing or len(report["scenes"]) > 8, f"{step}: the test report needs failing and passing rows ({failing}, {passing})")
    set_control_by_id(driver, "filter-status", "fail")
    check(sorted(visible()) == failing, f"filter 'fail': rows {visible()}, expected {failing}")
    for name in passing:
        check(name not in visible(), f"filter 'fail': the passing row {name} is shown")
    set_control_by_id(driver, "filter-status", "pass")
    expect_pass = sorted(s["name"] for s in report["scenes"] if any(r["status"] == "pass" for r in s["results"]))
    check(sorted(visible()) == expect_pass, f"filter 'pass': rows {visible()}, expected {expect_pass}")
    set_control_by_id(driver, "filter-status", "")
    renderer = "baseline"
    set_control_by_id(driver, "filter-renderer", renderer)
    shown_cols = driver.execute_script(
        "return Array.from(document.querySelectorAll('#matrix thead th[data-renderer]')).filter(t => t.offsetParent !== null).map(t => t.dataset.renderer);")
    check(shown_cols == [renderer], f"filter renderer={renderer}: columns {shown_cols}")
    with_baseline = sorted(s["name"] for s in report["scenes"] if any(r["renderer"] == renderer for r in s["results"]))
    check(sorted(visible()) == with_baseline, f"filter renderer={renderer}: rows {visible()}, expected {with_baseline}")
    set_control_by_id(driver, "filter-renderer", "")
    name = report["scenes"][-1]["name"]
    set_control_by_id(driver, "filter-text", name[:6].upper())
    expect_text = sorted(s["name"] for s in report["scenes"] if name[:6] in s["name"] or name[:6] in s["description"].lower())
    check(set(expect_text) <= set(visible()) and name in visible(), f"filter text {name[:6]}: rows {visible()}")
    set_control_by_id(driver, "filter-text", "no-such-scene-xyz")
    check(visible() == [], f"filter text: rows {visible()} for a text no scene holds")
    set_control_by_id(driver, "filter-text", "")
    check(len(visible()) == len(report["scenes"]), "clearing the filters does not show every row")
    # The bench plot and the stress summary are reachable from the top.
    nav = driver.execute_script("return Array.from(document.querySelectorAll('header nav a')).map(a => a.getAttribute('href'));")
    check("#bench" in nav and "#stress" in nav, f"{step}: the header links {nav} lack #bench or #stress")
    stress = driver.execute_script("const s = document.getElementById('stress'); return s ? s.innerText : '';")
    check("1234" in stress and "max_ulps.float.phong_cosine" in stress and "1 difference" in stress,
          f"{step}: the stress summary reads {stress!r}")
    link = driver.execute_script("const a = document.querySelector('#stress a'); return a ? a.getAttribute('href') : '';")
    check(link == "stress.html" and (out / "stress.html").exists(), f"{step}: the stress page link {link!r}")
    check(driver.execute_script("return !!document.getElementById('bench');"), f"{step}: no bench section")
    console_errors(driver, step)


def set_control_by_id(driver, element_id, value):
    driver.execute_script(
        "const el = document.getElementById(arguments[0]); el.value = arguments[1];"
        "el.dispatchEvent(new Event('input', {bubbles: true}));", element_id, value)


def check_viewer(driver, report, out):
    scene = next(s for s in report["scenes"] if s["name"] == "phong-lobe")
    ref_result = next(r for r in scene["results"] if r["renderer"] == "reference")
    ref = Exr(out / ref_result["exr"])
    aux = Exr(str(out / ref_result["exr"]).replace(".exr", ".aux.exr"))
    base = Exr(out.parent / "baseline" / "phong-lobe.exr")
    step = "viewer phong-lobe/baseline"
    ready = open_scene(driver, "phong-lobe", "baseline")
    if not check(ready == "yes", f"{step}: the viewer did not open ({ready})"):
        return
    broken_images(driver, step)
    w, h, b_px = canvas_pixels(driver)
    check((w, h) == (ref.width, ref.height), f"{step}: canvas {w}x{h}, the scene is {ref.width}x{ref.height}")
    # Pixels where the 4-spp baseline and the reference differ on screen.
    differing = [(x, y) for y in range(0, h, 3) for x in range(0, w, 3)
                 if any(shown(a) != shown(b) for a, b in zip(ref.at(x, y), base.at(x, y)))]
    if not check(len(differing) > 20, f"{step}: only {len(differing)} pixels differ between A and B"):
        return

    def px(pixels, x, y):
        i = 3 * (y * w + x)
        return tuple(pixels[i:i + 3])

    # B (the baseline) is shown first, with the sRGB curve at EV 0.
    for x, y in differing[:40]:
        check(px(b_px, x, y) == tuple(shown(v) for v in base.at(x, y)), f"{step}: B at ({x}, {y}) is {px(b_px, x, y)}")
    # Flicker: holding F shows A (the reference); releasing it, B again.
    body = driver.find_element(By.TAG_NAME, "body")
    ActionChains(driver, duration=0).key_down("f", body).perform()
    _, _, a_px = canvas_pixels(driver)
    ActionChains(driver, duration=0).key_up("f", body).perform()
    check(a_px != b_px, f"{step}: holding F does not change the canvas")
    for x, y in differing[:40]:
        check(px(a_px, x, y) == tuple(shown(v) for v in ref.at(x, y)), f"{step}: A (held F) at ({x}, {y}) is {px(a_px, x, y)}")
    check(canvas_pixels(driver)[2] == b_px, f"{step}: releasing F does not bring B back")
    # A click on the image flicks too (and a second one back).
    canvas = driver.find_element(By.CSS_SELECTOR, "canvas.view")
    zoom = driver.execute_script("return shadevalReport.viewer().zoom;")
    pointer_to(driver, canvas, w // 2, h // 2, zoom).click().perform()
    check(canvas_pixels(driver)[2] == a_px, f"{step}: clicking the image does not show A")
    pointer_to(driver, canvas, w // 2, h // 2, zoom).click().perform()
    check(canvas_pixels(driver)[2] == b_px, f"{step}: a second click does not bring B back")
    # Wipe at 50 %: A left of column round(0.5 w), B right of it.
    set_control(driver, "wipe", 0.5)
    _, _, wipe_px = canvas_pixels(driver)
    split = round(0.5 * w)
    left = [(x, y) for x, y in differing if x < split]
    right = [(x, y) for x, y in differing if x >= split]
    check(left and right, f"{step}: no differing pixels on both sides of the wipe")
    check(all(px(wipe_px, x, y) == px(a_px, x, y) for x, y in left), f"{step}: wipe: left of the line is not A")
    check(all(px(wipe_px, x, y) == px(b_px, x, y) for x, y in right), f"{step}: wipe: right of the line is not B")
    line = driver.execute_script("const l = document.querySelector('.wipe-line'); return [l.hidden, parseFloat(l.style.left)];")
    check(line == [False, split * zoom], f"{step}: wipe line {line}, expected at {split * zoom}px")
    set_control(driver, "wipe", 0)
    # Exposure +2 EV and gamma 1.0 (the sRGB curve off): the page's bytes follow.
    set_control(driver, "ev", 2)
    _, _, ev_px = canvas_pixels(driver)
    check(ev_px != b_px, f"{step}: exposure +2 EV does not change the canvas")
    for x, y in differing[:40]:
        check(px(ev_px, x, y) == tuple(shown(v, ev=2) for v in base.at(x, y)), f"{step}: +2 EV at ({x}, {y}) is {px(ev_px, x, y)}")
    set_control(driver, "ev", 0)
    set_control(driver, "gamma", 1.0)
    _, _, g_px = canvas_pixels(driver)
    check(g_px != b_px, f"{step}: gamma 1.0 does not change the canvas")
    for x, y in differing[:40]:
        check(px(g_px, x, y) == tuple(shown(v, gamma=1.0) for v in base.at(x, y)), f"{step}: gamma 1 at ({x}, {y}) is {px(g_px, x, y)}")
    set_control(driver, "srgb", True)
    check(canvas_pixels(driver)[2] == b_px, f"{step}: the sRGB curve back does not restore the canvas")
    # Zoom: twice the CSS size, the same pixels, drawn nearest-neighbour.
    before = canvas.size["width"]
    driver.find_element(By.CSS_SELECTOR, "[data-c=zoom-in]").click()
    after = driver.execute_script("return [document.querySelector('canvas.view').getBoundingClientRect().width, getComputedStyle(document.querySelector('canvas.view')).imageRendering];")
    check(abs(after[0] - 2 * before) < 1 and after[1] == "pixelated", f"{step}: zoom in: {before} -> {after}")
    driver.find_element(By.CSS_SELECTOR, "[data-c=zoom-out]").click()
    console_errors(driver, step)


def check_reference_view(driver):
    """The reference's own tab: the viewer opens on it (A = B = the reference)."""
    ready = open_scene(driver, "plane-shadows", "reference")
    check(ready == "yes", f"reference view: the viewer did not open ({ready})")
    broken_images(driver, "reference view")


def check_inspector(driver, report, out):
    scene = next(s for s in report["scenes"] if s["name"] == "plane-shadows")
    results = {r["renderer"]: r for r in scene["results"]}
    ref = Exr(out / results["reference"]["exr"])
    aux = Exr(str(out / results["reference"]["exr"]).replace(".exr", ".aux.exr"))
    pov = Exr(out / results["povray"]["exr"])
    step = "inspector plane-shadows/povray"
    ready = open_scene(driver, "plane-shadows", "povray")
    if not check(ready == "yes", f"{step}: the viewer did not open ({ready})"):
        return
    broken_images(driver, step)
    translation = driver.execute_script("const t = document.querySelector('table.translation'); return t ? t.innerText : '';")
    check("phong_size" in translation and "roughness" in translation and "parallel" in translation,
          f"{step}: the translation record lacks POV-Ray's finish or light values: {translation[:300]!r}")
    named = driver.execute_script("return document.getElementById('scene-view').innerText;")
    for d in results["povray"]["differences"]:
        check(d["id"] in named, f"{step}: the named difference {d['id']} is not on the panel")
    canvas = driver.find_element(By.CSS_SELECTOR, "canvas.view")
    zoom = driver.execute_script("return shadevalReport.viewer().zoom;")
    # Pixels that differ between the two files, one interior and one edge pixel among them.
    points = [(ref.width // 2, ref.height // 2), (0, 5), (137, 101), (82, 81)]
    points += [(x, y) for y in range(20, ref.height - 20, 37) for x in range(20, ref.width - 20, 41)][:6]
    classes = set()
    for x, y in points:
        pointer_to(driver, canvas, x, y, zoom).perform()
        got = driver.execute_script(
            "const t = document.querySelector('.inspector');"
            "const v = (k) => [0, 1, 2].map(c => parseFloat(t.querySelector('[data-k=' + k + '][data-c=\"' + c + '\"]').dataset.v));"
            "return {x: +t.dataset.x, y: +t.dataset.y, ref: v('ref'), render: v('render'), diff: v('diff'), cls: t.querySelector('[data-k=class]').textContent};")
        if not check((got["x"], got["y"]) == (x, y), f"{step}: pointer at ({x}, {y}) inspects ({got['x']}, {got['y']})"):
            continue
        r, p = ref.at(x, y), pov.at(x, y)
        check(tuple(got["ref"]) == tuple(r), f"{step}: reference at ({x}, {y}): page {got['ref']}, EXR {r}")
        check(tuple(got["render"]) == tuple(p), f"{step}: povray at ({x}, {y}): page {got['render']}, EXR {p}")
        check(tuple(got["diff"]) == tuple(b - a for a, b in zip(r, p)), f"{step}: difference at ({x}, {y}): {got['diff']}")
        expect = mask_class(aux, x, y)
        check(got["cls"] == expect, f"{step}: mask class at ({x}, {y}): page {got['cls']}, aux {expect}")
        classes.add(expect)
    check(classes == {"interior", "edge"}, f"{step}: the inspected pixels cover {classes}, not both classes")
    # The region statistic: drag from (30, 40) to (69, 79), both corners inside.
    x0, y0, x1, y1 = 30, 40, 69, 79
    pointer_to(driver, canvas, x0, y0, zoom).click_and_hold().perform()
    pointer_to(driver, canvas, x1, y1, zoom).release().perform()
    got = driver.execute_script("const r = document.querySelector('.region'); return [+r.dataset.pixels, +r.dataset.max, +r.dataset.mean, shadevalReport.viewer().showA];")
    diffs = [abs(b - a) for y in range(y0, y1 + 1) for x in range(x0, x1 + 1) for a, b in zip(ref.at(x, y), pov.at(x, y))]
    mx, mean = max(diffs), sum(diffs) / len(diffs)
    check(got[0] == (x1 - x0 + 1) * (y1 - y0 + 1), f"{step}: region holds {got[0]} px, expected {(x1 - x0 + 1) * (y1 - y0 + 1)}")
    check(got[1] == mx, f"{step}: region max {got[1]}, EXRs {mx}")
    check(abs(got[2] - mean) <= 1e-12 * mean, f"{step}: region mean {got[2]}, EXRs {mean}")
    check(got[3] is False, f"{step}: a drag must not flick to A")
    console_errors(driver, step)


def run_checks(out, shot):
    report = json.loads((out / "report.json").read_text())
    driver = browser()
    try:
        driver.get((out / "index.html").as_uri())
        gen = driver.execute_script("return document.querySelector('meta[name=shadeval-generation]').content;")
        check(gen == report["provenance"]["generation"], f"page generation {gen} != report.json's")
        check_overview(driver, report, out)
        check_viewer(driver, report, out)
        check_inspector(driver, report, out)
        check_reference_view(driver)
        driver.save_screenshot(str(shot))
        console_errors(driver, "end")
    finally:
        driver.quit()


def docs_screenshots(out, docs, scene="fresnel", renderer="povray"):
    """The README's two pictures from a report of the suite."""
    driver = browser(1280, 900)
    try:
        driver.get((out / "index.html").as_uri())
        driver.execute_script("document.querySelector('#overview h2').scrollIntoView();")
        driver.save_screenshot(str(docs / "report-overview.png"))
        driver.set_window_size(1280, 1400)
        if open_scene(driver, scene, renderer) != "yes":
            raise SystemExit(f"FAIL: the viewer of {scene}/{renderer} did not open")
        set_control(driver, "wipe", 0.45)
        canvas = driver.find_element(By.CSS_SELECTOR, "canvas.view")
        zoom = driver.execute_script("return shadevalReport.viewer().zoom;")
        pointer_to(driver, canvas, 150, 60, zoom).click_and_hold().perform()
        pointer_to(driver, canvas, 190, 100, zoom).release().perform()
        pointer_to(driver, canvas, 170, 80, zoom).perform()
        driver.execute_script("document.querySelector('#scene-view .tabs').scrollIntoView(); window.scrollBy(0, -70);")
        driver.save_screenshot(str(docs / "report-viewer.png"))
        console_errors(driver, "docs screenshots")
    finally:
        driver.quit()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shadeval")
    ap.add_argument("--source", type=pathlib.Path)
    ap.add_argument("--work", type=pathlib.Path)
    ap.add_argument("--report", type=pathlib.Path)
    ap.add_argument("--docs", type=pathlib.Path)
    ap.add_argument("screenshot", nargs="?", type=pathlib.Path)
    a = ap.parse_args()
    if a.docs:
        docs_screenshots(a.report.resolve(), a.docs.resolve())
    else:
        out = make_report(a.shadeval, a.source.resolve(), a.work.resolve())
        if not failures:
            run_checks(out, a.screenshot.resolve())
    for f in failures:
        print("FAIL:", f)
    print(f"{len(failures)} failures")
    print(f"{1 if not failures else 0} passed, {1 if failures else 0} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
