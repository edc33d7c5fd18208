#!/usr/bin/python3
"""auv-gains, checked from outside (ctest gains_design_certificate, label integration).

Usage: check_gains_certificate.py AUV_GAINS AUV_SIM SCENARIO_DIR FW_CONFIG WORK_DIR CERT_DIR

1. The shipped gains: every scenario of SCENARIO_DIR and FW_CONFIG hold, read from the TOML
   itself, exactly the gains of the shipped certificate for their Ts (CERT_DIR/table2_ts50.json,
   table2_ts100.json), and CERT_DIR/certified_gains.toml those of certified_ts50.json and
   certified_ts100.json; each certificate's P certifies those TOML values with the stated
   margin: P = P' with MARGIN I <= P <= PMAX I, max eig W(K0, P | alpha, L) <= -MARGIN (Remark 8,
   eq 72), min eig [[rho^2 P, M'], [M, P]] >= MARGIN (the sampled loop), and the sampled loop
   contracting at the four corners of the slope box of |sigma| >= band (the real phi1, phi2,
   docs/control.md section 15). Everything is re-derived with numpy alone, not importing the tool.
   With those gains the simulated |sigma| (full-model law and GSTA+TDE, disturbed spirals at 50
   and 100 ms, t >= 15 s) stays inside each axis's band, and the full-model law's within the
   sampled-loop bound (cell mapping; GSTA+TDE's residual is outside its class);
   `auv-gains check` recomputes that bound from the certificate.
2. For Ts = 50 ms and 100 ms the tool designs gains; the same checks run on the gains read back
   from the TOML file it wrote (not from its JSON).
3. Feasibility: the requests the earlier tool refused falsely are designed (exit 0, the output
   certified as in 2); over a grid of (Ts, beta, alpha) feasibility is monotone (designed at a
   harder request implies designed at every easier one); a request far outside what Ts allows is
   refused (exit 2) with the solver's dual bound; bad input exits 2 naming the option; certify
   refuses gains the sampled loop cannot carry; tune skips an uncertified candidate and picks
   the certified one from a short Monte Carlo sweep.
4. The designed gains load in every spiral scenario (--set-file) and in auv-fw.toml
   ([controller]), and keep every GSTA law's closed loop stable in every shipped spiral scenario:
   no divergence, no invalid output, a finite RMS below the spiral's 1 m radius; the full-model
   law, whose only perturbation (J M^-1 rho) lies in the certified class when its model is exact
   (no *_mass* scenario), within 2 cm. The RMS per case is printed.
"""
import json
import math
import os
import re
import subprocess
import sys
import tomllib

import numpy as np

A0 = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.0]])
MARGIN = 1e-3
PMAX = 1e6

failures = []


def expect(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)


def toml_gains(path, ts=None):
    """k1, k2, mu1, mu2 as a TOML file holds them, and its Ts (or the given one)."""
    with open(path, "rb") as f:
        doc = tomllib.load(f)
    table = doc["gains"] if "gains" in doc else doc["controller"]
    if ts is None:
        ts = doc["sim"]["sample_period_s"] if "sim" in doc else doc["loop"]["period_ms"] / 1000.0
    return {k: [float(v) for v in table[k]] for k in ("k1", "k2", "mu1", "mu2")}, ts


def recheck(cert, gains, ts, label):
    """The certificate's P certifies the gains read from a TOML (not the JSON's own gains)."""
    expect(cert["ts_s"] == ts, f"{label}: certificate Ts {cert['ts_s']} != {ts}")
    expect(cert["margin"] >= MARGIN, f"{label}: stated margin {cert['margin']} < {MARGIN}")
    for i, a in enumerate(cert["axes"]):
        k1, k2, mu1, mu2 = (gains[k][i] for k in ("k1", "k2", "mu1", "mu2"))
        expect((a["k1"], a["k2"], a["mu1"], a["mu2"]) == (k1, k2, mu1, mu2),
               f"{label} {a['axis']}: TOML gains {(k1, k2, mu1, mu2)} are not the certified "
               f"{(a['k1'], a['k2'], a['mu1'], a['mu2'])}")
        p = np.array(a["P"], dtype=float)
        alpha, lip, rho = a["alpha"], a["L"], a["rho"]
        expect(np.array_equal(p, p.T), f"{label} {a['axis']}: P not symmetric")
        lam = np.linalg.eigvalsh(p)
        expect(MARGIN <= lam[0] and lam[-1] <= PMAX, f"{label} {a['axis']}: eig P {lam}")
        k0 = np.array([[k1], [k2]])
        a_cl = A0 - k0 @ C
        top = a_cl.T @ p + p @ a_cl + alpha * p + lip**2 * C.T @ C
        w = np.block([[top, p @ B], [B.T @ p, -np.ones((1, 1))]])
        lw = np.linalg.eigvalsh(w)[-1]
        expect(lw <= -MARGIN, f"{label} {a['axis']}: max eig W {lw} > -{MARGIN}")
        ad = np.eye(2) + mu2 * ts * a_cl
        s = np.block([[rho**2 * p, (p @ ad).T], [p @ ad, p]])
        ls = np.linalg.eigvalsh(s)[0]
        expect(ls >= MARGIN, f"{label} {a['axis']}: sampled block min eig {ls} < {MARGIN}")
        band = a.get("band_sigma")
        if band is not None:
            worst = -math.inf
            for g1 in (mu2, mu2 + (1 + math.sqrt(2)) / 2 * mu1 / math.sqrt(band)):
                for g2 in (mu2, mu2 + mu1 / (2 * math.sqrt(band))):
                    adv = np.eye(2) + ts * np.array([[-k1 * g1, g1], [-k2 * g2, 0.0]])
                    worst = max(worst, np.linalg.eigvalsh(adv.T @ p @ adv - rho**2 * p)[-1])
            expect(worst <= 0.0, f"{label} {a['axis']}: band {band} corner fails ({worst})")
        print(f"  {label}: {a['axis']}: k1 {k1:g} k2 {k2:g} eig P {lam} max eig W {lw:.3g} "
              f"min eig S {ls:.3g} band {band}")


def design(gains_tool, ts, beta, alpha, work, tag):
    out = os.path.join(work, f"gains_{tag}.toml")
    cert = os.path.join(work, f"cert_{tag}.json")
    r = subprocess.run([gains_tool, "design", "--ts", str(ts), "--beta", str(beta), "--alpha",
                        str(alpha), "--out", out, "--certificate", cert],
                       capture_output=True, text=True)
    return r, out, cert


def main():
    gains_tool, sim, scen_dir, fw_config, work, cert_dir = sys.argv[1:7]
    os.makedirs(work, exist_ok=True)

    # 1. The shipped gains, read from the files that run.
    shipped = {}
    for ts, name in ((0.05, "table2_ts50.json"), (0.1, "table2_ts100.json")):
        with open(os.path.join(cert_dir, name), encoding="utf-8") as f:
            shipped[ts] = json.load(f)
    files = [os.path.join(scen_dir, f) for f in sorted(os.listdir(scen_dir)) if f.endswith(".toml")]
    # The shipped firmware configs and the paper's gains as a --set-file (table2_gains.toml).
    fw_files = [os.path.join(os.path.dirname(fw_config), f)
                for f in sorted(os.listdir(os.path.dirname(fw_config)))
                if f.startswith("auv-fw") and f.endswith(".toml")]
    for path in files + fw_files:
        gains, ts = toml_gains(path)
        expect(ts in shipped, f"{path}: no shipped certificate for Ts = {ts}")
        if ts in shipped:
            recheck(shipped[ts], gains, ts, os.path.basename(path))
    # The tuned certified gains of each law and Table 2's gains file (one --set-file away),
    # certified for both periods.
    for stem, toml_name in (("certified", "certified_gains.toml"),
                            ("nominal_tuned", "nominal_tuned_gains.toml"),
                            ("table2", "table2_gains.toml")):
        for ts, name in ((0.05, f"{stem}_ts50.json"), (0.1, f"{stem}_ts100.json")):
            with open(os.path.join(cert_dir, name), encoding="utf-8") as f:
                cert = json.load(f)
            gains, _ = toml_gains(os.path.join(cert_dir, toml_name), ts)
            recheck(cert, gains, ts, f"{toml_name} at Ts {ts}")
    r = subprocess.run([gains_tool, "check", os.path.join(cert_dir, "table2_ts50.json"),
                        "--gains", fw_config], capture_output=True, text=True)
    expect(r.returncode == 0, f"auv-gains check of the shipped certificate: {r.stdout}{r.stderr}")

    # The sampled loop in simulation: with the shipped gains every law's |sigma| from the
    # disturbance onset (t >= 15 s) stays within the certificate's cell-mapping bound, inside
    # its band and ultimate bound (docs/control.md, section 15, "Near the surface").
    for ts, name in ((0.05, "spiral_disturbed_ts50"), (0.1, "spiral_disturbed_ts100_h400")):
        out_dir = os.path.join(work, "sigma_" + name)
        r = subprocess.run([sim, "run", os.path.join(scen_dir, name + ".toml"), "--no-plots",
                            "--controllers", "full_model,gsta_tde", "--out", out_dir],
                           capture_output=True, text=True)
        expect(r.returncode == 0, f"{name}: auv-sim exit {r.returncode}: {r.stderr}")
        if r.returncode != 0:
            continue
        d = np.genfromtxt(os.path.join(out_dir, "timeseries.csv"), delimiter=",", names=True)
        late = d["t_s"] >= 15.0
        for law in ("full_model", "gsta_tde"):
            for i, ax in enumerate(("x", "y", "z")):
                col = [n for n in d.dtype.names if n.startswith(f"{law}_sigma_{ax}")][0]
                peak = float(np.nanmax(np.abs(d[col][late])))
                a = shipped[ts]["axes"][i]
                # The bound is for a perturbation with |d/dt| <= sampled_beta: the full-model
                # law's (the disturbance and the feedforward's drift within a period); the TDE
                # residual of GSTA+TDE is outside that class, so that law is held to the band.
                in_class = law == "full_model"
                expect((peak <= a["sampled_sigma_bound"] or not in_class)
                       and peak < a["band_sigma"] < a["ultimate_sigma_bound"],
                       f"{name} {law} {ax}: max |sigma| {peak} vs sampled-loop bound "
                       f"{a['sampled_sigma_bound']}, band {a['band_sigma']}, ultimate "
                       f"{a['ultimate_sigma_bound']}")
                print(f"  {name} {law} {ax}: max |sigma| {peak:.4f}, sampled-loop bound "
                      f"{a['sampled_sigma_bound']:.4f} (beta {a['sampled_beta']:g}), band "
                      f"{a['band_sigma']:.4f}, ultimate {a['ultimate_sigma_bound']:.3g}")

    # 2. Designs, checked from the TOML written.
    designed = {}
    for ts in (0.05, 0.1):
        r, out, cert_path = design(gains_tool, ts, 1.5, 0.5, work, f"ts{ts}")
        expect(r.returncode == 0, f"design Ts={ts} exit {r.returncode}: {r.stderr}")
        if r.returncode != 0:
            continue
        with open(cert_path, encoding="utf-8") as f:
            cert = json.load(f)
        written, _ = toml_gains(out, ts)
        recheck(cert, written, ts, f"designed Ts {ts}")
        designed[ts] = out
        fw = subprocess.run([gains_tool, "design", "--ts", str(ts), "--target", "firmware"],
                            capture_output=True, text=True)
        expect(fw.returncode == 0 and "[controller]" in fw.stdout, "firmware target output")
        # Splice the [controller] k1/k2/mu1/mu2 into a copy of auv-fw.toml; auv-sim loads it.
        with open(fw_config, encoding="utf-8") as f:
            text = f.read()
        for key in ("k1", "k2", "mu1", "mu2"):
            line = re.search(rf"^{key} = .*$", fw.stdout, re.M).group(0)
            text, n = re.subn(rf"^{key} = .*$", line, text, count=1, flags=re.M)
            expect(n == 1, f"auv-fw.toml has no {key} line")
        fw_copy = os.path.join(work, f"auv-fw-ts{ts}.toml")
        with open(fw_copy, "w", encoding="utf-8") as f:
            f.write(text)
        chk = subprocess.run([sim, "run", os.path.join(scen_dir, "spiral_undisturbed_ts50.toml"),
                              "--no-plots", "--controllers", "gsta_tde", "--fw-config", fw_copy,
                              "--out", os.path.join(work, "fwcheck")],
                             capture_output=True, text=True)
        expect(chk.returncode == 0, f"auv-fw.toml with designed gains refused: {chk.stderr}")

    # 3. Feasibility: the earlier false refusals, monotonicity over a grid, a true refusal.
    for ts, beta, alpha in ((0.1, 20, 0.5), (0.05, 10, 3), (0.05, 15, 0.5), (0.1, 8, 1),
                            (0.1, 15, 2), (0.1, 20, 2)):
        r, out, cert_path = design(gains_tool, ts, beta, alpha, work, "fr")
        expect(r.returncode == 0, f"(Ts {ts}, beta {beta}, alpha {alpha}) refused: {r.stderr}")
        if r.returncode == 0:
            with open(cert_path, encoding="utf-8") as f:
                cert = json.load(f)
            written, _ = toml_gains(out, ts)
            recheck(cert, written, ts, f"Ts {ts} beta {beta} alpha {alpha}")
    betas, alphas = (1.5, 20, 40, 100, 150), (0.5, 2, 3)
    for ts in (0.05, 0.1):
        ok = {}
        for beta in betas:
            for alpha in alphas:
                r, _, _ = design(gains_tool, ts, beta, alpha, work, "grid")
                expect(r.returncode in (0, 2), f"grid (Ts {ts}, beta {beta}, alpha {alpha}): "
                       f"undecided (exit {r.returncode}): {r.stderr}")
                ok[(beta, alpha)] = r.returncode == 0
                if r.returncode == 2:
                    expect("dual bounds" in r.stderr, f"refusal without a dual bound: {r.stderr}")
        print(f"  grid Ts {ts}: designed " + " ".join(
            f"({b},{a})" for (b, a), v in sorted(ok.items()) if v))
        for (b, a), v in ok.items():
            for (b2, a2), v2 in ok.items():
                if v and b2 <= b and a2 <= a:
                    expect(v2, f"not monotone at Ts {ts}: (beta {b}, alpha {a}) designed, "
                               f"(beta {b2}, alpha {a2}) refused")
        expect(not all(ok.values()) and any(ok.values()), f"grid Ts {ts}: no boundary crossed")
    r = subprocess.run([gains_tool, "design", "--ts", "0.1", "--beta", "200"],
                       capture_output=True, text=True)
    expect(r.returncode == 2 and "infeasible on axis" in r.stderr and "dual bounds" in r.stderr,
           f"infeasible case: exit {r.returncode}, {r.stderr}")
    # --objective rate: the fastest certified alpha within a force-step budget; a larger budget
    # never gives a slower design, and the written gains keep Mbar Ts k2 mu1^2 / 2 in budget.
    rates = {}
    for budget in (100.0, 150.0):
        out = os.path.join(work, f"rate_{budget:g}.toml")
        cert_path = out.replace(".toml", ".json")
        r = subprocess.run([gains_tool, "design", "--ts", "0.05", "--objective", "rate",
                            "--force-step-budget", f"{budget},{budget},{budget / 4},{budget / 4}",
                            "--out", out, "--certificate", cert_path],
                           capture_output=True, text=True)
        expect(r.returncode == 0, f"rate design, budget {budget}: {r.stderr}")
        if r.returncode != 0:
            continue
        with open(cert_path, encoding="utf-8") as f:
            cert = json.load(f)
        gains, _ = toml_gains(out, 0.05)
        recheck(cert, gains, 0.05, f"rate budget {budget}")
        for i, (mbar, b) in enumerate(zip((200, 200, 200, 50), (1, 1, 0.25, 0.25))):
            step = mbar * 0.05 * gains["k2"][i] * gains["mu1"][i] ** 2 / 2
            expect(step <= budget * b * (1 + 1e-9), f"rate budget {budget}: axis {i} force "
                   f"step {step} N over {budget * b}")
        rates[budget] = [a["alpha"] for a in cert["axes"]]
    if len(rates) == 2:
        expect(all(a <= b for a, b in zip(rates[100.0], rates[150.0])),
               f"rate design not monotone in the budget: {rates}")
        print(f"  rate designs: alpha {rates}")
    # certify refuses gains the sampled loop cannot carry (k1 mu2 Ts = 7.5 at 50 ms).
    wild = os.path.join(work, "wild_gains.toml")
    with open(wild, "w", encoding="utf-8") as f:
        f.write("[gains]\nk1 = [50.0, 50.0, 3.0, 50.0]\nk2 = [5.0, 5.0, 5.0, 5.0]\n"
                "mu1 = [2.0, 2.0, 1.0, 2.0]\nmu2 = [3.0, 3.0, 2.0, 3.0]\n")
    r = subprocess.run([gains_tool, "certify", wild, "--ts", "0.05"], capture_output=True,
                       text=True)
    expect(r.returncode == 2 and "axis x" in r.stderr, f"certify wild gains: {r.returncode} "
           f"{r.stderr}")
    # tune: the uncertified candidate is skipped, the certified one scored by the Monte Carlo
    # sweep and picked when it beats the base within the TV budget (4 cases keep it short).
    spec = os.path.join(os.path.dirname(scen_dir), "sweeps", "tune_ts50.toml")
    picked = os.path.join(work, "tuned.toml")
    r = subprocess.run([gains_tool, "tune", "--spec", spec, "--sim", sim, "--cases", "4",
                        "--candidates", wild, os.path.join(cert_dir, "certified_gains.toml"),
                        "--work", os.path.join(work, "tune"), "--out", picked],
                       capture_output=True, text=True)
    expect(r.returncode == 0 and "not certified" in r.stdout and os.path.exists(picked),
           f"tune: exit {r.returncode}: {r.stdout}{r.stderr}")
    if r.returncode == 0:
        got, _ = toml_gains(picked, 0.05)
        want, _ = toml_gains(os.path.join(cert_dir, "certified_gains.toml"), 0.05)
        expect(got == want, f"tune picked {got}, not the certified candidate {want}")
    r = subprocess.run([gains_tool, "design", "--ts", "-1"], capture_output=True, text=True)
    expect(r.returncode == 2 and "--ts" in r.stderr, f"bad --ts: exit {r.returncode} {r.stderr}")
    r = subprocess.run([gains_tool, "design", "--ts", "0.05", "--mu1", "1,2"],
                       capture_output=True, text=True)
    expect(r.returncode == 2 and "--mu1" in r.stderr, f"bad --mu1: {r.returncode} {r.stderr}")

    # --set-file refusals: a missing file, and a key the scenario does not know (exit 2, named).
    scen0 = os.path.join(scen_dir, "spiral_undisturbed_ts50.toml")
    missing = os.path.join(work, "no_such_gains.toml")
    r = subprocess.run([sim, "run", scen0, "--no-plots", "--set-file", missing,
                        "--out", os.path.join(work, "bad")], capture_output=True, text=True)
    expect(r.returncode == 2 and "no_such_gains.toml" in r.stderr,
           f"--set-file missing: exit {r.returncode} {r.stderr}")
    bad = os.path.join(work, "bad_gains.toml")
    with open(bad, "w", encoding="utf-8") as f:
        f.write("[gains]\nk3 = [1.0, 1.0, 1.0, 1.0]\n")
    r = subprocess.run([sim, "run", scen0, "--no-plots", "--set-file", bad,
                        "--out", os.path.join(work, "bad")], capture_output=True, text=True)
    expect(r.returncode == 2 and "gains.k3" in r.stderr,
           f"--set-file unknown key: exit {r.returncode} {r.stderr}")

    spirals = sorted(f for f in os.listdir(scen_dir) if f.startswith(("spiral", "survey_spiral")))
    expect(len(spirals) >= 10, f"spiral scenarios found: {spirals}")
    for name in spirals:
        with open(os.path.join(scen_dir, name), encoding="utf-8") as f:
            ts = float(re.search(r"^sample_period_s = ([0-9.]+)", f.read(), re.M).group(1))
        if ts not in designed:
            expect(False, f"{name}: no design for Ts = {ts}")
            continue
        out_dir = os.path.join(work, "run_" + name[:-5])
        r = subprocess.run([sim, "run", os.path.join(scen_dir, name), "--no-plots",
                            "--set-file", designed[ts], "--controllers",
                            "gsta_tde,nominal_gsta,full_model,gsta_known_inertia",
                            "--out", out_dir], capture_output=True, text=True)
        expect(r.returncode == 0, f"{name}: auv-sim exit {r.returncode}: {r.stderr}")
        if r.returncode != 0:
            continue
        with open(os.path.join(out_dir, "metrics.json"), encoding="utf-8") as f:
            metrics = json.load(f)
        for c in metrics["controllers"]:
            rms = c["position_error_m"]["rms_after_transient"]
            exact_model = "_mass" not in name  # no [model_error]: the oracle's model is true
            bound = 0.02 if c["name"] == "full_model" and exact_model else 1.0
            ok = (not c["diverged"]) and c["invalid_outputs"] == 0 and rms is not None \
                and np.isfinite(rms) and rms < bound
            expect(ok, f"{name} {c['name']}: diverged={c['diverged']} rms={rms}")
            print(f"  designed gains, {name[:-5]}, {c['name']}: position RMS {rms:.4f} m")
    print(f"{0 if failures else 1} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
