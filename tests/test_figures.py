"""The README's figures are the committed results files' (benchmarks/results/*.json).

The generated blocks of README.md (``<!-- figures:NAME -->``) must equal what
``benchmarks/figures.py`` renders from the results files, character for character, so a
number edited by hand or a results file changed without regenerating fails here (run
``python benchmarks/figures.py`` to regenerate). No timing is measured or asserted.
"""

import copy
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import figures  # noqa: E402

README = (ROOT / "README.md").read_text()
#: every file with generated blocks (README.md and the docs pages of figures.PAGES)
PAGES = "".join(Path(p).read_text() for p in figures.PAGES)


def test_every_block_is_in_the_readme_once():
    found = [m.group("name") for m in figures._BLOCK.finditer(PAGES)]
    assert sorted(found) == sorted(figures.BLOCKS)


@pytest.mark.parametrize("name", sorted(figures.BLOCKS))
def test_readme_block_equals_its_results(name):
    body = figures.blocks(PAGES)[name]
    assert body == figures.render(name), (
        f"README block {name!r} differs from benchmarks/results: run "
        "`python benchmarks/figures.py` (or fix the template there)")


def test_a_hand_edited_number_is_caught():
    body = figures.blocks(README)["performance"]
    i = next(i for i, ch in enumerate(body) if ch.isdigit() and i > body.index("| goal |"))
    edited = README.replace(body, body[:i] + str((int(body[i]) + 1) % 10) + body[i + 1:])
    assert edited != README
    assert figures.regenerate(edited) == README


def test_a_changed_results_file_is_caught_and_ranges_span_every_run():
    speed = copy.deepcopy(figures.load("speed"))
    key = "closed_loop_vs_numba_reference"
    speed["runs"][0][key] = 9.87
    speed["runs"][-1][key] = 0.12
    text = figures.render("performance", {"speed": speed})
    assert text != figures.blocks(README)["performance"]
    assert "| 0.12-9.87 (" in text  # min-max over the runs, at the printed precision


def test_span():
    assert figures.span([1.234, 1.236], ".2f") == "1.23-1.24"
    assert figures.span([1.2341, 1.2349], ".2f") == "1.23"  # equal when printed
    assert figures.span([3, 1, 2], ".0f") == "1-3"


def test_unknown_block_is_an_error():
    with pytest.raises(ValueError, match="unknown figures block"):
        figures.regenerate("<!-- figures:nope -->\nx\n<!-- /figures:nope -->")


def test_results_files_record_the_machine():
    for path in sorted((ROOT / "benchmarks" / "results").glob("*.json")):
        doc = json.loads(path.read_text())
        if path.stem == "reproduce":  # the output of `sftc reproduce --json` itself
            continue
        if path.stem == "backends":  # one machine per row (rows of earlier runs say when)
            assert all(r.get("machine") or r.get("measured") for r in doc["rows"])
            continue
        m = doc["machine"]
        assert m["date"] and m["cpu_count"] and m["python"] and m["packages"]["sftc"]


def test_backends_page_is_generated_from_its_results():
    backends = pytest.importorskip("backends")
    rows = json.loads((ROOT / "benchmarks" / "results" / "backends.json").read_text())["rows"]
    assert (ROOT / "docs" / "results" / "backends.md").read_text() == backends.markdown(rows)


def test_estimator_ratios_statistics(monkeypatch):
    # scripted wall times instead of the commands: per round each estimator's ratio to
    # the none of its own round; best-of is the fastest estimator round over the fastest
    # none round (not the smallest per-round ratio); the warm-up is not counted
    import numpy as np

    er = pytest.importorskip("estimator_ratios")
    walls = {"none": iter([99.0, 10.0, 8.0, 12.0]), "uio": iter([99.0, 11.0, 9.6, 12.6])}
    monkeypatch.setattr(er, "timed", lambda cmd: (next(walls[cmd[cmd.index("--estimators")
                                                                     + 1]]), 1.0))
    run = er.measure(["uio"], 20, 3, np.random.default_rng(0), "/nonexistent")
    assert run["wall_s"]["none"] == [10.0, 8.0, 12.0]
    assert run["ratio_rounds"]["uio"] == pytest.approx([1.1, 1.2, 1.05])
    assert run["ratio_median"]["uio"] == pytest.approx(1.1)
    assert run["ratio_best"]["uio"] == pytest.approx(9.6 / 8.0)
    assert er.command("ukf", 20, "D")[3:] == ["benchmark", "--runs", "20", "--estimators",
                                               "ukf", "--no-plots", "--out", "D"]
