"""Plots mars-identify's fit_series.csv: fitted against measured thrust and torques.

usage: /usr/bin/python3 plot_fit.py fit_series.csv fit.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(src, dst):
    with open(src, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit("empty series")
    t = [float(r["t_s"]) for r in rows]
    test = [r["test"] == "1" for r in rows]
    split = next((t[i] for i, x in enumerate(test) if x), None)
    panels = [("thrust", "N"), ("tau_x", "N m"), ("tau_y", "N m"), ("tau_z", "N m")]
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 9), sharex=True)
    for ax, (name, unit) in zip(axes, panels):
        meas = [float(r[name + "_meas"]) for r in rows]
        fit = [float(r[name + "_fit"]) for r in rows]
        ax.plot(t, meas, ".", ms=2, color="0.45", label="inferred from motion")
        ax.plot(t, fit, "-", lw=1.0, color="tab:blue", label="rotor model")
        if name != "thrust":
            comp = [float(r[name + "_comp"]) for r in rows]
            ax.plot(t, comp, "-", lw=0.8, color="tab:orange", label="near-hover + compensation")
        if split is not None:
            ax.axvline(split, color="k", ls="--", lw=0.8)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[0].set_title("mars-identify: fitted against measured (held-out part right of the dashed line)")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(dst, dpi=110)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
