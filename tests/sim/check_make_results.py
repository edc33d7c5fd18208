#!/usr/bin/env python3
"""Checks of the docs/results.md generator's pieces (sim_host/plots/make_results.py) and of the
estimate-vs-truth plotter (sim_host/plots/plot_estimate.py), without running auv-sim.

Usage: check_make_results.py WORK_DIR
- the `auv-sim can` summary parser on a fixture;
- the generated firmware and node configs: only the named keys change, the rest of the shipped
  file stays line for line, and the values parse as TOML;
- the overview's issue 8 acceptance marks (2x, absolute, 2x not applied under the estimate error);
- the byte-identical can_steps.csv comparison;
- plot_estimate.py: rows without an estimate skipped, psi error wrapped, the 2-sigma share, a
  file of another shape refused with exit code 2, and the two PNGs written byte-identically twice.
Prints 'N passed, N failed' and exits non-zero on any failure.
"""
import os
import subprocess
import sys
import tomllib
import types

HERE = os.path.dirname(os.path.abspath(__file__))
PLOTS = os.path.normpath(os.path.join(HERE, "..", "..", "sim_host", "plots"))
sys.path.insert(0, PLOTS)
import make_results as mr  # noqa: E402
import plot_estimate as pe  # noqa: E402

PASSED, FAILED = [], []


def check(name, cond, detail=""):
    (PASSED if cond else FAILED).append(name)
    if not cond:
        print(f"FAIL {name}: {detail}")


SUMMARY = """scenario: spiral_disturbed_ts50
mode: one process (virtual bus), lock-step
steps: 801
position_rms_m: 0.0199
position_max_m: 0.0377
position_rms_disturbed_m: 0.0197
yaw_rms_rad: 0.0592
direct_loop_position_rms_m: 0.0188
can_over_direct_ratio: 1.06
Through the firmware over CAN gsta_tde tracks to 0.0199 m RMS, 1.1 times the 0.0188 m: the cost.
estimate_position_rms_m: 0.0056
estimate_velocity_rms_m_s: 0.0025
estimate_covariance: no (this estimator gives none: no NEES)
estimate_nees_mean: nan
estimate_nees_in_95_share: nan
"""


def test_parse_summary():
    s = mr.parse_summary(SUMMARY)
    check("summary.value", s["position_rms_m"] == "0.0199", s.get("position_rms_m"))
    check("summary.mode_with_colon", s["mode"] == "one process (virtual bus), lock-step")
    check("summary.sentence_not_a_key", not any(k.startswith("Through") for k in s), list(s))
    check("summary.nan_is_none", mr.num(s, "estimate_nees_mean") is None)
    missing = [k for k in mr.CAN_KEYS if k not in s]
    check("summary.fixture_has_keys", missing == [], missing)


def changed_lines(a, b):
    la, lb = a.split("\n"), b.split("\n")
    return None if len(la) != len(lb) else [(x, y) for x, y in zip(la, lb) if x != y]


def test_configs(work):
    args = types.SimpleNamespace(work=work)
    with open(mr.FW_CONFIG, encoding="utf-8") as f:
        shipped = f.read()
    fw = mr.fw_config(args, mr.FW_CONFIG, 0.1, 0.4, "nominal_gsta", "hold", 0.001)
    with open(fw, encoding="utf-8") as f:
        text = f.read()
    diff = changed_lines(shipped, text)
    check("fw.same_line_count", diff is not None)
    check("fw.five_lines_changed", diff is not None and len(diff) == 5, diff)
    d = tomllib.loads(text)
    check("fw.period", d["loop"]["period_ms"] == 100.0, d["loop"])
    check("fw.delay", d["controller"]["tde_delay_s"] == 0.4)
    check("fw.kind", d["controller"]["kind"] == "nominal_gsta")
    check("fw.policy", d["sensors"]["velocity_policy"] == "hold")
    check("fw.lag", d["allocation"]["thruster_time_constant_s"] == 0.001)
    check("fw.name", os.path.basename(fw) == "auv-fw_nominal_gsta_hold_ts100_h400_lag1ms.toml", fw)
    fw2 = mr.fw_config(args, mr.FW_REALISTIC, 0.05, 0.2, "gsta_tde", "filter")
    d2 = mr.read_toml(fw2)
    check("fw.realistic_thrusters", all(t["max_thrust_n"] == 100.0 for t in d2["thrusters"]))
    check("fw.lag_kept", d2["allocation"]["thruster_time_constant_s"] ==
          mr.read_toml(mr.FW_REALISTIC)["allocation"]["thruster_time_constant_s"])
    node = mr.node_config(args, 10.0, 0.0)
    n = mr.read_toml(node)
    check("node.rates", n["dvl"]["rate_hz"] == 10.0 and n["position"]["rate_hz"] == 10.0)
    check("node.latency", n["dvl"]["latency_ms"] == 0.0 and n["position"]["latency_ms"] == 0.0)
    node_default = mr.read_toml(mr.node_config(args, 4.0, None))
    shipped_node = mr.read_toml(mr.NODE_DEFAULT)
    check("node.latency_kept",
          node_default["dvl"]["latency_ms"] == shipped_node["dvl"]["latency_ms"])
    check("node.rest_kept", node_default["ahrs"] == shipped_node["ahrs"])


def fake_run(rms, ratio, est_pos):
    return {"position_rms_m": str(rms), "can_over_direct_ratio": str(ratio),
            "estimate_position_rms_m": str(est_pos), "estimate_velocity_rms_m_s": "0.002",
            "estimate_nees_in_95_share": "0.9", "final_mode": "tracking"}


def test_overview_marks():
    rate0, _ = mr.default_dvl()

    def metrics(ts, ideal):
        return {"sample_period_s": ts, "tde_delay_s": 0.2,
                "controllers": [{"name": k, "position_error_m": {"rms_after_transient": ideal}}
                                for k in mr.CAN_CONTROLLERS]}

    cases = {"a": (0.05, 0.02, 0.03, 1.5, 0.005),    # within 2x and 5 cm
             "b": (0.05, 0.02, 0.045, 2.25, 0.005),  # over 2x
             "c": (0.1, 0.02, 0.12, 6.0, 0.005),     # over 10 cm and 2x
             "d": (0.05, 0.0006, 0.008, 13.0, 0.005)}  # ideal under the estimate error
    results, runs = {}, {}
    for name, (ts, ideal, rms, ratio, est) in cases.items():
        results[name] = (metrics(ts, ideal), "")
        for kind in mr.CAN_CONTROLLERS:
            runs[(name, kind, "ideal")] = fake_run(ideal, 1.0, 0.0005)
            for e in mr.ESTIMATORS:
                runs[(name, kind, e, rate0, None)] = fake_run(rms, ratio, est)
    rows = {}
    for line in mr.overview_table(results, runs).split("\n")[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[(cells[0], cells[3])] = cells[-1]
    tde, nom = mr.LABEL["gsta_tde"], mr.LABEL["nominal_gsta"]
    check("overview.a", rows[("a", tde)] == "yes" and rows[("a", nom)] == "yes", rows)
    check("overview.b_2x", rows[("b", tde)] == "**NO** (2x)" and rows[("b", nom)] == "yes", rows)
    check("overview.c_both", rows[("c", tde)] == "**NO** (2x) (absolute)" and
          rows[("c", nom)] == "**NO** (absolute)", rows)
    check("overview.d_2x_not_applied", rows[("d", tde)] == "yes", rows)


def write_csv(path, rows, header=None):
    cols = header or (["t_s"] + [c for c, _, _ in pe.STATES] + [f"est_{c}" for c, _, _ in pe.STATES]
                      + [f"std_{c}" for c, _, _ in pe.STATES])
    with open(path, "w", encoding="ascii") as f:
        f.write(",".join(cols) + "\n")
        for r in rows:
            f.write(",".join(r) + "\n")


def test_same_steps(work):
    for name, text in (("a", "x\n1\n"), ("b", "x\n1\n"), ("c", "x\n2\n")):
        os.makedirs(os.path.join(work, "same", name), exist_ok=True)
        with open(os.path.join(work, "same", name, "can_steps.csv"), "w") as f:
            f.write(text)
    run = {n: {"out": os.path.join(work, "same", n)} for n in "abc"}
    check("same.equal", mr.same_steps(run["a"], run["b"]))
    check("same.different", not mr.same_steps(run["a"], run["c"]))


def test_plot_estimate(work):
    n = len(pe.STATES)
    empty = ["0.0"] + ["0"] * n + [""] * n + [""] * n
    # psi truth 3.1, estimate -3.1: the error is 2 pi - 6.2 = 0.0832 after wrapping.
    r1 = ["1.0"] + ["0", "0", "0", "3.1", "1", "0", "0", "0"] + \
        ["0.01", "0", "0", "-3.1", "1.02", "0", "0", "0"] + ["0.01"] * n
    r2 = ["2.0"] + ["0"] * n + ["0.05"] + ["0"] * (n - 1) + [""] * n
    path = os.path.join(work, "steps.csv")
    write_csv(path, [empty, r1, r2])
    t, truth, est, std = pe.load(path)
    check("plot.rows_without_estimate_skipped", t == [1.0, 2.0], t)
    err = pe.errors(truth, est)
    check("plot.psi_wrapped", abs(err["psi_rad"][0] - (2 * 3.141592653589793 - 6.2)) < 1e-9,
          err["psi_rad"])
    share = pe.band_share(err, std)
    # row 1: x error 0.01 <= 2 x 0.01; u error 0.02 <= 0.02; row 2 has no std.
    check("plot.share_x", share["x_m"] == 1.0, share)
    check("plot.share_psi", share["psi_rad"] == 0.0, share)
    bad = os.path.join(work, "bad.csv")
    write_csv(bad, [["1"]], header=["t_s"])
    rc = subprocess.run([sys.executable, os.path.join(PLOTS, "plot_estimate.py"), bad,
                         os.path.join(work, "bad")], capture_output=True, text=True)
    check("plot.bad_file_exit_2", rc.returncode == 2 and "no column" in rc.stderr, rc.stderr)
    none = os.path.join(work, "none.csv")
    write_csv(none, [empty])
    rc = subprocess.run([sys.executable, os.path.join(PLOTS, "plot_estimate.py"), none,
                         os.path.join(work, "none")], capture_output=True, text=True)
    check("plot.no_estimate_exit_2", rc.returncode == 2 and "no row" in rc.stderr, rc.stderr)
    outs = []
    for i in range(2):
        prefix = os.path.join(work, f"p{i}")
        rc = subprocess.run([sys.executable, os.path.join(PLOTS, "plot_estimate.py"), path, prefix],
                            capture_output=True, text=True)
        check(f"plot.run{i}", rc.returncode == 0, rc.stderr)
        check(f"plot.prints_share{i}", "inside_2sigma_x: 1.0000" in rc.stdout, rc.stdout)
        files = [f"{prefix}_estimate_vs_truth.png", f"{prefix}_estimate_error.png"]
        check(f"plot.files{i}", all(os.path.getsize(f) > 1000 for f in files))
        outs.append([open(f, "rb").read() for f in files])
    check("plot.byte_identical", outs[0] == outs[1])


def fake_metrics(values, disturbed=True):
    """A metrics.json shape with one position RMS per controller and constant TV."""
    ctrls = []
    for name, rms in values.items():
        ctrls.append({"name": name, "diverged": rms is None, "diverged_at_s": None,
                      "invalid_outputs": 0,
                      "position_error_m": {"rms_after_transient": rms, "rms_after_disturbance": rms,
                                           "max_after_transient": rms,
                                           "max_after_disturbance": rms},
                      "axes": {a: {"control_tv_per_s": 100.0, "rms_error_after_transient": 0.01}
                               for a in ("x", "y", "z", "yaw")}})
    return {"disturbance_start_s": 15.0 if disturbed else None, "sample_period_s": 0.05,
            "tde_delay_s": 0.2, "controllers": ctrls}


def test_where_tde_helps():
    """Issue 10: the 'Where TDE helps' table marks a >= 30 % gain over the same-knowledge nominal
    law in bold, reports smaller gains and losses plainly, and says when a law diverged."""
    results = {"a": (fake_metrics({"gsta_tde": 0.01, "nominal_gsta": 0.02, "tdc": 0.03}), ""),
               "b": (fake_metrics({"gsta_tde": 0.019, "nominal_gsta": 0.02}), ""),
               "c": (fake_metrics({"gsta_tde": None, "nominal_gsta": 0.02}), "")}
    abl = [("h = Ts", "a", ["gains.delta=0.5"], fake_metrics({"gsta_tde": 0.03,
                                                               "nominal_gsta": 0.02})),
           ("auv-gains design", "a", [], fake_metrics({"gsta_tde": 0.001, "nominal_gsta": 0.02}))]
    text = mr.where_tde_helps(results, abl)
    rows = text.splitlines()[2:]
    check("helps.rows", len(rows) == 4, text)
    check("helps.bold", "| **50 %** |" in rows[0], rows[0])
    check("helps.small", "| 5 % |" in rows[1], rows[1])
    check("helps.diverged", "n/a (diverged)" in rows[2], rows[2])
    check("helps.loss", "| -50 % |" in rows[3] and "gains.delta=0.5" in rows[3], rows[3])
    check("helps.labels", mr.LABEL["nominal_gsta"] == "nominal GSTA"
          and "known inertia" in mr.LABEL["gsta_known_inertia"] and "tdc" in mr.CONTROLLERS)


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: check_make_results.py WORK_DIR\n")
        return 2
    work = os.path.abspath(argv[1])
    os.makedirs(work, exist_ok=True)
    test_parse_summary()
    test_configs(work)
    test_overview_marks()
    test_same_steps(work)
    test_plot_estimate(work)
    test_where_tde_helps()
    print(f"{len(PASSED)} passed, {len(FAILED)} failed")
    return 0 if not FAILED else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
