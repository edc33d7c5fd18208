#!/usr/bin/env python3
"""Heat maps and Monte Carlo statistics from `auv-sim sweep` tables (docs/results.md, "Maps and Monte Carlo").

make_results.py imports this module for docs/results.md; it also runs alone on a sweep's
results.csv (header `case,<swept keys>,controller,diverged,<metrics>`, docs/simulator.md
"Sweeps"):
  sweep_maps.py map RESULTS.csv X_KEY Y_KEY PREFIX   draws PREFIX_rms.png and PREFIX_tv.png
  sweep_maps.py mc RESULTS.csv                       prints the Monte Carlo statistics
Definitions (used by the page and by tests/sim/check_make_results.py):
- the metrics are the CSV's position_rms_after_disturbance_m (RMS of the position error after
  the disturbance starts) and force_tv_xyz_n_per_s (total variation of F_u + F_v + F_w per
  second after the transient);
- the TDE gain of a case is 1 - RMS(gsta_tde) / RMS(nominal_gsta); the region where TDE wins is
  the cells with a gain >= WIN_GAIN (30 %), outlined on every panel along the cell edges (the
  cells are the sampled points: nothing is interpolated between them);
- a run that diverged (diverged = 1, or a nan metric) is drawn hatched and never counts as a win;
- Monte Carlo: median and p95 are numpy.percentile(values, 50 / 95) (linear interpolation) over
  the cases that did not diverge, worst is their maximum, with its case; diverged runs are
  counted apart.
The PNGs carry no software/date metadata, so equal tables give byte-identical files.
"""
import csv
import math
import sys

import numpy as np

TDE, NOMINAL = "gsta_tde", "nominal_gsta"
RMS = "position_rms_after_disturbance_m"
TV = "force_tv_xyz_n_per_s"
WIN_GAIN = 0.30
DPI = 110


def read_results(path):
    """(swept keys, rows as dicts) of a sweep's results.csv."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        fields = reader.fieldnames or []
    if "controller" not in fields or "case" not in fields:
        raise ValueError(f"{path}: not an auv-sim sweep results.csv (no case/controller column)")
    return fields[1:fields.index("controller")], rows


def value(row, metric):
    """The metric of a row as a float, None when the run diverged or the metric is nan."""
    if row["diverged"] != "0":
        return None
    v = float(row[metric])
    return None if math.isnan(v) else v


class Grid:
    """A two-key grid of a sweep: xs, ys (sorted values), cell (iy, ix) -> {controller: row}."""

    def __init__(self, rows, x_key, y_key):
        self.x_key, self.y_key = x_key, y_key
        self.xs = sorted({float(r[x_key]) for r in rows})
        self.ys = sorted({float(r[y_key]) for r in rows})
        self.controllers = sorted({r["controller"] for r in rows})
        self.cells = {}
        for r in rows:
            cell = self.cells.setdefault((self.ys.index(float(r[y_key])),
                                          self.xs.index(float(r[x_key]))), {})
            if r["controller"] in cell:
                raise ValueError(f"two rows for ({x_key}, {y_key}) = ({r[x_key]}, {r[y_key]}), "
                                 f"{r['controller']}: the sweep has more than these two keys")
            cell[r["controller"]] = r
        for iy in range(len(self.ys)):
            for ix in range(len(self.xs)):
                got = sorted(self.cells.get((iy, ix), {}))
                if got != self.controllers:
                    raise ValueError(f"cell ({self.xs[ix]:g}, {self.ys[iy]:g}) has {got}, "
                                     f"not every controller {self.controllers}: not a full grid")

    def matrix(self, controller, metric):
        """len(ys) x len(xs) array of the metric, nan where the run diverged."""
        m = np.full((len(self.ys), len(self.xs)), np.nan)
        for (iy, ix), cell in self.cells.items():
            v = value(cell[controller], metric)
            m[iy, ix] = np.nan if v is None else v
        return m

    def case(self, iy, ix):
        return int(self.cells[(iy, ix)][TDE]["case"])

    def gain(self):
        """1 - RMS(GSTA+TDE) / RMS(nominal GSTA) per cell; nan where either diverged."""
        tde, nom = self.matrix(TDE, RMS), self.matrix(NOMINAL, RMS)
        with np.errstate(invalid="ignore", divide="ignore"):
            return 1.0 - tde / nom

    def win_mask(self):
        g = self.gain()
        return np.where(np.isnan(g), False, g >= WIN_GAIN)


def case_ranges(cases):
    """'3-7, 12' for sorted case numbers."""
    out, start, prev = [], None, None
    for c in cases:
        if start is None:
            start = prev = c
        elif c == prev + 1:
            prev = c
        else:
            out.append(f"{start}" if start == prev else f"{start}-{prev}")
            start = prev = c
    if start is not None:
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
    return ", ".join(out)


def region(grid):
    """The winning region per y value: [(y, [(x_first, x_last, [cases])...])], rows without a
    winning cell left out. Runs are maximal sets of neighbouring winning cells along x."""
    mask = grid.win_mask()
    out = []
    for iy, y in enumerate(grid.ys):
        runs, current = [], []
        for ix in range(len(grid.xs)):
            if mask[iy, ix]:
                current.append(ix)
            elif current:
                runs.append(current)
                current = []
        if current:
            runs.append(current)
        if runs:
            out.append((y, [(grid.xs[r[0]], grid.xs[r[-1]], [grid.case(iy, ix) for ix in r])
                            for r in runs]))
    return out


def outline(ax, mask, **style):
    """Draws the boundary of the True cells of `mask` along the cell edges (index space)."""
    ny, nx = mask.shape
    for iy in range(ny):
        for ix in range(nx):
            if not mask[iy, ix]:
                continue
            x0, x1, y0, y1 = ix - 0.5, ix + 0.5, iy - 0.5, iy + 0.5
            if iy == 0 or not mask[iy - 1, ix]:
                ax.plot([x0, x1], [y0, y0], **style)
            if iy == ny - 1 or not mask[iy + 1, ix]:
                ax.plot([x0, x1], [y1, y1], **style)
            if ix == 0 or not mask[iy, ix - 1]:
                ax.plot([x0, x0], [y0, y1], **style)
            if ix == nx - 1 or not mask[iy, ix + 1]:
                ax.plot([x1, x1], [y0, y1], **style)


def draw_map(grid, metric, path, title, labels, controllers, x_label, y_label):
    """One PNG: a heat map of `metric` per controller on a shared log colour scale, and a last
    panel with the per-cell comparison (RMS figure: the TDE gain in %; TV figure: TV of GSTA+TDE
    over nominal GSTA), each cell annotated. The >= 30 % RMS region is outlined on every panel."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, TwoSlopeNorm
    from matplotlib.patches import Rectangle

    plt.rcParams["svg.hashsalt"] = "auv-sim"
    mats = [grid.matrix(c, metric) for c in controllers]
    finite = np.concatenate([m[np.isfinite(m)] for m in mats])
    finite = finite[finite > 0]
    norm = LogNorm(vmin=float(finite.min()), vmax=float(finite.max())) if finite.size else None
    mask = grid.win_mask()
    n = len(controllers) + 1
    fig, axes = plt.subplots(1, n, figsize=(3.0 * n, 3.4), constrained_layout=True)
    ny, nx = len(grid.ys), len(grid.xs)
    xe, ye = np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5
    line = {"color": "red", "linewidth": 1.6}

    def frame(ax, sub, data):
        ax.set_xticks(range(nx), [f"{x:g}" for x in grid.xs], rotation=90, fontsize=7)
        ax.set_yticks(range(ny), [f"{y:g}" for y in grid.ys], fontsize=7)
        ax.set_xlabel(x_label, fontsize=8)
        ax.set_title(sub, fontsize=9)
        for iy in range(ny):
            for ix in range(nx):
                if not np.isfinite(data[iy, ix]):
                    ax.add_patch(Rectangle((ix - 0.5, iy - 0.5), 1, 1, facecolor="0.85",
                                           hatch="xx", edgecolor="0.5", linewidth=0))
        outline(ax, mask, **line)

    image = None
    for ax, c, m in zip(axes, controllers, mats):
        image = ax.pcolormesh(xe, ye, np.ma.masked_invalid(m), norm=norm, cmap="viridis")
        frame(ax, labels.get(c, c), m)
    axes[0].set_ylabel(y_label, fontsize=8)
    unit = "m" if metric == RMS else "N/s"
    if image is not None:
        fig.colorbar(image, ax=list(axes[:-1]), shrink=0.85,
                     label=("position RMS after disturbance" if metric == RMS
                            else "TV of F_u+F_v+F_w") + f" ({unit}), log")
    last = axes[-1]
    if metric == RMS:
        # Colours clipped to +-100 % (a loss can be -1000 %); the numbers are not.
        comp = 100.0 * grid.gain()
        cnorm = TwoSlopeNorm(vcenter=0.0, vmin=-100.0, vmax=100.0)
        cmap, sub, fmt = "RdBu", "TDE gain over nominal (%)", "{:.0f}"
    else:
        with np.errstate(invalid="ignore", divide="ignore"):
            comp = grid.matrix(TDE, TV) / grid.matrix(NOMINAL, TV)
        cnorm = TwoSlopeNorm(vcenter=1.0, vmin=0.0, vmax=3.0)  # clipped above 3x
        cmap, sub, fmt = "RdBu_r", "TV GSTA+TDE / nominal", "{:.2g}"
    last.pcolormesh(xe, ye, np.ma.masked_invalid(comp), norm=cnorm, cmap=cmap)
    for iy in range(ny):
        for ix in range(nx):
            if np.isfinite(comp[iy, ix]):
                shade = float(np.clip(cnorm(comp[iy, ix]), 0.0, 1.0))
                last.text(ix, iy, fmt.format(comp[iy, ix]), ha="center", va="center", fontsize=5,
                          color="white" if abs(shade - 0.5) > 0.3 else "black")
    frame(last, sub, comp)
    fig.suptitle(title + f"; red outline: GSTA+TDE RMS >= {WIN_GAIN * 100:.0f} % below "
                 "nominal GSTA; hatched: diverged", fontsize=9)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def stats(values):
    """(median, p95, worst, worst index) of a list of (case, value); Nones for an empty list."""
    if not values:
        return None, None, None, None
    v = np.array([x for _, x in values])
    worst = max(values, key=lambda cv: cv[1])
    return (float(np.percentile(v, 50)), float(np.percentile(v, 95)), float(worst[1]),
            int(worst[0]))


def monte_carlo(rows, controllers):
    """Per controller: {"cases", "diverged" (case list), "rms", "tv"} with rms/tv = stats(); and
    "gain": the per-case TDE gain over nominal GSTA ({"cases", "median", "p05", "wins",
    "worst", "worst_case"}), over the cases where both stayed bounded."""
    out = {}
    by_case = {}
    for r in rows:
        by_case.setdefault(int(r["case"]), {})[r["controller"]] = r
    for c in controllers:
        mine = [(k, cell[c]) for k, cell in sorted(by_case.items()) if c in cell]
        ok = [(k, r) for k, r in mine if value(r, RMS) is not None and value(r, TV) is not None]
        out[c] = {"cases": len(mine),
                  "diverged": [k for k, r in mine if (k, r) not in ok],
                  "rms": stats([(k, value(r, RMS)) for k, r in ok]),
                  "tv": stats([(k, value(r, TV)) for k, r in ok])}
    gains = []
    for k, cell in sorted(by_case.items()):
        if TDE in cell and NOMINAL in cell:
            a, b = value(cell[TDE], RMS), value(cell[NOMINAL], RMS)
            if a is not None and b is not None and b > 0:
                gains.append((k, 1.0 - a / b))
    if gains:
        g = np.array([x for _, x in gains])
        worst = min(gains, key=lambda cv: cv[1])
        out["gain"] = {"cases": len(gains), "median": float(np.percentile(g, 50)),
                       "p05": float(np.percentile(g, 5)),
                       "wins": int(np.sum(g >= WIN_GAIN)), "worst": float(worst[1]),
                       "worst_case": int(worst[0])}
    return out


def main(argv):
    if len(argv) >= 2 and argv[1] == "map" and len(argv) == 6:
        _, rows = read_results(argv[2])
        grid = Grid(rows, argv[3], argv[4])
        for metric, suffix in ((RMS, "rms"), (TV, "tv")):
            draw_map(grid, metric, f"{argv[5]}_{suffix}.png", argv[2], {}, grid.controllers,
                     argv[3], argv[4])
        for y, runs in region(grid):
            print(f"{argv[4]} = {y:g}: " + "; ".join(
                f"{argv[3]} {a:g}-{b:g} (cases {case_ranges(c)})" for a, b, c in runs))
        return 0
    if len(argv) == 3 and argv[1] == "mc":
        _, rows = read_results(argv[2])
        controllers = sorted({r["controller"] for r in rows})
        for c, s in monte_carlo(rows, controllers).items():
            print(f"{c}: {s}")
        return 0
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
