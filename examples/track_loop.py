#!/usr/bin/env python3
"""A lab's tracking loop against `gridmap controller`, with a simulated plant.

Each frame: "track" the particles (the plant's true positions plus Gaussian tracking noise),
send them with the targets to the controller as one JSON line, read the reply, play its mode
for one control step on the plant (the paper's closed-form motion under one mode), repeat.
When every particle is within the tolerance of its target, a new random target is drawn.

Malformed lines are interleaved at random frames: each must get an {"error": ...} reply, and
the controller must keep serving. The script prints one JSON summary line and exits non-zero
if any good request got an error or any malformed one was not answered with one.

    python3 examples/track_loop.py --gridmap target/release/gridmap --requests 10000
    python3 examples/track_loop.py --tcp          # the same over a loopback TCP socket

Only the standard library is used.
"""

import argparse
import json
import math
import os
import random
import shutil
import socket
import statistics
import subprocess
import sys
import time

# The defaults of gridmap's model (`gridmap --help`): water, H = 800 um, contrast 0.17,
# E_ac = 10 J/m^3, radii 1 um, 2 um, then 1.5 um.
H_UM = 800.0
VISCOSITY = 0.89e-3
CONTRAST = 0.17
ENERGY = 10.0


def radius_um(i):
    return [1.0, 2.0][i] if i < 2 else 1.5


def coefficient(i):
    """A_i in 1/s (scaled coordinates): pi a^2 Phi E / (2 H^2 eta)."""
    a = radius_um(i) * 1e-6
    h = H_UM * 1e-6
    return math.pi * a * a * CONTRAST * ENERGY / (2.0 * h * h * VISCOSITY)


def cell_flow(y0, s):
    """Inside a cell, tan(pi y) scales by exp(s): the closed form of dy/dt = A u^2 sin(2 pi y)."""
    if y0 <= 0.0 or y0 >= 1.0 or y0 == 0.5:
        return y0
    upper = y0 > 0.5
    d0 = 1.0 - y0 if upper else y0
    g = math.log(math.tan(math.pi * d0)) + s
    if g <= 0.0:
        d = math.atan(math.exp(g)) / math.pi
    else:
        d = 0.5 - math.atan(math.exp(-g)) / math.pi
    return 1.0 - d if upper else d


def flow(x_um, mode, t):
    """Every particle after t seconds of `mode` (None: silence)."""
    if mode is None:
        return list(x_um)
    out = []
    for i, x in enumerate(x_um):
        z = mode * x / H_UM
        j = math.floor(z)
        s = 2.0 * math.pi * coefficient(i) * mode * mode * t
        out.append((j + cell_flow(z - j, s)) / mode * H_UM)
    return out


def same_side_target(rng, x_um):
    """A target on the same side of the channel's middle (a node of every mode) as x."""
    return [rng.uniform(5.0, H_UM / 2 - 5.0) if x < H_UM / 2 else rng.uniform(H_UM / 2 + 5.0, H_UM - 5.0) for x in x_um]


class Lines:
    """One JSON line out, one line back: over the controller's stdin/stdout or a socket."""

    def __init__(self, args):
        cmd = [args.gridmap, "controller", "--modes", str(args.modes), "--particles", str(args.particles),
               "--step", f"{args.step}s"]
        if args.tcp:
            cmd += ["--listen", "127.0.0.1:0", "--connections", "1"]
            self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=subprocess.PIPE, text=True)
            line = self.proc.stderr.readline()
            if not line.startswith("listening on "):
                raise SystemExit(f"the controller did not listen: {line!r}")
            host, port = line.split()[-1].rsplit(":", 1)
            self.sock = socket.create_connection((host, int(port)), timeout=30)
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.reader = self.sock.makefile("r", encoding="utf-8")
            self.send = lambda text: self.sock.sendall((text + "\n").encode())
        else:
            self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
            self.reader = self.proc.stdout

            def send(text):
                self.proc.stdin.write(text + "\n")
                self.proc.stdin.flush()
            self.send = send

    def ask(self, text):
        self.send(text)
        line = self.reader.readline()
        if not line:
            raise SystemExit("the controller closed the connection")
        return json.loads(line)

    def close(self):
        if hasattr(self, "sock"):
            # The file made from the socket holds it open too: close both.
            self.reader.close()
            self.sock.close()
        else:
            self.proc.stdin.close()
        return self.proc.wait(timeout=30)


MALFORMED = [
    "",
    "not json",
    "{",
    "[]",
    '{"positions_um": [1, 2]}',
    '{"positions_um": "here", "targets_um": [1, 2]}',
    '{"positions_um": [100, 200, 300], "targets_um": [1, 2]}',
    '{"positions_um": [-5, 200], "targets_um": [100, 200]}',
    '{"positions_um": [100, 200], "targets_um": [100, 9000]}',
    '{"positions_um": [100, 200], "targets_um": [100, 200], "modes": 0}',
    '{"positions_um": [100, 200], "targets_um": [100, 200], "policy": "magic"}',
    '{"positions_um": [100, 200], "targets_um": [100, 200], "unknown": 1}',
    '{"positions_um": [NaN, 200], "targets_um": [100, 200]}',
]


def find_gridmap(given):
    """The binary to run: `given`, else gridmap on PATH, else this checkout's build; a one-line
    error (exit 2) where there is none, instead of a traceback from subprocess."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    candidates = [given] if given else [shutil.which("gridmap"),
                                        os.path.join(root, "target", "release", "gridmap"),
                                        os.path.join(root, "target", "debug", "gridmap")]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    where = f"'{given}' is not an executable file" if given else \
        "no gridmap on PATH and no build in target/release or target/debug"
    print(f"error: --gridmap: {where}: build it (cargo build --release) or pass --gridmap PATH",
          file=sys.stderr)
    sys.exit(2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gridmap", default=None,
                    help="the gridmap binary (default: gridmap on PATH, else this checkout's target/release "
                         "or target/debug build)")
    ap.add_argument("--requests", type=int, default=10000, help="good requests to send")
    ap.add_argument("--malformed", type=int, default=100, help="malformed lines to interleave")
    ap.add_argument("--modes", type=int, default=10)
    ap.add_argument("--particles", type=int, default=2)
    ap.add_argument("--step", type=float, default=0.2, help="control step, s")
    ap.add_argument("--tracking-noise", type=float, default=0.5, help="um")
    ap.add_argument("--tolerance", type=float, default=5.0, help="um")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--tcp", action="store_true", help="talk over a loopback TCP socket")
    args = ap.parse_args()
    args.gridmap = find_gridmap(args.gridmap)

    rng = random.Random(args.seed)
    lines = Lines(args)
    x = [rng.uniform(20.0, H_UM - 20.0) for _ in range(args.particles)]
    target = same_side_target(rng, x)
    bad_at = set(rng.sample(range(args.requests), min(args.malformed, args.requests)))
    latencies, good_errors, bad_answered, reached, modes_played = [], 0, 0, 0, {}
    first_error = None
    for k in range(args.requests):
        if k in bad_at:
            reply = lines.ask(MALFORMED[k % len(MALFORMED)])
            bad_answered += "error" in reply
        seen = [min(max(v + rng.gauss(0.0, args.tracking_noise), 0.0), H_UM) for v in x]
        request = json.dumps({"positions_um": seen, "targets_um": target, "id": k})
        t0 = time.perf_counter()
        reply = lines.ask(request)
        latencies.append(time.perf_counter() - t0)
        if "error" in reply or reply.get("id") != k:
            good_errors += 1
            first_error = first_error or reply
            continue
        mode = reply["mode"]
        modes_played[str(mode)] = modes_played.get(str(mode), 0) + 1
        x = flow(x, mode, args.step)
        if max(abs(a - b) for a, b in zip(x, target)) <= args.tolerance:
            reached += 1
            target = same_side_target(rng, x)
    code = lines.close()
    summary = {
        "requests": args.requests,
        "transport": "tcp" if args.tcp else "stdio",
        "good_request_errors": good_errors,
        "malformed_sent": len(bad_at),
        "malformed_answered_with_error": bad_answered,
        "targets_reached": reached,
        "median_round_trip_us": 1e6 * statistics.median(latencies),
        "p99_round_trip_us": 1e6 * sorted(latencies)[int(0.99 * (len(latencies) - 1))],
        "controller_exit": code,
        "modes_played": modes_played,
    }
    if first_error:
        summary["first_error"] = first_error
    print(json.dumps(summary))
    ok = good_errors == 0 and bad_answered == len(bad_at) and code == 0
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
