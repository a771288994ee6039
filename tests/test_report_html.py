"""The study report writer: what a person opening report.html sees, checked in headless Chromium."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd
import pytest

from cosim.report_html import Report, Section, Verdict, read_render_check, write_report
from browser import dump_dom


def _figure(path):
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(path)
    plt.close(fig)


def _report(figures):
    table = pd.DataFrame({"line_length": [2.0, 10.0], "mse_force": [1.5, float("nan")]})
    return Report("A study", [Section("Results", paragraphs=["Text <with> markup"], figures=figures,
                                      tables=[("MSE", table)],
                                      verdicts=[Verdict("claim one", True, "1 < 2"),
                                                Verdict("claim two", False, "3 > 2")])])


def test_report_renders_every_figure_and_fills_every_cell(tmp_path):
    _figure(tmp_path / "a.png")
    page = write_report(_report([("first", "a.png"), ("again, by absolute path", tmp_path / "a.png")]),
                        tmp_path / "report.html")
    text = page.read_text()
    assert "Text &lt;with&gt; markup" in text and "does not hold" in text and "n/a" in text
    seen = read_render_check(dump_dom(page))
    assert seen["checked"] == "yes"
    assert seen["figures"] == seen["figures-shown"] == 2
    assert seen["tables"] == 1 and seen["cells"] == 4 and seen["cells-empty"] == 0


def test_browser_check_sees_a_figure_that_does_not_render(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"not a png")
    page = write_report(_report([("broken", "broken.png")]), tmp_path / "report.html")
    seen = read_render_check(dump_dom(page))
    assert seen["figures"] == 1 and seen["figures-shown"] == 0


def test_missing_figure_is_refused_and_nothing_is_written(tmp_path):
    with pytest.raises(FileNotFoundError, match="report figure 'gone'"):
        write_report(_report([("gone", "gone.png")]), tmp_path / "report.html")
    assert list(tmp_path.iterdir()) == []
