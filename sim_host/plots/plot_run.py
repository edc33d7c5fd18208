#!/usr/bin/env python3
"""Plots of one auv-sim results folder, like the paper's figures.

Usage: plot_run.py RESULTS_DIR
Reads RESULTS_DIR/timeseries.csv and metrics.json; writes path_3d.png (3-D path), errors.png
(tracking error per axis) and controls.png (generalized force per axis). The PNGs carry no
software/date metadata, so equal inputs give byte-identical files.
"""
import json
import os
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as exc:  # a clear message instead of a traceback
    sys.stderr.write(
        f"plot_run.py: {exc}: the plots need python3-matplotlib and python3-numpy "
        "(apt-get install python3-matplotlib), or run auv-sim with --no-plots\n")
    sys.exit(3)

DPI = 80
COLORS = {"full_model": "tab:green", "nominal_gsta": "tab:blue", "gsta_tde": "tab:red",
          "pid": "tab:orange"}
LABELS = {"full_model": "full model (oracle, eq 31)", "nominal_gsta": "nominal GSTA (eq 35)",
          "gsta_tde": "GSTA + TDE (eq 46)", "pid": "PID baseline"}
AXES = ["x", "y", "z", "yaw"]
BODY = ["u", "v", "w", "r"]
# timeseries.csv column suffixes (each name ends in its unit: sim_host/src/output.cpp)
POSE_COLS = ["x_m", "y_m", "z_m", "yaw_rad"]
FORCE_COLS = ["u_n", "v_n", "w_n", "r_nm"]
ERR_UNITS = ["m", "m", "m", "rad"]
FORCE_UNITS = ["N", "N", "N", "N m"]


def load(results_dir):
    path = os.path.join(results_dir, "timeseries.csv")
    with open(path, encoding="ascii") as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1)
    if data.ndim == 1:
        data = data[np.newaxis, :]
    cols = {name: data[:, i] for i, name in enumerate(header)}
    with open(os.path.join(results_dir, "metrics.json"), encoding="utf-8") as f:
        metrics = json.load(f)
    return cols, metrics


def label(m):
    name = m["name"]
    text = LABELS.get(name, name)
    if m["diverged"]:
        text += f" (diverged at {m['diverged_at_s']:g} s)"
    return text


def robust_limits(series):
    """y-limits that ignore runs that blew up, so the rest stay readable."""
    finite = [s[np.isfinite(s)] for s in series]
    finite = [s for s in finite if s.size]
    if not finite:
        return None
    lo = min(float(np.min(s)) for s in finite)
    hi = max(float(np.max(s)) for s in finite)
    pad = 0.05 * (hi - lo) if hi > lo else 1.0
    return lo - pad, hi + pad


def save(fig, path):
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def plot_path(cols, metrics, out):
    fig = plt.figure(figsize=(6.4, 5.6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(cols["ref_x_m"], cols["ref_y_m"], cols["ref_z_m"], color="black", lw=1.5,
            label="reference")
    for m in metrics["controllers"]:
        n = m["name"]
        if m["diverged"]:
            continue
        ax.plot(cols[f"{n}_x_m"], cols[f"{n}_y_m"], cols[f"{n}_z_m"], color=COLORS.get(n), lw=1.0,
                label=label(m))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m, down)")
    ax.invert_zaxis()
    ax.set_title(f"{metrics['scenario']}: 3-D path")
    ax.legend(loc="upper left", fontsize=7)
    save(fig, out)


def plot_per_axis(cols, metrics, out, kind):
    fig, axs = plt.subplots(4, 1, figsize=(7.0, 8.0), sharex=True)
    t = cols["t_s"]
    for i, ax in enumerate(axs):
        series = []
        for m in metrics["controllers"]:
            n = m["name"]
            key = f"{n}_e_{POSE_COLS[i]}" if kind == "error" else f"{n}_f_{FORCE_COLS[i]}"
            y = cols[key]
            ax.plot(t, y, color=COLORS.get(n), lw=0.8, label=label(m))
            if not m["diverged"]:
                series.append(y)
        lim = robust_limits(series)
        if lim is not None:
            ax.set_ylim(*lim)
        if kind == "error":
            ax.set_ylabel(f"e_{AXES[i]} ({ERR_UNITS[i]})")
        else:
            ax.set_ylabel(f"F_{BODY[i]} ({FORCE_UNITS[i]})")
        ax.grid(True, lw=0.3)
        if metrics.get("disturbance_start_s") is not None:
            ax.axvline(metrics["disturbance_start_s"], color="gray", lw=0.6, ls="--")
    axs[-1].set_xlabel("t (s)")
    axs[0].legend(loc="upper right", fontsize=7)
    title = "tracking error" if kind == "error" else "control input (body-frame force)"
    axs[0].set_title(f"{metrics['scenario']}: {title}")
    fig.tight_layout()
    save(fig, out)


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: plot_run.py RESULTS_DIR\n")
        return 2
    results_dir = argv[1]
    try:
        cols, metrics = load(results_dir)
    except (OSError, ValueError, KeyError) as exc:
        sys.stderr.write(f"plot_run.py: {results_dir}: {exc}\n")
        return 1
    plt.rcParams["svg.hashsalt"] = "auv-sim"
    plot_path(cols, metrics, os.path.join(results_dir, "path_3d.png"))
    plot_per_axis(cols, metrics, os.path.join(results_dir, "errors.png"), "error")
    plot_per_axis(cols, metrics, os.path.join(results_dir, "controls.png"), "control")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
