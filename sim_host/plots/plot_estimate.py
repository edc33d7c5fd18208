#!/usr/bin/env python3
"""The firmware's estimate against the truth, from one `auv-sim can` run's can_steps.csv.

Usage: plot_estimate.py CAN_STEPS_CSV OUT_PREFIX [--title TEXT]
Writes OUT_PREFIX_estimate_vs_truth.png (x, y, z, psi, u, v, w, r: estimate and truth against
time) and OUT_PREFIX_estimate_error.png (estimate - truth, yaw wrapped, with the +-2 sigma band
from the std_* columns). Rows without an estimate (before the firmware has one, or a two-process
run) are left out; a file without any std_* value gives the error plot without a band. Exit
code 2 for a file that is not a can_steps.csv with an estimate, 3 without matplotlib. The PNGs
carry no software/date metadata, so equal inputs give byte-identical files.
"""
import argparse
import math
import sys

STATES = [("x_m", "x", "m"), ("y_m", "y", "m"), ("z_m", "z", "m"), ("psi_rad", "psi", "rad"),
          ("u_m_s", "u", "m/s"), ("v_m_s", "v", "m/s"), ("w_m_s", "w", "m/s"),
          ("r_rad_s", "r", "rad/s")]
DPI = 80


class CsvError(Exception):
    pass


def wrap_pi(a):
    return math.atan2(math.sin(a), math.cos(a))


def load(path):
    """Returns (t, truth, est, std) dicts of lists keyed by state column, rows with an estimate.

    std lists hold None where the std_* field is empty. Raises CsvError for a file of another
    shape or one without any estimate row.
    """
    with open(path, encoding="ascii") as f:
        lines = [ln.rstrip("\n") for ln in f if ln.strip()]
    if not lines:
        raise CsvError("empty file")
    head = lines[0].split(",")
    need = ["t_s"] + [c for c, _, _ in STATES] + [f"est_{c}" for c, _, _ in STATES] + \
        [f"std_{c}" for c, _, _ in STATES]
    missing = [c for c in need if c not in head]
    if missing:
        raise CsvError(f"not a can_steps.csv: no column {', '.join(missing)}")
    idx = {c: head.index(c) for c in need}
    t, truth, est, std = [], {c: [] for c, _, _ in STATES}, {c: [] for c, _, _ in STATES}, \
        {c: [] for c, _, _ in STATES}
    for n, line in enumerate(lines[1:], start=2):
        row = line.split(",")
        if len(row) != len(head):
            raise CsvError(f"line {n}: {len(row)} fields, header has {len(head)}")
        if any(row[idx[f"est_{c}"]] == "" for c, _, _ in STATES):
            continue
        try:
            t.append(float(row[idx["t_s"]]))
            for c, _, _ in STATES:
                truth[c].append(float(row[idx[c]]))
                est[c].append(float(row[idx[f"est_{c}"]]))
                s = row[idx[f"std_{c}"]]
                std[c].append(float(s) if s != "" else None)
        except ValueError as exc:
            raise CsvError(f"line {n}: {exc}") from exc
    if not t:
        raise CsvError("no row with an estimate (a two-process run has none)")
    return t, truth, est, std


def errors(truth, est):
    """estimate - truth per state; psi wrapped to [-pi, pi]."""
    out = {}
    for c, _, _ in STATES:
        e = [a - b for a, b in zip(est[c], truth[c])]
        out[c] = [wrap_pi(v) for v in e] if c == "psi_rad" else e
    return out


def band_share(err, std, sigmas=2.0):
    """Share of rows with a std whose |error| <= sigmas * std, per state (None without std)."""
    out = {}
    for c, _, _ in STATES:
        pairs = [(e, s) for e, s in zip(err[c], std[c]) if s is not None]
        out[c] = (sum(1 for e, s in pairs if abs(e) <= sigmas * s) / len(pairs)) if pairs else None
    return out


def plot(t, truth, est, std, prefix, title):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        sys.stderr.write(f"plot_estimate.py: {exc}: needs python3-matplotlib\n")
        sys.exit(3)

    def save(fig, path):
        fig.tight_layout()
        fig.savefig(path, dpi=DPI, metadata={"Software": None})
        plt.close(fig)

    fig, axs = plt.subplots(4, 2, figsize=(10.0, 8.0), sharex=True)
    for k, (c, name, unit) in enumerate(STATES):
        ax = axs[k % 4][k // 4]
        ax.plot(t, truth[c], color="black", lw=1.4, label="truth")
        ax.plot(t, est[c], color="tab:red", lw=0.8, ls="--", label="estimate")
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, lw=0.3)
    axs[0][0].legend(loc="upper right", fontsize=7)
    for ax in axs[-1]:
        ax.set_xlabel("t (s, bus time)")
    fig.suptitle(f"{title}: estimate and truth")
    save(fig, f"{prefix}_estimate_vs_truth.png")

    err = errors(truth, est)
    share = band_share(err, std)
    fig, axs = plt.subplots(4, 2, figsize=(10.0, 8.0), sharex=True)
    for k, (c, name, unit) in enumerate(STATES):
        ax = axs[k % 4][k // 4]
        pts = [(ti, s) for ti, s in zip(t, std[c]) if s is not None]
        if pts:
            tb = [p[0] for p in pts]
            ax.fill_between(tb, [-2.0 * p[1] for p in pts], [2.0 * p[1] for p in pts],
                            color="tab:blue", alpha=0.25, lw=0, label="+-2 sigma (std_*)")
        ax.plot(t, err[c], color="tab:red", lw=0.7, label="estimate - truth")
        ax.axhline(0.0, color="gray", lw=0.5)
        note = "" if share[c] is None else f", {100.0 * share[c]:.0f} % inside 2 sigma"
        ax.set_ylabel(f"e_{name} ({unit})")
        ax.set_title(f"{name}{note}", fontsize=8)
        ax.grid(True, lw=0.3)
    axs[0][0].legend(loc="upper right", fontsize=7)
    for ax in axs[-1]:
        ax.set_xlabel("t (s, bus time)")
    fig.suptitle(f"{title}: estimation error and its 2-sigma band")
    save(fig, f"{prefix}_estimate_error.png")
    return share


def main(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv")
    p.add_argument("prefix")
    p.add_argument("--title", default="auv-sim can")
    args = p.parse_args(argv)
    try:
        t, truth, est, std = load(args.csv)
    except (OSError, CsvError) as exc:
        sys.stderr.write(f"plot_estimate.py: {args.csv}: {exc}\n")
        return 2
    share = plot(t, truth, est, std, args.prefix, args.title)
    for c, name, _ in STATES:
        if share[c] is not None:
            print(f"inside_2sigma_{name}: {share[c]:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
