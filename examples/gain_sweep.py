"""A gain sweep with a plot: how the tracking error of the KCO89 reference case (Kelly, Carelli &
Ortega 1989, section 4.4: their adaptive controller with the gradient law on their 2-link arm)
depends on the filter pole ``controller.lambda`` and the adaptation gain ``adaptation.gamma``.

`adaptarm.sweep` runs the grid's product over both cores (the engine's batch) and returns the
table, one row a run; this script plots the largest RMS position error after 0.5 s against
``lambda``, one line per ``gamma``, into ``gain_sweep.png`` and prints the best gains. With
``--folder`` the sweep also keeps its table (Parquet, CSV), its own plots, a report and the best
run there, and a second call with the same folder runs only what is missing.

    python examples/gain_sweep.py                       # 8 x 3 runs, out/gain_sweep/gain_sweep.png
    python examples/gain_sweep.py --points 20 --gammas 0.05,0.1,0.2,0.4,0.8
    python examples/gain_sweep.py --folder out/gain_sweep/sweep   # keep the table and the best run
                                                                  # (then: adaptarm run out/gain_sweep/sweep/best.toml)

The same sweep from the command line: ``adaptarm sweep kco89 --grid controller.lambda=log:3:100:8
--grid adaptation.gamma=0.05,0.2,0.8``. Needs ``pip install "adaptarm[sweep,plot]"``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import adaptarm

METRIC = "rms_error_after"  # the largest over the joints of the RMS error after output.metrics_after


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Runs the sweep and writes the plot; returns the numbers (and prints them)."""
    p = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("--points", type=int, default=8, help="lambda values, log-spaced over [--lambda-min, --lambda-max] (default 8)")
    p.add_argument("--lambda-min", type=float, default=3.0)
    p.add_argument("--lambda-max", type=float, default=100.0)
    p.add_argument("--gammas", default="0.05,0.2,0.8", help="comma-separated adaptation gains (default 0.05,0.2,0.8)")
    p.add_argument("--duration", type=float, default=None, help="seconds per run (default the scenario's 2 s)")
    p.add_argument("--out", default="out/gain_sweep", help="where gain_sweep.png goes (default out/gain_sweep)")
    p.add_argument("--folder", default=None, help="also keep the sweep (table, plots, report, best run) in this folder")
    args = p.parse_args(argv)

    base = adaptarm.scenarios.load("kco89")
    if args.duration is not None:
        base = base.with_values({"duration": args.duration})
    gammas = [float(g) for g in args.gammas.split(",") if g.strip()]
    grid = {"controller.lambda": f"log:{args.lambda_min}:{args.lambda_max}:{args.points}", "adaptation.gamma": gammas}
    table = adaptarm.sweep(base, grid=grid, folder=args.folder, metric=METRIC, progress=False)

    done = table[table["status"] == "completed"]
    best = adaptarm.sweeps.best_run(table, METRIC)

    from matplotlib.figure import Figure  # no pyplot: nothing is left open, no backend switched

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for gamma in gammas:
        rows = done[np.isclose(done["adaptation.gamma"], gamma)].sort_values("controller.lambda")
        ax.plot(rows["controller.lambda"], rows[METRIC], marker="o", label=f"gamma = {gamma:g}")
    ax.plot([best["controller.lambda"]], [best[METRIC]], marker="*", markersize=14, color="k", linestyle="none", label="best")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("controller.lambda (filter pole, 1/s)")
    ax.set_ylabel(f"max over joints of RMS error after {base.get('output.metrics_after'):g} s (rad)")
    ax.set_title(f"{base.name}: {len(table)} runs, {len(done)} completed")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    png = Path(args.out) / "gain_sweep.png"
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=100)

    out: dict[str, Any] = {
        "runs": len(table),
        "completed": len(done),
        "best_lambda": float(best["controller.lambda"]),
        "best_gamma": float(best["adaptation.gamma"]),
        "best_error": float(best[METRIC]),
        "worst_error": float(done[METRIC].max()),
        "png": png,
        "table": table,
    }
    print(f"{base.name}: {out['runs']} runs ({out['completed']} completed) over controller.lambda x adaptation.gamma")
    print(f"best: lambda = {out['best_lambda']:.4g}, gamma = {out['best_gamma']:g}: {METRIC} = {out['best_error']:.3g} rad (worst {out['worst_error']:.3g} rad)")
    print(f"wrote {png}" + (f"; the sweep is kept in {args.folder}" if args.folder else ""))
    return out


if __name__ == "__main__":
    main()
