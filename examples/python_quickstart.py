#!/usr/bin/env python3
"""gridmap from Python, as a scientist would use it: the paper's map with a matplotlib figure,
a sweep into pandas, a chip's field given as arrays, and a closed-loop steering run.

    pip install ./python            # from the checkout (needs a Rust toolchain)
    python examples/python_quickstart.py --out figures/
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import gridmap  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("figures"), help="folder for the figures")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    # 1. The paper's map (fig:grid): modes 1..5 on the 5 um grid of an 800 um channel.
    m = gridmap.map(modes=5, spacing="5um", height="800um")
    print(f"map: {m.counts}  locally controllable {m.percent:.2f} % (closed hull {m.percent_closed:.2f} %)")
    colours = matplotlib.colors.ListedColormap(["#2a9d8f", "#e9c46a", "#e76f51", "#264653"])
    fig, ax = plt.subplots(figsize=(5, 4.5))
    extent = [m.x_um[0], m.x_um[-1], m.x_um[0], m.x_um[-1]]
    im = ax.imshow(m.classes.T, origin="lower", extent=extent, cmap=colours, vmin=-0.5, vmax=3.5)
    cbar = fig.colorbar(im, ticks=range(4))
    cbar.ax.set_yticklabels(gridmap.CLASS_NAMES)
    ax.set(xlabel="x1 (um)", ylabel="x2 (um)", title=f"modes 1-5: {m.percent:.1f} % interior")
    fig.savefig(args.out / "map.png", dpi=120, bbox_inches="tight")
    plt.close(fig)

    # 2. A sweep over particle and mode counts into pandas.
    df = pd.DataFrame(gridmap.sweep(particles=(2, 4), modes=(2, 12), samples=1000, seed=1))
    table = df.pivot(index="modes", columns="particles", values="percent")
    print("sweep (% locally controllable; rows N, columns p):")
    print(table.round(1).to_string())
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for p, rows in df.groupby("particles"):
        ax.errorbar(rows["modes"], rows["percent"],
                    yerr=[rows["percent"] - rows["wilson_low"], rows["wilson_high"] - rows["percent"]],
                    label=f"p = {p}", capsize=2)
    ax.set(xlabel="modes N", ylabel="locally controllable (%)")
    ax.legend()
    fig.savefig(args.out / "sweep.png", dpi=120, bbox_inches="tight")
    plt.close(fig)

    # 3. A chip's field from arrays (here synthetic forces in pN, as a COMSOL export read with
    #    numpy.loadtxt would give: x, then one column per mode).
    x = np.linspace(0.0, 800.0, 321)
    forces = np.stack([np.sin(2 * np.pi * u * x / 800.0 + 0.15 * u * x / 800.0) for u in range(1, 6)], axis=1)
    chip = gridmap.Field.from_arrays(x, forces, unit="pN")
    c = gridmap.map(modes=5, field=chip)
    print(f"chip field ({chip.modes} modes, {chip.quantity}): {c.percent:.2f} % interior, ideal {m.percent:.2f} %")

    # 4. Steering two particles to their targets in closed loop, and the controller in-process.
    run = gridmap.steer([100.0, 300.0], [300.0, 200.0], modes=5)  # README "Steering"
    print(f"steer: reached={run.reached} in {run.report['time_s']:.1f} s, {len(run.t_s) - 1} control steps")
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for i in range(run.x_um.shape[1]):
        ax.plot(run.t_s, run.x_um[:, i], label=f"particle {i + 1}")
    ax.set(xlabel="t (s)", ylabel="position (um)")
    ax.legend()
    fig.savefig(args.out / "steer.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    decision = gridmap.Controller(modes=5).decide([100.0, 300.0], [300.0, 500.0])
    print(f"controller: play mode {decision['mode']} (rule {decision['rule']}, margin {decision['margin']:.3g})")

    # 5. The certified interior test on any vectors: do these 6 directions positively span R^3?
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    r = gridmap.interior(dirs)
    print(f"interior: {r.verdicts[0]} (certified {bool(r.certified[0])}); without the last: "
          f"{gridmap.interior(dirs[:-1]).verdicts[0]}")
    print(f"figures in {args.out}")


if __name__ == "__main__":
    main()
