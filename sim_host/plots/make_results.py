#!/usr/bin/env python3
"""Regenerates docs/results.md and docs/figures/ from fresh auv-sim runs.

Called by the CMake target `results` (cmake --build build/default --target results):
  make_results.py --auv-sim BIN --work DIR --doc docs/results.md --figures docs/figures S.toml...
Runs every scenario (with plots) into WORK/<name>/, copies the PNGs to FIGURES/<name>_*.png and
writes DOC. Every scenario then also runs through the firmware over CAN (`auv-sim can`, the
firmware loop and the simulator CAN node in one process) with generated firmware and node configs
in WORK/can/configs/. Every number in DOC comes from the runs' metrics.json or the `auv-sim can`
summary; the hand-written commentary is read from results_commentary.md beside this script and
marked as such in DOC.
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tomllib

CONTROLLERS = ["full_model", "nominal_gsta", "gsta_tde", "pid"]
LABEL = {"full_model": "full model (oracle)", "nominal_gsta": "nominal GSTA",
         "gsta_tde": "GSTA+TDE", "pid": "PID"}
AXES = ["x", "y", "z", "yaw"]
FIGURES = ["path_3d", "errors", "controls"]
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
FW_CONFIG = os.path.join(REPO, "firmware", "config", "auv-fw.toml")
NODE_DEFAULT = os.path.join(REPO, "sim_host", "can_node", "config", "sensors_default.toml")
NODE_IDEAL = os.path.join(REPO, "sim_host", "can_node", "config", "sensors_ideal.toml")
# Firmware-in-the-loop runs: controllers, the realistic DVL rate of the main table, and the
# DVL-rate sweep (rates in Hz x DVL latency in ms; None = the node config's own latency). The CAN
# node takes sample k on the first clock.tick_ms tick at or after k / rate_hz, so 3 Hz is exactly
# 3 samples per second (335, 670, 1000 ms, ...).
CAN_CONTROLLERS = ["gsta_tde", "nominal_gsta"]
CAN_DVL_RATE_HZ = 3.0
SWEEP_SCENARIOS = ["spiral_disturbed_ts50", "depth_yaw_ts100_h400"]
SWEEP_RATES_HZ = [3.0, 4.0, 5.0, 10.0]
SWEEP_LATENCIES_MS = [None, 0.0]
FW_MODE = {0: "init", 1: "disarmed", 2: "armed hold", 3: "tracking", 4: "failsafe"}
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


def set_toml_key(text, section, key, value, origin):
    """Returns TOML text with `key = ...` of [section] set to the literal `value`.

    Line-based on purpose: the shipped files keep one key per line, and their comments stay. Exits
    with a message naming the file when the key is not there (the shipped file changed shape).
    """
    lines = text.split("\n")
    current = None
    for i, line in enumerate(lines):
        stripped = line.strip()
        header = re.match(r"^\[+([^\]]+)\]+", stripped)
        if header:
            current = header.group(1).strip()
            continue
        m = re.match(rf"^{re.escape(key)}\s*=\s*[^#]*?(\s*#.*)?$", stripped)
        if current == section and m:
            lines[i] = f"{key} = {value}{m.group(1) or ''}"
            return "\n".join(lines)
    sys.exit(f"make_results: {origin}: no key {key} in [{section}]")


def write_config(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def fw_config(args, period_s, tde_delay_s, kind):
    """Firmware config: the shipped auv-fw.toml with loop period, TDE delay and controller kind
    taken from the scenario (auv-sim can refuses a loop period different from the scenario's)."""
    with open(FW_CONFIG, encoding="utf-8") as f:
        text = f.read()
    text = set_toml_key(text, "loop", "period_ms", f"{period_s * 1e3:.1f}", FW_CONFIG)
    text = set_toml_key(text, "controller", "tde_delay_ms", f"{tde_delay_s * 1e3:.1f}", FW_CONFIG)
    text = set_toml_key(text, "controller", "kind", f'"{kind}"', FW_CONFIG)
    name = f"fw_{kind}_ts{period_s * 1e3:g}_h{tde_delay_s * 1e3:g}.toml"
    return write_config(os.path.join(args.work, "can", "configs", name), text)


def node_config(args, dvl_hz, dvl_latency_ms):
    """Node config: sensors_default.toml with the DVL (velocity and its navigation fix, one
    instrument) sampled at dvl_hz and, unless None, the DVL latency dvl_latency_ms."""
    with open(NODE_DEFAULT, encoding="utf-8") as f:
        text = f.read()
    for section in ("dvl", "position"):
        text = set_toml_key(text, section, "rate_hz", repr(dvl_hz), NODE_DEFAULT)
        if dvl_latency_ms is not None:
            text = set_toml_key(text, section, "latency_ms", f"{dvl_latency_ms:.1f}", NODE_DEFAULT)
    lat = "" if dvl_latency_ms is None else f"_lat{dvl_latency_ms:g}"
    name = f"sensors_dvl{dvl_hz:g}hz{lat}.toml"
    return write_config(os.path.join(args.work, "can", "configs", name), text)


def run_can(args, scenario, fw, node, out):
    """One `auv-sim can` run; returns its key: value summary plus the firmware's final mode."""
    cmd = [args.auv_sim, "can", scenario, "--fw-config", fw, "--node-config", node, "--out", out]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {proc.returncode}:\n"
                 f"{proc.stdout}{proc.stderr}")
    summary = {}
    for line in proc.stdout.splitlines():
        key, sep, value = line.partition(": ")
        if sep:
            summary[key.strip()] = value.strip()
    for key in ("position_rms_m", "position_rms_disturbed_m", "yaw_rms_rad", "steps"):
        if key not in summary:
            sys.exit(f"make_results: {' '.join(cmd)} printed no {key}")
    with open(fw, "rb") as f:
        max_n = [t["max_thrust_n"] for t in tomllib.load(f)["thrusters"]]
    with open(os.path.join(out, "can_steps.csv"), encoding="utf-8") as f:
        rows = [r.split(",") for r in f.read().strip().split("\n")]
    head = rows[0]
    sp = [head.index(f"sp{i}_n") for i in range(len(max_n))]
    mode = head.index("fw_mode")
    tracking = [r for r in rows[1:] if int(r[mode]) == 3]
    # The CSV keeps 0.1 N: a setpoint within 0.5 N of its limit counts as at the limit.
    at_limit = sum(1 for r in tracking
                   if any(abs(float(r[c])) >= m - 0.5 for c, m in zip(sp, max_n)))
    summary["saturated_pct"] = 100.0 * at_limit / len(tracking) if tracking else None
    summary["final_mode"] = FW_MODE.get(int(rows[-1][mode]), "unknown")
    return summary


def num(summary, key):
    v = float(summary[key])
    return None if math.isnan(v) else v


def can_available(args):
    proc = subprocess.run([args.auv_sim, "can", "--help"], check=False, capture_output=True)
    return proc.returncode == 0


def run_can_all(args, results):
    """The paper's scenarios through the firmware: ideal-sensor and realistic (DVL 3 Hz) nodes,
    and the DVL-rate sweep. Returns (table rows, sweep rows) or None without `auv-sim can`."""
    if not can_available(args):
        print("make_results: auv-sim has no can subcommand (AUV_SIM_CAN_NODE=OFF?): "
              "the firmware section is left out", flush=True)
        return None
    by_name = {os.path.splitext(os.path.basename(p))[0]: p for p in args.scenarios}
    node_real = node_config(args, CAN_DVL_RATE_HZ, None)
    table = []
    for name, (m, _) in results.items():
        print(f"make_results: {name} through the firmware over CAN", flush=True)
        for kind in CAN_CONTROLLERS:
            fw = fw_config(args, m["sample_period_s"], m["tde_delay_s"], kind)
            base = os.path.join(args.work, "can", name, kind)
            ideal = run_can(args, by_name[name], fw, NODE_IDEAL, os.path.join(base, "ideal"))
            real = run_can(args, by_name[name], fw, node_real,
                           os.path.join(base, f"dvl{CAN_DVL_RATE_HZ:g}hz"))
            table.append((name, m, kind, ideal, real))
    sweep = {}
    for scen in SWEEP_SCENARIOS:
        if scen not in results:
            continue
        m = results[scen][0]
        sweep[scen] = (m, [])
        print(f"make_results: DVL rate sweep on {scen}", flush=True)
        for kind in CAN_CONTROLLERS:
            fw = fw_config(args, m["sample_period_s"], m["tde_delay_s"], kind)
            for lat in SWEEP_LATENCIES_MS:
                for rate_hz in SWEEP_RATES_HZ:
                    node = node_config(args, rate_hz, lat)
                    out = os.path.join(args.work, "can", "dvl_sweep", scen,
                                       f"{kind}_{os.path.splitext(os.path.basename(node))[0]}")
                    sweep[scen][1].append((kind, rate_hz, lat,
                                           run_can(args, by_name[scen], fw, node, out)))
    return table, sweep


def hz_label(rate_hz):
    return f"{rate_hz:g} Hz"


def can_window(m):
    return "disturbed" if m["disturbance_start_s"] is not None else "transient"


def mode_note(s):
    return "" if s["final_mode"] == "tracking" else f" (ended in {s['final_mode']})"


def can_table(rows):
    lines = ["| scenario | Ts (s) | h (s) | controller | window | pos RMS, ideal sampling (m) | "
             "pos RMS, CAN + ideal sensors (m) | pos RMS, CAN + realistic sensors, DVL "
             f"{hz_label(CAN_DVL_RATE_HZ)} (m) | yaw RMS, ideal sampling (rad) | yaw RMS, CAN + "
             f"ideal sensors (rad) | yaw RMS, CAN + DVL {hz_label(CAN_DVL_RATE_HZ)} (rad) | "
             "thruster at limit, CAN + ideal sensors (% of steps) | thruster at limit, CAN + "
             f"DVL {hz_label(CAN_DVL_RATE_HZ)} (% of steps) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m, kind, ideal, real in rows:
        c = ctrl(m, kind)
        if can_window(m) == "disturbed":
            window, sim_key, can_key = "after disturbance", "rms_after_disturbance", \
                "position_rms_disturbed_m"
        else:
            window, sim_key, can_key = "after transient", "rms_after_transient", "position_rms_m"
        sim_pos = None if c is None else c["position_error_m"][sim_key]
        sim_yaw = None if c is None else c["axes"]["yaw"]["rms_error_after_transient"]
        lines.append(
            f"| {name} | {m['sample_period_s']:g} | {m['tde_delay_s']:g} | {LABEL[kind]} | "
            f"{window} | {fmt(sim_pos)} | {fmt(num(ideal, can_key))}{mode_note(ideal)} | "
            f"{fmt(num(real, can_key))}{mode_note(real)} | {fmt(sim_yaw)} | "
            f"{fmt(num(ideal, 'yaw_rms_rad'))} | {fmt(num(real, 'yaw_rms_rad'))} | "
            f"{fmt(ideal['saturated_pct'], 3)} | {fmt(real['saturated_pct'], 3)} |")
    return "\n".join(lines)


def sweep_table(rows):
    lines = ["| controller | DVL period (ms) | DVL rate (Hz) | DVL latency (ms) | "
             "pos RMS after transient (m) | "
             "pos max after transient (m) | pos RMS after disturbance (m) | yaw RMS (rad) | "
             "thruster at limit (% of steps) |",
             "|---|---|---|---|---|---|---|---|---|"]
    with open(NODE_DEFAULT, "rb") as f:
        default_lat = tomllib.load(f)["dvl"]["latency_ms"]
    for kind, rate_hz, lat, s in rows:
        lat_txt = f"{float(default_lat):g} (default)" if lat is None else f"{lat:g}"
        lines.append(f"| {LABEL[kind]} | {1000.0 / rate_hz:.4g} | {rate_hz:g} | {lat_txt} | "
                     f"{fmt(num(s, 'position_rms_m'))}{mode_note(s)} | "
                     f"{fmt(num(s, 'position_max_m'))} | "
                     f"{fmt(num(s, 'position_rms_disturbed_m'))} | {fmt(num(s, 'yaw_rms_rad'))} | "
                     f"{fmt(s['saturated_pct'], 3)} |")
    return "\n".join(lines)


def can_section(can):
    if can is None:
        return ["This auv-sim was built without the CAN node (`AUV_SIM_CAN_NODE=OFF`), so the "
                "firmware runs were not made; rebuild with it to regenerate this section.", ""]
    table, sweep = can
    with open(NODE_DEFAULT, "rb") as f:
        d = tomllib.load(f)
    with open(FW_CONFIG, "rb") as f:
        thr = {t["name"]: t["max_thrust_n"] for t in tomllib.load(f)["thrusters"]}
    return [
        "Every scenario again, now through the firmware: `auv-sim can` runs auv-fw's loop "
        "(`FirmwareLoop`: CAN codec, sensor front-end, mode manager, controller, thrust "
        "allocation) and the simulator CAN node in one process over the virtual bus, lock-step "
        "(docs/firmware.md). The firmware only sees sensor frames and commands thrusters "
        f"through the 8-thruster allocation ({thr['surge_port']:g} N surge and "
        f"{thr['lateral_fore_port']:g} N lateral, {thr['heave_port']:g} N heave, `scale` "
        "saturation); the plant integrates the thrust the thrusters deliver.",
        "",
        "How scenario and firmware config combine: the plant, the disturbance, the duration, "
        "the transient and the trajectory come from the scenario (`auv-sim can` overwrites the "
        "firmware's `[trajectory]` with the scenario's); controller kind, gains and `tde_delay_ms` "
        "come from the firmware config, and `loop.period_ms` must equal the scenario's Ts "
        "(auv-sim can refuses a mismatch). The scenario's `[gains]` are not read over CAN. So "
        "this page generates one firmware config per (controller, Ts, h) from "
        "`firmware/config/auv-fw.toml`, changing only `[loop] period_ms`, `[controller] "
        "tde_delay_ms` and `[controller] kind` (its gains equal the scenarios' `[gains]`). "
        "The topside script arms at 0.5 s and starts the trajectory at 1 s, so over CAN the "
        "trajectory runs 1 s shorter and its time is bus time minus 1 s; \"after transient\" "
        "is trajectory time >= the scenario's transient_s, \"after disturbance\" is bus time >= "
        "the disturbance start (trajectory time 14 s instead of 15 s in the ideal-sampling run).",
        "",
        "Columns: *ideal sampling* is the `auv-sim run` result above (true state every period, "
        "force applied exactly); *CAN + ideal sensors* uses "
        "`sim_host/can_node/config/sensors_ideal.toml` (every sensor at 20 Hz, no latency, no "
        "noise, 1 ms thruster lag), which isolates the allocation and saturation; *CAN + "
        f"realistic sensors* uses `sim_host/can_node/config/sensors_default.toml` with the DVL "
        f"velocity and its navigation position fix both sampled at {hz_label(CAN_DVL_RATE_HZ)} "
        f"(sample k on the first {d['clock']['tick_ms']:g} ms tick at or after k / rate, so "
        f"exactly {CAN_DVL_RATE_HZ:g} samples per second) instead of its "
        f"{d['dvl']['rate_hz']:g} Hz; the rest as shipped: DVL latency "
        f"{d['dvl']['latency_ms']:g} ms and noise {d['dvl']['noise_m_s']:g} m/s, position fix "
        f"noise {d['position']['noise_m']:g} m, depth {d['depth']['rate_hz']:g} Hz, AHRS "
        f"{d['ahrs']['rate_hz']:g} Hz, thruster time constant "
        f"{d['thrusters']['time_constant_s'] * 1e3:g} ms. "
        "Each run's configs are in `build/<dir>/results/can/configs/`; reproduce one with "
        "`auv-sim can sim_host/scenarios/SCENARIO.toml --fw-config FW.toml --node-config "
        "NODE.toml --out DIR` and read `position_rms_disturbed_m` / `position_rms_m` and "
        "`yaw_rms_rad`. *thruster at limit* is the share of tracking steps (firmware mode "
        "`tracking` in `OUT/can_steps.csv`) in which at least one thruster setpoint is within "
        "0.5 N of its `max_thrust_n`. Every run below ended with the firmware tracking unless "
        "marked.",
        "",
        can_table(table),
        "",
        "### What the slow DVL costs: DVL-rate sweep [generated]",
        "",
        "`sensors_default.toml` with only the DVL sample rate (velocity and position fix) "
        "changed and, in the second half of each controller's rows, the DVL latency set to 0; "
        "every other sensor, the thrusters and the firmware config as in the table above.",
        "",
    ] + [line for scen, (m, rows) in sweep.items() for line in (
        f"{scen} (Ts = {m['sample_period_s'] * 1e3:g} ms, h = {m['tde_delay_s'] * 1e3:g} ms):",
        "",
        sweep_table(rows),
        "",
    )]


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


def write_doc(args, results, ablations, can):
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
        "sampled full-state measurement), then runs each of them again through the firmware over "
        "CAN with `auv-sim can` (section \"Through the firmware over CAN\"), copies the plots "
        "to `docs/figures/` and writes this file. Sections marked **[generated]** are produced "
        "from the runs' `metrics.json` and `auv-sim can` summaries only; "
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
        "## Through the firmware over CAN [generated]",
        "",
        *can_section(can),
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
    can = run_can_all(args, results)
    write_doc(args, results, ablations, can)
    return 0


if __name__ == "__main__":
    sys.exit(main())
