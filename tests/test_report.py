"""The report: goals table and verdict, numbers with units, the page's order and player, seeds, Chromium.

The end-to-end checks reuse the tiny evaluation of ``conftest.evaluated`` (synthetic clips, ci-sized models).
The Chromium check (``/usr/bin/chromium``, or ``RESLGAN_CHROMIUM``) skips with a reason where it is absent.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from markupsafe import escape  # what the template escapes text with

from reslgan.evaluate import goals as goals_table
from reslgan.evaluate.controls import CONTROL_COLUMNS, CONTROLS
from reslgan.evaluate.report import quantity, significant, table, verdict_lines, verdict_sentence

GOALS = goals_table.load_goals()


def _rows(**reslgan) -> dict:
    base = {"SRA": 0.9, "SRA_pose": 0.7, "CRA": 0.95, "FMD": 100.0, "traj_end_err_m": 0.0004, "skating_ratio": 0.30,
            "skating_input": 0.32, "skating_real": 0.29, "jitter_ratio": 1.3, "export_bone_err_max": 1e-15}  # fmt: skip
    base.update(reslgan)
    return {("reslgan", "walk+turn"): base, ("identity", "walk+turn"): {"FMD": 1000.0}}


def test_goals_table_is_the_issue_list() -> None:
    assert [g.key for g in GOALS] == ["style", "style_pose", "action", "fmd", "path", "skating", "jitter", "bones",
                                     "contacts", "action_walk", "action_turn_left", "action_turn_right", "action_run",
                                     "lean", "lean_off", "heading", "posture_low", "posture_high",
                                     "posture_direction"]  # fmt: skip
    by = {g.key: g for g in GOALS}
    assert by["style"].threshold == 0.90 and by["style"].comparison == ">=" and by["style"].unit == "%"
    assert by["skating"].reference == {"columns": ["skating_real", "skating_input"], "combine": "max"}
    assert by["path"].threshold == 0.05 and by["bones"].threshold == 1e-6
    assert by["contacts"].threshold == 0.95 and by["contacts"].comparison == ">="
    assert [by[f"action_{a}"].column for a in ("walk", "turn_left", "turn_right", "run")] == [
        "CRA_walk", "CRA_turn_left", "CRA_turn_right", "CRA_run"]
    assert all(by[f"action_{a}"].threshold == 0.90 for a in ("walk", "turn_left", "turn_right", "run"))
    assert (by["lean"].column, by["lean"].threshold, by["lean"].comparison) == ("lean_kept", 0.6, ">=")
    assert (by["lean_off"].threshold, by["heading"].threshold, by["heading"].comparison) == (1.0, 8.0, "<=")
    assert [(by[k].column, by[k].threshold, by[k].comparison) for k in ("posture_low", "posture_high",
            "posture_direction")] == [("posture_share_min", 0.8, ">="), ("posture_share_max", 1.25, "<="),
                                      ("posture_cos_min", 0.8, ">=")]  # fmt: skip


def test_goals_judge_thresholds_and_references() -> None:
    rows = _rows()
    got = {g.key: goals_table.judge(g, rows[("reslgan", "walk+turn")], rows, "walk+turn") for g in GOALS}
    assert got["style"].met is True and got["style_pose"].met is False and got["action"].met is True
    assert got["fmd"].target == pytest.approx(250.0) and got["fmd"].met is True  # 25 % of identity's 1000
    assert got["skating"].target == pytest.approx(0.32) and got["skating"].met is True  # max(real 0.29, input 0.32)
    assert got["jitter"].met is False and got["path"].met is True and got["bones"].met is True
    # skating above both references, and a missing identity row: not met / not measurable
    worse = _rows(skating_ratio=0.33)
    del worse[("identity", "walk+turn")]
    assert goals_table.judge(GOALS[5], worse[("reslgan", "walk+turn")], worse, "walk+turn").met is False
    fmd = goals_table.judge(GOALS[3], worse[("reslgan", "walk+turn")], worse, "walk+turn")
    assert fmd.met is None and math.isnan(fmd.target)
    assert goals_table.judge(GOALS[0], None, worse, "run").met is None


def test_verdict_lines_and_sentence() -> None:
    lines = verdict_lines(_rows(), "reslgan", ("walk+turn", "run"))
    assert [line.label for line in lines] == [g.label for g in GOALS]
    assert lines[0].cells == [("90.0 %", "met"), ("n/a", "n/a")]
    assert lines[5].cells[0] == ("30.0 % (goal 32.0 %)", "met")  # a reference goal shows the number it was held to
    assert lines[4].cells[0] == ("0.04 cm", "met") and lines[7].cells[0] == ("1e-15 m", "met")
    text = verdict_sentence(lines, "reslgan", ("walk+turn", "run"))
    assert text.startswith("reslgan meets 6 of 8 measured goals on walk+turn and 0 of 0 on run; not met: ")
    assert "style recognised by the pose-only judge (walk+turn)" in text
    assert "jitter (× the input's) (walk+turn)" in text


def test_bad_goals_file_names_the_file_and_goal(tmp_path: Path) -> None:
    bad = tmp_path / "goals.yaml"
    bad.write_text("goals:\n  - {key: x, label: X, column: SRA, comparison: '>', goal: g, unit: '%', threshold: 1}\n")
    with pytest.raises(ValueError, match=r"goals\.yaml: goal 1 \(x\): comparison must be one of"):
        goals_table.load_goals(bad)
    bad.write_text("goals:\n  - {key: x, label: X, column: SRA, comparison: '>=', goal: g, unit: '%'}\n")
    with pytest.raises(ValueError, match="exactly one of threshold and reference"):
        goals_table.load_goals(bad)
    bad.write_text("goals:\n  - {key: x, label: X, column: SRA, comparison: '>=', goal: g, unit: '%', limit: 1}\n")
    with pytest.raises(ValueError, match=r"unknown keys \['limit'\]"):
        goals_table.load_goals(bad)


def test_numbers_read_with_units() -> None:
    assert quantity(0.335, "%") == "33.5 %" and quantity(1.0, "%") == "100 %"
    assert quantity(0.0003, "cm") == "0.03 cm" and quantity(1.33, "cm") == "133 cm"
    assert quantity(1751.23, "") == "1751" and quantity(8.4512, "m/s²") == "8.45 m/s²"
    assert quantity(1.149, "x") == "1.15 ×" and quantity(1e-15, "m") == "1e-15 m"
    assert quantity(math.nan, "%") == "n/a" and quantity(12, "%") == "12" and quantity("walk+turn") == "walk+turn"
    assert significant(1.943e-05) == "1.94e-5" and significant(0.3005294) == "0.301"
    t = table("t", [{"method": "reslgan", "SRA": 0.7321, "traj_end_err_m": 0.0123, "jitter": 6.54}],
              ["method", "SRA", "traj_end_err_m", "jitter"])
    assert t.headers == ["method", "SRA (%)", "path end error / 4 s (cm)", "jitter (m/s²)"]
    assert t.cells == [["reslgan", "73.2 %", "1.23 cm", "6.54 m/s²"]] and not t.folded


def test_report_reads_in_order(evaluated: Path) -> None:
    page = (evaluated / "report.html").read_text()
    order = [page.index(f'<section id="{s}">') for s in ("verdict", "motion", "styles", "tables", "more", "judges")]
    assert order == sorted(order)
    verdict = page[order[0] : order[1]]
    assert verdict.count("<tr><td>") == len(GOALS) and "reslgan meets " in verdict
    assert all(str(escape(g.label)) in verdict for g in GOALS) and ("✓ met" in verdict or "✗ not met" in verdict)
    # the Fig. 8 of the first style and the per-style bars come before the tables
    styles = page[order[2] : order[3]]
    assert styles.count("data:image/png;base64,") >= 3 and "per target style" in styles
    assert (evaluated / "figures" / "style_bars.png").stat().st_size > 0
    assert (evaluated / "figures" / "style_posture.png").stat().st_size > 0 and "the posture of each style" in styles
    controls = (evaluated / "controls.csv").read_text().splitlines()
    assert controls[0] == ",".join(CONTROL_COLUMNS) and [c.split(",")[0] for c in controls[1:]][:5] == list(CONTROLS)
    # tables: units, no raw float formatting, wide ones folded
    tables = page[order[3] : order[4]]
    assert "Style controls: goals" in tables and "--posture-strength 0: posture kept" in tables
    assert "<details><summary>Per method and action group" in tables and "SRA (%)" in tables
    cells = re.findall(r"<td>([^<]*)</td>", tables)
    assert cells and not [c for c in cells if re.fullmatch(r"-?\d+\.\d{5,}", c)], "unrounded numbers"
    assert "Judges per class" in page[order[5] :]


def test_report_player_holds_the_walk_and_every_style(evaluated: Path) -> None:
    page = (evaluated / "report.html").read_text()
    blob = re.search(r'<script type="application/json" id="motion-data">(.*?)</script>', page, re.S)
    assert blob is not None
    data = json.loads(blob.group(1))
    assert set(data["outputs"]) == {"tired", "zombie"} and data["method"] == "reslgan"
    assert data["clip"].startswith("neutral_walk_") and data["joints"] == 21 and data["fps"] == 30.0
    frames = len(data["input"]) // 63
    assert frames > 30 and len(data["contacts"]) == frames and all(len(c) == 4 for c in data["contacts"])
    assert all(len(v) == len(data["input"]) for v in data["outputs"].values())
    assert any(any(c) for c in data["contacts"])  # a walk plants its feet
    assert max(abs(v) for v in data["input"][1::3]) < 2500  # millimetres: heights of a person
    assert data["outputs"]["tired"] != data["input"]


def test_seed_summary_has_the_verdict(evaluated: Path, tmp_path: Path) -> None:
    from reslgan.evaluate.aggregate import read_headline
    from reslgan.evaluate.seeds import write_seed_summary

    dirs = []
    for seed in (0, 1):
        d = tmp_path / f"s{seed}"
        d.mkdir()
        shutil.copy(evaluated / "headline.csv", d / "headline.csv")
        dirs.append(d)
    write_seed_summary(dirs, [0, 1], tmp_path / "summary.md", tmp_path / "seeds.csv")
    text = (tmp_path / "summary.md").read_text()
    assert "## Verdict: reslgan (means over the seeds; goals: reslgan/evaluate/goals.yaml)" in text
    sra = next(r["SRA"] for r in read_headline(evaluated) if r["method"] == "reslgan" and r["group"] == "walk+turn")
    row = next(line for line in text.splitlines() if line.startswith("| style recognised (SRA) |"))
    assert f"{quantity(sra, '%')} ({'met' if sra >= 0.90 else 'not met'})" in row
    bones = next(line for line in text.splitlines() if line.startswith("| exported bone-length error |"))
    assert "n/a (n/a)" in bones  # not a headline column: not claimed either way


# ------------------------------------------------------------------------------------------ in a browser

CHROMIUM = os.environ.get("RESLGAN_CHROMIUM", "/usr/bin/chromium")
_PROBE = """<script>
window.addEventListener("load", function () { setTimeout(function () {
  function box(id) { var e = document.getElementById(id); return e ? e.getBoundingClientRect() : null; }
  function top(id) { var b = box(id); return b ? b.top + scrollY : -1; }
  function bottom(id) { var b = box(id); return b ? b.bottom + scrollY : -1; }
  var imgs = Array.prototype.slice.call(document.images), cv = document.getElementById("cv-out"), ink = 0;
  var player = document.getElementById("player");
  if (cv) { var d = cv.getContext("2d").getImageData(0, 0, cv.width, cv.height).data;
            for (var i = 3; i < d.length; i += 4) { if (d[i] > 0) { ink++; } } }
  var r = {innerWidth: innerWidth, scrollWidth: document.documentElement.scrollWidth,
           verdictBottom: bottom("verdict"), motionTop: top("motion"), playerBottom: bottom("player"),
           ready: player ? player.getAttribute("data-ready") : null, images: imgs.length,
           broken: imgs.filter(function (m) { return !(m.complete && m.naturalWidth > 0); }).length,
           ink: ink};
  var pre = document.createElement("pre"); pre.id = "probe"; pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
}, 500); });
</script>"""


def chromium(args: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", *args],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


@pytest.mark.slow
def test_report_in_chromium_at_1280(evaluated: Path, tmp_path: Path) -> None:
    if not os.access(CHROMIUM, os.X_OK):
        pytest.skip(f"Chromium not found at {CHROMIUM} (apt-get install chromium, or set RESLGAN_CHROMIUM)")
    page = tmp_path / "report.html"
    page.write_text((evaluated / "report.html").read_text().replace("</body>", _PROBE + "</body>"))
    out = chromium(["--window-size=1280,800", "--virtual-time-budget=10000", "--dump-dom", page.as_uri()])
    found = re.search(r'<pre id="probe">(.*?)</pre>', out.stdout)
    assert found is not None, out.stderr[-2000:]
    r = json.loads(found.group(1).replace("&quot;", '"'))
    assert r["innerWidth"] == 1280 and r["scrollWidth"] <= 1280, r  # no sideways scrolling
    assert 0 < r["verdictBottom"] <= 800, r  # the whole verdict on the first screen
    assert 0 < r["motionTop"] and r["playerBottom"] <= 1600, r  # the motion within the first two screens
    assert r["ready"] == "1" and r["ink"] > 500, r  # the player ran and drew the skeleton
    assert r["images"] >= 8 and r["broken"] == 0, r  # every figure and GIF decoded
    shot = tmp_path / "first_screen.png"
    chromium(["--window-size=1280,1600", f"--screenshot={shot}", "--virtual-time-budget=5000",
              (evaluated / "report.html").as_uri()])  # fmt: skip
    assert shot.stat().st_size > 10_000
    keep = os.environ.get("RESLGAN_REPORT_SCREENSHOT")  # to look at it: set a path
    if keep:
        shutil.copy(shot, keep)


def test_style_bars_want_one_row_per_style(tmp_path: Path) -> None:
    """The summary holds a row per style for each action group (walk+turn, run, all); given them all, the bars drew
    every style three times with the last group's value, so more than one row per style is an error."""
    from reslgan.evaluate.figures import style_bars

    rows = [{"method": "reslgan", "style": s, "group": g, "SRA": v, "SRA_pose": v}
            for s in ("old", "tired") for g, v in (("walk+turn", 0.9), ("run", 0.5), ("all", 0.75))]  # fmt: skip
    with pytest.raises(ValueError, match=r"more than one row per style \(old, tired\)"):
        style_bars(tmp_path / "bars.png", rows, "reslgan", [("SRA", "SRA")])
    walks = [r for r in rows if r["group"] == "walk+turn"]
    assert style_bars(tmp_path / "bars.png", walks, "reslgan", [("SRA", "SRA")]).stat().st_size > 0
