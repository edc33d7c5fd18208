#!/usr/bin/env python3
"""Checks of the docs/results.md generator's pieces (sim_host/plots/make_results.py) and of the
estimate-vs-truth plotter (sim_host/plots/plot_estimate.py), without running auv-sim.

Usage: check_make_results.py WORK_DIR
- the `auv-sim can` summary parser on a fixture;
- the generated firmware and node configs: only the named keys change, the rest of the shipped
  file stays line for line, and the values parse as TOML;
- the overview's acceptance-bound marks (docs/results.md, "Tracking bounds the tests enforce") (2x, absolute, 2x not applied under the estimate error);
- the byte-identical can_steps.csv comparison;
- plot_estimate.py: rows without an estimate skipped, psi error wrapped, the 2-sigma share, a
  file of another shape refused with exit code 2, and the two PNGs written byte-identically twice;
- sweep_maps.py (docs/results.md, "Maps and Monte Carlo") on a fixture grid and sample: the TDE gain, the >= 30 % region
  and its cases, the outline, diverged runs, the Monte Carlo statistics against hand-computed
  values, an incomplete grid refused, the maps written byte-identically twice;
- the committed page: every heat map of SWEEP_MAPS is in docs/figures and docs/results.md, its
  region and Monte Carlo table are the ones docs/sweeps/*.csv give, recomputed here without
  sweep_maps (own percentile, own gain), and each Monte Carlo has 200+ cases and noise seeds;
- envelope_maps.py (docs/firmware.md, "The envelope: off the tuning point") on a fixture: a run's pass/fail/no track/failsafe, a cell
  passing only when every seed does, its worst seed (NaN worst); the committed envelope: the
  tables of docs/sweeps/envelope_can*.csv are in docs/results.md as the module gives them, the
  grid has 200+ cases and 10 seeds, its pass counts recomputed here with the csv module only, and
  its four heat maps are in docs/figures and linked;
- gains_compare.py (docs/results.md, "Certified gains against Table 2"): the RMS and force TV of a
  fixture can_steps.csv against hand-computed values (windows, thruster directions), the bar
  (lower RMS at <= 1.2 x TV, no failsafe) at its edges, the per-period grid verdict; and the
  committed page's verdict agrees with the shipped files (Table 2 in every scenario and
  firmware/config/auv-fw*.toml unless the page says the certified set meets the bar).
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
import gains_compare as gc  # noqa: E402
import plot_estimate as pe  # noqa: E402
import envelope_maps as em  # noqa: E402
import sweep_maps as sm  # noqa: E402

REPO = os.path.normpath(os.path.join(HERE, "..", ".."))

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
    check("fw.six_lines_changed", diff is not None and len(diff) == 6, diff)  # + lag_identification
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
    """docs/control.md, "13. Named variants": the 'Where TDE helps' table marks a >= 30 % gain over the same-knowledge nominal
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


SWEEP_HEADER = ("case,gains.delta,gains.tde_delay_s,controller,diverged,"
                "position_rms_after_transient_m,position_rms_after_disturbance_m,"
                "position_max_after_transient_m,force_tv_xyz_n_per_s")


def write_sweep_csv(path, cells, header=SWEEP_HEADER):
    """cells: [(delta, h, {controller: rms or None (diverged)})], case = index; TV = 1000 * rms."""
    with open(path, "w", encoding="ascii") as f:
        f.write(header + "\n")
        for k, (d, h, laws) in enumerate(cells):
            for c, rms in laws.items():
                div = "1" if rms is None else "0"
                v = "nan" if rms is None else repr(rms)
                tv = "nan" if rms is None else repr(1000.0 * rms)
                f.write(f"{k},{d},{h},{c},{div},{v},{v},{v},{tv}\n")


def laws(tde, nom, ki=0.01, tdc=0.02):
    return {"gsta_tde": tde, "nominal_gsta": nom, "gsta_known_inertia": ki, "tdc": tdc}


def test_sweep_maps(work):
    """docs/results.md, "Maps and Monte Carlo": the map and Monte Carlo pieces on a 3 x 2 fixture grid."""
    # y = Delta (0.1, 0.5), x = h (0.05, 0.1, 0.2); gains: 50 %, 30 %, 29 % / -100 %, 40 %, div.
    cells = [(0.1, 0.05, laws(0.01, 0.02)), (0.1, 0.1, laws(0.014, 0.02)),
             (0.1, 0.2, laws(0.0142, 0.02)), (0.5, 0.05, laws(0.04, 0.02)),
             (0.5, 0.1, laws(0.012, 0.02, tdc=None)), (0.5, 0.2, laws(None, 0.02))]
    path = os.path.join(work, "grid.csv")
    write_sweep_csv(path, cells)
    keys, rows = sm.read_results(path)
    check("maps.keys", keys == ["gains.delta", "gains.tde_delay_s"], keys)
    g = sm.Grid(rows, "gains.tde_delay_s", "gains.delta")
    check("maps.axes", g.xs == [0.05, 0.1, 0.2] and g.ys == [0.1, 0.5], (g.xs, g.ys))
    gain = g.gain()
    check("maps.gain", abs(gain[0, 0] - 0.5) < 1e-12 and abs(gain[1, 0] + 1.0) < 1e-12
          and abs(gain[1, 1] - 0.4) < 1e-12, gain)
    check("maps.diverged_nan", str(gain[1, 2]) == "nan" and str(g.matrix("tdc", sm.RMS)[1, 1])
          == "nan", gain)
    mask = g.win_mask().tolist()
    check("maps.mask", mask == [[True, True, False], [False, True, False]], mask)
    reg = sm.region(g)
    check("maps.region", reg == [(0.1, [(0.05, 0.1, [0, 1])]), (0.5, [(0.1, 0.1, [4])])], reg)
    check("maps.case_ranges", sm.case_ranges([0, 1, 2, 5, 7, 8]) == "0-2, 5, 7-8")
    segments = []

    class Ax:
        def plot(self, xs, ys, **_):
            segments.append((tuple(xs), tuple(ys)))
    sm.outline(Ax(), g.win_mask())
    # Cells (0,0), (0,1), (1,1): an L of 3 unit cells has a perimeter of 8 unit edges.
    check("maps.outline_edges", len(segments) == 8, segments)
    outs = []
    for i in range(2):
        files = [os.path.join(work, f"map{i}_{n}.png") for n in ("rms", "tv")]
        for metric, f in zip((sm.RMS, sm.TV), files):
            sm.draw_map(g, metric, f, "fixture", mr.LABEL, mr.SWEEP_CONTROLLERS, "h", "Delta")
        check(f"maps.files{i}", all(os.path.getsize(f) > 1000 for f in files))
        outs.append([open(f, "rb").read() for f in files])
    check("maps.byte_identical", outs[0] == outs[1])
    write_sweep_csv(os.path.join(work, "holes.csv"), cells[:5])
    try:
        sm.Grid(sm.read_results(os.path.join(work, "holes.csv"))[1], "gains.tde_delay_s",
                "gains.delta")
        check("maps.incomplete_refused", False, "a grid with a missing cell was accepted")
    except ValueError as e:
        check("maps.incomplete_refused", "not a full grid" in str(e), str(e))
    # Monte Carlo over the same rows (cases 0-5): GSTA+TDE finite in 0-4.
    mc = sm.monte_carlo(rows, mr.SWEEP_CONTROLLERS)
    tde = mc["gsta_tde"]
    check("mc.diverged", tde["diverged"] == [5] and mc["tdc"]["diverged"] == [4], tde)
    # sorted 0.01, 0.012, 0.014, 0.0142, 0.04: median 0.014; p95 at 3.8 -> 0.0142 + 0.8 * 0.0258.
    check("mc.median", abs(tde["rms"][0] - 0.014) < 1e-15, tde["rms"])
    check("mc.p95", abs(tde["rms"][1] - (0.0142 + 0.8 * 0.0258)) < 1e-12, tde["rms"])
    check("mc.worst", tde["rms"][2] == 0.04 and tde["rms"][3] == 3, tde["rms"])
    check("mc.tv", abs(tde["tv"][2] - 40.0) < 1e-9 and tde["tv"][3] == 3, tde["tv"])
    check("mc.gain", mc["gain"]["cases"] == 5 and mc["gain"]["wins"] == 3 and
          mc["gain"]["worst_case"] == 3 and abs(mc["gain"]["worst"] + 1.0) < 1e-12, mc["gain"])
    table = mr.mc_table({"summary": mc})
    check("mc.table_row", f"| {mr.LABEL['gsta_tde']} | 6 | 1 (cases 5) | 0.014 |" in table, table)


def percentile(values, q):
    """Linear interpolation between closest ranks (numpy's default), written out."""
    v = sorted(values)
    pos = (len(v) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def raw_rows(path):
    """{case: {controller: (rms or None, tv or None)}} read with the csv module only."""
    import csv
    out = {}
    with open(path, newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            ok = r["diverged"] == "0" and r[sm.RMS] != "nan" and r[sm.TV] != "nan"
            out.setdefault(int(r["case"]), {})[r["controller"]] = (
                (float(r[sm.RMS]), float(r[sm.TV])) if ok else (None, None))
    return out


def test_committed_page():
    """docs/results.md against docs/sweeps/*.csv: the maps and Monte Carlo tables are there and
    are what the tables give."""
    doc_path = os.path.join(REPO, "docs", "results.md")
    with open(doc_path, encoding="utf-8") as f:
        doc = f.read()
    data = os.path.join(REPO, "docs", "sweeps")
    for stem, x, y, *_ in mr.SWEEP_MAPS:
        path = os.path.join(data, f"{stem}.csv")
        check(f"page.{stem}.csv", os.path.exists(path), path)
        if not os.path.exists(path):
            continue
        for suffix in ("rms", "tv"):
            fig = os.path.join(REPO, "docs", "figures", f"{stem}_{suffix}.png")
            check(f"page.{stem}.{suffix}.png", os.path.getsize(fig) > 10000
                  if os.path.exists(fig) else False, fig)
            check(f"page.{stem}.{suffix}.linked", f"(figures/{stem}_{suffix}.png)" in doc)
        m = mr.map_entry(stem, path)
        check(f"page.{stem}.region_text", mr.region_text(m) in doc, mr.region_text(m))
        check(f"page.{stem}.range_text", mr.map_range_text(m) in doc)
        # Independently: the winning cases are those with 1 - tde / nominal >= 0.3.
        raw = raw_rows(path)
        wins = sorted(k for k, c in raw.items() if c["gsta_tde"][0] is not None and
                      c["nominal_gsta"][0] is not None and
                      1.0 - c["gsta_tde"][0] / c["nominal_gsta"][0] >= 0.3)
        cited = sorted(cs for _, runs in sm.region(m["grid"]) for _, _, cc in runs for cs in cc)
        check(f"page.{stem}.wins", wins == cited and len(wins) > 0, (wins, cited))
        check(f"page.{stem}.win_count", f"in {len(wins)} of {len(raw)} cells" in doc)
    for stem, _ in mr.MONTE_CARLO:
        path = os.path.join(data, f"{stem}.csv")
        check(f"page.{stem}.csv", os.path.exists(path), path)
        if not os.path.exists(path):
            continue
        keys, rows = sm.read_results(path)
        seeds = {r["measurement.noise_seed"] for r in rows} if "measurement.noise_seed" in keys \
            else set()
        raw = raw_rows(path)
        check(f"page.{stem}.200_cases", len(raw) >= 200 and len(seeds) >= 200,
              (len(raw), len(seeds)))
        m = mr.mc_entry(stem, path)
        check(f"page.{stem}.table", mr.mc_table(m) in doc)
        check(f"page.{stem}.gain_text", mr.mc_gain_text(m) in doc)
        table = mr.mc_table(m).split("\n")[2:]
        for c in mr.SWEEP_CONTROLLERS:
            fin = [(v[c][0], v[c][1], k) for k, v in sorted(raw.items()) if v[c][0] is not None]
            rms, tv = [a for a, _, _ in fin], [b for _, b, _ in fin]
            worst = max(fin)
            expect = [mr.fmt(percentile(rms, 50)), mr.fmt(percentile(rms, 95)),
                      f"{mr.fmt(worst[0])} [{worst[2]}]", mr.fmt(percentile(tv, 50)),
                      mr.fmt(percentile(tv, 95))]
            row = next((r for r in table if r.startswith(f"| {mr.LABEL[c]} |")), "")
            cells = [x.strip() for x in row.strip().strip("|").split("|")]
            check(f"page.{stem}.{c}.stats", cells[3:8] == expect and row in doc, (cells, expect))


CAN_HEADER = ("case,node.dvl.latency_ms,node.dvl.rate_hz,node.noise.seed,node.position.rate_hz,"
              "node.thrusters.time_constant_s,controller,tracking_steps,firmware_start_s,"
              "position_rms_m,position_rms_scripted_m,direct_position_rms_m,ratio,position_max_m,"
              "estimate_position_rms_m,estimate_nees_in_95_share,failsafe,failsafe_cause,"
              "refusals,late_drops,missed_steps,policy_triggers,policy_first_s")


def can_row(case, seed, tau, tracking, rms, ratio, failsafe="0", law="gsta_tde"):
    return (f"{case},60.0,3.0,{seed},3.0,{tau},{law},{tracking},1,{rms},{rms},0.02,{ratio},"
            f"{rms},0.005,0.9,{failsafe},{'sensor' if failsafe == '1' else ''},0,0,0,0,nan")


def test_envelope_maps(work):
    path = os.path.join(work, "envelope_fixture.csv")
    rows = [
        can_row(0, 1, 0.05, 700, 0.02, 1.0), can_row(1, 2, 0.05, 700, 0.03, 1.5),  # pass
        can_row(2, 1, 0.1, 700, 0.02, 1.0), can_row(3, 2, 0.1, 700, 0.06, 3.0),    # one fails
        can_row(4, 1, 0.2, 0, "nan", "nan"), can_row(5, 2, 0.2, 0, "nan", "nan"),  # no track
        can_row(6, 1, 0.3, 50, 22.0, 900, "1"), can_row(7, 2, 0.3, 700, "nan", "nan"),
    ]
    with open(path, "w", encoding="utf-8") as f:
        f.write(CAN_HEADER + "\n" + "\n".join(rows) + "\n")
    keys, got = em.read_results(path)
    check("envelope.keys", em.grid_keys(keys) == ["node.dvl.latency_ms", "node.dvl.rate_hz",
                                                  "node.position.rate_hz",
                                                  "node.thrusters.time_constant_s"], keys)
    check("envelope.run_status", [em.status(r) for r in got] ==
          ["pass", "pass", "pass", "fail", "no track", "no track", "failsafe", "fail"])
    cells = em.cells(got, [em.TAU])
    check("envelope.cell_pass", cells[("gsta_tde", 0.05)].status == "pass" and
          cells[("gsta_tde", 0.05)].rms == 0.03 and cells[("gsta_tde", 0.05)].ratio == 1.5)
    c = cells[("gsta_tde", 0.1)]
    check("envelope.cell_one_seed_fails", c.status == "fail" and c.passes == 1 and
          c.rms == 0.06 and c.text() == "0.06 m 3x (1/2)", c.text())
    check("envelope.cell_no_track", cells[("gsta_tde", 0.2)].text() == "no track")
    c = cells[("gsta_tde", 0.3)]
    check("envelope.cell_failsafe_nan_worst", c.status == "failsafe" and c.rms is None and
          c.text() == "nan m nanx F (0/2)", c.text())
    check("envelope.bold_pass", cells[("gsta_tde", 0.05)].text() == "**0.03 m 1.5x**")
    try:
        em.read_results(os.path.join(REPO, "docs", "sweeps", "map_h_delta.csv"))
        check("envelope.refuses_direct_table", False)
    except ValueError:
        check("envelope.refuses_direct_table", True)


def test_committed_envelope():
    import csv
    with open(os.path.join(REPO, "docs", "results.md"), encoding="utf-8") as f:
        doc = f.read()
    for stem, kind, _ in mr.ENVELOPE:
        path = os.path.join(REPO, "docs", "sweeps", f"{stem}.csv")
        check(f"envelope.{stem}.csv", os.path.exists(path), path)
        if not os.path.exists(path):
            continue
        e = mr.envelope_entry(stem, path)
        check(f"envelope.{stem}.text", mr.envelope_text(e) in doc)
        for name in e["files"]:
            fig = os.path.join(REPO, "docs", "figures", name)
            check(f"envelope.{stem}.{name}", os.path.exists(fig) and os.path.getsize(fig) > 10000,
                  fig)
            check(f"envelope.{stem}.{name}.linked", f"(figures/{name})" in doc)
        if kind != "grid":
            continue
        # Independently of envelope_maps: the cells (all keys but the seed) and their passes.
        with open(path, newline="", encoding="utf-8") as f:
            raw = list(csv.DictReader(f))
        cases = {r["case"] for r in raw}
        seeds = {r["node.noise.seed"] for r in raw}
        check(f"envelope.{stem}.200_cases_10_seeds", len(cases) >= 200 and len(seeds) >= 10,
              (len(cases), len(seeds)))
        by_cell = {}
        for r in raw:
            ok = (int(r["tracking_steps"]) > 0 and r["failsafe"] == "0" and
                  r["position_rms_m"] != "nan" and r["ratio"] != "nan" and
                  float(r["position_rms_m"]) <= 0.05 and float(r["ratio"]) <= 2.0)
            key = (r["controller"], r["node.thrusters.time_constant_s"], r["node.dvl.rate_hz"],
                   r["node.dvl.latency_ms"], r["node.position.rate_hz"])
            by_cell.setdefault(key, []).append(ok)
        for law in e["laws"]:
            mine = [v for k, v in by_cell.items() if k[0] == law]
            n_pass = sum(all(v) for v in mine)
            runs_pass = sum(sum(v) for v in mine)
            text = (f"{n_pass} of {len(mine)} cells pass on every seed ({runs_pass} of "
                    f"{sum(len(v) for v in mine)} runs pass")
            check(f"envelope.{stem}.{law}.pass_count", text in doc, text)


def test_gains_compare(work):
    path = os.path.join(work, "gains_can_steps.csv")
    with open(path, "w", encoding="utf-8") as f:
        f.write("t_s,ex_m,ey_m,ez_m,sp0_n,sp1_n\n")
        for t in range(31):  # 1 s rows; before 15 s |e| = 1, from 15 s |e| = 0.5
            ex, ey = (0.3, 0.4) if t >= 15 else (1.0, 0.0)
            f.write(f"{t}.000,{ex},{ey},0.0,{10.0 if t % 2 else 0.0},{7.0 * t}\n")
    dirs = [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # sp0 surge: |dF| 10 per row; sp1 heave: 7 per row
    info = {"transient_s": 5.0, "disturbed": True, "disturbance_s": 15.0}
    rms, tv = gc.can_window_metrics(path, dirs, 1.0, info)  # window from trajectory time 5: t >= 6
    check("gains.can.rms_disturbed", abs(rms - 0.5) < 1e-12, rms)
    check("gains.can.tv", abs(tv - (24 * 10.0 + 24 * 7.0) / 24.0) < 1e-9, tv)
    rms, _ = gc.can_window_metrics(path, dirs, 1.0, dict(info, disturbed=False))
    check("gains.can.rms_after_transient", abs(rms - ((9 * 1.0 + 16 * 0.25) / 25) ** 0.5) < 1e-12,
          rms)
    rms, tv = gc.can_window_metrics(path, [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]], 1.0, info)
    # both on sway: dF = +-10 + 7 per row, |dF| 17 and 3 in turn: the sum, not the sum of |dF_i|
    check("gains.can.tv_by_direction", abs(tv - 10.0) < 1e-9, tv)

    def res(rms, tv, diverged=False, each=None):
        return {"rms_m": rms, "tv_n_s": tv, "diverged": diverged,
                "each_rms_m": each if each is not None else [rms]}
    key = ("s", "can")
    ref = {key: res(1.0, 100.0, each=[1.0, 1.0, 1.0])}
    for name, b, want in (("lower_within_budget", res(0.99, 120.0), True),
                          ("tv_over_budget", res(0.5, 120.5), False),
                          ("equal_rms", res(1.0, 100.0), False),
                          ("failsafe", res(0.5, 100.0, diverged=True), False)):
        c = gc.compare(ref, {key: b})[key]
        check(f"gains.bar.{name}", c["pass"] == want, c)
    c = gc.compare(ref, {key: res(0.9, 90.0, each=[0.9, 1.1, 0.8])})[key]
    check("gains.bar.wins", c["wins"] == 2 and c["runs"] == 3, c)
    cmp = {("a50", "direct"): {"rms_ratio": 0.9, "tv_ratio": 1.3, "pass": False},
           ("a50", "can"): {"rms_ratio": 0.8, "tv_ratio": 1.0, "pass": True},
           ("b100", "can"): {"rms_ratio": 0.7, "tv_ratio": 1.1, "pass": True}}
    line = gc.grid_line((3.5, 5.0), cmp, {"a50": 0.05, "b100": 0.1})
    check("gains.grid_line", line == "| 3.5 / 5 | no: a50 direct 0.900 / 1.300 | yes |", line)


def test_committed_gains_verdict():
    with open(os.path.join(REPO, "docs", "results.md"), encoding="utf-8") as f:
        doc = f.read()
    meets = "The certified set meets the bar for replacing Table 2 everywhere." in doc
    refuses = "The certified set does not meet the bar on every spiral scenario" in doc
    check("gains.verdict.present", meets != refuses, (meets, refuses))
    shipped = gc.load_gains(mr.CERTIFIED_GAINS if meets else mr.TABLE2_GAINS)
    scen_dir = os.path.join(REPO, "sim_host", "scenarios")
    for name in sorted(os.listdir(scen_dir)):
        if "spiral" in name and name.endswith(".toml"):
            got = gc.load_gains(os.path.join(scen_dir, name))
            check(f"gains.verdict.{name}", got == shipped, got)
    fw_dir = os.path.join(REPO, "firmware", "config")
    for name in sorted(os.listdir(fw_dir)):
        if name.startswith("auv-fw") and name.endswith(".toml") and "table2" not in name:
            with open(os.path.join(fw_dir, name), "rb") as f:
                c = tomllib.load(f)["controller"]
            got = {k: c[k] for k in gc.GAIN_KEYS}
            check(f"gains.verdict.{name}", got == shipped, got)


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
    test_sweep_maps(work)
    test_committed_page()
    test_envelope_maps(work)
    test_committed_envelope()
    test_gains_compare(work)
    test_committed_gains_verdict()
    print(f"{len(PASSED)} passed, {len(FAILED)} failed")
    return 0 if not FAILED else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
