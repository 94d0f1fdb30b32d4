"""The HTML report opens in headless Chromium and shows its plots (a screenshot, its pixels).

Needs Chromium on the machine (Debian: `apt-get install chromium`); skipped, saying so, without
it — the only test that leans on something pip cannot install.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bench.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

PLAN = """\
[plan]
name = "browser"

[[cases]]
name = "step-ia"
kind = "step"
axis = "ia"
amplitude_rad = 0.3
duration_s = 0.3
limits = { settling_time_s = "<= 0.1" }

[[cases]]
name = "dropout"
kind = "fault_reaction"
fault = { kind = "gyro.silence", at_s = 0.2, duration_s = 0.1 }
duration_s = 0.5
limits = { torques_zero_ms = "<= 10" }
"""

BLUE = np.array([31, 119, 180])  # matplotlib's first line colour (C0)


@pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (apt-get install chromium)"
)
def test_the_report_renders_its_plots_in_headless_chromium(tmp_path: Path) -> None:
    plan = tmp_path / "plan.toml"
    plan.write_text(PLAN)
    out = tmp_path / "out"
    assert main(["run", str(plan), "--out", str(out)]) == 0
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1200,2000",
            f"--screenshot={shot}",
            (out / "report.html").resolve().as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape[:2] == (2000, 1200)
    blue = np.all(np.abs(img - BLUE) < 30, axis=2)
    rows = np.nonzero(blue.any(axis=1))[0]
    assert blue.sum() > 300, "the plots' lines are drawn"
    assert rows.max() - rows.min() > 150, "a curve, not a speck"
    pink = np.all(np.abs(img - np.array([255, 224, 224])) < 12, axis=2)
    assert pink.sum() > 2000, "the fault timeline's fault window is shaded"
    green = np.all(np.abs(img - np.array([17, 102, 17])) < 40, axis=2)
    assert green.sum() > 50, "the PASS verdicts are shown"
