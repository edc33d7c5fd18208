#!/usr/bin/env python3
"""Envelope tables and heat maps from `auv-sim sweep` tables of runner = "can" (docs/firmware.md, "The envelope: off the tuning point").

make_results.py imports this module for docs/results.md ("The envelope over CAN"); it also runs
alone on a CAN sweep's results.csv (header `case,<swept keys>,controller,tracking_steps,...`,
docs/simulator.md "Sweeps"):
  envelope_maps.py maps RESULTS.csv PREFIX     draws PREFIX_{ratio,rms}_{fix,nofix}.png
  envelope_maps.py table RESULTS.csv           prints the envelope table and the summary
Definitions (used by the page and by tests/sim/check_make_results.py):
- a row's scores are its position_rms_m (from the firmware's own trajectory start) and ratio
  (that over direct_position_rms_m, the direct loop of the same law over the same window);
- a run PASSES when the firmware tracked (tracking_steps > 0), did not enter the failsafe, and
  its RMS is <= PASS_RMS_M (5 cm) and its ratio <= PASS_RATIO (2x): the envelope's pass bar (docs/firmware.md, "The envelope: off the tuning point");
- otherwise it fails as "no track" (never tracked: nothing measured), "failsafe" (entered it),
  "policy" (the navigation uncertainty policy acted, policy_triggers > 0: the configured
  response to a navigation loss, e.g. a long DVL dropout; its RMS scores the hold), or "fail"
  (tracked, over a bound);
- a CELL is one point of the swept keys other than the noise seed (SEED) and one law: it passes
  when every seed passes; it is "no track" when no seed tracked, "failsafe" when a seed entered
  the failsafe, "policy" when a seed's policy acted, else "fail"; its scores are the worst (largest) over its seeds (NaN counts as
  worst). The maps show the cells (hatched: no track; F: failsafe; P: policy; white box: pass).
The PNGs carry no software/date metadata, so equal tables give byte-identical files.
"""
import csv
import math
import sys

import numpy as np

PASS_RMS_M = 0.05
PASS_RATIO = 2.0
DPI = 110
TAU = "node.thrusters.time_constant_s"
DVL_RATE = "node.dvl.rate_hz"
LATENCY = "node.dvl.latency_ms"
FIX = "node.position.rate_hz"
SEED = "node.noise.seed"
FIX_ON, FIX_OFF = 3.0, 0.0
CAN_COLUMNS = ("tracking_steps", "position_rms_m", "direct_position_rms_m", "ratio", "failsafe")


def read_results(path):
    """(swept keys, rows as dicts) of a CAN sweep's results.csv."""
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        fields = reader.fieldnames or []
    if "controller" not in fields or any(c not in fields for c in CAN_COLUMNS):
        raise ValueError(f"{path}: not a runner = \"can\" sweep results.csv (columns "
                         f"{', '.join(CAN_COLUMNS)} missing)")
    return fields[1:fields.index("controller")], rows


def num(row, key):
    """The column as a float, None for nan."""
    v = float(row[key])
    return None if math.isnan(v) else v


def status(row):
    """"no track", "failsafe", "pass" or "fail" of one run (module docstring)."""
    if int(row["tracking_steps"]) == 0:
        return "no track"
    if row["failsafe"] != "0":
        return "failsafe"
    if int(row.get("policy_triggers", "0") or "0") > 0:
        return "policy"
    rms, ratio = num(row, "position_rms_m"), num(row, "ratio")
    if rms is not None and ratio is not None and rms <= PASS_RMS_M and ratio <= PASS_RATIO:
        return "pass"
    return "fail"


def worst(vals):
    """Largest of the values, None (NaN) when any is None."""
    return None if any(v is None for v in vals) else max(vals)


class Cell:
    """The runs of one law at one point of the keys other than SEED (module docstring)."""

    def __init__(self, runs):
        self.runs = sorted(runs, key=lambda r: int(r["case"]))
        sts = [status(r) for r in self.runs]
        self.seeds = len(self.runs)
        self.passes = sts.count("pass")
        if self.passes == self.seeds:
            self.status = "pass"
        elif sts.count("no track") == self.seeds:
            self.status = "no track"
        elif "failsafe" in sts:
            self.status = "failsafe"
        elif "policy" in sts:
            self.status = "policy"
        else:
            self.status = "fail"
        tracked = [r for r, s in zip(self.runs, sts) if s != "no track"]
        self.rms = worst([num(r, "position_rms_m") for r in tracked]) if tracked else None
        self.ratio = worst([num(r, "ratio") for r in tracked]) if tracked else None
        self.cases = [int(r["case"]) for r in self.runs]

    def text(self):
        """`0.0224 m 1.2x` (bold when it passes), `no track`; failsafe marked F; the seeds that
        pass as k/n when there is more than one seed and not all pass."""
        if self.status == "no track":
            return "no track"
        t = f"{fmt(self.rms)} m {fmt(self.ratio, 2)}x"
        if self.status == "failsafe":
            t += " F"
        elif self.status == "policy":
            t += " P"
        if self.seeds > 1 and self.status != "pass":
            t += f" ({self.passes}/{self.seeds})"
        return f"**{t}**" if self.status == "pass" else t


def fmt(v, digits=3):
    return "nan" if v is None else f"{v:.{digits}g}"


def cells(rows, keys):
    """{(controller, value of each key in `keys` as floats...): Cell} over the rows."""
    groups = {}
    for r in rows:
        groups.setdefault((r["controller"],) + tuple(float(r[k]) for k in keys), []).append(r)
    return {k: Cell(v) for k, v in groups.items()}


def values(rows, key):
    return sorted({float(r[key]) for r in rows})


def grid_keys(keys):
    """The swept keys a cell is made of: every swept key but the seed."""
    return [k for k in keys if k != SEED]


def fix_text(fix):
    return "on" if fix == FIX_ON else "off" if fix == FIX_OFF else f"{fix:g} Hz"


def envelope_table(keys, rows, laws, labels):
    """Markdown: a row per (law, fix, latency, DVL rate), a column per thruster time constant,
    each cell Cell.text() with its first case."""
    cs = cells(rows, [TAU, DVL_RATE, LATENCY, FIX])
    taus = values(rows, TAU)
    head = ("| law | fix | DVL + fix latency (ms) | DVL rate (Hz) | " +
            " | ".join(f"tau {t * 1e3:g} ms" for t in taus) + " |")
    out = [head, "|" + "---|" * (4 + len(taus))]
    for law in laws:
        for fix in sorted(values(rows, FIX), reverse=True):
            for lat in values(rows, LATENCY):
                for rate in values(rows, DVL_RATE):
                    texts = []
                    for t in taus:
                        c = cs[(law, t, rate, lat, fix)]
                        texts.append(f"{c.text()} [{c.cases[0]}]")
                    out.append(f"| {labels.get(law, law)} | {fix_text(fix)} | {lat:g} | "
                               f"{rate:g} | " + " | ".join(texts) + " |")
    return "\n".join(out)


def laws_table(keys, rows, laws, labels):
    """Markdown for a sweep over other keys (dropout, AHRS rate): a row per point of the keys
    other than the seed, a column per law, each Cell.text() with its first case."""
    ks = grid_keys(keys)
    cs = cells(rows, ks)
    points = sorted({k[1:] for k in cs})
    out = ["| " + " | ".join(ks) + " | " + " | ".join(labels.get(l, l) for l in laws) + " |",
           "|" + "---|" * (len(ks) + len(laws))]
    for p in points:
        texts = [f"{cs[(law,) + p].text()} [{cs[(law,) + p].cases[0]}]" for law in laws]
        out.append("| " + " | ".join(f"{v:g}" for v in p) + " | " + " | ".join(texts) + " |")
    return "\n".join(out)


def summary(keys, rows, laws):
    """Per law: {"cells", "runs", "pass", "fail", "no track", "failsafe" (cell counts),
    "runs_pass" (runs), "failing": {(fix, latency): [(tau, rate, status)]}}."""
    cs = cells(rows, [TAU, DVL_RATE, LATENCY, FIX])
    out = {}
    for law in laws:
        mine = {k: c for k, c in cs.items() if k[0] == law}
        counts = {"cells": len(mine), "runs": sum(c.seeds for c in mine.values()),
                  "runs_pass": sum(c.passes for c in mine.values()),
                  "pass": 0, "fail": 0, "no track": 0, "failsafe": 0, "policy": 0}
        failing = {}
        for (_, tau, rate, lat, fix), c in mine.items():
            counts[c.status] += 1
            if c.status != "pass":
                failing.setdefault((fix, lat), []).append((tau, rate, c.status))
        counts["failing"] = {k: sorted(v) for k, v in sorted(failing.items(), reverse=True)}
        out[law] = counts
    return out


def summary_text(keys, rows, laws, labels):
    """Markdown bullets of summary(): pass counts and where each law fails."""
    out = []
    for law, s in summary(keys, rows, laws).items():
        out.append(f"- **{labels.get(law, law)}**: {s['pass']} of {s['cells']} cells pass on "
                   f"every seed ({s['runs_pass']} of {s['runs']} runs pass: <= "
                   f"{PASS_RMS_M * 100:g} cm and <= {PASS_RATIO:g}x the direct loop); of the "
                   f"other cells {s['fail']} are over a bound, {s['failsafe']} entered the "
                   f"failsafe, {s['policy']} were held by the uncertainty policy, "
                   f"{s['no track']} never tracked.")
        for (fix, lat), fails in s["failing"].items():
            kinds = {}
            for tau, rate, st in fails:
                kinds.setdefault(st, []).append(f"{tau * 1e3:g}/{rate:g}")
            out.append(f"  - fix {fix_text(fix)}, latency {lat:g} ms: " + "; ".join(
                f"{k} at tau ms/DVL Hz {', '.join(v)}" for k, v in sorted(kinds.items())))
    return "\n".join(out)


def draw_maps(rows, metric, fix, path, laws, labels, title):
    """One PNG: a heat map of the cells' `metric` ("ratio" or "rms") over thruster time
    constant (x) and DVL rate (y), a row of panels per law and a column per latency, for the
    fix on or off; a log colour scale shared by all panels, each cell annotated; "no track"
    cells hatched, failsafe cells marked F, passing cells boxed in white."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    cs = cells(rows, [TAU, DVL_RATE, LATENCY, FIX])
    taus, rates, lats = values(rows, TAU), values(rows, DVL_RATE), values(rows, LATENCY)
    nx, ny = len(taus), len(rates)
    grid = {}
    for law in laws:
        for lat in lats:
            m = np.full((ny, nx), np.nan)
            st = {}
            for iy, rate in enumerate(rates):
                for ix, t in enumerate(taus):
                    c = cs[(law, t, rate, lat, fix)]
                    st[(iy, ix)] = c.status
                    v = c.ratio if metric == "ratio" else c.rms
                    if v is not None and v > 0:
                        m[iy, ix] = v
            grid[(law, lat)] = (m, st)
    finite = np.concatenate([m[np.isfinite(m)] for m, _ in grid.values()])
    lo = float(finite.min()) if finite.size else 1e-3
    hi = float(finite.max()) if finite.size else 1.0
    norm = LogNorm(vmin=lo, vmax=max(hi, lo * 1.01))
    fig, axes = plt.subplots(len(laws), len(lats), figsize=(3.3 * len(lats), 2.6 * len(laws)),
                             constrained_layout=True, squeeze=False)
    xe, ye = np.arange(nx + 1) - 0.5, np.arange(ny + 1) - 0.5
    image = None
    for i, law in enumerate(laws):
        for j, lat in enumerate(lats):
            ax = axes[i][j]
            m, st = grid[(law, lat)]
            image = ax.pcolormesh(xe, ye, np.ma.masked_invalid(m), norm=norm, cmap="viridis")
            for (iy, ix), s in sorted(st.items()):
                if s == "no track":
                    ax.add_patch(Rectangle((ix - 0.5, iy - 0.5), 1, 1, facecolor="0.85",
                                           hatch="xx", edgecolor="0.5", linewidth=0))
                    continue
                v = m[iy, ix]
                shown = v if metric == "ratio" else v * 100.0
                label = ("nan" if not np.isfinite(v) else
                         f"{shown:.0f}" if shown >= 100.0 else f"{shown:.2g}")
                if s == "failsafe":
                    label += " F"
                elif s == "policy":
                    label += " P"
                shade = float(np.clip(norm(v), 0.0, 1.0)) if np.isfinite(v) else 0.0
                ax.text(ix, iy, label, ha="center", va="center",
                        fontsize=6 if len(label) <= 4 else 5,
                        color="black" if shade > 0.6 else "white")
                if s == "pass":
                    ax.add_patch(Rectangle((ix - 0.45, iy - 0.45), 0.9, 0.9, fill=False,
                                           edgecolor="white", linewidth=1.2))
            ax.set_xticks(range(nx), [f"{t * 1e3:g}" for t in taus], fontsize=7)
            ax.set_yticks(range(ny), [f"{r:g}" for r in rates], fontsize=7)
            ax.set_title(f"{labels.get(law, law)}, latency {lat:g} ms", fontsize=8)
            if i == len(laws) - 1:
                ax.set_xlabel("plant thruster time constant (ms)", fontsize=8)
            if j == 0:
                ax.set_ylabel("DVL rate (Hz)", fontsize=8)
    if image is not None:
        what = ("worst-seed position RMS / direct loop's, log" if metric == "ratio"
                else "worst-seed position RMS (m; cells in cm), log")
        fig.colorbar(image, ax=[a for row in axes for a in row], shrink=0.85, label=what)
    fig.suptitle(title + f"; fix {fix_text(fix)}; white box: every seed passes (<= 5 cm and "
                 "<= 2x); hatched: never tracked; F: failsafe; P: policy", fontsize=8)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def map_files(prefix):
    """[(metric, fix, file name)] of the four maps of one envelope sweep."""
    return [(metric, fix, f"{prefix}_{metric}_{'fix' if fix == FIX_ON else 'nofix'}.png")
            for metric in ("ratio", "rms") for fix in (FIX_ON, FIX_OFF)]


def main(argv):
    if len(argv) == 4 and argv[1] == "maps":
        _, rows = read_results(argv[2])
        laws = sorted({r["controller"] for r in rows})
        for metric, fix, name in map_files(argv[3]):
            draw_maps(rows, metric, fix, name, laws, {}, argv[2])
        return 0
    if len(argv) == 3 and argv[1] == "table":
        keys, rows = read_results(argv[2])
        laws = sorted({r["controller"] for r in rows})
        if TAU in keys:
            print(envelope_table(keys, rows, laws, {}))
            print(summary_text(keys, rows, laws, {}))
        else:
            print(laws_table(keys, rows, laws, {}))
        return 0
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
