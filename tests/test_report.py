"""The Markdown + HTML report writer."""

from __future__ import annotations

import base64
import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import numpy as np
import pytest
from matplotlib.figure import Figure

from fake_runs import make_fake_run
from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.report.document import (
    ReportSection,
    Table,
    format_cell,
    markdown_to_html,
    write_report,
)
from swarmpc.viz import figures as plots
from swarmpc.viz.common import save_figure

MD_IMAGE = re.compile(r"!\[(?P<alt>[^\]]*)\]\((?P<link>[^)]+)\)")


class _Collector(HTMLParser):
    """Collects tags, image sources, links and text; checks every tag is closed."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.hrefs: list[str] = []
        self.tags: list[str] = []
        self.stack: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        values = dict(attrs)
        if tag == "img":
            self.images.append(values.get("src") or "")
        if tag == "a":
            self.hrefs.append(values.get("href") or "")
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag: str) -> None:
        assert self.stack and self.stack[-1] == tag, f"</{tag}> closes {self.stack[-1:]}"
        self.stack.pop()

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _png(path: Path) -> Path:
    fig = Figure(figsize=(1.5, 1.0))
    fig.add_subplot().plot([0, 1], [1, 0])
    return save_figure(fig, path, dpi=40)


@pytest.fixture
def sections(tmp_path: Path) -> list[ReportSection]:
    figures = tmp_path / "run 1" / "figures"
    first, second = _png(figures / "ground_tracks.png"), _png(figures / "centre error.png")
    table = Table(
        title="Solves per UAV <Table 5>",
        headers=("uav", "with triggering", "without", "ratio"),
        rows=(("uav1", 203, 400, 0.5075), ("uav|2", np.int64(190), 400, float("nan"))),
        note="Paper: about **200** per UAV.",
    )
    return [
        ReportSection(
            title="Example 1 & <friends>",
            text_md="Target: *converges* in `22 s`.\n\n- first <b>item</b>\n- second\n\n"
            "See [the paper](https://doi.org/10.1016/j.cja.2020.02.009).",
            tables=(table,),
            figures=(first, second),
            captions=("Ground tracks (Fig. 22)",),
        ),
        ReportSection(title="Notes", text_md="```\nx < y\n```"),
    ]


def test_markdown_links_resolve(tmp_path: Path, sections: list[ReportSection]) -> None:
    out = tmp_path / "report"
    md_path, html_path = write_report(out, "Reproduction <report>", sections)
    assert md_path == out / "report.md" and html_path == out / "report.html"
    text = md_path.read_text(encoding="utf-8")
    links = MD_IMAGE.findall(text)
    assert len(links) == 2
    for _alt, link in links:
        assert not Path(unquote(link)).is_absolute()
        assert (out / unquote(link)).resolve().is_file()
    assert "![Ground tracks (Fig. 22)](" in text and "*Centre error*" in text
    assert "| uav\\|2 | 190 | 400 | — |" in text
    assert "| --- | ---: | ---: | ---: |" in text
    assert text.startswith("# Reproduction <report>\n")


def test_html_is_self_contained_and_escaped(tmp_path: Path, sections: list[ReportSection]) -> None:
    _, html_path = write_report(tmp_path / "report", "Reproduction <report>", sections)
    page = html_path.read_text(encoding="utf-8")
    parser = _Collector()
    parser.feed(page)
    parser.close()
    assert parser.stack == [], f"unclosed tags {parser.stack}"
    assert len(parser.images) == 2
    expected = (tmp_path / "run 1" / "figures" / "ground_tracks.png").read_bytes()
    assert parser.images[0] == "data:image/png;base64," + base64.b64encode(expected).decode()
    assert all(src.startswith("data:image/png;base64,") for src in parser.images)
    # Nothing is fetched from elsewhere: no external scripts, stylesheets or images.
    assert "<script" not in page and "<link" not in page
    assert all(h.startswith(("#", "https://")) for h in parser.hrefs)
    assert "Reproduction &lt;report&gt;" in page
    assert "Example 1 &amp; &lt;friends&gt;" in page
    assert "first &lt;b&gt;item&lt;/b&gt;" in page and "<b>" not in page
    assert "Solves per UAV &lt;Table 5&gt;" in page
    assert "<em>converges</em>" in page and "<code>22 s</code>" in page
    assert "<strong>200</strong>" in page
    assert '<td class="num">0.5075</td>' in page and "<td>uav|2</td>" in page
    assert "<pre><code>x &lt; y</code></pre>" in page
    assert parser.tags.count("table") == 1 and parser.tags.count("section") == 2
    assert "nav" in parser.tags


def test_missing_figure_is_an_error(tmp_path: Path) -> None:
    section = ReportSection("A", figures=(tmp_path / "nope.png",))
    with pytest.raises(SwarmpcError, match=r"nope\.png not found"):
        write_report(tmp_path, "t", [section])


def test_table_rows_must_match_headers() -> None:
    with pytest.raises(ValueError, match="row 0 has 1 cells, expected 2"):
        Table("t", ("a", "b"), (("x",),))


def test_report_rewrites_atomically(tmp_path: Path) -> None:
    write_report(tmp_path, "t", [ReportSection("A", "one")])
    write_report(tmp_path, "t", [ReportSection("A", "two")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html", "report.md"]
    assert "two" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize(
    ("value", "text"),
    [(None, "—"), (float("nan"), "—"), (True, "yes"), (3, "3"), (np.int64(7), "7"),
     (22.0, "22"), (0.123456, "0.1235"), (1.5e-5, "1.500e-05"), (2.5e7, "2.500e+07"),
     (np.float32(1.25), "1.25"), ("E2;E7", "E2;E7"), (float("inf"), "∞")],
)  # fmt: skip
def test_format_cell(value: object, text: str) -> None:
    assert format_cell(value) == text


def test_markdown_subset() -> None:
    html = markdown_to_html("# Head\npara *a* and **b**\n\n1. one\n2. two\n\n[x](javascript:alert)")
    assert "<h3>Head</h3>" in html
    assert "<p>para <em>a</em> and <strong>b</strong></p>" in html
    assert "<ol><li>one</li><li>two</li></ol>" in html
    assert 'href="#"' in html and "javascript" not in html


def test_report_from_run_figures(tmp_path: Path) -> None:
    """End to end: a run folder, its figures, and a report that embeds them."""
    run = RunData.load(make_fake_run(tmp_path, steps=12, zones=False, triggered=False))
    fig = plots.plot_centre_error(run)
    figure = save_figure(fig, run.folder / "figures" / "centre_error.png", dpi=40)
    md_path, html_path = write_report(
        tmp_path / "out", run.name, [ReportSection("Run", figures=(figure,))]
    )
    (link,) = [m["link"] for m in MD_IMAGE.finditer(md_path.read_text())]
    assert (md_path.parent / unquote(link)).resolve() == figure.resolve()
    assert "data:image/png;base64," in html_path.read_text()


def test_solves_table_reports_new_plan_messages_when_counted():
    from types import SimpleNamespace as Record

    from swarmpc.report.sections import _solves_table

    def summary(solves, new_plans, network=True):
        # Only the fields the table reads, as attributes like the typed Summary's.
        net = Record(per_uav={"uav1": Record(new_plans=new_plans)}) if network else None
        return Record(
            uavs=["uav1"],
            solves={"uav1": Record(total=solves, without_triggering=40)},
            network=net,
        )

    s = {"trig": summary(12, 13), "untrig": summary(40, 40)}
    table = _solves_table(5, s, "A", {"A": ("trig", "untrig")})
    assert table.title == "Table 5 — solves per UAV (Cases A)"
    assert table.rows[0][5:] == (13, 40, "32%")
    old = {"trig": summary(12, 13, network=False)}
    assert _solves_table(5, old, "A", {"A": ("trig", "none")}).rows[0][5:] == ("—", 40, "—")
