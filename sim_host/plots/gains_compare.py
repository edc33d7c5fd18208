#!/usr/bin/env python3
"""Two GSTA gain sets side by side on every spiral scenario, direct loop and over CAN.

    gains_compare.py --auv-sim BIN --work DIR [--gains NAME=FILE --gains NAME=FILE] [--seeds 8]
                     [--grid-k1 a,b,.. --grid-k2 c,d,..] [--out TABLE.md] [--jobs 2] [S.toml ...]

Each --gains FILE is a TOML file with a [gains] table holding k1, k2, mu1, mu2 (as
tools/certificates/table2_gains.toml and certified_gains.toml do, the default pair; the first is
the reference the ratios are taken against). Every scenario (default:
sim_host/scenarios/*spiral*.toml) runs GSTA+TDE with each gain set:
- direct loop, once: `auv-sim run S --no-plots --controllers gsta_tde --set gains.k1=.. (k2, mu1,
  mu2)`, position RMS from the disturbance onset (after the transient where there is none) and the
  force total variation per second, x + y + z, from t >= transient (metrics.json,
  docs/simulator.md);
- over CAN, at node noise seeds 1..--seeds (mean RMS and TV, and on how many seeds the second set's
  RMS is the lower): `auv-sim can S --fw-config FW --set node.noise.seed=K` with FW the shipped
  auv-fw.toml (auv-fw-realistic.toml for survey_spiral_realistic_ts50, as make_results.py
  FW_CONFIG_FOR), its loop period and TDE delay set to the scenario's, the default node config
  (realistic sensors) and the same gains for the firmware (`--set fw.controller.k1=..`) and for the
  direct loop it reports against. RMS: the summary's windows (position_rms_disturbed_m, or
  position_rms_m without a disturbance), recomputed from can_steps.csv for more digits and checked
  against the summary; TV: the body force x + y + z that the thruster setpoints of can_steps.csv
  command (the config's thruster directions), trajectory time >= transient, per second. A run
  whose firmware left `armed` fails.
A scenario passes when the second set's RMS is below the first's at <= 1.2 times its TV, in both
loops. --grid-k1 x --grid-k2 also scores candidates: the second set with x, y, yaw k1 / k2
replaced, one row each with its verdict per sampling period. Writes a markdown table (stdout, or
--out) and WORK/gains_compare.json; exits 3 when the second set does not pass everywhere.
docs/results.md, "Certified gains against Table 2, direct and over CAN", is this table.
"""
import argparse
import concurrent.futures
import csv
import glob
import json
import os
import statistics
import subprocess
import sys
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
FW_CONFIG = os.path.join(REPO, "firmware", "config", "auv-fw.toml")
FW_REALISTIC = os.path.join(REPO, "firmware", "config", "auv-fw-realistic.toml")
FW_CONFIG_FOR = {"survey_spiral_realistic_ts50": FW_REALISTIC}
GAIN_KEYS = ("k1", "k2", "mu1", "mu2")
TV_BUDGET = 1.2


def vec(v):
    return "[" + ",".join(repr(float(x)) for x in v) + "]"


def load_gains(path):
    with open(path, "rb") as f:
        g = tomllib.load(f)["gains"]
    return {k: g[k] for k in GAIN_KEYS}


def scenario_info(path):
    with open(path, "rb") as f:
        s = tomllib.load(f)
    return {"ts_s": s["sim"]["sample_period_s"], "h_s": s["gains"]["tde_delay_s"],
            "transient_s": s["sim"]["transient_s"],
            "disturbed": bool(s.get("disturbance", {}).get("enabled", False)),
            "disturbance_s": s.get("disturbance", {}).get("start_s", 0.0)}


def run(cmd):
    p = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"gains_compare: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    return p.stdout


def direct(args, scen, info, name, gains):
    out = os.path.join(args.work, "direct", os.path.basename(scen)[:-5], name)
    cmd = [args.auv_sim, "run", scen, "--no-plots", "--controllers", "gsta_tde", "--out", out]
    for k in GAIN_KEYS:
        cmd += ["--set", f"gains.{k}={vec(gains[k])}"]
    run(cmd)
    with open(os.path.join(out, "metrics.json"), encoding="utf-8") as f:
        c = json.load(f)["controllers"][0]
    pe = c["position_error_m"]
    rms = pe["rms_after_disturbance"] if info["disturbed"] else pe["rms_after_transient"]
    tv = sum(c["axes"][a]["control_tv_per_s"] for a in ("x", "y", "z"))
    return {"rms_m": rms, "tv_n_s": tv, "diverged": c["diverged"]}


def body_force_rows(fw_path):
    """Per thruster its direction (x, y, z): body force = sum of setpoint * direction."""
    with open(fw_path, "rb") as f:
        return [t["direction"] for t in tomllib.load(f)["thrusters"]]


def can_window_metrics(csv_path, dirs, t0, info):
    """(position RMS, force TV per second) of an `auv-sim can` can_steps.csv. dirs: per thruster its
    direction (x, y, z), so the body force is sum(setpoint * direction); t0: the firmware's
    trajectory start (s). TV over trajectory time >= transient_s, summed over x, y, z, per second
    of that window; RMS of |(ex, ey, ez)| from the disturbance onset (simulation time), or over
    the TV's window without a disturbance."""
    tv = [0.0, 0.0, 0.0]
    prev = None
    t_first = t_last = None
    sq, n = 0.0, 0
    rms_from = info["disturbance_s"] if info["disturbed"] else t0 + info["transient_s"]
    with open(csv_path, encoding="utf-8") as f:
        for row in csv.DictReader(f):
            t = float(row["t_s"])
            if t - t0 < info["transient_s"]:
                continue
            if t >= rms_from:
                sq += sum(float(row[c]) ** 2 for c in ("ex_m", "ey_m", "ez_m"))
                n += 1
            sp = [float(row[f"sp{i}_n"]) for i in range(len(dirs))]
            force = [sum(v * d[a] for v, d in zip(sp, dirs)) for a in range(3)]
            if prev is not None:
                tv = [acc + abs(fa - pa) for acc, fa, pa in zip(tv, force, prev)]
            else:
                t_first = t
            prev, t_last = force, t
    window = (t_last - t_first) if t_first is not None else 0.0
    return ((sq / n) ** 0.5 if n else float("nan"),
            sum(tv) / window if window > 0 else float("nan"))


def can(args, scen, info, name, gains, seed=1):
    stem = os.path.basename(scen)[:-5]
    fw = FW_CONFIG_FOR.get(stem, FW_CONFIG)
    out = os.path.join(args.work, "can", stem, name, f"seed{seed}")
    cmd = [args.auv_sim, "can", scen, "--fw-config", fw, "--out", out,
           "--set", f"node.noise.seed={seed}",
           "--set", f"fw.loop.period_ms={info['ts_s'] * 1e3:.1f}",
           "--set", f"fw.controller.tde_delay_s={info['h_s']!r}"]
    for k in GAIN_KEYS:
        cmd += ["--set", f"fw.controller.{k}={vec(gains[k])}", "--set", f"gains.{k}={vec(gains[k])}"]
    text = run(cmd)
    summary = {}
    for line in text.splitlines():
        if ": " in line:
            key, value = line.split(": ", 1)
            summary.setdefault(key.strip(), value.strip())
    key = "position_rms_disturbed_m" if info["disturbed"] else "position_rms_m"
    # The summary's windows (docs/firmware.md, "What auv-sim can prints"): trajectory time (from the
    # firmware's own start) >= transient, or simulation time >= the disturbance onset; the RMS is
    # recomputed from can_steps.csv for more digits than the summary prints, and checked against it.
    t0 = float(summary["trajectory_start_s"].split()[0])
    rms, tv = can_window_metrics(os.path.join(out, "can_steps.csv"), body_force_rows(fw), t0, info)
    if abs(rms - float(summary[key])) > 6e-5:
        sys.exit(f"gains_compare: {scen} {name}: RMS {rms:.6f} from can_steps.csv is not the "
                 f"summary's {key} {summary[key]}")
    return {"rms_m": rms, "tv_n_s": tv,
            "direct_rms_m": float(summary.get("direct_loop_position_rms_disturbed_m"
                                              if info["disturbed"] else
                                              "direct_loop_position_rms_m", "nan")),
            "ratio": summary.get("can_over_direct_ratio", "n/a"),
            "mode": summary.get("firmware_mode", "?"),
            # a run whose firmware left `armed` (a failsafe) is not a comparison: it fails the bar
            "diverged": not summary.get("firmware_mode", "").startswith("armed")}


def evaluate(args, pool, scenarios, name, gains):
    """Futures of one gain set: per (scenario stem, loop) the direct run, or the CAN runs at
    node noise seeds 1..args.seeds."""
    futs = {}
    for s in scenarios:
        stem = os.path.basename(s)[:-5]
        info = scenario_info(s)
        futs[(stem, "direct")] = [pool.submit(direct, args, s, info, name, gains)]
        futs[(stem, "can")] = [pool.submit(can, args, s, info, name, gains, seed)
                               for seed in range(1, args.seeds + 1)]
    return futs


def collect(futs):
    """Mean RMS and TV over the seeds (one run for the direct loop), and the per-seed RMS."""
    res = {}
    for key, fs in futs.items():
        runs = [f.result() for f in fs]
        res[key] = {"rms_m": statistics.fmean(r["rms_m"] for r in runs),
                    "tv_n_s": statistics.fmean(r["tv_n_s"] for r in runs),
                    "each_rms_m": [r["rms_m"] for r in runs],
                    "diverged": any(r.get("diverged", False) for r in runs)}
    return res


def compare(ra, rb):
    """Ratios b / a per (scenario, loop), whether b passes (lower RMS at <= TV_BUDGET x TV, no
    divergence), and on how many seeds b's RMS is the lower one."""
    out = {}
    for key in ra:
        rr = rb[key]["rms_m"] / ra[key]["rms_m"]
        tr = rb[key]["tv_n_s"] / ra[key]["tv_n_s"]
        wins = sum(x < y for x, y in zip(rb[key]["each_rms_m"], ra[key]["each_rms_m"]))
        out[key] = {"rms_ratio": rr, "tv_ratio": tr, "wins": wins,
                    "runs": len(ra[key]["each_rms_m"]),
                    "pass": rr < 1.0 and tr <= TV_BUDGET and not rb[key]["diverged"]}
    return out


def fmt(v, digits=4):
    return f"{v:.{digits}g}"


def table(stems, names, ra, rb, cmp):
    a, b = names
    lines = [
        f"| scenario | loop | {a}: RMS (m) / TV (N/s) | {b}: RMS (m) / TV (N/s) | "
        f"RMS {b} / {a} | TV {b} / {a} | {b} lower RMS (seeds) | {b} better at <= {TV_BUDGET} x TV |",
        "|---|---|---|---|---|---|---|---|"]
    for stem in stems:
        for loop in ("direct", "can"):
            key = (stem, loop)
            c = cmp[key]
            label = "direct" if loop == "direct" else "over CAN"
            seeds = "" if loop == "direct" else f"{c['wins']} of {c['runs']}"
            lines.append(f"| {stem} | {label} | {fmt(ra[key]['rms_m'])} / {ra[key]['tv_n_s']:.0f} | "
                         f"{fmt(rb[key]['rms_m'])} / {rb[key]['tv_n_s']:.0f} | "
                         f"{c['rms_ratio']:.3f} | {c['tv_ratio']:.3f} | {seeds} | "
                         f"{'yes' if c['pass'] else '**no**'} |")
    return lines


def verdict_line(stems, names, cmp):
    failed = [s for s in stems if not (cmp[(s, "direct")]["pass"] and cmp[(s, "can")]["pass"])]
    text = (f"{names[1]} beats {names[0]} at <= {TV_BUDGET} x its force TV, direct and over CAN, on "
            f"{len(stems) - len(failed)} of {len(stems)} spiral scenarios")
    return text + ("." if not failed else f" (not on: {', '.join(failed)}).")


def grid_line(cand, cmp, ts_of):
    """One candidate: per sampling period whether it beats the reference on every scenario of that
    period, and its failing (scenario, loop) cells with their RMS / TV ratios."""
    cells = []
    for ts in sorted(set(ts_of.values())):
        fails = [f"{k[0]} {'CAN' if k[1] == 'can' else 'direct'} {c['rms_ratio']:.3f} / "
                 f"{c['tv_ratio']:.3f}" for k, c in sorted(cmp.items())
                 if ts_of[k[0]] == ts and not c["pass"]]
        cells.append("yes" if not fails else "no: " + "; ".join(fails))
    return f"| {cand[0]:g} / {cand[1]:g} | " + " | ".join(cells) + " |"


def floats(text):
    return [float(v) for v in text.split(",")] if text else []


def run_comparison(auv_sim, work, sets, scenarios, seeds=8, jobs=2, grid=()):
    """sets: [(name, gains)] (reference first), scenarios: paths, grid: [(k1, k2)] candidates (x, y,
    yaw of the second set changed). Returns (markdown lines, {(stem, loop): compare entry}, the
    two sets' results)."""
    class Args:
        pass
    args = Args()
    args.auv_sim, args.work, args.seeds = os.path.abspath(auv_sim), work, seeds
    stems = [os.path.basename(s)[:-5] for s in scenarios]
    ts_of = {os.path.basename(s)[:-5]: scenario_info(s)["ts_s"] for s in scenarios}
    names = [n for n, _ in sets]
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        fa = evaluate(args, pool, scenarios, "a", sets[0][1])
        fb = evaluate(args, pool, scenarios, "b", sets[1][1])
        fg = []
        for k1, k2 in grid:
            g = {k: list(v) for k, v in sets[1][1].items()}
            for i in (0, 1, 3):
                g["k1"][i], g["k2"][i] = k1, k2
            fg.append(((k1, k2), evaluate(args, pool, scenarios, f"grid_{k1:g}_{k2:g}", g)))
        ra, rb = collect(fa), collect(fb)
        rg = [(cand, collect(f)) for cand, f in fg]
    cmp = compare(ra, rb)
    lines = table(stems, names, ra, rb, cmp)
    lines += ["", verdict_line(stems, names, cmp)]
    if rg:
        periods = sorted(set(ts_of.values()))
        lines += ["", f"| x, y, yaw k1 / k2 (heave, mu: {names[1]}'s) | "
                  + " | ".join(f"Ts = {ts * 1e3:g} ms: better than {names[0]} on every scenario "
                               f"(else the failing cells, RMS / TV ratio)" for ts in periods) + " |",
                  "|---|" + "---|" * len(periods)]
        lines += [grid_line(cand, compare(ra, r), ts_of) for cand, r in rg]
    os.makedirs(work, exist_ok=True)
    with open(os.path.join(work, "gains_compare.json"), "w", encoding="utf-8") as f:
        json.dump({"names": names, "seeds": seeds,
                   "results": {n: {"|".join(k): v for k, v in r.items()}
                               for n, r in ((names[0], ra), (names[1], rb))},
                   "pass": {"|".join(k): c["pass"] for k, c in cmp.items()}}, f, indent=1)
    return lines, cmp, (ra, rb)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--auv-sim", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--gains", action="append", default=[],
                    help="NAME=FILE, a TOML file with [gains] k1, k2, mu1, mu2 (twice: reference "
                    "first; default Table 2 and tools/certificates/certified_gains.toml)")
    ap.add_argument("--seeds", type=int, default=8,
                    help="CAN runs per scenario and gain set at node noise seeds 1..N (mean RMS, "
                    "mean TV; default 8)")
    ap.add_argument("--grid-k1", default="", help="also score x, y, yaw k1 values (heave and "
                    "mu kept from the second --gains) against the reference")
    ap.add_argument("--grid-k2", default="", help="with --grid-k1: the k2 values")
    ap.add_argument("--out", help="write the markdown table here (default: stdout)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("scenarios", nargs="*")
    args = ap.parse_args()
    if not args.gains:
        args.gains = DEFAULT_GAINS
    if len(args.gains) != 2:
        sys.exit("gains_compare: give two --gains NAME=FILE (reference first)")
    if args.seeds < 1:
        sys.exit("gains_compare: --seeds must be >= 1")
    if bool(args.grid_k1) != bool(args.grid_k2):
        sys.exit("gains_compare: --grid-k1 and --grid-k2 go together")
    sets = []
    for spec in args.gains:
        name, _, path = spec.partition("=")
        if not path:
            sys.exit(f"gains_compare: --gains {spec}: expected NAME=FILE")
        sets.append((name, load_gains(path)))
    grid = [(k1, k2) for k1 in floats(args.grid_k1) for k2 in floats(args.grid_k2)]
    scenarios = [os.path.abspath(s) for s in (args.scenarios or spiral_scenarios())]
    lines, cmp, _ = run_comparison(args.auv_sim, args.work, sets, scenarios, args.seeds,
                                   args.jobs, grid)
    text = "\n".join(lines) + "\n"
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0 if all(c["pass"] for c in cmp.values()) else 3


def spiral_scenarios():
    return sorted(glob.glob(os.path.join(REPO, "sim_host", "scenarios", "*spiral*.toml")))


CERT_DIR = os.path.join(REPO, "tools", "certificates")
DEFAULT_GAINS = ["Table 2=" + os.path.join(CERT_DIR, "table2_gains.toml"),
                 "certified=" + os.path.join(CERT_DIR, "certified_gains.toml")]


if __name__ == "__main__":
    sys.exit(main())
