#!/usr/bin/env python3
"""Two GSTA gain sets side by side on every spiral scenario, direct loop and over CAN.

    gains_compare.py --auv-sim BIN --work DIR [--gains NAME=FILE ...] [--out TABLE.md]
                     [--jobs 2] [S.toml ...]

Each --gains FILE is a TOML file with a [gains] table holding k1, k2, mu1, mu2 (as
tools/certificates/table2_gains.toml and certified_gains.toml do; the first --gains is the
reference the ratios are taken against). Every scenario (default: sim_host/scenarios/*spiral*.toml)
runs GSTA+TDE with each gain set twice:
- direct loop: `auv-sim run S --no-plots --controllers gsta_tde --set gains.k1=.. (k2, mu1, mu2)`,
  position RMS from the disturbance onset (after the transient where there is none) and the force
  total variation per second, x + y + z, from t >= transient (metrics.json, docs/simulator.md);
- over CAN: `auv-sim can S --fw-config FW` with FW the shipped auv-fw.toml (auv-fw-realistic.toml for
  survey_spiral_realistic_ts50, as make_results.py), its loop period and TDE delay set to the
  scenario's, the default node config (realistic sensors) and the same gains for the firmware
  (`--set fw.controller.k1=..`) and for the direct loop it reports against. RMS: the summary's
  position_rms_disturbed_m (position_rms_m without a disturbance); TV: the body force x + y + z
  that the thruster setpoints of can_steps.csv command (the config's thruster directions), from
  t >= transient, per second.
Writes a markdown table (stdout, or --out) and WORK/gains_compare.json. A scenario passes when the
second set's RMS is below the first's at <= 1.2 times its TV, in both loops.
"""
import argparse
import concurrent.futures
import csv
import glob
import json
import os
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


def can(args, scen, info, name, gains):
    stem = os.path.basename(scen)[:-5]
    fw = FW_CONFIG_FOR.get(stem, FW_CONFIG)
    out = os.path.join(args.work, "can", stem, name)
    cmd = [args.auv_sim, "can", scen, "--fw-config", fw, "--out", out,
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
    dirs = body_force_rows(fw)
    tv = [0.0, 0.0, 0.0]
    prev = None
    t_first = t_last = None
    sq, n = 0.0, 0
    with open(os.path.join(out, "can_steps.csv"), encoding="utf-8") as f:
        for row in csv.DictReader(f):
            t = float(row["t_s"])
            if t - t0 < info["transient_s"]:
                continue
            if t >= (info["disturbance_s"] if info["disturbed"] else t0 + info["transient_s"]):
                sq += sum(float(row[c]) ** 2 for c in ("ex_m", "ey_m", "ez_m"))
                n += 1
            sp = [float(row[f"sp{i}_n"]) for i in range(len(dirs))]
            force = [sum(s * d[a] for s, d in zip(sp, dirs)) for a in range(3)]
            if prev is not None:
                tv = [acc + abs(fa - pa) for acc, fa, pa in zip(tv, force, prev)]
            else:
                t_first = t
            prev, t_last = force, t
    rms = (sq / n) ** 0.5 if n else float("nan")
    if abs(rms - float(summary[key])) > 6e-5:
        sys.exit(f"gains_compare: {scen} {name}: RMS {rms:.6f} from can_steps.csv is not the "
                 f"summary's {key} {summary[key]}")
    window = (t_last - t_first) if t_first is not None else 0.0
    return {"rms_m": rms, "tv_n_s": sum(tv) / window if window > 0 else float("nan"),
            "direct_rms_m": float(summary.get("direct_loop_position_rms_disturbed_m"
                                              if info["disturbed"] else
                                              "direct_loop_position_rms_m", "nan")),
            "ratio": summary.get("can_over_direct_ratio", "n/a"),
            "mode": summary.get("firmware_mode", "?")}


def fmt(v, digits=4):
    return f"{v:.{digits}g}"


def table(scenarios, names, res):
    a, b = names[0], names[1]
    lines = [
        f"| scenario | loop | {a}: RMS (m) / TV (N/s) | {b}: RMS (m) / TV (N/s) | "
        f"RMS {b} / {a} | TV {b} / {a} | {b} better at <= {TV_BUDGET} x TV |",
        "|---|---|---|---|---|---|---|"]
    verdict = {}
    for scen in scenarios:
        stem = os.path.basename(scen)[:-5]
        ok_all = True
        for loop in ("direct", "can"):
            ra, rb = res[(stem, loop, a)], res[(stem, loop, b)]
            rr, tr = rb["rms_m"] / ra["rms_m"], rb["tv_n_s"] / ra["tv_n_s"]
            ok = rr < 1.0 and tr <= TV_BUDGET
            ok_all = ok_all and ok
            label = "direct" if loop == "direct" else "over CAN"
            lines.append(f"| {stem} | {label} | {fmt(ra['rms_m'])} / {ra['tv_n_s']:.0f} | "
                         f"{fmt(rb['rms_m'])} / {rb['tv_n_s']:.0f} | {rr:.3f} | {tr:.3f} | "
                         f"{'yes' if ok else '**no**'} |")
        verdict[stem] = ok_all
    return lines, verdict


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--auv-sim", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--gains", action="append", default=[],
                    help="NAME=FILE, a TOML file with [gains] k1, k2, mu1, mu2 (twice: reference "
                    "first)")
    ap.add_argument("--out", help="write the markdown table here (default: stdout)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("scenarios", nargs="*")
    args = ap.parse_args()
    if not args.gains:
        args.gains = ["Table 2=" + os.path.join(REPO, "tools", "certificates", "table2_gains.toml"),
                      "certified=" + os.path.join(REPO, "tools", "certificates",
                                                  "certified_gains.toml")]
    if len(args.gains) != 2:
        sys.exit("gains_compare: give two --gains NAME=FILE (reference first)")
    sets = []
    for spec in args.gains:
        name, _, path = spec.partition("=")
        if not path:
            sys.exit(f"gains_compare: --gains {spec}: expected NAME=FILE")
        sets.append((name, load_gains(path)))
    scenarios = args.scenarios or sorted(
        glob.glob(os.path.join(REPO, "sim_host", "scenarios", "*spiral*.toml")))
    scenarios = [os.path.abspath(s) for s in scenarios]
    args.auv_sim = os.path.abspath(args.auv_sim)
    infos = {s: scenario_info(s) for s in scenarios}
    res = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        futs = {}
        for s in scenarios:
            stem = os.path.basename(s)[:-5]
            for name, g in sets:
                futs[(stem, "direct", name)] = pool.submit(direct, args, s, infos[s], name, g)
                futs[(stem, "can", name)] = pool.submit(can, args, s, infos[s], name, g)
        for key, fut in futs.items():
            res[key] = fut.result()
    names = [n for n, _ in sets]
    lines, verdict = table(scenarios, names, res)
    passed = sum(verdict.values())
    lines.append("")
    lines.append(f"{names[1]} beats {names[0]} at <= {TV_BUDGET} x its force TV, direct and over "
                 f"CAN, on {passed} of {len(verdict)} spiral scenarios"
                 + ("." if passed == len(verdict) else
                    f" (not on: {', '.join(s for s, ok in verdict.items() if not ok)})."))
    text = "\n".join(lines) + "\n"
    os.makedirs(args.work, exist_ok=True)
    with open(os.path.join(args.work, "gains_compare.json"), "w", encoding="utf-8") as f:
        json.dump({"|".join(k): v for k, v in res.items()}, f, indent=1)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return 0 if passed == len(verdict) else 3


if __name__ == "__main__":
    sys.exit(main())
