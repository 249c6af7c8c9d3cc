"""End-to-end: JupyterLab in a real (Debian) Chromium driven by Playwright.

Starts JupyterLab headless on localhost, opens notebook 08, runs all cells, clicks the unstable
middle branch of the explorer's response canvas and checks that the orbit panel then shows that
orbit (compared with periodic_orbit at the clicked point, computed here on the same figure),
moves the pinion torque slider and checks that the figures change and that no error output
appears.  A screenshot is saved in ``test-artifacts/``.  Skips with a reason where
Chromium or Playwright is missing, except in CI (CI=true), where that is a failure.
"""
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _require():
    missing = []
    if not Path(CHROMIUM).exists():
        missing.append(f"Chromium ({CHROMIUM}; apt-get install chromium)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("the playwright Python package")
    if missing:
        reason = "browser test needs " + " and ".join(missing)
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(reason + " (required in CI)")
        pytest.skip(reason)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    _require()
    port = _free_port()
    work = tmp_path_factory.mktemp("lab")
    shutil.copytree(ROOT / "notebooks", work / "notebooks")
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(work / "cfg"),
               JUPYTER_RUNTIME_DIR=str(work / "rt"))
    proc = subprocess.Popen(
        [sys.executable, "-m", "jupyterlab", "--no-browser", f"--port={port}",
         "--ServerApp.ip=127.0.0.1", "--IdentityProvider.token=", "--ServerApp.password=",
         "--ServerApp.disable_check_xsrf=True", "--LabApp.expose_app_in_browser=True",
         f"--ServerApp.root_dir={work}", "--ServerApp.allow_root=True"],
        cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    for _ in range(120):
        try:
            urllib.request.urlopen(url + "/api/status", timeout=1)
            break
        except OSError:
            if proc.poll() is not None:
                raise RuntimeError("JupyterLab exited: " + proc.stdout.read().decode()[-2000:])
            time.sleep(0.5)
    else:
        proc.kill()
        raise RuntimeError("JupyterLab did not start within 60 s")
    yield url
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_explorer_in_jupyterlab(lab):
    from playwright.sync_api import sync_playwright
    art = ROOT / "test-artifacts"
    art.mkdir(exist_ok=True)
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1500, "height": 1100})
        page.goto(f"{lab}/lab/tree/notebooks/08_interactive_explorer.ipynb")
        page.wait_for_function("window.jupyterapp && document.querySelector('.jp-Notebook')",
                               timeout=90_000)
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
        # wait for the kernel, then run every cell
        page.wait_for_function(
            "() => { const w = window.jupyterapp.shell.currentWidget;"
            " return w && w.sessionContext && w.sessionContext.session &&"
            " w.sessionContext.session.kernel &&"
            " w.sessionContext.session.kernel.connectionStatus === 'connected'; }",
            timeout=90_000)
        page.evaluate("window.jupyterapp.commands.execute('notebook:run-all-cells')")
        busy = ("() => { const w = window.jupyterapp.shell.currentWidget;"
                " const k = w.sessionContext.session.kernel;"
                " const prompts = Array.from(document.querySelectorAll('.jp-InputPrompt'));"
                " return k.status === 'idle' && prompts.length > 0 &&"
                " !prompts.some(p => p.textContent.includes('*')) &&"
                " prompts.every(p => /\\[\\d+\\]/.test(p.textContent) || p.textContent.trim() === ''); }")
        try:
            page.wait_for_timeout(2000)
            page.wait_for_function(busy, timeout=180_000)
            clicked_label = _click_an_orbit(page, busy)
            img = page.locator(".widget-image").first
            img.wait_for(timeout=60_000)
            before = img.get_attribute("src")
            # move the pinion-torque slider: type a new value into its readout
            slider = page.locator(".widget-slider").filter(has_text="pinion torque").first
            readout = slider.locator(".widget-readout")
            readout.click()
            page.keyboard.press("Control+A")
            page.keyboard.type("20")
            page.keyboard.press("Enter")
            page.wait_for_function(
                "(b) => document.querySelector('.widget-image').src !== b", arg=before,
                timeout=60_000)
            after = img.get_attribute("src")
            page.wait_for_function(busy, timeout=60_000)
        finally:
            page.screenshot(path=str(art / "explorer_jupyterlab.png"), full_page=True)
        errors = page.locator(".jp-OutputArea-output[data-mime-type="
                              "'application/vnd.jupyter.stderr']")
        texts = [errors.nth(i).inner_text() for i in range(errors.count())]
        tracebacks = [t for t in texts if "Error" in t or "Traceback" in t]
        widget_errors = page.locator(".widget-html").filter(has_text="Not updated").count()
        browser.close()
    # the kernel picked the clicked (unstable, middle) orbit of branch 0: its label names the
    # branch and stability, and its size is that of periodic_orbit at the clicked point (the
    # nearest drawn point to the click may be a neighbour: 3 %)
    assert clicked_label.startswith("branch 0, period 1, unstable"), (clicked_label, EXPECTED)
    pp = float(clicked_label.split("p-p DTE ")[1].split()[0])
    assert abs(pp - EXPECTED["pp_um"]) <= 0.03 * EXPECTED["pp_um"], (clicked_label, EXPECTED)
    assert after != before, "the frequency-response figure did not change"
    assert not tracebacks, tracebacks
    assert widget_errors == 0


EXPECTED = {}


def _replica():
    """The first explorer of notebook 08 as it stands after its cells ran (same code, same
    figure): where to click, and what the click must show."""
    import hypoidlib as hl
    ex = hl.explore(hl.presets.seed_hypoid())
    ex.controls["torque"].value = 30.0
    ex.controls["pick"].value = 2.0
    b = ex.diagram.branches[0]
    mid = [i for i in range(len(b)) if not b.stable[i] and b.omega[i] < 1.2]
    i = mid[len(mid) // 2]  # an unstable orbit inside the hysteresis band
    x, y = ex.pixel_of(0, i)
    ex.pick_point(0, i)
    want = hl.periodic_orbit(ex.model, b.omega[i], guess=b.state[i])
    assert not want.stable and abs(ex.orbit.u_max - want.u_max) < 1e-9
    EXPECTED.update(label=ex.controls["orbit"].label, x=x, y=y,
                    pp_um=float(ex.system.dte_um(want.u_max - want.u_min)))
    return x, y


def _click_an_orbit(page, busy):
    """Click the unstable middle branch of the first explorer's response canvas; return the
    orbit menu's label afterwards."""
    x, y = _replica()
    canvas = page.locator(".jupyter-matplotlib-canvas-div").first
    canvas.wait_for(timeout=60_000)
    canvas.scroll_into_view_if_needed()
    box = canvas.bounding_box()
    menu = page.locator(".widget-dropdown").filter(has_text="orbit").first.locator("select")
    before = menu.evaluate("el => el.options[el.selectedIndex].text")
    page.mouse.click(box["x"] + x, box["y"] + y)
    page.wait_for_function(
        "([el, old]) => el.options[el.selectedIndex] &&"
        " el.options[el.selectedIndex].text !== old",
        arg=[menu.element_handle(), before], timeout=60_000)
    page.wait_for_function(busy, timeout=60_000)
    return menu.evaluate("el => el.options[el.selectedIndex].text").replace("\xa0", " ")
