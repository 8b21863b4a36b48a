"""gridmap.steer and gridmap.trajectory against the command line's reports."""

import numpy as np
import pytest

import gridmap


def test_steer_is_the_cli_run(cli):
    want = cli.json("steer", "--from", "100um,300um", "--to", "300um,200um", "--modes", "5")
    r = gridmap.steer([100.0, 300.0], [300.0, 200.0], modes=5)
    assert r.reached
    assert r.report == want
    assert r.x_um.shape == (len(r.t_s), 2) and r.weights.shape == (len(r.t_s) - 1, 5)
    assert (np.diff(r.t_s) > 0).all()
    assert list(r.x_um[-1]) == want["end_um"] and r.reached == want["reached"]


def test_trajectory_is_the_cli_report(cli):
    want = cli.json("trajectory", "--from", "100um,250um", "--schedule", "3:2s,1:until-settled")
    t = gridmap.trajectory([100.0, 250.0], [(3, "2s"), (1, "until-settled")], samples=50)
    assert t.report == want
    assert t.x_um.shape == (len(t.t_s), 2) and list(t.x_um[0]) == pytest.approx([100.0, 250.0])
    assert set(t.mode.tolist()) == {1, 3}
    assert (np.diff(t.t_s) >= 0).all()
