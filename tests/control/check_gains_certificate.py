#!/usr/bin/python3
"""auv-gains design, checked from outside (ctest gains_design_certificate, label integration).

Usage: check_gains_certificate.py AUV_GAINS AUV_SIM SCENARIO_DIR FW_CONFIG WORK_DIR

1. For Ts = 50 ms and 100 ms the tool designs gains and a certificate; this script re-derives
   every claim of the certificate with numpy alone (not importing the tool): P symmetric with
   the stated positive eigenvalues, W(K0, P | alpha, L) of Remark 8 (eq 72, Y = P K0) negative
   semi-definite with the stated largest eigenvalue, the Euler-sampled linear part contracting
   (discrete Lyapunov inequality, spectral radius < 1), K0 = P^-1 Y.
2. An infeasible request (perturbation bound far above what Ts allows) exits 2 naming the
   axis; bad input exits 2 naming the option.
3. The designed gains load in every spiral scenario (--set-file) and in firmware/config/
   auv-fw.toml ([controller]), and keep every GSTA law's closed loop stable in every shipped
   spiral scenario: no divergence, no invalid output, a finite RMS below the spiral's 1 m
   radius; the full-model law, whose only perturbation (J M^-1 rho) lies in the certified class
   when its model is exact (no *_mass* scenario), within 2 cm. The RMS per case is printed (docs/control.md, section 15, reads them).
"""
import json
import os
import re
import subprocess
import sys

import numpy as np

A0 = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])
C = np.array([[1.0, 0.0]])

failures = []


def expect(cond, msg):
    if not cond:
        failures.append(msg)
        print("FAIL:", msg)


def recheck(cert, ts):
    for a in cert["axes"]:
        p = np.array(a["P"], dtype=float)
        k0 = np.array([[a["k1"]], [a["k2"]]])
        alpha, lip, mu2, rho = a["alpha"], a["L"], a["mu2"], a["rho"]
        expect(np.allclose(p, p.T, atol=0.0), f"{a['axis']}: P not symmetric")
        lam = np.linalg.eigvalsh(p)
        expect(lam[0] > 0.0, f"{a['axis']}: P not positive definite {lam}")
        expect(np.allclose(lam, a["P_eigenvalues"], rtol=1e-9, atol=1e-12),
               f"{a['axis']}: stated P eigenvalues {a['P_eigenvalues']} != {lam}")
        y = p @ k0
        a_cl = A0 - k0 @ C
        top = a_cl.T @ p + p @ a_cl + alpha * p + lip**2 * C.T @ C
        w = np.block([[top, p @ B], [B.T @ p, -np.ones((1, 1))]])
        top_y = A0.T @ p + p @ A0 - C.T @ y.T - y @ C + alpha * p + lip**2 * C.T @ C
        expect(np.allclose(top, top_y, atol=1e-9), f"{a['axis']}: Y = P K0 form differs")
        lw = np.linalg.eigvalsh(w)[-1]
        expect(lw <= 0.0, f"{a['axis']}: W has a positive eigenvalue {lw}")
        expect(abs(lw - a["W_max_eigenvalue"]) <= 1e-9 * (1 + abs(lw)),
               f"{a['axis']}: stated max eig W {a['W_max_eigenvalue']} != {lw}")
        ad = np.eye(2) + mu2 * ts * a_cl
        ld = np.linalg.eigvalsh(ad.T @ p @ ad - rho**2 * p)[-1]
        expect(ld <= 0.0, f"{a['axis']}: sampled Lyapunov inequality fails ({ld})")
        radius = max(abs(np.linalg.eigvals(ad)))
        expect(radius < 1.0, f"{a['axis']}: sampled linear part not contracting ({radius})")
        expect(alpha > 0 and a["k1"] > 0 and a["k2"] > 0, f"{a['axis']}: alpha, k1, k2 > 0")
        print(f"  Ts {ts}: {a['axis']}: k1 {a['k1']:.4f} k2 {a['k2']:.4f} eig P {lam} "
              f"max eig W {lw:.3g} radius {radius:.4f}")


def main():
    gains_tool, sim, scen_dir, fw_config, work = sys.argv[1:6]
    os.makedirs(work, exist_ok=True)
    designed = {}
    for ts in (0.05, 0.1):
        out = os.path.join(work, f"gains_ts{ts}.toml")
        cert_path = os.path.join(work, f"cert_ts{ts}.json")
        r = subprocess.run([gains_tool, "design", "--ts", str(ts), "--out", out,
                            "--certificate", cert_path], capture_output=True, text=True)
        expect(r.returncode == 0, f"design Ts={ts} exit {r.returncode}: {r.stderr}")
        if r.returncode != 0:
            continue
        with open(cert_path, encoding="utf-8") as f:
            cert = json.load(f)
        expect(cert["ts_s"] == ts, "certificate Ts")
        recheck(cert, ts)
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

    r = subprocess.run([gains_tool, "design", "--ts", "0.1", "--beta", "200"],
                       capture_output=True, text=True)
    expect(r.returncode == 2 and "infeasible on axis" in r.stderr,
           f"infeasible case: exit {r.returncode}, {r.stderr}")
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
