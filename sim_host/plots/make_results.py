#!/usr/bin/env python3
"""Regenerates docs/results.md and docs/figures/ from fresh auv-sim runs.

Called by the CMake target `results` (cmake --build build/default --target results):
  make_results.py --auv-sim BIN --work DIR --doc docs/results.md --figures docs/figures S.toml...
Runs every scenario (with plots) into WORK/<name>/, copies the PNGs to FIGURES/<name>_*.png and
writes DOC. Every number in DOC comes from the runs' metrics.json; the hand-written commentary
is read from results_commentary.md beside this script and marked as such in DOC.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

CONTROLLERS = ["full_model", "nominal_gsta", "gsta_tde", "pid"]
LABEL = {"full_model": "full model (oracle)", "nominal_gsta": "nominal GSTA",
         "gsta_tde": "GSTA+TDE", "pid": "PID"}
AXES = ["x", "y", "z", "yaw"]
FIGURES = ["path_3d", "errors", "controls"]
HERE = os.path.dirname(os.path.abspath(__file__))
# Paper order (sections 5.1-5.4); scenarios not listed follow alphabetically.
ORDER = ["spiral_undisturbed_ts50", "spiral_disturbed_ts50", "spiral_disturbed_ts100_h400",
         "spiral_disturbed_ts100_h200", "spiral_disturbed_ts100_h800", "depth_yaw_ts100_h400"]


def order_key(path):
    name = os.path.splitext(os.path.basename(path))[0]
    return (ORDER.index(name) if name in ORDER else len(ORDER), name)

# The bounds tests/sim/test_closed_loop.cpp enforces: (scenario, controller, metric, bound, unit).
BOUNDS = [
    ("spiral_undisturbed_ts50", "gsta_tde", "position_rms_after_transient", 0.05, "m"),
    ("spiral_undisturbed_ts50", "nominal_gsta", "position_rms_after_transient", 0.05, "m"),
    ("spiral_undisturbed_ts50", "full_model", "position_rms_after_transient", 0.01, "m"),
    ("spiral_disturbed_ts50", "gsta_tde", "position_rms_after_disturbance", 0.05, "m"),
    ("spiral_disturbed_ts50", "nominal_gsta", "position_rms_after_disturbance", 0.05, "m"),
    ("spiral_disturbed_ts50", "full_model", "position_rms_after_disturbance", 0.01, "m"),
    ("spiral_disturbed_ts100_h200", "gsta_tde", "position_rms_after_disturbance", 0.10, "m"),
    ("spiral_disturbed_ts100_h400", "gsta_tde", "position_rms_after_disturbance", 0.10, "m"),
    ("spiral_disturbed_ts100_h800", "gsta_tde", "position_rms_after_disturbance", 0.10, "m"),
    ("spiral_disturbed_ts100_h200", "full_model", "position_rms_after_disturbance", 0.02, "m"),
    ("spiral_disturbed_ts100_h400", "full_model", "position_rms_after_disturbance", 0.02, "m"),
    ("spiral_disturbed_ts100_h800", "full_model", "position_rms_after_disturbance", 0.02, "m"),
    ("depth_yaw_ts100_h400", "gsta_tde", "z.rms_error_after_transient", 0.02, "m"),
    ("depth_yaw_ts100_h400", "gsta_tde", "yaw.rms_error_after_transient", 0.02, "rad"),
    ("depth_yaw_ts100_h400", "gsta_tde", "position_rms_after_transient", 0.02, "m"),
]


# Extra runs (no plots) that isolate one factor each: (group, scenario, --set list, controllers).
MBAR = "gains.mhat=[200.0, 200.0, 200.0, 50.0]"
MTRUE = "gains.mbar=[391.5, 693.6, 639.6, 135.7]"
ABLATIONS = [
    ("same mass knowledge", "spiral_undisturbed_ts50", [MBAR], "nominal_gsta,gsta_tde"),
    ("same mass knowledge", "spiral_disturbed_ts100_h200", [MBAR], "nominal_gsta,gsta_tde"),
    ("same mass knowledge", "spiral_disturbed_ts100_h400", [MBAR], "nominal_gsta,gsta_tde"),
    ("same mass knowledge", "spiral_disturbed_ts100_h800", [MBAR], "nominal_gsta,gsta_tde"),
    ("Mbar = M, Delta = 1", "spiral_undisturbed_ts50", [MTRUE, "gains.delta=1"], "gsta_tde"),
    ("Mbar = M, Delta = 1", "spiral_disturbed_ts100_h200", [MTRUE, "gains.delta=1"], "gsta_tde"),
    ("Mbar = M, Delta = 1", "spiral_disturbed_ts100_h400", [MTRUE, "gains.delta=1"], "gsta_tde"),
    ("Mbar = M, Delta = 1", "spiral_disturbed_ts100_h800", [MTRUE, "gains.delta=1"], "gsta_tde"),
    ("Delta sweep", "spiral_undisturbed_ts50", ["gains.delta=0"], "gsta_tde"),
    ("Delta sweep", "spiral_undisturbed_ts50", ["gains.delta=0.5"], "gsta_tde"),
    ("Delta sweep", "spiral_undisturbed_ts50", ["gains.delta=1"], "gsta_tde"),
    ("Delta sweep", "spiral_disturbed_ts100_h400", ["gains.delta=0"], "gsta_tde"),
    ("Delta sweep", "spiral_disturbed_ts100_h400", ["gains.delta=0.5"], "gsta_tde"),
    ("Delta sweep", "spiral_disturbed_ts100_h400", ["gains.delta=1"], "gsta_tde"),
] + [
    # mu1, mu2 of x, y and yaw varied around the shipped (2, 3); heave stays at its shipped
    # (1, 2), as control chose it (docs/control.md, "mu1, mu2 of the GSTA"). (1, 2) is the
    # earlier default.
    ("mu sweep", scen, [f"gains.mu1=[{m1}, {m1}, 1.0, {m1}]", f"gains.mu2=[{m2}, {m2}, 2.0, {m2}]"],
     "full_model,nominal_gsta,gsta_tde")
    for scen in ("spiral_undisturbed_ts50", "spiral_disturbed_ts100_h400", "depth_yaw_ts100_h400")
    for m1, m2 in ((1.0, 2.0), (1.5, 3.0), (2.0, 2.5), (2.0, 3.0), (2.0, 3.5), (2.5, 3.0))
]


def fmt(v, digits=4):
    return "n/a" if v is None else f"{v:.{digits}g}"


def ctrl(metrics, name):
    for c in metrics["controllers"]:
        if c["name"] == name:
            return c
    return None


def metric(c, key):
    if c is None:
        return None
    if key.startswith("position_"):
        return c["position_error_m"][key[len("position_"):]]
    axis, field = key.split(".")
    return c["axes"][axis][field]


def tv_sum(c):
    """Total variation per second summed over the three force axes (N/s)."""
    vals = [c["axes"][a]["control_tv_per_s"] for a in ("x", "y", "z")]
    return None if any(v is None for v in vals) else sum(vals)


def run_all(args):
    results = {}
    for scenario in sorted(args.scenarios, key=order_key):
        name = os.path.splitext(os.path.basename(scenario))[0]
        out = os.path.join(args.work, name)
        print(f"make_results: {name}", flush=True)
        rc = subprocess.run([args.auv_sim, "run", scenario, "--out", out], check=False).returncode
        if rc != 0:
            sys.exit(f"make_results: auv-sim run {scenario} failed with exit code {rc}")
        with open(os.path.join(out, "metrics.json"), encoding="utf-8") as f:
            metrics = json.load(f)
        with open(os.path.join(out, "metrics.md"), encoding="utf-8") as f:
            table = f.read()
        os.makedirs(args.figures, exist_ok=True)
        for fig in FIGURES:
            shutil.copyfile(os.path.join(out, f"{fig}.png"),
                            os.path.join(args.figures, f"{name}_{fig}.png"))
        results[name] = (metrics, table)
    return results


def run_ablations(args):
    by_name = {os.path.splitext(os.path.basename(p))[0]: p for p in args.scenarios}
    rows = []
    for i, (group, scen, sets, controllers) in enumerate(ABLATIONS):
        if scen not in by_name:
            continue
        out = os.path.join(args.work, "ablations", f"{i:02d}_{scen}")
        cmd = [args.auv_sim, "run", by_name[scen], "--out", out, "--no-plots",
               "--controllers", controllers]
        for kv in sets:
            cmd += ["--set", kv]
        rc = subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL).returncode
        if rc != 0:
            sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {rc}")
        with open(os.path.join(out, "metrics.json"), encoding="utf-8") as f:
            rows.append((group, scen, sets, json.load(f)))
    return rows


def ablation_table(rows):
    lines = ["| factor | scenario | overrides (--set) | controller | pos RMS after transient (m) | "
             "pos RMS after disturbance (m) | yaw RMS (rad) | TV of F_u+F_v+F_w (N/s) |",
             "|---|---|---|---|---|---|---|---|"]
    for group, scen, sets, m in rows:
        for c in m["controllers"]:
            p = c["position_error_m"]
            status = " (diverged)" if c["diverged"] else ""
            lines.append(f"| {group} | {scen} | `{' '.join(sets)}` | {LABEL[c['name']]}{status} | "
                         f"{fmt(p['rms_after_transient'])} | {fmt(p['rms_after_disturbance'])} | "
                         f"{fmt(c['axes']['yaw']['rms_error_after_transient'])} | "
                         f"{fmt(tv_sum(c))} |")
    return "\n".join(lines)


def summary_table(results):
    lines = ["| scenario | Ts (s) | h (s) | controller | pos RMS after transient (m) | "
             "pos RMS after disturbance (m) | pos max after transient (m) | yaw RMS (rad) | "
             "TV of F_u+F_v+F_w (N/s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, (m, _) in results.items():
        for cname in CONTROLLERS:
            c = ctrl(m, cname)
            if c is None:
                continue
            p = c["position_error_m"]
            status = f" (diverged at {c['diverged_at_s']:g} s)" if c["diverged"] else ""
            lines.append(
                f"| {name} | {m['sample_period_s']:g} | {m['tde_delay_s']:g} | "
                f"{LABEL[cname]}{status} | {fmt(p['rms_after_transient'])} | "
                f"{fmt(p['rms_after_disturbance'])} | {fmt(p['max_after_transient'])} | "
                f"{fmt(c['axes']['yaw']['rms_error_after_transient'])} | {fmt(tv_sum(c))} |")
    return "\n".join(lines)


def comparison_text(results):
    """Plain statements computed from the numbers (no judgement words beyond the comparison)."""
    out = []
    for name, (m, _) in results.items():
        tde, nom = ctrl(m, "gsta_tde"), ctrl(m, "nominal_gsta")
        if any(ctrl(m, n) is None for n in CONTROLLERS):
            continue
        key = ("position_rms_after_disturbance" if m["disturbance_start_s"] is not None
               else "position_rms_after_transient")
        window = "after the disturbance starts" if "disturbance" in key else "after the transient"
        e = {n: metric(ctrl(m, n), key) for n in CONTROLLERS}
        if None in e.values():
            out.append(f"- **{name}**: a controller has no finite metric (diverged).")
            continue
        ratio_nom = e["gsta_tde"] / e["nominal_gsta"] if e["nominal_gsta"] > 0 else float("inf")
        tv_ratio = (tv_sum(tde) / tv_sum(nom)) if tv_sum(nom) else float("nan")
        verdict = "lower" if ratio_nom < 1.0 else "higher"
        out.append(
            f"- **{name}** (RMS position error {window}): GSTA+TDE {fmt(e['gsta_tde'])} m, "
            f"nominal GSTA {fmt(e['nominal_gsta'])} m (GSTA+TDE is {fmt(ratio_nom, 3)}x, "
            f"{verdict}), oracle {fmt(e['full_model'])} m, PID {fmt(e['pid'])} m. "
            f"Force total variation GSTA+TDE / nominal GSTA = {fmt(tv_ratio, 3)}.")
    return "\n".join(out)


def delay_sweep(results):
    rows = []
    for name, (m, _) in results.items():
        if name.startswith("spiral_disturbed_ts100_h"):
            rows.append((m["tde_delay_s"], name, m))
    rows.sort()
    lines = ["| h (s) | GSTA+TDE pos RMS after disturbance (m) | max (m) | GSTA+TDE TV of F (N/s) | "
             "nominal GSTA pos RMS (m) | nominal GSTA TV of F (N/s) |",
             "|---|---|---|---|---|---|"]
    for h, _, m in rows:
        tde, nom = ctrl(m, "gsta_tde"), ctrl(m, "nominal_gsta")
        if tde is None or nom is None:
            continue
        lines.append(f"| {h:g} | {fmt(tde['position_error_m']['rms_after_disturbance'])} | "
                     f"{fmt(tde['position_error_m']['max_after_disturbance'])} | "
                     f"{fmt(tv_sum(tde))} | {fmt(nom['position_error_m']['rms_after_disturbance'])} | "
                     f"{fmt(tv_sum(nom))} |")
    return "\n".join(lines)


def bounds_table(results):
    lines = ["| scenario | controller | metric | bound | measured | met |", "|---|---|---|---|---|---|"]
    for scen, cname, key, bound, unit in BOUNDS:
        if scen not in results:
            continue
        v = metric(ctrl(results[scen][0], cname), key)
        met = v is not None and v < bound
        lines.append(f"| {scen} | {LABEL[cname]} | {key} | < {bound:g} {unit} | {fmt(v)} | "
                     f"{'yes' if met else '**NO**'} |")
    return "\n".join(lines)


def write_doc(args, results, ablations):
    with open(os.path.join(HERE, "results_commentary.md"), encoding="utf-8") as f:
        commentary = f.read().strip()
    rel_fig = os.path.relpath(args.figures, os.path.dirname(os.path.abspath(args.doc)))
    parts = [
        "# Results: GSTA+TDE against nominal GSTA, the full-model oracle and PID",
        "",
        "<!-- GENERATED by sim_host/plots/make_results.py: do not edit by hand. -->",
        "This page is regenerated by one command from a fresh build:",
        "",
        "    cmake --build build/default --target results",
        "",
        "which runs every scenario of `sim_host/scenarios/` with `auv-sim run` (lock-step, ideal "
        "sampled full-state measurement), copies the plots to `docs/figures/` and writes this "
        "file. Sections marked **[generated]** are produced from the runs' `metrics.json` only; "
        "the section marked **[commentary]** was written by hand after reading these numbers "
        "(source: `sim_host/plots/results_commentary.md`) and must be re-read when gains or "
        "the model change. Metric definitions: docs/simulator.md, \"Metrics\".",
        "",
        "## Summary of every run [generated]",
        "",
        summary_table(results),
        "",
        "## GSTA+TDE compared with the other laws [generated]",
        "",
        comparison_text(results),
        "",
        "## TDE delay sweep, Ts = 100 ms, disturbed spiral [generated]",
        "",
        delay_sweep(results),
        "",
        "## One factor at a time [generated]",
        "",
        "Extra runs without plots, each changing only the listed keys of the shipped scenario "
        "(reproduce one with `auv-sim run sim_host/scenarios/SCENARIO.toml --no-plots "
        "--set KEY=VALUE`). \"same mass knowledge\" gives nominal GSTA the mass estimate "
        "Mbar that GSTA+TDE uses, instead of the true M it uses by default (`gains.mhat` all "
        "zero), so the only difference left is the TDE term.",
        "",
        ablation_table(ablations),
        "",
        "## Tracking bounds the tests enforce [generated status]",
        "",
        "tests/sim/test_closed_loop.cpp checks these bounds (reasons in the commentary). "
        "The \"met\" column is computed from this run.",
        "",
        bounds_table(results),
        "",
        "## Commentary [commentary: hand-written]",
        "",
        commentary,
        "",
        "## Per-scenario tables and figures [generated]",
        "",
    ]
    for name, (_, table) in results.items():
        parts.append(table.replace("### ", "### Scenario ", 1).rstrip())
        parts.append("")
        for fig in FIGURES:
            parts.append(f"![{name} {fig}]({rel_fig}/{name}_{fig}.png)")
        parts.append("")
    with open(args.doc, "w", encoding="utf-8") as f:
        f.write("\n".join(parts))
    print(f"make_results: wrote {args.doc}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--auv-sim", required=True, dest="auv_sim")
    p.add_argument("--work", required=True)
    p.add_argument("--doc", required=True)
    p.add_argument("--figures", required=True)
    p.add_argument("scenarios", nargs="+")
    args = p.parse_args()
    results = run_all(args)
    ablations = run_ablations(args)
    write_doc(args, results, ablations)
    return 0


if __name__ == "__main__":
    sys.exit(main())
