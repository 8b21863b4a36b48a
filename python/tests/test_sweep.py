"""gridmap.sweep against `gridmap sweep --json` on the same inputs."""

import pandas as pd
import pytest

import gridmap


@pytest.mark.parametrize("positions", ["continuous", "grid"])
def test_sweep_records_are_the_cli_json(cli, positions):
    want = cli.json("sweep", "--particles", "2-4", "--modes", "2-9", "--samples", "400",
                    "--positions", positions, "--seed", "3", "--backend", "cpu")
    got = gridmap.sweep(particles=(2, 4), modes="2-9", samples=400, positions=positions, seed=3,
                        backend="cpu")
    assert got == want


def test_sweep_records_make_a_dataframe():
    df = pd.DataFrame(gridmap.sweep(particles=2, modes=(3, 6), samples=200))
    assert list(df["modes"]) == [3, 4, 5, 6]
    assert {"particles", "percent", "wilson_low", "wilson_high", "controllable", "uncertain"} <= set(df.columns)
    assert (df["wilson_low"] <= df["percent"]).all() and (df["percent"] <= df["wilson_high"]).all()


def test_sweep_refuses_a_backwards_range():
    with pytest.raises(ValueError, match="particles"):
        gridmap.sweep(particles=(5, 2))
