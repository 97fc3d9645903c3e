"""docs/reproduction.md and docs/img/ are what scripts/reproduce.sh regenerates.

Deterministic and fast: the Markdown must be exactly the rendering of the committed data
(docs/img/reproduction.json); every committed PNG carries the fingerprint of the data it shows;
and a quick regeneration (the showcase runs with their figures, plus one point of every sweep)
must give the committed numbers and figure fingerprints again. `scripts/reproduce.sh --check`
does the same for every run of the study.
"""
from __future__ import annotations

import copy
import json
import re

import pytest

from reproduction import report, study

DATA = json.loads(report.DATA.read_text())


def test_report_is_the_rendering_of_its_data():
    assert report.render(DATA) == report.DOC.read_text(), (
        "docs/reproduction.md differs from the rendering of docs/img/reproduction.json: "
        "rerun scripts/reproduce.sh")


def test_every_figure_of_the_report_is_committed_with_its_data():
    text = report.DOC.read_text()
    referenced = set(re.findall(r"\]\(img/([^)]+)\)", text))
    assert referenced == set(DATA["figures"])
    for name, info in DATA["figures"].items():
        path = report.IMG_DIR / name
        assert path.stat().st_size > 10_000, name
        assert report.png_fingerprint(path) == info["data_sha256"], name


def test_table4_is_beside_duavs_numbers():
    text = report.DOC.read_text()
    for c, value in study.PAPER_TABLE4.items():
        assert repr(value) in text
        assert f"{DATA['showcases']['baseline'][c]['rmse_mm']:.4f}" in text
    # Every sweep point of the study is in the data, and the data are every sweep point.
    assert set(DATA["cases"]) == {c.key for c in study.all_cases()}


@pytest.mark.parametrize("showcase, controller, value", [
    # Were the SMC behind the prefilter at Table 4's value, the report's case against that
    # reading (the SMC then scores the filter's RMSE) would be wrong.
    ("prefilter", "smc", study.PAPER_TABLE4["smc"]),
    # Were the committed SMC far from Table 4, "close, not reproduced" and the reason given for
    # the committed reading would be wrong.
    ("baseline", "smc", 2 * study.PAPER_TABLE4["smc"]),
    # Were the committed F-SMFC a smooth tracking loop, the limit-cycle explanation would be.
    ("baseline", "fsmfc", study.PAPER_TABLE4["fsmfc"]),
])
def test_a_sentence_the_data_no_longer_support_stops_the_rendering(showcase, controller, value):
    changed = copy.deepcopy(DATA)
    changed["showcases"][showcase][controller]["rmse_mm"] = value
    if controller == "fsmfc":
        changed["showcases"][showcase][controller]["time_saturated_s"] = 0.0
    with pytest.raises(report.OutOfDate):
        report.render(changed)


@pytest.mark.parametrize("value, verdict", [(12.72049 * 1.019, "reproduced"),
                                            (12.72049 * 0.95, "close, not reproduced"),
                                            (12.72049 * 1.2, "not reproduced")])
def test_verdict_bands(value, verdict):
    assert report.Renderer(DATA).verdict(value, 12.72049) == verdict


def test_quick_regeneration_gives_the_committed_numbers_and_figures(duav_run):
    problems = report.check(duav_run, jobs=2, quick=True, log=lambda *a: None)
    assert not problems, "\n".join(problems)
