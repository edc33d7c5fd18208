#!/usr/bin/env python3
"""Regenerates docs/results.md and docs/figures/ from fresh auv-sim runs.

Called by the CMake target `results` (cmake --build build/default --target results):
  make_results.py --auv-sim BIN --work DIR --doc docs/results.md --figures docs/figures S.toml...
Runs every scenario (with plots) into WORK/<name>/, copies the PNGs to FIGURES/<name>_*.png and
writes DOC. Every scenario then also runs through the firmware over CAN (`auv-sim can`, the
firmware loop and the simulator CAN node in one process) with generated firmware and node configs
in WORK/can/configs/: with ideal sensors, and with the default sensor set for each estimator
(hold, model, filter) over DVL rates and latencies (run --jobs at a time), and draws the
estimate-vs-truth figures of one filter run with plot_estimate.py. Then it runs the sweeps of
SWEEP_MAPS and MONTE_CARLO (`auv-sim sweep`, sim_host/sweeps/), copies their results.csv to
SWEEP_DATA (default: docs/sweeps/ beside DOC), draws the heat maps into FIGURES with
sweep_maps.py and writes the Monte Carlo table. Last, the ENVELOPE sweeps run every case through
the firmware over CAN (runner = "can" specs); their tables go to SWEEP_DATA too, their heat maps
(envelope_maps.py) to FIGURES. `--only-envelope` runs those alone and rewrites only their section
of an existing DOC. Every number in DOC comes from the runs'
metrics.json, the `auv-sim can` summary or a sweep's results.csv; the hand-written commentary is
read from results_commentary.md beside this script and marked as such in DOC.
"""
import argparse
import concurrent.futures
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib

import numpy as np

import envelope_maps
import gains_compare
import sweep_maps

CONTROLLERS = ["full_model", "gsta_known_inertia", "nominal_gsta", "gsta_tde", "tdc", "pid"]
# "nominal GSTA" is the paper's (no hydrodynamic knowledge: Mhat = Mbar); the law given the
# model's M is named for what it knows (docs/control.md, "13. Named variants").
LABEL = {"full_model": "full model (oracle)", "nominal_gsta": "nominal GSTA",
         "gsta_known_inertia": "GSTA, known inertia", "gsta_tde": "GSTA+TDE",
         "tdc": "TDC (Kim et al. 2016)", "pid": "PID"}
# Gains designed by tools/auv-gains (Remark 8's LMI, docs/control.md) per sampling period,
# run on every spiral scenario as a results row (the closed loop stays stable).
AUV_GAINS = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))), "tools", "auv-gains")
AXES = ["x", "y", "z", "yaw"]
FIGURES = ["path_3d", "errors", "controls"]
HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
FW_CONFIG = os.path.join(REPO, "firmware", "config", "auv-fw.toml")
NODE_DEFAULT = os.path.join(REPO, "sim_host", "can_node", "config", "sensors_default.toml")
NODE_IDEAL = os.path.join(REPO, "sim_host", "can_node", "config", "sensors_ideal.toml")
FW_REALISTIC = os.path.join(REPO, "firmware", "config", "auv-fw-realistic.toml")
# Scenarios that fly with other thrusters than auv-fw.toml's (their scenario file says which);
# the direct loop uses the file only for the reference feasibility it reports.
FW_CONFIG_FOR = {"survey_spiral_realistic_ts50": FW_REALISTIC}
# Firmware-in-the-loop runs: controllers, estimators ([sensors] velocity_policy) and the DVL grid
# (rates in Hz x DVL latency in ms; None = the node config's own latency). The CAN node takes
# sample k on the first clock.tick_ms tick at or after k / rate_hz, so 3 Hz is exactly 3 samples
# per second (335, 670, 1000 ms, ...). 2 x (1 + 3 x 4 x 2) = 50 runs per scenario.
CAN_CONTROLLERS = ["gsta_tde", "nominal_gsta"]
ESTIMATORS = ["hold", "model", "filter"]
DVL_RATES_HZ = [3.0, 4.0, 5.0, 10.0]
DVL_LATENCIES_MS = [None, 0.0]
# The run the estimate-vs-truth figures are drawn from (shipped sensors_default.toml, filter).
ESTIMATE_PLOT = ("spiral_disturbed_ts50", "gsta_tde")
# The absolute tracking bounds over CAN by Ts (s): 5 cm at 50 ms, 10 cm at 100 ms (docs/results.md,
# "Tracking bounds the tests enforce").
ISSUE_BOUND_M = {0.05: 0.05, 0.1: 0.10}
FW_MODE = {0: "init", 1: "disarmed", 2: "armed hold", 3: "tracking", 4: "failsafe"}
# Paper order (sections 5.1-5.4); scenarios not listed follow alphabetically.
ORDER = ["spiral_undisturbed_ts50", "spiral_disturbed_ts50", "spiral_disturbed_ts100_h400",
         "spiral_disturbed_ts100_h200", "spiral_disturbed_ts100_h800", "depth_yaw_ts100_h400"]


def order_key(path):
    name = os.path.splitext(os.path.basename(path))[0]
    return (ORDER.index(name) if name in ORDER else len(ORDER), name)

# The bounds tests/sim/closed_loop_test.cpp enforces: (scenario, controller, metric, bound, unit).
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
] + [
    # +-30 % model error (ClosedLoop.ModelErrorCasesStayWithinBounds): 10 cm at 50 ms, 40 cm at 100.
    (f"spiral_disturbed_{ts}_mass{f}", law, "position_rms_after_disturbance", bound, "m")
    for ts, bound in (("ts50", 0.10), ("ts100_h400", 0.40)) for f in ("130", "070")
    for law in ("gsta_tde", "nominal_gsta", "tdc")
]


# Extra runs (no plots) that isolate one factor each: (group, scenario, --set list, controllers).
MTRUE = "gains.mbar=[391.5, 693.6, 639.6, 135.7]"
ABLATIONS = [
    # TDE at its best on this plant: h = Ts, Delta 0.3-0.5, the Table 2 Mbar (docs/control.md, "13. Named variants").
    ("h = Ts, Delta 0.3", "spiral_disturbed_ts50", ["gains.tde_delay_s=0.05", "gains.delta=0.3"],
     "nominal_gsta,gsta_tde,tdc"),
    ("h = Ts, Delta 0.5", "spiral_disturbed_ts50", ["gains.tde_delay_s=0.05", "gains.delta=0.5"],
     "nominal_gsta,gsta_tde,tdc"),
    ("h = Ts, Delta 0.3", "spiral_disturbed_ts100_h400",
     ["gains.tde_delay_s=0.1", "gains.delta=0.3"], "nominal_gsta,gsta_tde,tdc"),
    # +30 % vehicle, TDE with Mbar = the model's M, h = Ts, Delta 0.8.
    ("+30 %, Mbar = M, h = Ts, Delta 0.8", "spiral_disturbed_ts50_mass130",
     [MTRUE, "gains.tde_delay_s=0.05", "gains.delta=0.8"], "nominal_gsta,gsta_tde,tdc"),
    ("+30 %, Mbar = M, h = Ts, Delta 0.8", "spiral_disturbed_ts100_h400_mass130",
     [MTRUE, "gains.tde_delay_s=0.1", "gains.delta=0.8"], "nominal_gsta,gsta_tde,tdc"),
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


# docs/results.md, "Maps and Monte Carlo": the sweeps of sim_host/sweeps/ drawn as heat maps (spec stem, x key, y key,
# x label, y label, title) and summarised as Monte Carlo tables (spec stem, what it draws), for
# A map cell whose position RMS exceeds this tracked nothing (the spiral has a 1 m scale): named
# apart from the runs whose state left the finite numbers, so "did not diverge" never hides it.
LOST_RMS_M = 0.5
# the laws of SWEEP_CONTROLLERS (every spec runs exactly these).
SWEEP_DIR = os.path.join(REPO, "sim_host", "sweeps")
SWEEP_CONTROLLERS = ["gsta_tde", "nominal_gsta", "gsta_known_inertia", "tdc"]
SWEEP_MAPS = [
    ("map_h_delta", "gains.tde_delay_s", "gains.delta", "h = gains.tde_delay_s (s)",
     "Delta = gains.delta (all axes)", "(h, Delta), disturbed spiral, Ts = 50 ms, sensor noise"),
    ("map_ts_model_error", "sim.sample_period_s", "model_error.mass", "Ts (s), h = Ts",
     "model error (mass = damping factor)",
     "(Ts, model error), disturbed spiral, Delta = 0.5, sensor noise"),
]
MONTE_CARLO = [
    ("monte_carlo", "300 cases: a sensor noise seed and 13 parameter factors, each uniform in "
     "[0.7, 1.3], per case; shipped gains (h = 200 ms, Delta = [0.2, 0.1, 0.1, 0.1])"),
    ("monte_carlo_tde_region", "the same 300 cases with h = 100 ms and Delta = 0.4, a cell "
     "inside map_h_delta's >= 30 % region"),
]


# docs/firmware.md, "The envelope: off the tuning point": the envelope through the firmware over CAN (runner = "can" specs): the grid
# over thruster lag, DVL rate, DVL/fix latency, fix on/off and 10 seeds (table and heat maps), and
# the dropout x AHRS x every-law set (table). (spec stem, kind, what it sweeps.)
ENVELOPE = [
    ("envelope_can", "grid", "plant thruster time constant 25-200 ms (the firmware's model stays "
     "at 50 ms) x DVL rate 1, 3, 5 Hz x DVL and fix latency 60, 150, 300 ms x fix on (3 Hz) / off "
     "x 10 node noise seeds, GSTA+TDE and nominal GSTA"),
    ("envelope_can_notelemetry", "grid", "the same grid without ESC telemetry (`[allocation] "
     "use_telemetry = false`: the thruster lag identified from the measured acceleration)"),
    ("envelope_can_laws", "laws", "a DVL dropout from t = 8 s to `node.dvl.dropout_end_s` (8 s: "
     "none; 18 s: 10 s; 38 s: 30 s, the fix lost with it) x AHRS at 50 / 100 Hz x 5 node noise "
     "seeds, every law"),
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
        # The feasibility table names the thruster file: relative to the repository, so the page
        # does not carry the build machine's paths.
        fw = os.path.relpath(FW_CONFIG_FOR.get(name, FW_CONFIG), REPO)
        rc = subprocess.run([args.auv_sim, "run", scenario, "--out", out, "--fw-config", fw],
                            check=False, cwd=REPO).returncode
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


def designed_gain_sets(args):
    """`auv-gains design --ts TS` for 50 and 100 ms: {ts: [--set k1=..., k2=..., ...]}."""
    sets = {}
    for ts in (0.05, 0.1):
        out = os.path.join(args.work, "designed_gains", f"gains_ts{ts:g}.toml")
        os.makedirs(os.path.dirname(out), exist_ok=True)
        rc = subprocess.run(["/usr/bin/python3", AUV_GAINS, "design", "--ts", str(ts), "--out", out,
                             "--certificate", out.replace(".toml", "_certificate.json")],
                            check=False, stderr=subprocess.DEVNULL).returncode
        if rc != 0:
            sys.exit(f"make_results: auv-gains design --ts {ts} failed with exit code {rc}")
        with open(out, "rb") as f:
            g = tomllib.load(f)["gains"]
        sets[ts] = [f"gains.{k}=[{', '.join(f'{v:.6g}' for v in g[k])}]"
                    for k in ("k1", "k2", "mu1", "mu2")]
    return sets


def designed_ablations(args):
    """Every spiral scenario with the gains auv-gains designs for its Ts (stability row)."""
    sets = designed_gain_sets(args)
    rows = []
    for path in sorted(args.scenarios, key=order_key):
        name = os.path.splitext(os.path.basename(path))[0]
        if "spiral" not in name:
            continue
        with open(path, "rb") as f:
            ts = tomllib.load(f)["sim"]["sample_period_s"]
        rows.append(("auv-gains design", name, sets[ts],
                     "full_model,gsta_known_inertia,nominal_gsta,gsta_tde"))
    return rows


CERTIFIED_GAINS = os.path.join(os.path.dirname(AUV_GAINS), "certificates", "certified_gains.toml")
# The nominal law tuned by the same procedure (docs/control.md section 15, "Tuning"), and the paper's
# Table 2 as a gains file: the fair comparison of "Where TDE helps" and the gains section.
NOMINAL_TUNED = os.path.join(os.path.dirname(AUV_GAINS), "certificates", "nominal_tuned_gains.toml")
TABLE2_GAINS = os.path.join(os.path.dirname(AUV_GAINS), "certificates", "table2_gains.toml")
# docs/results.md, "Certified gains against Table 2": sim_host/plots/gains_compare.py with these
# node noise seeds per CAN run and this grid of x, y, yaw k1 x k2 candidates.
GAINS_SEEDS = 16
GAINS_GRID_K1 = [3.25, 3.5, 3.75, 4.0]
GAINS_GRID_K2 = [4.5, 5.0, 5.5, 6.0]


def certified_ablations(args):
    """Every spiral scenario with the certified tuned gains (tools/certificates, one --set-file
    away from Table 2; docs/control.md section 15, "Tuning"), GSTA+TDE and nominal GSTA."""
    with open(CERTIFIED_GAINS, "rb") as f:
        g = tomllib.load(f)["gains"]
    sets = [f"gains.{k}=[{', '.join(f'{v:.6g}' for v in g[k])}]"
            for k in ("k1", "k2", "mu1", "mu2")]
    nominal = gain_sets(NOMINAL_TUNED)
    rows = []
    for path in sorted(args.scenarios, key=order_key):
        name = os.path.splitext(os.path.basename(path))[0]
        if "spiral" in name:
            rows.append(("certified gains", name, sets, "gsta_tde,nominal_gsta"))
            rows.append(("nominal tuned gains", name, nominal, "nominal_gsta"))
    return rows


def gain_sets(path):
    """The --set overrides of a gains file's k1, k2, mu1, mu2."""
    with open(path, "rb") as f:
        g = tomllib.load(f)["gains"]
    return [f"gains.{k}=[{', '.join(f'{v:.6g}' for v in g[k])}]" for k in ("k1", "k2", "mu1", "mu2")]


def run_ablations(args):
    by_name = {os.path.splitext(os.path.basename(p))[0]: p for p in args.scenarios}
    rows = []
    groups = ABLATIONS + designed_ablations(args) + certified_ablations(args)
    for i, (group, scen, sets, controllers) in enumerate(groups):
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


def fw_config(args, base, period_s, tde_delay_s, kind, policy, thruster_tc_s=None):
    """Firmware config: the shipped `base` (auv-fw.toml or auv-fw-realistic.toml) with loop
    period and TDE delay taken from the scenario (auv-sim can refuses a loop period different
    from the scenario's), the controller kind, the estimator `sensors.velocity_policy` and, unless
    None, the modelled thruster time constant `allocation.thruster_time_constant_s`."""
    with open(base, encoding="utf-8") as f:
        text = f.read()
    text = set_toml_key(text, "loop", "period_ms", f"{period_s * 1e3:.1f}", base)
    text = set_toml_key(text, "controller", "tde_delay_s", repr(float(tde_delay_s)), base)
    text = set_toml_key(text, "controller", "kind", f'"{kind}"', base)
    text = set_toml_key(text, "sensors", "velocity_policy", f'"{policy}"', base)
    lag = ""
    if thruster_tc_s is not None:
        # A lag known to the firmware: set, and not identified online (a 0 means none).
        text = set_toml_key(text, "allocation", "thruster_time_constant_s", repr(thruster_tc_s),
                            base)
        text = set_toml_key(text, "allocation", "lag_identification", "false", base)
        if thruster_tc_s == 0.0:
            # The ideal plant's 1 ms thrusters are faster than the shipped declaration (25 ms):
            # declare the fastest the loader admits and the AhrsMotion rate limit that follows
            # (2 x 17.3 m/s^2 / 2 ms), else that limit refuses the plant's real jerks.
            text = set_toml_key(text, "allocation", "thruster_time_constant_min_s", "0.002", base)
            text = set_toml_key(text, "plausibility", "jerk_max_m_s3", "20000.0", base)
        lag = f"_lag{thruster_tc_s * 1e3:g}ms"
    stem = os.path.splitext(os.path.basename(base))[0]
    name = f"{stem}_{kind}_{policy}_ts{period_s * 1e3:g}_h{tde_delay_s * 1e3:g}{lag}.toml"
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


# Keys every `auv-sim can` summary must print (the section reads them).
CAN_KEYS = ("position_rms_m", "position_max_m", "position_rms_disturbed_m", "yaw_rms_rad",
            "steps", "can_over_direct_ratio", "estimate_position_rms_m",
            "estimate_velocity_rms_m_s", "estimate_nees_mean", "estimate_nees_in_95_share")


def parse_summary(text):
    """`key: value` lines of an `auv-sim can` summary as a dict (first colon-space splits)."""
    summary = {}
    for line in text.splitlines():
        key, sep, value = line.partition(": ")
        if sep and " " not in key.strip():
            summary[key.strip()] = value.strip()
    return summary


def saturation_and_mode(fw, csv_path):
    """(share of tracking steps with a thruster setpoint at its limit in %, final firmware mode)
    from a run's can_steps.csv and the firmware config's max_thrust_n."""
    with open(fw, "rb") as f:
        max_n = [t["max_thrust_n"] for t in tomllib.load(f)["thrusters"]]
    with open(csv_path, encoding="utf-8") as f:
        rows = [r.split(",") for r in f.read().strip().split("\n")]
    head = rows[0]
    sp = [head.index(f"sp{i}_n") for i in range(len(max_n))]
    mode = head.index("fw_mode")
    tracking = [r for r in rows[1:] if int(r[mode]) == 3]
    # The CSV keeps 0.1 N: a setpoint within 0.5 N of its limit counts as at the limit.
    at_limit = sum(1 for r in tracking
                   if any(abs(float(r[c])) >= m - 0.5 for c, m in zip(sp, max_n)))
    pct = 100.0 * at_limit / len(tracking) if tracking else None
    return pct, FW_MODE.get(int(rows[-1][mode]), "unknown")


def run_can(args, scenario, fw, node, out):
    """One `auv-sim can` run; returns its key: value summary plus the firmware's final mode."""
    cmd = [args.auv_sim, "can", scenario, "--fw-config", fw, "--node-config", node, "--out", out]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {proc.returncode}:\n"
                 f"{proc.stdout}{proc.stderr}")
    with open(os.path.join(out, "summary.txt"), "w", encoding="utf-8") as f:
        f.write(proc.stdout)
    summary = parse_summary(proc.stdout)
    for key in CAN_KEYS:
        if key not in summary:
            sys.exit(f"make_results: {' '.join(cmd)} printed no {key}")
    summary["saturated_pct"], summary["final_mode"] = saturation_and_mode(
        fw, os.path.join(out, "can_steps.csv"))
    summary["out"] = out
    summary["fw"] = fw
    summary["node"] = node
    return summary


def num(summary, key):
    if summary[key].startswith("n/a"):  # auv-sim can: nothing to measure (never "nan")
        return None
    v = float(summary[key])
    return None if math.isnan(v) else v


def can_available(args):
    proc = subprocess.run([args.auv_sim, "can", "--help"], check=False, capture_output=True)
    return proc.returncode == 0


def read_toml(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


def default_dvl():
    """(rate_hz, latency_ms) of the shipped sensors_default.toml's DVL."""
    d = read_toml(NODE_DEFAULT)["dvl"]
    return float(d["rate_hz"]), float(d["latency_ms"])


def run_can_all(args, results):
    """Every scenario through the firmware, for each law of CAN_CONTROLLERS: the ideal-sensor
    node, and the realistic node with each estimator over DVL_RATES_HZ x DVL_LATENCIES_MS; plus
    the run the estimate plot is drawn from. Returns a dict or None without `auv-sim can`."""
    if not can_available(args):
        print("make_results: auv-sim has no can subcommand (AUV_SIM_CAN_NODE=OFF?): "
              "the firmware section is left out", flush=True)
        return None
    rate0, _ = default_dvl()
    if rate0 not in DVL_RATES_HZ:
        sys.exit(f"make_results: {NODE_DEFAULT}: DVL rate {rate0:g} Hz is not in DVL_RATES_HZ "
                 f"{DVL_RATES_HZ}; add it (the overview table reads the default sensor set)")
    by_name = {os.path.splitext(os.path.basename(p))[0]: p for p in args.scenarios}
    jobs = []  # (key, scenario file, fw config, node config, out dir)
    for name, (m, _) in results.items():
        base = FW_CONFIG_FOR.get(name, FW_CONFIG)
        ts, h = m["sample_period_s"], m["tde_delay_s"]
        root = os.path.join(args.work, "can", name)
        for kind in CAN_CONTROLLERS:
            # The ideal plant's 1 ms lag is below what the firmware's lag model admits ([25, 200]
            # ms identified): modelled as none (0), negligible against Ts >= 50 ms.
            fw = fw_config(args, base, ts, h, kind, "filter", 0.0)
            jobs.append(((name, kind, "ideal"), by_name[name], fw, NODE_IDEAL,
                         os.path.join(root, kind, "ideal")))
            for est in ESTIMATORS:
                fw = fw_config(args, base, ts, h, kind, est)
                for lat in DVL_LATENCIES_MS:
                    for rate_hz in DVL_RATES_HZ:
                        node = node_config(args, rate_hz, lat)
                        tag = os.path.splitext(os.path.basename(node))[0]
                        jobs.append(((name, kind, est, rate_hz, lat), by_name[name], fw, node,
                                     os.path.join(root, kind, f"{est}_{tag}")))
    plot_scen, plot_kind = ESTIMATE_PLOT
    if plot_scen in results:
        m = results[plot_scen][0]
        fw = fw_config(args, FW_CONFIG_FOR.get(plot_scen, FW_CONFIG), m["sample_period_s"],
                       m["tde_delay_s"], plot_kind, "filter")
        jobs.append((("plot",), by_name[plot_scen], fw, NODE_DEFAULT,
                     os.path.join(args.work, "can", "estimate_plot")))
    print(f"make_results: {len(jobs)} runs through the firmware over CAN ({args.jobs} at a time)",
          flush=True)
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [(key, pool.submit(run_can, args, scen, fw, node, out))
                   for key, scen, fw, node, out in jobs]
        runs = {key: fut.result() for key, fut in futures}
    plot = None
    if ("plot",) in runs:
        plot = make_estimate_plot(args, runs[("plot",)], plot_scen, plot_kind)
    return {"runs": runs, "plot": plot}


def make_estimate_plot(args, run, scen, kind):
    """Draws the estimate-vs-truth figures with plot_estimate.py; returns their names and the
    shares inside 2 sigma it printed."""
    prefix = f"{scen}_can_{kind}"
    rate, lat = default_dvl()
    title = f"{scen}, {LABEL[kind]}, filter, DVL {rate:g} Hz / {lat:g} ms"
    cmd = [sys.executable, os.path.join(HERE, "plot_estimate.py"),
           os.path.join(run["out"], "can_steps.csv"), os.path.join(args.figures, prefix),
           "--title", title]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {proc.returncode}:\n"
                 f"{proc.stdout}{proc.stderr}")
    share = {k[len("inside_2sigma_"):]: float(v) for k, v in parse_summary(proc.stdout).items()
             if k.startswith("inside_2sigma_")}
    return {"scenario": scen, "kind": kind, "run": run, "share": share,
            "files": [f"{prefix}_estimate_vs_truth.png", f"{prefix}_estimate_error.png"]}


def hz_label(rate_hz):
    return f"{rate_hz:g} Hz"


def mode_note(s):
    return "" if s["final_mode"] == "tracking" else f" (ended in {s['final_mode']})"


def lat_label(lat):
    if lat is None:
        return f"{default_dvl()[1]:g} (default)"
    return f"{lat:g}"


def pct(v):
    return "n/a" if v is None else f"{100.0 * v:.3g}"


def ratio_txt(s):
    r = num(s, "can_over_direct_ratio")
    return "n/a" if r is None else f"{r:.3g}x"


def ideal_rms(m, kind):
    c = ctrl(m, kind)
    return None if c is None else c["position_error_m"]["rms_after_transient"]


def ideal_yaw(m, kind):
    c = ctrl(m, kind)
    return None if c is None else c["axes"]["yaw"]["rms_error_after_transient"]


def rms_cell(s):
    return f"{fmt(num(s, 'position_rms_m'))} ({ratio_txt(s)}){mode_note(s)}"


def issue_bound(m, kind):
    """(text, absolute bound in m, needs 2x) of the acceptance bound for this law and Ts."""
    absolute = ISSUE_BOUND_M.get(round(m["sample_period_s"], 3))
    if absolute is None:
        return None
    two = kind == "gsta_tde"
    text = (f"< 2x ideal, < {absolute * 100:g} cm" if two else f"< {absolute * 100:g} cm")
    return text, absolute, two


def overview_table(results, runs):
    rate0, _ = default_dvl()
    lines = ["| scenario | Ts (s) | h (s) | controller | ideal sampling (m) | CAN + ideal sensors "
             "(m) | hold (m) | model (m) | filter (m) | filter / ideal sampling | filter estimate "
             "error: position (m) / velocity (m/s) | NEES in 95 % bounds (% of steps) | "
             "bound | met |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, (m, _) in results.items():
        for kind in CAN_CONTROLLERS:
            ideal = runs[(name, kind, "ideal")]
            est = {e: runs[(name, kind, e, rate0, None)] for e in ESTIMATORS}
            f = est["filter"]
            b = issue_bound(m, kind)
            if b is None:
                bound_txt, met = "none", "n/a"
            else:
                rms, ratio = num(f, "position_rms_m"), num(f, "can_over_direct_ratio")
                est_pos, ideal_m = num(f, "estimate_position_rms_m"), ideal_rms(m, kind)
                ok_abs = rms is not None and rms < b[1]
                # docs/results.md, "Tracking bounds the tests enforce": where the ideal RMS is below the estimate's own error, only the
                # absolute bound counts (a law cannot track better than its estimate).
                two_applies = b[2] and not (est_pos is not None and ideal_m is not None
                                            and ideal_m < est_pos)
                ok_two = (not two_applies) or (ratio is not None and ratio < 2.0)
                bound_txt = b[0]
                if b[2] and not two_applies:
                    bound_txt += " (2x not applied: ideal RMS below the estimate error)"
                met = "yes" if ok_abs and ok_two else \
                    "**NO**" + ("" if ok_two else " (2x)") + ("" if ok_abs else " (absolute)")
            lines.append(
                f"| {name} | {m['sample_period_s']:g} | {m['tde_delay_s']:g} | {LABEL[kind]} | "
                f"{fmt(ideal_rms(m, kind))} | {fmt(num(ideal, 'position_rms_m'))}"
                f"{mode_note(ideal)} | "
                + " | ".join(f"{fmt(num(est[e], 'position_rms_m'))}{mode_note(est[e])}"
                             for e in ESTIMATORS)
                + f" | {ratio_txt(f)} | {fmt(num(f, 'estimate_position_rms_m'))} / "
                f"{fmt(num(f, 'estimate_velocity_rms_m_s'))} | "
                f"{pct(num(f, 'estimate_nees_in_95_share'))} | {bound_txt} | {met} |")
    return "\n".join(lines)


def baseline_table(name, m, runs):
    lines = ["| controller | ideal sampling: pos RMS (m) | ideal sampling: yaw RMS (rad) | "
             "CAN + ideal sensors: pos RMS (m) | / ideal sampling | yaw RMS (rad) | thruster at "
             "limit (% of steps) | estimate error: position (m) | velocity (m/s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for kind in CAN_CONTROLLERS:
        s = runs[(name, kind, "ideal")]
        lines.append(
            f"| {LABEL[kind]} | {fmt(ideal_rms(m, kind))} | {fmt(ideal_yaw(m, kind))} | "
            f"{fmt(num(s, 'position_rms_m'))}{mode_note(s)} | {ratio_txt(s)} | "
            f"{fmt(num(s, 'yaw_rms_rad'))} | {fmt(s['saturated_pct'], 3)} | "
            f"{fmt(num(s, 'estimate_position_rms_m'))} | "
            f"{fmt(num(s, 'estimate_velocity_rms_m_s'))} |")
    return "\n".join(lines)


def matrix_table(name, runs, cell):
    head = " | ".join(f"DVL {hz_label(r)}" for r in DVL_RATES_HZ)
    lines = [f"| controller | estimator | DVL latency (ms) | {head} |",
             "|---|---|---|" + "---|" * len(DVL_RATES_HZ)]
    for kind in CAN_CONTROLLERS:
        for est in ESTIMATORS:
            for lat in DVL_LATENCIES_MS:
                cells = " | ".join(cell(runs[(name, kind, est, r, lat)]) for r in DVL_RATES_HZ)
                lines.append(f"| {LABEL[kind]} | {est} | {lat_label(lat)} | {cells} |")
    return "\n".join(lines)


def estimate_cell(s):
    return (f"{fmt(num(s, 'estimate_position_rms_m'))} / "
            f"{fmt(num(s, 'estimate_velocity_rms_m_s'))}")


def filter_table(name, runs):
    lines = ["| controller | DVL rate (Hz) | DVL latency (ms) | pos RMS (m) | / ideal sampling | "
             "pos max (m) | yaw RMS (rad) | estimate error: position (m) | velocity (m/s) | "
             "NEES mean (8 dof) | NEES in 95 % bounds (% of steps) | thruster at limit "
             "(% of steps) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for kind in CAN_CONTROLLERS:
        for lat in DVL_LATENCIES_MS:
            for r in DVL_RATES_HZ:
                s = runs[(name, kind, "filter", r, lat)]
                lines.append(
                    f"| {LABEL[kind]} | {r:g} | {lat_label(lat)} | "
                    f"{fmt(num(s, 'position_rms_m'))}{mode_note(s)} | {ratio_txt(s)} | "
                    f"{fmt(num(s, 'position_max_m'))} | {fmt(num(s, 'yaw_rms_rad'))} | "
                    f"{fmt(num(s, 'estimate_position_rms_m'))} | "
                    f"{fmt(num(s, 'estimate_velocity_rms_m_s'))} | "
                    f"{fmt(num(s, 'estimate_nees_mean'))} | "
                    f"{pct(num(s, 'estimate_nees_in_95_share'))} | "
                    f"{fmt(s['saturated_pct'], 3)} |")
    return "\n".join(lines)


def spread(values):
    vals = [v for v in values if v is not None]
    return (min(vals), max(vals)) if vals else (None, None)


def same_steps(a, b):
    """True when two runs wrote byte-identical can_steps.csv files."""
    with open(os.path.join(a["out"], "can_steps.csv"), "rb") as fa, \
            open(os.path.join(b["out"], "can_steps.csv"), "rb") as fb:
        return fa.read() == fb.read()


def can_comparison_text(results, runs):
    """Plain statements computed from the runs: per scenario and law, each estimator at the
    default sensor set, its range over the DVL grid, and what removing the latency changes."""
    rate0, lat0 = default_dvl()
    out = []
    for name, (m, _) in results.items():
        for kind in CAN_CONTROLLERS:
            rms = {e: {(r, lat): num(runs[(name, kind, e, r, lat)], "position_rms_m")
                       for r in DVL_RATES_HZ for lat in DVL_LATENCIES_MS} for e in ESTIMATORS}
            at0 = {e: rms[e][(rate0, None)] for e in ESTIMATORS}
            ideal = ideal_rms(m, kind)
            can_ideal = num(runs[(name, kind, "ideal")], "position_rms_m")
            parts = [f"{e} {fmt(at0[e])} m ({ratio_txt(runs[(name, kind, e, rate0, None)])})"
                     for e in ESTIMATORS]
            ranges = []
            for e in ESTIMATORS:
                lo, hi = spread(rms[e].values())
                ranges.append(f"{e} {fmt(lo)}-{fmt(hi)} m")
            lat_eff = []
            for e in ESTIMATORS:
                d = [abs(rms[e][(r, None)] - rms[e][(r, 0.0)]) for r in DVL_RATES_HZ
                     if rms[e][(r, None)] is not None and rms[e][(r, 0.0)] is not None]
                same = sum(1 for r in DVL_RATES_HZ
                           if same_steps(runs[(name, kind, e, r, None)],
                                         runs[(name, kind, e, r, 0.0)]))
                note = f" (can_steps.csv byte-identical at {same} of {len(DVL_RATES_HZ)} rates)" \
                    if same else ""
                lat_eff.append(f"{e} {fmt(max(d)) if d else 'n/a'} m{note}")
            out.append(
                f"- **{name}, {LABEL[kind]}**: ideal sampling {fmt(ideal)} m, CAN + ideal "
                f"sensors {fmt(can_ideal)} m; default sensors (DVL {rate0:g} Hz, {lat0:g} ms): "
                + ", ".join(parts) + ". Over DVL " + "/".join(f"{r:g}" for r in DVL_RATES_HZ)
                + " Hz with and without latency: " + ", ".join(ranges)
                + f". Largest change from removing the {lat0:g} ms latency at one rate: "
                + ", ".join(lat_eff) + ".")
    return "\n".join(out)


def can_intro_lines(can, results):
    """The CAN section's text before the per-scenario tables: how the runs are made, what is
    compared, the overview of the default sensor set and the statements computed from the runs."""
    runs = can["runs"]
    rate0, lat0 = default_dvl()
    return (can_setup_lines(results) + can_compared_lines(runs, lat0)
            + can_overview_lines(results, runs, rate0, lat0))


def can_setup_lines(results):
    """How the firmware runs are made and how a scenario and a firmware config combine."""

    def thr_text(path):
        thr = {t["name"]: t["max_thrust_n"] for t in read_toml(path)["thrusters"]}
        return (f"{thr['surge_port']:g} N surge, {thr['lateral_fore_port']:g} N lateral, "
                f"{thr['heave_port']:g} N heave")

    special = "; ".join(f"{n} with `{os.path.relpath(p, REPO)}` ({thr_text(p)})"
                        for n, p in FW_CONFIG_FOR.items() if n in results)
    return [
        "Every scenario again, now through the firmware: `auv-sim can` runs auv-fw's loop "
        "(`CanAdapter`: CAN codec, sensor front-end and navigation filter, mode manager, "
        "controller, thruster lag model, thrust allocation) and the simulator CAN node in one "
        "process over the virtual bus, lock-step (docs/firmware.md). The firmware only sees "
        "sensor frames and commands thrusters through the 8-thruster allocation "
        f"(`firmware/config/auv-fw.toml`: {thr_text(FW_CONFIG)}, `group_scale` saturation"
        + (f"; {special}" if special else "") + "); the plant integrates the thrust the "
        "thrusters deliver.",
        "",
        "How scenario and firmware config combine: the plant, the disturbance, the duration, "
        "the transient and the trajectory come from the scenario (`auv-sim can` overwrites the "
        "firmware's `[trajectory]` with the scenario's); controller kind, gains and `tde_delay_s` "
        "come from the firmware config, and `loop.period_ms` must equal the scenario's Ts "
        "(auv-sim can refuses a mismatch). The scenario's `[gains]` are not read over CAN. So "
        "this page generates one firmware config per (controller, estimator, Ts, h) from the "
        "shipped file, changing only `[loop] period_ms`, `[controller] tde_delay_s`, "
        "`[controller] kind`, `[sensors] velocity_policy` and, for the ideal-sensor runs, "
        "`[allocation] thruster_time_constant_s` (its gains equal the scenarios' `[gains]`). "
        "The topside script arms at 0.5 s and starts the trajectory at 1 s, so over CAN the "
        "trajectory runs 1 s shorter and its time is bus time minus 1 s.",
        "",
    ]


def can_compared_lines(runs, lat0):
    """What each CAN run is compared with (ideal sampling, ideal and realistic sensors, the three
    estimators) and what each figure means."""
    d = read_toml(NODE_DEFAULT)
    ideal_tc_s = float(read_toml(NODE_IDEAL)["thrusters"]["time_constant_s"])
    fw_tc_s = float(read_toml(FW_CONFIG)["allocation"]["thruster_time_constant_s"])
    nav = read_toml(FW_CONFIG)["navigation"]
    n_runs = len([k for k in runs if k != ("plot",)])
    return [
        "What is compared, per scenario and law:",
        "",
        "- *ideal sampling*: the `auv-sim run` result above (the direct loop: true state every "
        "period, force applied exactly, no thrusters).",
        "- *CAN + ideal sensors*: `sim_host/can_node/config/sensors_ideal.toml` (every sensor "
        "at 20 Hz and the AHRS at 200 Hz, no latency, no noise, "
        f"{ideal_tc_s * 1e3:g} ms thruster lag) with the navigation filter, and the firmware's "
        f"thruster lag model set to none (`thruster_time_constant_s = 0`, `lag_identification = "
        f"false`: a {ideal_tc_s * 1e3:g} ms lag is below the [25, 200] ms the identification "
        f"admits and negligible at these periods; the shipped prior is {fw_tc_s * 1e3:g} ms, "
        "docs/firmware.md \"Thruster lag model\"); it isolates the CAN path, the allocation and "
        "saturation.",
        "- *CAN + realistic sensors*: `sim_host/can_node/config/sensors_default.toml` with the "
        "DVL velocity and its navigation position fix both sampled at "
        + ", ".join(hz_label(r) for r in DVL_RATES_HZ)
        + f" (sample k on the first {d['clock']['tick_ms']:g} ms tick at or after k / rate), "
        f"each with the shipped DVL latency of {lat0:g} ms and with latency 0; the rest as "
        f"shipped: DVL noise {d['dvl']['noise_m_s']:g} m/s averaged over a "
        f"{d['dvl']['ping_ms']:g} ms ping stamped at its middle, position fix noise "
        f"{d['position']['noise_m']:g} m, depth {d['depth']['rate_hz']:g} Hz, AHRS "
        f"{d['ahrs']['rate_hz']:g} Hz with body accelerations, thruster time constant "
        f"{d['thrusters']['time_constant_s'] * 1e3:g} ms (firmware model {fw_tc_s * 1e3:g} ms). "
        "Each with the three estimators of `[sensors] velocity_policy`: `hold` (hold the "
        "latest DVL velocity, dead-reckon x, y), `model` (propagate it with the nominal model "
        "and the applied force) and `filter` (the navigation filter, the default; fusion "
        "horizon "
        + (
            '"auto", from the sensors\' configured latencies'
            if nav["fusion_delay_ms"] == "auto"
            else f"{nav['fusion_delay_ms']:g} ms"
        )
        + ").",
        "",
        "Every position figure over CAN is `position_rms_m`, the RMS of |e_xyz| after the "
        "scenario's transient in trajectory time, and \"/ ideal sampling\" (or the x-factor in "
        "parentheses) is `can_over_direct_ratio`: that RMS over the direct loop's with the same "
        "firmware controller, which `auv-sim can` runs itself and which equals the ideal-sampling "
        "column. The estimate errors are `estimate_position_rms_m` (3-D) and "
        "`estimate_velocity_rms_m_s` (u, v, w) against the plant's truth over the same window; "
        "the NEES figures (`estimate_nees_mean`, `estimate_nees_in_95_share`: share of steps "
        "whose 8-dof NEES lies inside the two-sided 95 % chi-square bounds) exist only for the "
        "filter, the one estimator with a covariance. *thruster at limit* is the share of "
        "tracking steps (firmware mode `tracking` in `OUT/can_steps.csv`) in which at least one "
        "thruster setpoint is within 0.5 N of its `max_thrust_n`. Every run ended with the "
        "firmware tracking unless marked. Each run's configs are in "
        "`build/<dir>/results/can/configs/` and its output in "
        "`build/<dir>/results/can/SCENARIO/CONTROLLER/` (its printed summary in `summary.txt`); "
        "reproduce one with `auv-sim can sim_host/scenarios/SCENARIO.toml --fw-config FW.toml "
        "--node-config NODE.toml --out DIR`. "
        f"{n_runs} runs.",
        "",
    ]


def can_overview_lines(results, runs, rate0, lat0):
    """The overview table of the default sensor set and the statements computed from the runs."""
    return [
        f"### Overview: the default sensor set (DVL {rate0:g} Hz, {lat0:g} ms) [generated]",
        "",
        "Position RMS after the transient through the firmware with each estimator. The bound "
        "column is the acceptance bound (\"Tracking bounds the tests enforce\" below): GSTA+TDE within 2x its "
        "ideal-sampling RMS and within 5 cm at Ts = 50 ms (10 cm at Ts = 100 ms), every other GSTA "
        "law within 5 cm at Ts = 50 ms and 10 cm at Ts = 100 ms; the bound adds that where the "
        "ideal RMS is far below the estimation error the absolute bound is the one that counts, "
        "so the 2x bound is not applied where the ideal-sampling RMS is below the filter's "
        "position error. \"met\" is computed from the filter column.",
        "",
        overview_table(results, runs),
        "",
        "### Statements computed from the runs [generated]",
        "",
        can_comparison_text(results, runs),
        "",
    ]


def can_scenario_lines(name, m, runs):
    """One scenario's CAN tables: ideal sampling and CAN + ideal sensors, then the realistic
    sensors' position and estimate errors, and the navigation filter in detail."""
    base = os.path.relpath(FW_CONFIG_FOR.get(name, FW_CONFIG), REPO)
    return [
        f"### {name} through the firmware [generated]",
        "",
        f"Ts = {m['sample_period_s'] * 1e3:g} ms, h = {m['tde_delay_s'] * 1e3:g} ms, "
        f"firmware config from `{base}`.",
        "",
        "Ideal sampling and CAN + ideal sensors:",
        "",
        baseline_table(name, m, runs),
        "",
        "CAN + realistic sensors, position RMS after the transient in m (and / ideal "
        "sampling):",
        "",
        matrix_table(name, runs, rms_cell),
        "",
        "CAN + realistic sensors, estimate error RMS against the truth, position (m) / "
        "velocity (m/s):",
        "",
        matrix_table(name, runs, estimate_cell),
        "",
        "The navigation filter in detail:",
        "",
        filter_table(name, runs),
        "",
    ]


def can_plot_lines(plot, rel_fig, rate0, lat0):
    """The estimate-against-truth figures of one CAN run with the navigation filter; none when the
    run was not made."""
    if plot is None:
        return []
    s = plot["run"]
    share = ", ".join(f"{k} {100.0 * v:.0f} %" for k, v in plot["share"].items())
    return [
        "### Estimate against truth [generated]",
        "",
        f"{plot['scenario']} with {LABEL[plot['kind']]} through the firmware, the navigation "
        "filter and the shipped `sensors_default.toml` (DVL "
        f"{rate0:g} Hz, {lat0:g} ms): the firmware's estimate (`est_*` columns of "
        "`can_steps.csv`) against the plant's truth, and the estimate error with the "
        "+-2 sigma band from the filter's covariance (`std_*` columns), drawn by "
        "`sim_host/plots/plot_estimate.py OUT/can_steps.csv PREFIX`. This run: position RMS "
        f"{fmt(num(s, 'position_rms_m'))} m ({ratio_txt(s)} ideal sampling), estimate error "
        f"{fmt(num(s, 'estimate_position_rms_m'))} m / "
        f"{fmt(num(s, 'estimate_velocity_rms_m_s'))} m/s, NEES in 95 % bounds on "
        f"{pct(num(s, 'estimate_nees_in_95_share'))} % of steps. Share of steps with an "
        f"estimate whose error lies inside +-2 sigma (from t = 0, start-up included): {share}.",
        "",
    ] + [f"![{plot['scenario']} {f}]({rel_fig}/{f})" for f in plot["files"]] + [""]


def can_section(can, results, rel_fig):
    if can is None:
        return ["This auv-sim was built without the CAN node (`AUV_SIM_CAN_NODE=OFF`), so the "
                "firmware runs were not made; rebuild with it to regenerate this section.", ""]
    lines = can_intro_lines(can, results)
    for name, (m, _) in results.items():
        lines += can_scenario_lines(name, m, can["runs"])
    rate0, lat0 = default_dvl()
    return lines + can_plot_lines(can["plot"], rel_fig, rate0, lat0)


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
            bad = ", ".join(LABEL[n] for n, v in e.items() if v is None)
            out.append(f"- **{name}**: no finite metric for {bad} (diverged).")
            continue
        ratio_nom = e["gsta_tde"] / e["nominal_gsta"] if e["nominal_gsta"] > 0 else float("inf")
        ratio_tdc = e["gsta_tde"] / e["tdc"] if e["tdc"] > 0 else float("inf")
        tv_ratio = (tv_sum(tde) / tv_sum(nom)) if tv_sum(nom) else float("nan")
        verdict = "lower" if ratio_nom < 1.0 else "higher"
        out.append(
            f"- **{name}** (RMS position error {window}): GSTA+TDE {fmt(e['gsta_tde'])} m, "
            f"nominal GSTA {fmt(e['nominal_gsta'])} m (GSTA+TDE is {fmt(ratio_nom, 3)}x, "
            f"{verdict}), TDC {fmt(e['tdc'])} m (GSTA+TDE is {fmt(ratio_tdc, 3)}x), "
            f"GSTA with known inertia {fmt(e['gsta_known_inertia'])} m, oracle "
            f"{fmt(e['full_model'])} m, PID {fmt(e['pid'])} m. "
            f"Force total variation GSTA+TDE / nominal GSTA = {fmt(tv_ratio, 3)}.")
    return "\n".join(out)


def where_tde_helps(results, ablations):
    """Every run (shipped scenario or one-factor row) that has both GSTA+TDE and nominal GSTA:
    the gain of GSTA+TDE over the same-knowledge nominal law, >= 30 % marked."""
    lines = ["| run | overrides (--set) | GSTA+TDE pos RMS (m) | nominal GSTA pos RMS (m) | "
             "TDC pos RMS (m) | GSTA+TDE better by | TV GSTA+TDE / nominal |",
             "|---|---|---|---|---|---|---|"]
    rows = [(name, [], m) for name, (m, _) in results.items()]
    rows += [(scen, sets, m) for group, scen, sets, m in ablations
             if group not in ("auv-gains design", "certified gains", "nominal tuned gains")
             and not group.startswith("mu sweep")]
    for name, sets, m in rows:
        tde, nom, tdc = ctrl(m, "gsta_tde"), ctrl(m, "nominal_gsta"), ctrl(m, "tdc")
        if tde is None or nom is None:
            continue
        key = ("position_rms_after_disturbance" if m["disturbance_start_s"] is not None
               else "position_rms_after_transient")
        a, b = metric(tde, key), metric(nom, key)
        c = metric(tdc, key) if tdc is not None else None
        if a is None or b is None or b <= 0:
            gain = "n/a (diverged)"
        else:
            g = 1.0 - a / b
            gain = f"**{g * 100:.0f} %**" if g >= 0.30 else f"{g * 100:.0f} %"
        tv = (f"{tv_sum(tde) / tv_sum(nom):.3g}" if tv_sum(tde) is not None and tv_sum(nom)
              else "n/a")
        lines.append(f"| {name} | `{' '.join(sets)}` | {fmt(a)} | {fmt(b)} | {fmt(c)} | {gain} | "
                     f"{tv} |")
    return "\n".join(lines)


def tuned_vs_tuned(results, ablations):
    """Every spiral scenario: GSTA+TDE and nominal GSTA each with Table 2, and each with its own
    tuned certified gains (the same tune procedure, docs/control.md section 15, "Tuning")."""
    tde_tuned = {scen: ctrl(m, "gsta_tde") for g, scen, _, m in ablations if g == "certified gains"}
    nom_tuned = {scen: ctrl(m, "nominal_gsta") for g, scen, _, m in ablations
                 if g == "nominal tuned gains"}
    lines = ["| scenario | GSTA+TDE, Table 2: RMS (m) / TV (N/s) | nominal GSTA, Table 2 | "
             "GSTA+TDE, its tuned gains | nominal GSTA, its tuned gains | GSTA+TDE better by, "
             "tuned vs tuned | TV GSTA+TDE / nominal, tuned |", "|---|---|---|---|---|---|---|"]
    for name, (m, _) in results.items():
        if name not in tde_tuned or name not in nom_tuned:
            continue
        key = ("position_rms_after_disturbance" if m["disturbance_start_s"] is not None
               else "position_rms_after_transient")
        cells = [ctrl(m, "gsta_tde"), ctrl(m, "nominal_gsta"), tde_tuned[name], nom_tuned[name]]
        if any(c is None for c in cells):
            continue
        rms = [metric(c, key) for c in cells]
        tv = [tv_sum(c) for c in cells]
        text = [f"{fmt(r)} / {fmt(t, 5)}" for r, t in zip(rms, tv)]
        gain = ("n/a" if rms[2] is None or not rms[3] else
                f"{(1.0 - rms[2] / rms[3]) * 100:.0f} %")
        ratio = f"{tv[2] / tv[3]:.3g}" if tv[2] is not None and tv[3] else "n/a"
        lines.append(f"| {name} | " + " | ".join(text) + f" | {gain} | {ratio} |")
    return "\n".join(lines)


def run_tuned_maps(args):
    """The two heat-map specs once per law with its own tuned gains (controllers = that law, its
    gains file's keys added to [set]): per map the cells where GSTA+TDE's RMS is at least
    WIN_GAIN below nominal GSTA's, and their TV ratio range."""
    out = []
    for stem, x, y, *_ in SWEEP_MAPS:
        spec_path = os.path.join(SWEEP_DIR, f"{stem}.toml")
        with open(spec_path, encoding="utf-8") as f:
            text = f.read()
        rows = []
        for law, gains in (("gsta_tde", CERTIFIED_GAINS), ("nominal_gsta", NOMINAL_TUNED)):
            spec = re.sub(r'^scenario = "([^"]+)"',
                          lambda mt: f'scenario = "{os.path.normpath(os.path.join(SWEEP_DIR, mt.group(1)))}"',
                          text, count=1, flags=re.M)
            spec = re.sub(r"^controllers = .*$", f'controllers = ["{law}"]', spec, count=1, flags=re.M)
            extra = "".join(f'"{kv.split("=", 1)[0]}" = {kv.split("=", 1)[1]}\n'
                            for kv in gain_sets(gains))
            spec = spec.replace("[set]\n", "[set]\n" + extra, 1)
            work = os.path.join(args.work, "sweeps_tuned", f"{stem}_{law}")
            shutil.rmtree(work, ignore_errors=True)
            os.makedirs(work)
            spec_file = os.path.join(work, "spec.toml")
            with open(spec_file, "w", encoding="utf-8") as f:
                f.write(spec)
            cmd = [args.auv_sim, "sweep", spec_file, "--out", os.path.join(work, "out"), "--quiet",
                   "--jobs", str(args.jobs)]
            rc = subprocess.run(cmd, check=False).returncode
            if rc != 0:
                sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {rc}")
            rows += sweep_maps.read_results(os.path.join(work, "out", "results.csv"))[1]
        grid = sweep_maps.Grid(rows, x, y)
        mask = grid.win_mask()
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = (grid.matrix("gsta_tde", sweep_maps.TV) /
                     grid.matrix("nominal_gsta", sweep_maps.TV))[mask]
        out.append({"stem": stem, "wins": int(mask.sum()), "cells": int(mask.size),
                    "tv": (float(np.min(ratio)), float(np.max(ratio))) if mask.any() else None})
    return out


def tuned_maps_text(tuned, sweeps):
    table2 = {m["stem"]: m["grid"] for m in sweeps["maps"]}
    lines = []
    for t in tuned:
        g = table2.get(t["stem"])
        base = ""
        if g is not None:
            mask = g.win_mask()
            base = f" (with Table 2 for both: {int(mask.sum())} of {int(mask.size)})"
        tv = ("" if t["tv"] is None else
              f", TV GSTA+TDE / nominal {t['tv'][0]:.3g} to {t['tv'][1]:.3g} in those cells")
        lines.append(f"- **{t['stem']}**, each law with its own tuned gains: GSTA+TDE's RMS is at "
                     f"least {sweep_maps.WIN_GAIN * 100:.0f} % below nominal GSTA's in {t['wins']} "
                     f"of {t['cells']} cells{tv}{base}.")
    return "\n".join(lines)


def run_gains_compare(args):
    """sim_host/plots/gains_compare.py on every spiral scenario: Table 2 against the certified
    gains, direct and over CAN (GAINS_SEEDS seeds), and the GAINS_GRID candidates."""
    spirals = [s for s in args.scenarios if "spiral" in os.path.basename(s)]
    sets = [("Table 2", gains_compare.load_gains(TABLE2_GAINS)),
            ("certified", gains_compare.load_gains(CERTIFIED_GAINS))]
    grid = [(a, b) for a in GAINS_GRID_K1 for b in GAINS_GRID_K2]
    t0 = time.monotonic()
    lines, cmp, _ = gains_compare.run_comparison(
        args.auv_sim, os.path.join(args.work, "gains_compare"), sets,
        sorted(spirals, key=order_key), GAINS_SEEDS, args.jobs, grid)
    print(f"make_results: gains_compare in {time.monotonic() - t0:.0f} s", flush=True)
    return {"lines": lines, "all_pass": all(c["pass"] for c in cmp.values())}


def gains_section(gains):
    k1 = ",".join(f"{v:g}" for v in GAINS_GRID_K1)
    k2 = ",".join(f"{v:g}" for v in GAINS_GRID_K2)
    verdict = (
        "The certified set meets the bar for replacing Table 2 everywhere."
        if gains["all_pass"] else
        "The certified set does not meet the bar on every spiral scenario, and no candidate of the "
        "grid does at both periods: the shipped scenarios and `firmware/config/auv-fw*.toml` keep "
        "Table 2 (docs/control.md section 15, \"Shipped default\", says why, per scenario); the "
        "certified set is one `--set-file tools/certificates/certified_gains.toml` away.")
    return [
        "GSTA+TDE with the paper's Table 2 gains (`tools/certificates/table2_gains.toml`, the "
        "shipped configuration) and with the certified tuned gains "
        "(`tools/certificates/certified_gains.toml`: x, y, yaw k1 = 3.75, k2 = 5.5; certified for "
        "50 and 100 ms, docs/control.md section 15) on every spiral scenario, in the direct loop "
        "(`auv-sim run`, ideal measurement) and through the firmware over CAN (`auv-sim can` with "
        "the shipped `auv-fw.toml`, `auv-fw-realistic.toml` for survey_spiral_realistic_ts50, its "
        "loop period and TDE delay set to the scenario's, realistic sensors of "
        "`sensors_default.toml`, the same gains for the firmware and the direct loop), "
        f"over CAN the mean of {GAINS_SEEDS} node noise seeds. RMS: position error from the "
        "disturbance onset (t >= 15 s; after the 5 s transient without a disturbance); TV: force "
        "total variation per second, x + y + z, after the transient (over CAN the body force the "
        "thruster setpoints command). The bar: a lower RMS at <= 1.2 times Table 2's TV, in both "
        "loops, on every scenario. Regenerate this section alone with",
        "",
        f"    /usr/bin/python3 sim_host/plots/gains_compare.py --auv-sim build/default/sim_host/auv-sim "
        f"--work /tmp/gains --seeds {GAINS_SEEDS} --grid-k1 {k1} --grid-k2 {k2}",
        "",
        *gains["lines"],
        "",
        "The grid rows replace x, y and yaw k1 / k2 of the certified set (heave 3 / 5) and are "
        "scored the same way; a row that passes would still need its certificate "
        "(`tools/auv-gains certify`) before it could ship.",
        "",
        verdict,
        "",
    ]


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


def run_sweep(args, stem):
    """`auv-sim sweep sim_host/sweeps/STEM.toml` into WORK/sweeps/STEM (emptied first: a resumed
    sweep would keep the cases of an older binary); copies results.csv to SWEEP_DATA/STEM.csv
    and returns (that path, its rows, wall time in s)."""
    spec = os.path.join(SWEEP_DIR, f"{stem}.toml")
    out = os.path.join(args.work, "sweeps", stem)
    shutil.rmtree(out, ignore_errors=True)
    cmd = [args.auv_sim, "sweep", spec, "--out", out, "--quiet", "--jobs", str(args.jobs)]
    t0 = time.monotonic()
    rc = subprocess.run(cmd, check=False).returncode
    wall = time.monotonic() - t0
    if rc != 0:
        sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {rc}")
    os.makedirs(args.sweep_data, exist_ok=True)
    dst = os.path.join(args.sweep_data, f"{stem}.csv")
    shutil.copyfile(os.path.join(out, "results.csv"), dst)
    _, rows = sweep_maps.read_results(dst)
    got = sorted({r["controller"] for r in rows})
    if got != sorted(SWEEP_CONTROLLERS):
        sys.exit(f"make_results: {spec} runs {got}, not SWEEP_CONTROLLERS {SWEEP_CONTROLLERS}")
    print(f"make_results: sweep {stem}: {len(rows)} rows in {wall:.1f} s", flush=True)
    return dst, rows, wall


def map_entry(stem, path):
    """One SWEEP_MAPS entry read from its results.csv `path`: the grid and the names of its
    figures (drawn by run_sweeps)."""
    _, x, y, x_label, y_label, title = next(m for m in SWEEP_MAPS if m[0] == stem)
    _, rows = sweep_maps.read_results(path)
    return {"stem": stem, "csv": path, "grid": sweep_maps.Grid(rows, x, y),
            "files": [f"{stem}_rms.png", f"{stem}_tv.png"], "x_label": x_label,
            "y_label": y_label, "title": title}


def mc_entry(stem, path):
    """One MONTE_CARLO entry read from its results.csv `path`, with its statistics."""
    what = next(w for s, w in MONTE_CARLO if s == stem)
    _, rows = sweep_maps.read_results(path)
    return {"stem": stem, "csv": path, "what": what,
            "summary": sweep_maps.monte_carlo(rows, SWEEP_CONTROLLERS)}


def run_sweeps(args):
    """Runs every sweep, draws the heat maps: {"maps": [...], "mc": [...]}."""
    maps = []
    for stem, *_ in SWEEP_MAPS:
        path, _, _ = run_sweep(args, stem)
        m = map_entry(stem, path)
        for metric, name in zip((sweep_maps.RMS, sweep_maps.TV), m["files"]):
            sweep_maps.draw_map(m["grid"], metric, os.path.join(args.figures, name), m["title"],
                                LABEL, SWEEP_CONTROLLERS, m["x_label"], m["y_label"])
        maps.append(m)
    mc = [mc_entry(stem, run_sweep(args, stem)[0]) for stem, _ in MONTE_CARLO]
    return {"maps": maps, "mc": mc}


def run_can_sweep(args, stem):
    """A runner = "can" spec into WORK/sweeps/STEM (emptied first), its results.csv copied to
    SWEEP_DATA/STEM.csv: (that path, wall time in s, the load average before and after)."""
    spec = os.path.join(SWEEP_DIR, f"{stem}.toml")
    out = os.path.join(args.work, "sweeps", stem)
    shutil.rmtree(out, ignore_errors=True)
    cmd = [args.auv_sim, "sweep", spec, "--out", out, "--quiet", "--jobs", str(args.jobs)]
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    rc = subprocess.run(cmd, check=False).returncode
    wall = time.monotonic() - t0
    load1 = os.getloadavg()[0]
    if rc != 0:
        sys.exit(f"make_results: {' '.join(cmd)} failed with exit code {rc}")
    os.makedirs(args.sweep_data, exist_ok=True)
    dst = os.path.join(args.sweep_data, f"{stem}.csv")
    shutil.copyfile(os.path.join(out, "results.csv"), dst)
    print(f"make_results: CAN sweep {stem} in {wall:.1f} s", flush=True)
    return dst, wall, (load0, load1)


def envelope_entry(stem, path, wall=None, load=None):
    """One ENVELOPE entry read from its results.csv `path` (wall time and load of the run that
    wrote it, None when only read)."""
    _, kind, what = next(e for e in ENVELOPE if e[0] == stem)
    keys, rows = envelope_maps.read_results(path)
    laws = [c for c in CONTROLLERS if c in {r["controller"] for r in rows}]
    return {"stem": stem, "kind": kind, "what": what, "csv": path, "keys": keys, "rows": rows,
            "laws": laws, "wall": wall, "load": load,
            "files": [f for _, _, f in envelope_maps.map_files(stem)] if kind == "grid" else []}


def run_envelope(args):
    """Runs the ENVELOPE sweeps and draws the grid's heat maps: [envelope_entry]."""
    out = []
    for stem, kind, _ in ENVELOPE:
        path, wall, load = run_can_sweep(args, stem)
        e = envelope_entry(stem, path, wall, load)
        if kind == "grid":
            for metric, fix, name in envelope_maps.map_files(stem):
                envelope_maps.draw_maps(e["rows"], metric, fix, os.path.join(args.figures, name),
                                        e["laws"], LABEL, f"{stem}: worst seed per cell")
        out.append(e)
    return out


def envelope_text(e):
    """The generated text of one ENVELOPE entry (tables and summary; no figures, no timing)."""
    if e["kind"] == "grid":
        return "\n\n".join([envelope_maps.summary_text(e["keys"], e["rows"], e["laws"], LABEL),
                             envelope_maps.envelope_table(e["keys"], e["rows"], e["laws"],
                                                          LABEL)])
    return envelope_maps.laws_table(e["keys"], e["rows"], e["laws"], LABEL)


def envelope_section(envelope, rel_fig):
    lines = [
        "Every case of these sweeps runs through the firmware over CAN (`auv-sim sweep` with "
        "`runner = \"can\"`, docs/simulator.md \"Sweeps\": the one-process lock-step run of "
        "`auv-sim can` with the shipped `auv-fw.toml` and `sensors_default.toml`, the case's keys "
        "as `--set node.*` / `--set fw.*`), on the 40 s disturbed spiral at Ts = 50 ms. Scores "
        "are measured against the reference the firmware tracked, from its own trajectory start "
        "(docs/firmware.md, \"What auv-sim can prints\"), and compared with the direct loop of "
        "the same law over the same trajectory-time window. A run passes when the firmware "
        f"tracked, stayed out of the failsafe, and is <= {envelope_maps.PASS_RMS_M * 100:g} cm "
        f"and <= {envelope_maps.PASS_RATIO:g}x its direct loop (the envelope's pass bar, "
        "docs/firmware.md \"The envelope: off the tuning point\"); a cell (one "
        "point without the seed) passes when every seed does and shows its worst seed: `RMS m "
        "ratio x`, `F` = failsafe entered, `(k/n)` = seeds that pass, `no track` = the firmware "
        "never tracked (nothing measured), `[K]` = the cell's first case in the table. "
        "Definitions: `sim_host/plots/envelope_maps.py`.",
        "",
    ]
    for e in envelope:
        n_cases = len({r["case"] for r in e["rows"]})
        timing = ""
        if e["wall"] is not None:
            timing = (f" This run: {len(e['rows'])} CAN runs in {e['wall']:.0f} s wall on this "
                      f"machine (load average {e['load'][0]:.1f} -> {e['load'][1]:.1f}).")
        lines += [
            f"### Envelope {e['stem']} [generated]",
            "",
            f"`sim_host/sweeps/{e['stem']}.toml` ({n_cases} cases x {len(e['laws'])} laws; table "
            f"`{os.path.relpath(e['csv'], REPO)}`): {e['what']}. Reproduce with `auv-sim sweep "
            f"sim_host/sweeps/{e['stem']}.toml --out DIR`." + timing,
            "",
        ]
        if e["files"]:
            lines += ["Heat maps (thruster time constant x DVL rate, a row per law, a column per "
                      "latency; ratio to the direct loop, then absolute RMS; fix on, then off):",
                      ""] + [f"![{e['stem']} {f}]({rel_fig}/{f})" for f in e["files"]] + [""]
        lines += [envelope_text(e), ""]
    return lines


def short_key(key):
    return key.split(".")[-1]


def region_text(m):
    """The measured region of one map as Markdown bullets, each citing its results.csv cases."""
    grid = m["grid"]
    cells = len(grid.xs) * len(grid.ys)
    reg = sweep_maps.region(grid)
    wins = sum(len(c) for _, runs in reg for _, _, c in runs)
    gain = grid.gain()
    csv_name = os.path.relpath(m["csv"], REPO)
    out = [f"- **{m['stem']}** ({m['title']}; `{csv_name}`): GSTA+TDE's position RMS is at "
           f"least {sweep_maps.WIN_GAIN * 100:.0f} % below nominal GSTA's in {wins} of {cells} "
           "cells" + (":" if reg else ".")]
    for y, runs in reg:
        parts = []
        for a, b, cases in runs:
            xs = f"{a:g}" if a == b else f"{a:g}-{b:g}"
            parts.append(f"{short_key(grid.x_key)} {xs} (cases {sweep_maps.case_ranges(cases)})")
        out.append(f"  - {short_key(grid.y_key)} = {y:g}: " + "; ".join(parts))
    mask = grid.win_mask()
    if mask.any():
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = (grid.matrix("gsta_tde", sweep_maps.TV) /
                     grid.matrix("nominal_gsta", sweep_maps.TV))[mask]
        out.append(f"  - in these cells GSTA+TDE's force TV is {np.min(ratio):.3g} to "
                   f"{np.max(ratio):.3g} times nominal GSTA's.")
    if np.isfinite(gain).any():
        iy, ix = np.unravel_index(np.nanargmax(gain), gain.shape)
        cell = grid.cells[(iy, ix)]
        out.append(f"  - largest gain {gain[iy, ix] * 100:.0f} % at {short_key(grid.x_key)} = "
                   f"{grid.xs[ix]:g}, {short_key(grid.y_key)} = {grid.ys[iy]:g} (case "
                   f"{grid.case(iy, ix)}: GSTA+TDE {fmt(sweep_maps.value(cell['gsta_tde'], sweep_maps.RMS))} m, "
                   f"nominal GSTA {fmt(sweep_maps.value(cell['nominal_gsta'], sweep_maps.RMS))} m); "
                   f"smallest {np.nanmin(gain) * 100:.0f} %.")
    diverged = sorted({(c, int(r['case'])) for cell in grid.cells.values()
                       for c, r in cell.items() if sweep_maps.value(r, sweep_maps.RMS) is None})
    if diverged:
        by_law = {}
        for c, k in diverged:
            by_law.setdefault(c, []).append(k)
        out.append("  - diverged (hatched): " + "; ".join(
            f"{LABEL[c]} in {len(ks)} cells (cases {sweep_maps.case_ranges(sorted(ks))})"
            for c, ks in sorted(by_law.items())))
    return "\n".join(out)


def map_range_text(m):
    """Per law the smallest and largest RMS and TV over the map's cells, with their cases."""
    grid = m["grid"]
    out = []
    for c in SWEEP_CONTROLLERS:
        parts = []
        for metric, unit, what in ((sweep_maps.RMS, "m", "position RMS"),
                                   (sweep_maps.TV, "N/s", "force TV")):
            vals = [(sweep_maps.value(cell[c], metric), int(cell[c]["case"]))
                    for cell in grid.cells.values()]
            vals = sorted(v for v in vals if v[0] is not None)
            if vals and fmt(vals[0][0]) == fmt(vals[-1][0]):
                parts.append(f"{what} {fmt(vals[0][0])} {unit} in every cell (e.g. case "
                             f"{vals[0][1]}: the law has no swept key)")
            elif vals:
                (lo, klo), (hi, khi) = vals[0], vals[-1]
                parts.append(f"{what} {fmt(lo)} {unit} (case {klo}) to {fmt(hi)} {unit} "
                             f"(case {khi})")
        n_div = sum(1 for cell in grid.cells.values()
                    if sweep_maps.value(cell[c], sweep_maps.RMS) is None)
        parts.append(f"diverged (state not finite) in {n_div} cells")
        lost = sorted(int(cell[c]["case"]) for cell in grid.cells.values()
                      if (v := sweep_maps.value(cell[c], sweep_maps.RMS)) is not None
                      and v > LOST_RMS_M)
        parts.append(f"lost the trajectory (finite, but position RMS above {LOST_RMS_M:g} m) in "
                     f"{len(lost)} cells" +
                     (f" (cases {sweep_maps.case_ranges(lost)})" if lost else ""))
        out.append(f"- {LABEL[c]}: " + ", ".join(parts) + ".")
    return "\n".join(out)


def mc_gain_text(mc):
    g = mc["summary"].get("gain")
    csv_name = os.path.relpath(mc["csv"], REPO)
    if g is None:
        return f"- **{mc['stem']}** (`{csv_name}`): no case where both laws stayed bounded."
    return (f"- **{mc['stem']}** ({mc['what']}; `{csv_name}`): GSTA+TDE's position RMS is at "
            f"least {sweep_maps.WIN_GAIN * 100:.0f} % below nominal GSTA's in {g['wins']} of "
            f"{g['cases']} cases; the gain 1 - RMS(GSTA+TDE) / RMS(nominal) has median "
            f"{g['median'] * 100:.1f} %, 5th percentile {g['p05'] * 100:.1f} %, smallest "
            f"{g['worst'] * 100:.1f} % (case {g['worst_case']}).")


def mc_table(mc):
    """The Monte Carlo table: per law the cases, the diverged ones and the statistics."""
    lines = ["| controller | cases | diverged | pos RMS median (m) | p95 (m) | worst (m) [case] | "
             "TV median (N/s) | p95 (N/s) | worst (N/s) [case] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for c in SWEEP_CONTROLLERS:
        s = mc["summary"][c]
        r, t = s["rms"], s["tv"]
        div = str(len(s["diverged"])) + (f" (cases {sweep_maps.case_ranges(s['diverged'])})"
                                         if s["diverged"] else "")
        lines.append(f"| {LABEL[c]} | {s['cases']} | {div} | {fmt(r[0])} | {fmt(r[1])} | "
                     f"{fmt(r[2])} [{r[3]}] | {fmt(t[0])} | {fmt(t[1])} | {fmt(t[2])} [{t[3]}] |")
    return "\n".join(lines)


def sweep_section(sweeps, rel_fig, rel_data):
    lines = [
        "Sweeps of `sim_host/sweeps/` run by `auv-sim sweep` (docs/simulator.md, \"Sweeps\"), "
        "with the direct loop's Gaussian sensor noise on (docs/simulator.md, \"Measurement "
        "noise\": the shipped CAN node's sensor figures, applied once per Ts). Their tables are "
        f"copied to `{rel_data}/` (one row per case and law; a case is `auv-sim run "
        "<the spec's scenario> --set <the spec's [set] and [tie]> --set <the row's keys>`); every figure and number below is computed from them by "
        "`sim_host/plots/sweep_maps.py` (definitions in its header). Reproduce one table with "
        "`auv-sim sweep sim_host/sweeps/SPEC.toml --out DIR` and draw its maps with "
        "`sim_host/plots/sweep_maps.py map DIR/results.csv X_KEY Y_KEY PREFIX`.",
        "",
    ]
    for m in sweeps["maps"]:
        grid = m["grid"]
        lines += [
            f"### Map {m['stem']} [generated]",
            "",
            f"`sim_host/sweeps/{m['stem']}.toml`: {len(grid.xs)} x {len(grid.ys)} cells, "
            f"x = `{grid.x_key}`, y = `{grid.y_key}`. Panels: position RMS after the "
            "disturbance starts (first figure) and the total variation of F_u + F_v + F_w "
            "(second figure) per law; the last panel compares GSTA+TDE with nominal GSTA per "
            "cell. Red outline: the cells where GSTA+TDE's RMS is at least "
            f"{sweep_maps.WIN_GAIN * 100:.0f} % below nominal GSTA's.",
            "",
        ] + [f"![{m['stem']} {f}]({rel_fig}/{f})" for f in m["files"]] + [
            "",
            f"Over the {len(grid.xs) * len(grid.ys)} cells (`{os.path.relpath(m['csv'], REPO)}`; "
            "the region itself is listed in \"Where TDE helps\"):",
            "",
            map_range_text(m),
            "",
        ]
    for mc in sweeps["mc"]:
        lines += [
            f"### Monte Carlo {mc['stem']} [generated]",
            "",
            f"`sim_host/sweeps/{mc['stem']}.toml`: {mc['what']}. Median and p95 over the cases "
            "where the law stayed bounded (numpy.percentile, linear interpolation), worst = "
            "their largest value with its case; diverged runs counted apart.",
            "",
            mc_table(mc),
            "",
            mc_gain_text(mc),
            "",
        ]
    return lines


def replace_envelope_section(args, envelope):
    """--only-envelope: rewrites the "The envelope over CAN" section of the existing DOC (added
    before "Tracking bounds the tests enforce" when it is not there yet), the rest unchanged."""
    rel_fig = os.path.relpath(args.figures, os.path.dirname(os.path.abspath(args.doc)))
    with open(args.doc, encoding="utf-8") as f:
        doc = f.read()
    head = "## The envelope over CAN [generated]\n"
    section = head + "\n" + "\n".join(envelope_section(envelope, rel_fig)) + "\n"
    if head in doc:
        start = doc.index(head)
        end = doc.index("\n## ", start + len(head)) + 1
    else:
        start = end = doc.index("## Tracking bounds the tests enforce")
    with open(args.doc, "w", encoding="utf-8") as f:
        f.write(doc[:start] + section + doc[end:])
    print(f"make_results: rewrote the envelope section of {args.doc}")


def doc_intro_parts():
    """The page's title and how it is regenerated, which sections are generated and which is
    commentary."""
    return [
        "# Results: GSTA+TDE against nominal GSTA, TDC, the known-inertia GSTA, the oracle and PID",
        "",
        "<!-- GENERATED by sim_host/plots/make_results.py: do not edit by hand. -->",
        "This page is regenerated by one command from a fresh build:",
        "",
        "    cmake --build build/default --target results",
        "",
        "which runs every scenario of `sim_host/scenarios/` with `auv-sim run` (lock-step, ideal "
        "sampled full-state measurement), then runs each of them again through the firmware over "
        "CAN with `auv-sim can`, with ideal sensors and with realistic sensors for each "
        "estimator over DVL rates and latencies (section \"Through the firmware over CAN\"), "
        "copies the plots and the estimate-vs-truth figures of one firmware run to "
        "`docs/figures/`, runs the sweeps of section \"Maps and Monte Carlo\" with `auv-sim "
        "sweep` (their tables go to `docs/sweeps/`, their heat maps to `docs/figures/`), the "
        "sweeps of section \"The envelope over CAN\" through the firmware, and "
        "writes this file. Sections marked **[generated]** are produced "
        "from the runs' `metrics.json`, `auv-sim can` summaries and sweep tables only; "
        "the section marked **[commentary]** was written by hand after reading these numbers "
        "(source: `sim_host/plots/results_commentary.md`) and must be re-read when gains or "
        "the model change. Metric definitions: docs/simulator.md, \"Metrics\".",
        "",
    ]


def where_tde_parts(results, ablations, sweeps, tuned):
    """The "Where TDE helps" section: the measured region of the maps and the Monte Carlo, the
    individual runs, and each law with its own tuned gains."""
    return [
        "## Where TDE helps [generated]",
        "",
        "The measured region, from the heat maps and the Monte Carlo sample of section \"Maps "
        "and Monte Carlo\" (GSTA+TDE against the paper's nominal GSTA, the same mass knowledge "
        "Mbar; sensor noise on):",
        "",
        *[region_text(m) for m in sweeps["maps"]],
        *[mc_gain_text(mc) for mc in sweeps["mc"]],
        "",
        "The individual runs (ideal measurement): GSTA+TDE against the paper's nominal GSTA in "
        "every run "
        "that has both: the shipped scenarios (Table 2 gains, the paper's configuration, and "
        "the +-30 % model-error cases `*_mass130` / `*_mass070`: the vehicle's masses and drag "
        "1.3 / 0.7 times what the controllers are given) and the one-factor rows below. Gains "
        "of 30 % or more are in bold. RMS after the disturbance starts (after the transient "
        "where there is none).",
        "",
        where_tde_helps(results, ablations),
        "",
        "Each law tuned by the same procedure: the runs above give both laws Table 2's gains; "
        "here each has its own tuned, certified gains, picked by the same `tools/auv-gains tune` "
        "search (grid of x, y, yaw k1 x k2, model-error Monte Carlo p95 RMS within 1.2 times "
        "Table 2's p95 force TV; docs/control.md section 15, \"Tuning\"): GSTA+TDE "
        "`tools/certificates/certified_gains.toml` (k1 = 3.75, k2 = 5.5), nominal GSTA "
        "`tools/certificates/nominal_tuned_gains.toml` (k1 = 4, k2 = 5.5). The heat-map specs run "
        "once per law with its gains added to their `[set]`:",
        "",
        tuned_maps_text(tuned, sweeps),
        "",
        "and every spiral scenario (ideal measurement; RMS from the disturbance onset, t >= 15 s, "
        "after the 5 s transient without a disturbance; TV after the transient; reproduce a cell "
        "with `auv-sim run sim_host/scenarios/SCENARIO.toml --no-plots --controllers LAW "
        "--set-file GAINS.toml`):",
        "",
        tuned_vs_tuned(results, ablations),
        "",
    ]


def one_factor_parts(ablations):
    """The "One factor at a time" section: what the extra runs change, and their table."""
    return [
        "## One factor at a time [generated]",
        "",
        "Extra runs without plots, each changing only the listed keys of the shipped scenario "
        "(reproduce one with `auv-sim run sim_host/scenarios/SCENARIO.toml --no-plots "
        "--set KEY=VALUE`). Nominal GSTA is the paper's (Mhat = Mbar, the mass knowledge "
        "GSTA+TDE has), so against it the only difference is the TDE term. The "
        "\"auv-gains design\" rows run every spiral scenario with the gains that "
        "`tools/auv-gains design --ts TS` designs for its Ts (Remark 8's LMI with the sampled-loop "
        "contraction, docs/control.md): the closed loop stays stable with them. The "
        "\"certified gains\" rows run every spiral scenario with "
        "`tools/certificates/certified_gains.toml` (certified for 50 and 100 ms and picked by "
        "`tools/auv-gains tune`, docs/control.md section 15), the set that beats Table 2 on "
        "every spiral scenario in the direct loop (over CAN: section \"Certified gains against "
        "Table 2, direct and over CAN\"); the \"nominal tuned gains\" rows run nominal GSTA with "
        "its own tuned set, `tools/certificates/nominal_tuned_gains.toml`; RMS columns: after the transient (t >= 5 s) and from the "
        "disturbance onset (t >= 15 s).",
        "",
        ablation_table(ablations),
        "",
    ]


def scenario_parts(results, rel_fig):
    """Each scenario's table and figures, for the page's last section."""
    parts = []
    for name, (_, table) in results.items():
        parts.append(table.replace("### ", "### Scenario ", 1).rstrip())
        parts.append("")
        for fig in FIGURES:
            parts.append(f"![{name} {fig}]({rel_fig}/{name}_{fig}.png)")
        parts.append("")
    return parts


def write_doc(args, results, ablations, can, can_results, sweeps, envelope, gains, tuned):
    with open(os.path.join(HERE, "results_commentary.md"), encoding="utf-8") as f:
        commentary = f.read().strip()
    rel_fig = os.path.relpath(args.figures, os.path.dirname(os.path.abspath(args.doc)))
    rel_data = os.path.relpath(args.sweep_data, REPO)
    parts = [
        *doc_intro_parts(),
        "## Summary of every run [generated]",
        "",
        summary_table(results),
        "",
        "## GSTA+TDE compared with the other laws [generated]",
        "",
        comparison_text(results),
        "",
        *where_tde_parts(results, ablations, sweeps, tuned),
        "## Certified gains against Table 2, direct and over CAN [generated]",
        "",
        *gains_section(gains),
        "## TDE delay sweep, Ts = 100 ms, disturbed spiral [generated]",
        "",
        delay_sweep(results),
        "",
        *one_factor_parts(ablations),
        "## Maps and Monte Carlo [generated]",
        "",
        *sweep_section(sweeps, rel_fig, rel_data),
        "## Through the firmware over CAN [generated]",
        "",
        *can_section(can, can_results, rel_fig),
        "## The envelope over CAN [generated]",
        "",
        *envelope_section(envelope, rel_fig),
        "## Tracking bounds the tests enforce [generated status]",
        "",
        "tests/sim/closed_loop_test.cpp checks these bounds (reasons in the commentary). "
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
        *scenario_parts(results, rel_fig),
    ]
    with open(args.doc, "w", encoding="utf-8") as f:
        f.write("\n".join(parts))
    print(f"make_results: wrote {args.doc}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--auv-sim", required=True, dest="auv_sim")
    p.add_argument("--work", required=True)
    p.add_argument("--doc", required=True)
    p.add_argument("--figures", required=True)
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="auv-sim can runs at a time (default: 2, or 1 on one CPU)")
    p.add_argument("--sweep-data", dest="sweep_data", default=None,
                   help="where the sweeps' results.csv go (default: sweeps/ beside --doc)")
    p.add_argument("--only-envelope", dest="only_envelope", action="store_true",
                   help="run only the ENVELOPE sweeps (over CAN) and rewrite only their section "
                        "of DOC")
    p.add_argument("scenarios", nargs="+")
    args = p.parse_args()
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    # auv-sim run is started in the repository (relative --fw-config): every path made absolute.
    args.auv_sim = os.path.abspath(args.auv_sim)
    args.work, args.doc, args.figures = (os.path.abspath(x)
                                         for x in (args.work, args.doc, args.figures))
    args.scenarios = [os.path.abspath(x) for x in args.scenarios]
    args.sweep_data = os.path.abspath(args.sweep_data or os.path.join(
        os.path.dirname(args.doc), "sweeps"))
    if args.only_envelope:
        replace_envelope_section(args, run_envelope(args))
        return 0
    results = run_all(args)
    ablations = run_ablations(args)
    # The firmware runs cover the paper's scenarios; the model-error cases (*_mass*) are
    # direct-loop only (the firmware's own model is its config's, not the scenario's [plant]).
    can_results = {k: v for k, v in results.items() if "_mass" not in k}
    can = run_can_all(args, can_results)
    sweeps = run_sweeps(args)
    envelope = run_envelope(args)
    gains = run_gains_compare(args)
    tuned = run_tuned_maps(args)
    write_doc(args, results, ablations, can, can_results, sweeps, envelope, gains, tuned)
    return 0


if __name__ == "__main__":
    sys.exit(main())
