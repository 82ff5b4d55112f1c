#!/usr/bin/python3
"""PNG plots of a mars_campaign report directory, from its CSVs (Debian's python3-matplotlib)."""
import csv
import glob
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main(out):
    fig_dir = os.path.join(out, "figures")
    roc = rows(os.path.join(fig_dir, "roc.csv"))
    attacks = [a for a in dict.fromkeys(r["attack"] for r in roc) if "-k" not in a]
    fig, axes = plt.subplots(1, len(attacks), figsize=(4 * len(attacks), 3.6), squeeze=False)
    for ax, attack in zip(axes[0], attacks):
        for det in ("standard chi2", "standard CUSUM", "MARS CUSUM"):
            pts = sorted((float(r["far"]), float(r["tdr"])) for r in roc if r["attack"] == attack and r["detector"] == det)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker=".", label=det)
        ax.set_xscale("symlog", linthresh=1e-3)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.set_title(attack)
        ax.set_xlabel("false-alarm rate")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("true-detection rate")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "roc.png"), dpi=110)

    files = sorted(glob.glob(os.path.join(fig_dir, "altitude_*.csv")))
    attacks = sorted({os.path.basename(f)[:-4].split("_", 2)[2] for f in files})
    fig, axes = plt.subplots(1, max(1, len(attacks)), figsize=(4 * max(1, len(attacks)), 3.4), squeeze=False)
    for ax, attack in zip(axes[0], attacks):
        for f in files:
            method = os.path.basename(f)[:-4].split("_", 2)[1]
            if not f.endswith("_" + attack + ".csv"):
                continue
            d = rows(f)
            ax.plot([float(r["t_s"]) for r in d], [float(r["alt_m"]) for r in d], label=method)
        ax.axvline(10.0, color="k", lw=0.8, ls="--")
        ax.set_title(attack)
        ax.set_xlabel("t, s")
        ax.set_ylim(-0.5, 12)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("altitude, m")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "altitude.png"), dpi=110)

    fig, ax = plt.subplots(figsize=(6, 3.4))
    for f in sorted(glob.glob(os.path.join(fig_dir, "tracking_*.csv"))):
        d = rows(f)
        ax.plot([float(r["x_m"]) for r in d], [float(r["y_m"]) for r in d], label=os.path.basename(f)[9:-4])
    ax.set_xlabel("north, m")
    ax.set_ylabel("east, m")
    ax.set_title("10 m tracking under attack (MARS)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(fig_dir, "tracking.png"), dpi=110)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "report")
