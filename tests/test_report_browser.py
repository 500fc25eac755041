"""The report in a real browser (marker ``browser``; .ci/run runs these in a step of their own,
where a skip fails the run): headless Chromium opens each report with the network off (every
request goes to a proxy on a closed port, a fresh profile), takes a screenshot, and the test
checks that the screenshot is not blank, that the page logged no JavaScript error nor a failed
load, and that every figure was drawn by plotly.

The page is opened as written but for one small script put first in its head, which reports on
the console, prefixed ``groovewear-check``: each error (uncaught, console.error, a resource that
failed to load) and, once the page has loaded, how many plotly figures it drew.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from test_report import figures, files  # noqa: F401  (the module's input files)

from groovewear.sweeps.report import build_report

pytestmark = [
    pytest.mark.browser,
    pytest.mark.filterwarnings("ignore::DeprecationWarning"),
    pytest.mark.xdist_group("report-browser"),  # one process builds the module's files once
]

PROBE = """<script>
(function () {
  var say = console.log.bind(console);
  var error = console.error.bind(console);
  console.error = function () {
    say("groovewear-check error console.error " + Array.from(arguments).join(" "));
    error.apply(console, arguments);
  };
  window.addEventListener("error", function (e) {
    var what = e.target && e.target !== window ? "load " + (e.target.src || e.target.href) : e.message;
    say("groovewear-check error " + what);
  }, true);
  window.addEventListener("unhandledrejection", function (e) {
    say("groovewear-check error unhandled rejection " + e.reason);
  });
  window.addEventListener("load", function () {
    setTimeout(function () {
      say("groovewear-check figures " + document.querySelectorAll(".js-plotly-plot").length);
    }, 500);
  });
})();
</script>"""
WIDTH, HEIGHT = 1280, 2400


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no headless Chromium: apt-get install chromium (.ci/run does)")


def open_in_browser(page: str, folder: Path) -> tuple[Path, list[str]]:
    """Open ``page`` (with the probe) in headless Chromium without network; (the screenshot,
    the probe's console lines)."""
    html = folder / "page.html"
    html.write_text(page.replace("<head>", "<head>" + PROBE, 1), encoding="utf-8")
    shot = folder / "shot.png"
    command = [
        chromium(),
        "--headless=new",
        "--no-sandbox",  # root in a container
        "--disable-dev-shm-usage",
        "--disable-gpu",
        "--run-all-compositor-stages-before-draw",
        "--enable-unsafe-swiftshader",  # software WebGL for the parallel coordinates
        "--no-first-run",
        "--no-default-browser-check",
        f"--user-data-dir={folder / 'profile'}",  # a fresh profile
        "--proxy-server=127.0.0.1:9",  # the network off: every request to a closed port
        "--proxy-bypass-list=<-loopback>",
        "--host-resolver-rules=MAP * ~NOTFOUND",
        "--enable-logging=stderr",
        "--v=0",
        f"--window-size={WIDTH},{HEIGHT}",
        "--hide-scrollbars",
        "--virtual-time-budget=20000",
        f"--screenshot={shot}",
        html.as_uri(),
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=240)
    assert shot.is_file(), done.stderr[-3000:]
    lines = re.findall(r'"groovewear-check ([^"]*)"', done.stderr)
    return shot, lines


def check_screenshot(shot: Path) -> np.ndarray:
    image = matplotlib.image.imread(shot)[..., :3]
    assert image.shape[:2] == (HEIGHT, WIDTH)
    assert image.std() > 0.05  # not blank (a blank page: 0)
    coloured = np.ptp(image, axis=2) > 0.2  # neither white, grey nor black: the figures' colours
    assert coloured.mean() > 0.005
    return image


@pytest.mark.parametrize(
    "inputs", [("grid",), ("trials", "journal"), ("indices",)], ids=["sweep", "study", "indices"]
)
def test_the_report_draws_offline_without_a_javascript_error(inputs, files, tmp_path):  # noqa: F811
    validation = inputs == ("grid",)
    page = build_report([files[k] for k in inputs], validation=validation)
    shot, lines = open_in_browser(page, tmp_path)
    errors = [line for line in lines if line.startswith("error")]
    assert errors == []
    assert lines == [f"figures {len(figures(page))}"]
    check_screenshot(shot)
    keep = os.environ.get("GROOVEWEAR_SCREENSHOTS")
    if keep:  # a folder to keep the screenshots in, for a look at them
        shutil.copy(shot, Path(keep) / f"{'-'.join(inputs)}.png")


def test_the_probe_sees_a_javascript_error_and_a_blocked_load(files, tmp_path):  # noqa: F811
    """The test above can fail: a script that throws and an image from the network are both
    reported, and a figure left undrawn is counted."""
    page = build_report([files["indices"]], validation=False)
    bad = page.replace(
        "</body>",
        '<img src="https://example.org/x.png"><script>null.property;</script></body>',
    )
    _, lines = open_in_browser(bad, tmp_path)
    errors = [line for line in lines if line.startswith("error")]
    assert any("x.png" in e for e in errors), lines
    assert any("null" in e for e in errors), lines
