"""gridmap.Controller against `gridmap controller` replies on the same requests, in order
(the duty-cycle multiplexer and the LP's warm basis carry state from one request to the next)."""

import json
import random

import numpy as np
import pytest

import gridmap


def requests(count, p, n, seed):
    rng = random.Random(seed)
    # Positions with 4 decimals: serde_json (without its float_roundtrip feature) parses some
    # 17-digit decimals one ulp off, so the command would not see the floats Python holds.
    u = lambda: round(rng.uniform(0.5, 799.5), 4)  # noqa: E731
    out = []
    for k in range(count):
        req = {"positions_um": [u() for _ in range(p)], "targets_um": [u() for _ in range(p)]}
        if k % 7 == 3:
            req["modes"] = rng.randint(1, n)
        if k % 11 == 5:
            req["policy"] = "greedy"
        if k % 13 == 0:  # arrived: the target is where the particles are
            req["targets_um"] = list(req["positions_um"])
        out.append(req)
    return out


def cli_replies(cli, reqs, *args):
    text = "".join(json.dumps(r) + "\n" for r in reqs)
    return [json.loads(line) for line in cli("controller", *args, stdin=text).splitlines()]


@pytest.mark.parametrize("p,n,policy", [(2, 10, "lp"), (3, 8, "lp"), (2, 6, "greedy")])
def test_decisions_are_the_cli_replies(cli, p, n, policy):
    reqs = requests(300, p, n, seed=p * 100 + n)
    want = cli_replies(cli, reqs, "--modes", n, "--particles", p, "--policy", policy)
    c = gridmap.Controller(modes=n, particles=p, policy=policy)
    for req, reply in zip(reqs, want, strict=True):
        got = c.decide(req["positions_um"], req["targets_um"], modes=req.get("modes"),
                       policy=req.get("policy"))
        assert got == reply, req


def test_numpy_positions_and_errors():
    c = gridmap.Controller(modes=10)
    d = c.decide(np.array([100.0, 300.0]), np.array([300.0, 500.0]))
    assert len(d["weights"]) == 10 and d["rule"] in {"exact", "relaxed", "best-angle", "stuck", "arrived", "greedy"}
    with pytest.raises(ValueError, match="positions_um"):
        c.decide([100.0], [300.0, 500.0])
    with pytest.raises(ValueError, match="inside the channel"):
        c.decide([100.0, 900.0], [300.0, 500.0])
    with pytest.raises(ValueError, match="policy"):
        gridmap.Controller(policy="fastest")
