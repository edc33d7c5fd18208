#!/usr/bin/env python3
"""Envelope tables and heat maps from `auv-sim sweep` tables of runner = "can" (issue 17 item 7).

make_results.py imports this module for docs/results.md ("The envelope over CAN"); it also runs
alone on a CAN sweep's results.csv (header `case,<swept keys>,controller,tracking_steps,...`,
docs/simulator.md "Sweeps"):
  envelope_maps.py maps RESULTS.csv PREFIX     draws PREFIX_{ratio,rms}_{fix,nofix}.png
  envelope_maps.py table RESULTS.csv           prints the envelope table and the summary
Definitions (used by the page and by tests/sim/check_make_results.py):
- a row's scores are its position_rms_m (from the firmware's own trajectory start) and ratio
  (that over direct_position_rms_m, the direct loop of the same law over the same window);
- a case PASSES when the firmware tracked (tracking_steps > 0), did not enter the failsafe, and
  its RMS is <= PASS_RMS_M (5 cm) and its ratio <= PASS_RATIO (2x): issue 17's "done when";
- otherwise it fails as "no track" (never tracked: nothing measured), "failsafe" (entered it),
  or "fail" (tracked, over a bound); the maps hatch "no track" cells and mark failsafe cells F.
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
FIX_ON, FIX_OFF = 3.0, 0.01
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
    """"no track", "failsafe", "pass" or "fail" (module docstring)."""
    if int(row["tracking_steps"]) == 0:
        return "no track"
    if row["failsafe"] != "0":
        return "failsafe"
    rms, ratio = num(row, "position_rms_m"), num(row, "ratio")
    if rms is not None and ratio is not None and rms <= PASS_RMS_M and ratio <= PASS_RATIO:
        return "pass"
    return "fail"


def fmt(v, digits=3):
    return "nan" if v is None else f"{v:.{digits}g}"


def cell_text(row):
    """`0.0224 m 1.2x` (bold when it passes), `no track`, a failsafe marked F."""
    s = status(row)
    if s == "no track":
        return "no track"
    text = f"{fmt(num(row, 'position_rms_m'))} m {fmt(num(row, 'ratio'), 2)}x"
    if s == "failsafe":
        text += " F"
    return f"**{text}**" if s == "pass" else text


def values(rows, key):
    return sorted({float(r[key]) for r in rows})


def pick(rows, **match):
    """Rows whose columns (dotted keys given with __ for .) equal the floats/strings given."""
    out = []
    for r in rows:
        ok = True
        for k, v in match.items():
            col = k.replace("__", ".")
            ok = ok and (r[col] == v if isinstance(v, str) else float(r[col]) == v)
        if ok:
            out.append(r)
    return out


def by(rows, **match):
    got = pick(rows, **match)
    if len(got) != 1:
        raise ValueError(f"{len(got)} rows for {match}: not a full envelope grid")
    return got[0]


def envelope_table(rows, laws, labels):
    """Markdown: a row per (law, fix, latency, DVL rate), a column per thruster time constant,
    each cell cell_text()."""
    taus = values(rows, TAU)
    head = ("| law | fix | DVL + fix latency (ms) | DVL rate (Hz) | " +
            " | ".join(f"tau {t * 1e3:g} ms" for t in taus) + " |")
    out = [head, "|" + "---|" * (4 + len(taus))]
    for law in laws:
        for fix in sorted(values(rows, FIX), reverse=True):
            for lat in values(rows, LATENCY):
                for rate in values(rows, DVL_RATE):
                    cells = []
                    for t in taus:
                        r = by(rows, controller=law, **{TAU.replace(".", "__"): t,
                                                       DVL_RATE.replace(".", "__"): rate,
                                                       LATENCY.replace(".", "__"): lat,
                                                       FIX.replace(".", "__"): fix})
                        cells.append(f"{cell_text(r)} [{r['case']}]")
                    fix_text = "on" if fix == FIX_ON else "off" if fix == FIX_OFF else f"{fix:g} Hz"
                    out.append(f"| {labels.get(law, law)} | {fix_text} | {lat:g} | {rate:g} | " +
                               " | ".join(cells) + " |")
    return "\n".join(out)


def summary(rows, laws):
    """Per law: {"cases", "pass", "fail", "no track", "failsafe" (counts), "worst_pass_ratio",
    "failing": {(fix, latency): [(tau, rate, status)]}}."""
    out = {}
    for law in laws:
        mine = pick(rows, controller=law)
        counts = {"cases": len(mine), "pass": 0, "fail": 0, "no track": 0, "failsafe": 0}
        failing = {}
        for r in mine:
            s = status(r)
            counts[s] += 1
            if s != "pass":
                failing.setdefault((float(r[FIX]), float(r[LATENCY])), []).append(
                    (float(r[TAU]), float(r[DVL_RATE]), s))
        counts["failing"] = {k: sorted(v) for k, v in sorted(failing.items())}
        out[law] = counts
    return out


def summary_text(rows, laws, labels):
    """Markdown bullets of summary(): pass counts and where each law fails."""
    out = []
    for law, s in summary(rows, laws).items():
        out.append(f"- **{labels.get(law, law)}**: {s['pass']} of {s['cases']} cases pass "
                   f"(<= {PASS_RMS_M * 100:g} cm and <= {PASS_RATIO:g}x the direct loop); "
                   f"{s['fail']} over a bound, {s['failsafe']} entered the failsafe, "
                   f"{s['no track']} never tracked.")
        for (fix, lat), fails in s["failing"].items():
            fix_text = "fix on" if fix == FIX_ON else "fix off" if fix == FIX_OFF else f"fix {fix:g} Hz"
            kinds = {}
            for tau, rate, st in fails:
                kinds.setdefault(st, []).append(f"{tau * 1e3:g}/{rate:g}")
            out.append(f"  - {fix_text}, latency {lat:g} ms: " + "; ".join(
                f"{k} at tau ms/DVL Hz {', '.join(v)}" for k, v in sorted(kinds.items())))
    return "\n".join(out)


def draw_maps(rows, metric, fix, path, laws, labels, title):
    """One PNG: a heat map of `metric` ("ratio" or "position_rms_m") over thruster time
    constant (x) and DVL rate (y), a row of panels per law and a column per latency, for the
    fix on or off; log colour scale shared by all panels, each cell annotated; "no track" cells
    hatched, failsafe cells marked F, passing cells outlined in white."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Rectangle

    taus, rates, lats = values(rows, TAU), values(rows, DVL_RATE), values(rows, LATENCY)
    nx, ny = len(taus), len(rates)
    grid = {}
    for law in laws:
        for lat in lats:
            m = np.full((ny, nx), np.nan)
            st = {}
            for iy, rate in enumerate(rates):
                for ix, t in enumerate(taus):
                    r = by(rows, controller=law, **{TAU.replace(".", "__"): t,
                                                   DVL_RATE.replace(".", "__"): rate,
                                                   LATENCY.replace(".", "__"): lat,
                                                   FIX.replace(".", "__"): fix})
                    st[(iy, ix)] = status(r)
                    v = num(r, metric)
                    if st[(iy, ix)] != "no track" and v is not None and v > 0:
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
            for (iy, ix), s in st.items():
                if s == "no track":
                    ax.add_patch(Rectangle((ix - 0.5, iy - 0.5), 1, 1, facecolor="0.85",
                                           hatch="xx", edgecolor="0.5", linewidth=0))
                    continue
                v = m[iy, ix]
                label = ("nan" if not np.isfinite(v) else
                         f"{v:.2g}" if metric == "ratio" else f"{v * 100:.2g}")
                if s == "failsafe":
                    label += " F"
                shade = float(np.clip(norm(v), 0.0, 1.0)) if np.isfinite(v) else 0.0
                ax.text(ix, iy, label, ha="center", va="center", fontsize=6,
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
        what = ("position RMS / direct loop's, log" if metric == "ratio"
                else "position RMS (m; cells in cm), log")
        fig.colorbar(image, ax=[a for row in axes for a in row], shrink=0.85, label=what)
    fig.suptitle(title + "; white box: passes (<= 5 cm and <= 2x); hatched: never tracked; "
                 "F: failsafe", fontsize=8)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    plt.close(fig)


def map_files(prefix):
    """[(metric, fix, file name)] of the four maps of one envelope sweep."""
    return [(metric, fix, f"{prefix}_{short}_{'fix' if fix == FIX_ON else 'nofix'}.png")
            for metric, short in (("ratio", "ratio"), ("position_rms_m", "rms"))
            for fix in (FIX_ON, FIX_OFF)]


def main(argv):
    if len(argv) == 4 and argv[1] == "maps":
        _, rows = read_results(argv[2])
        laws = sorted({r["controller"] for r in rows})
        for metric, fix, name in map_files(argv[3]):
            draw_maps(rows, metric, fix, name, laws, {}, argv[2])
        return 0
    if len(argv) == 3 and argv[1] == "table":
        _, rows = read_results(argv[2])
        laws = sorted({r["controller"] for r in rows})
        print(envelope_table(rows, laws, {}))
        print(summary_text(rows, laws, {}))
        return 0
    sys.stderr.write(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
