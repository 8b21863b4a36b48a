"""gridmap.map and gridmap.modes_table against the command line on the same inputs."""

import csv

import numpy as np
import pytest

import gridmap


def test_paper_grid_counts_match_the_paper_and_the_cli(cli):
    m = gridmap.map(modes=5)
    assert m.counts["interior"] == 14_696
    assert m.counts["interior"] + m.counts["boundary"] == 14_768
    assert m.classes.shape == (159, 159) and m.classes.dtype == np.uint8
    assert m.x_um[0] == 5.0 and m.x_um[-1] == 795.0
    # The array holds the counts.
    codes = np.bincount(m.classes.ravel(), minlength=4)
    assert [int(c) for c in codes] == [m.counts[n] for n in gridmap.CLASS_NAMES]
    want = cli.json("--modes", "5")
    for name in gridmap.CLASS_NAMES:
        assert m.counts[name] == want[name]
    assert m.percent == want["percent"]
    assert m.percent_closed == pytest.approx(58.4, abs=0.05)
    # Counts only (folded) give the same numbers.
    assert gridmap.map(modes=5, classes=False).counts == m.counts


def test_every_cell_equals_the_cli_csv(cli, tmp_path):
    path = tmp_path / "cells.csv"
    cli("--modes", "4", "--spacing", "10um", "--csv", path)
    m = gridmap.map(modes=4, spacing="10um")
    rows = list(csv.DictReader(open(path)))
    assert len(rows) == m.classes.size
    got = [gridmap.CLASS_NAMES[c] for c in m.classes.ravel()]
    assert got == [r["class"] for r in rows]
    assert [float(r["x1_um"]) for r in rows[:: m.classes.shape[0]]] == list(m.x_um)


def test_summary_is_the_cli_json(cli, tmp_path):
    want = cli.json("--modes", "6", "--hull", "closed", "--spacing", "8um", "--csv", tmp_path / "c.csv")
    got = gridmap.map(modes=6, hull="closed", spacing=8.0).summary
    for d in (want, got):
        d.pop("elapsed_ms")
    assert got == want


def test_modes_table_is_the_cli_rows(cli):
    want = cli.json("modes", "--to", "8", "--spacing", "10um")["rows"]
    assert gridmap.modes_table(to=8, spacing="10um") == want


def test_errors_are_python_exceptions_without_flags(tmp_path):
    with pytest.raises(ValueError, match="hull") as e:
        gridmap.map(hull="convex")
    assert "--" not in str(e.value)
    with pytest.raises(ValueError, match="spacing"):
        gridmap.map(spacing="5")  # no unit
    with pytest.raises(ValueError, match="modes"):
        gridmap.map(modes=0)
    with pytest.raises(FileNotFoundError):
        gridmap.Field.read(tmp_path / "missing.csv")


def test_every_library_word_becomes_a_keyword():
    for name, words in gridmap._gridmap._wording():
        text = f"x {words} y"
        assert gridmap._gridmap._keyworded(text) != text, name
        assert "--" not in gridmap._gridmap._keyworded(text), name
    # Negative control: a message without the library's words is left as it is.
    assert gridmap._gridmap._keyworded("no adapter opens") == "no adapter opens"


def test_progress_callback_hears_the_whole_run():
    seen = []
    gridmap.map(modes=3, spacing="10um", progress=lambda done, total: seen.append((done, total)))
    assert seen and seen[-1][0] == seen[-1][1]
    assert all(a <= b for (a, _), (b, _) in zip(seen, seen[1:]))


def test_progress_never_goes_back_with_a_slow_callback_on_many_workers():
    # A callback that holds the GIL for a while lets the workers queue up behind it: the
    # counts they carry must still reach the callback in order (workers that find it busy
    # skip their call, so a slow callback hears fewer calls), ending at the total: the
    # 159 rows of the grid.
    import time

    seen = []

    def slow(done, total):
        time.sleep(0.002)
        seen.append(done)

    gridmap.map(modes=6, spacing="5um", progress=slow)
    assert len(seen) >= 2 and seen[-1] == 159
    assert all(a < b for a, b in zip(seen, seen[1:])), seen
