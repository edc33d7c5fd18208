#!/usr/bin/python3
"""auv-plot and auv-can-decode's table output agree with auv-can-decode's decode of a log.

Usage: check_plot_and_csv.py LOG DBC AUV_CAN_DECODE AUV_PLOT_PY WORK_DIR

1. --csv round-trips: one row per frame the text decoder printed, the same message, the same
   verdict (ok or the rejection reason), and every signal value the text decoder printed appears
   in the row as the very same text; the independent DBC decode of auv-plot (canmatrix) gives
   the same values within the printed precision.
2. --signals: every cell of every row is the latest accepted value at or before the row's time
   (recomputed from the --csv rows), rows every --period-s from the first frame.
3. auv-plot --png (the command line, Agg) writes a non-empty PNG: a real image with ink on it.
4. The figure auv-plot draws holds exactly the accepted frames' values: for each plotted line,
   the points are auv-can-decode's accepted rows of that message, times relative to the log's
   first frame, values equal within the printed precision.
5. Nothing is hard-coded: a copy of the DBC with an extra message (and a log frame of it with a
   valid CRC over its DataId) is plotted like any other message.
Exit status 1 on any difference.
"""
import csv
import io
import importlib.util
import os
import re
import subprocess
import sys

TOKEN = re.compile(r"(\w+)=(-?[0-9.]+)")
PLOT_PATTERNS = ["ControllerError.*", "ThrusterSetpoints0.*", "ControllerStatus.mode", "Ahrs.*"]


def tolerance(text):
    digits = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10 ** -digits + 1e-9


def main():
    log, dbc, decode, plot_py, work = sys.argv[1:6]
    os.makedirs(work, exist_ok=True)
    errors = []

    def check(cond, what):
        if not cond:
            errors.append(what)
        return cond

    text = subprocess.run([decode, log], check=True, capture_output=True, text=True).stdout
    lines = [l for l in text.splitlines() if l.startswith("(")]
    table = subprocess.run([decode, "--csv", log], check=True, capture_output=True, text=True)
    rows = list(csv.DictReader(io.StringIO(table.stdout)))
    check(len(rows) == len(lines), f"--csv has {len(rows)} rows, the text decode {len(lines)} frames")
    check("frames:" in table.stderr, "--csv: no counters on stderr")

    # 1. --csv against the text decoder, frame by frame.
    for i, (line, row) in enumerate(zip(lines, rows)):
        where = f"{os.path.basename(log)} frame {i + 1} ({row['id']})"
        body = line[52:]
        if "REJECTED" in body:
            reason = body.split("REJECTED", 1)[1].split()[0]
            check(row["verdict"] == reason, f"{where}: text says {reason}, csv {row['verdict']}")
            if "|" not in body:
                continue
            name = body.split("REJECTED", 1)[1].split()[1]
            body = body.split("|", 1)[1]
        else:
            name = body.split()[0]
            check(row["verdict"] == "ok", f"{where}: text accepts, csv says {row['verdict']}")
        check(row["message"] == name, f"{where}: text says {name}, csv {row['message']}")
        tokens = dict(TOKEN.findall(body))
        check(tokens.get("counter") == row["counter"], f"{where}: counter differs")
        for sig, value in tokens.items():
            if sig == "counter":
                continue
            col = f"{name}.{sig}"
            check(row.get(col) == value, f"{where}: {col}: text {value}, csv {row.get(col)}")
        filled = [k for k, v in row.items() if "." in k and v != "" and not k.startswith("time")]
        check(all(k.startswith(name + ".") for k in filled), f"{where}: cells of other messages")

    # The independent DBC decode (auv-plot's FrameDecoder) agrees with the csv values.
    spec = importlib.util.spec_from_file_location("auv_plot", plot_py)
    auv_plot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(auv_plot)
    import can
    frames = auv_plot.load_dbc(dbc)
    decoder = auv_plot.FrameDecoder(frames)
    for i, (msg, row) in enumerate(zip(can.CanutilsLogReader(log), rows)):
        decoded = decoder.decode(msg)
        where = f"{os.path.basename(log)} frame {i + 1} ({row['id']})"
        if not check((decoded is not None) == (row["verdict"] == "ok"),
                     f"{where}: auv-plot {'accepts' if decoded else 'refuses'}, csv {row['verdict']}"):
            continue
        if decoded is None:
            continue
        name, values = decoded
        for sig, value in values.items():
            if sig in ("crc", "counter"):
                continue
            cell = row[f"{name}.{sig}"]
            check(abs(float(cell) - value) <= tolerance(cell), f"{where}: {sig}: csv {cell}, dbc {value}")

    # 2. --signals: zero-order hold of the accepted rows.
    period_s = 0.05
    wide = subprocess.run([decode, "--signals", "--period-s", str(period_s), log], check=True,
                          capture_output=True, text=True).stdout
    grid = list(csv.DictReader(io.StringIO(wide)))
    columns = [c for c in rows[0].keys() if "." in c]
    check(list(grid[0].keys()) == ["time_s"] + columns, "--signals columns differ from --csv's")
    t_first = float(rows[0]["time_s"])
    t_last = float(rows[-1]["time_s"])
    check(abs(float(grid[0]["time_s"]) - t_first) < 1e-6, "--signals does not start at the first frame")
    check(float(grid[-1]["time_s"]) >= t_last - 1e-6 and
          float(grid[-1]["time_s"]) < t_last + period_s + 1e-6, "--signals does not end at the last frame")
    latest = {}
    j = 0
    accepted = [r for r in rows if r["verdict"] == "ok"]
    for k, g in enumerate(grid):
        t = float(g["time_s"])
        check(abs(t - (t_first + k * period_s)) < 2e-6, f"--signals row {k}: time {t}")
        while j < len(accepted) and float(accepted[j]["time_s"]) <= t + 1e-7:
            for c in columns:
                if c.startswith(accepted[j]["message"] + "."):
                    latest[c] = accepted[j][c]
            j += 1
        for c in columns:
            if g[c] != latest.get(c, ""):
                errors.append(f"--signals row {k} ({t}): {c} = '{g[c]}', expected '{latest.get(c, '')}'")
                break
    check(len(grid) > 10, f"--signals: only {len(grid)} rows")

    # 3. auv-plot --png through its command line.
    png = os.path.join(work, os.path.basename(log) + ".png")
    if os.path.exists(png):
        os.remove(png)
    run = subprocess.run([sys.executable, plot_py, "--dbc", dbc, log, *PLOT_PATTERNS, "--png", png],
                         capture_output=True, text=True)
    check(run.returncode == 0, f"auv-plot --png exited {run.returncode}: {run.stderr}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image
    if check(os.path.isfile(png) and os.path.getsize(png) > 10_000, f"{png}: missing or tiny"):
        with open(png, "rb") as f:
            check(f.read(8) == b"\x89PNG\r\n\x1a\n", f"{png}: not a PNG")
        img = matplotlib.image.imread(png)
        ink = float((img[:, :, :3].mean(axis=2) < 0.9).mean())
        check(img.shape[0] >= 300 and img.shape[1] >= 600 and ink > 0.01,
              f"{png}: {img.shape}, {ink:.3f} of the pixels inked")
        print(f"{png}: {img.shape[1]}x{img.shape[0]} px, {os.path.getsize(png)} bytes, "
              f"{100 * ink:.1f} % inked")

    # 4. The figure's lines are the accepted frames' values.
    series = auv_plot.Series(auv_plot.select_signals(frames, PLOT_PATTERNS))
    auv_plot.read_log(log, auv_plot.FrameDecoder(frames), series)
    frames_by_name = {f.name: f for f in frames.values()}
    fig, plotted = auv_plot.build_figure(frames, series, "check")
    groups = auv_plot.axis_groups(frames, series)
    check(len(fig.axes) == len(groups), "one subplot per message and unit")
    for m, signals, unit in groups:
        units = {frames_by_name[m].signal_by_name(s).unit or "" for s in signals}
        check(len(units) == 1, f"{m}: one axis mixes the units {units}")
        styles = [(plotted[f"{m}.{s}"].get_linestyle(), plotted[f"{m}.{s}"].get_marker())
                  for s in signals]
        check(len(set(styles)) == len(styles), f"{m} [{unit}]: two lines drawn alike {styles}")
    check(("ControllerError", ["error_yaw"], "rad") in groups and
          ("ThrusterSetpoints0", ["armed"], "") in groups,
          f"yaw and armed on their own axes: {groups}")
    t0 = float(rows[0]["time_s"])  # auv-plot's time origin: the first frame of the log
    points = 0
    for name, line in plotted.items():
        message = name.split(".", 1)[0]
        mine = [r for r in accepted if r["message"] == message]
        xs, ys = list(line.get_xdata()), list(line.get_ydata())
        if not check(len(xs) == len(mine) and len(mine) > 0,
                     f"figure {name}: {len(xs)} points, auv-can-decode accepted {len(mine)}"):
            continue
        failsafe = series.failsafe_spans()
        for x, y, r in zip(xs, ys, mine):
            if y != y:  # NaN: only the tracking telemetry, only inside a failsafe span
                if message not in auv_plot.MASKED_IN_FAILSAFE or not any(
                        a <= x < b for a, b in failsafe):
                    errors.append(f"figure {name} at {x:.6f} s: not drawn outside failsafe")
                    break
                continue
            if abs(x - (float(r["time_s"]) - t0)) > 2e-6 or abs(y - float(r[name])) > tolerance(r[name]):
                errors.append(f"figure {name} at {x:.6f} s: {y}, auv-can-decode {r[name]}")
                break
        points += len(xs)
    print(f"figure: {len(plotted)} lines, {points} points, all equal to auv-can-decode --csv")

    # 4b. Failsafe spans: shaded, and the tracking error not drawn there (not a flat 0).
    fs = auv_plot.Series(auv_plot.select_signals(frames, ["ControllerError.error_x"]))
    for k in range(40):
        mode = 4 if 10 <= k < 20 else 3
        fs.add(100.0 + 0.05 * k, ("ControllerStatus", {"mode": mode}))
        fs.add(100.0 + 0.05 * k, ("ControllerError", {"error_x": 0.0 if mode == 4 else 0.1}))
    fs.window(0.2, None)
    fig_fs, lines_fs = auv_plot.build_figure(frames, fs, auv_plot.duration_title("fs", fs))
    ys = list(lines_fs["ControllerError.error_x"].get_ydata())
    check([(round(a, 6), round(b, 6)) for a, b in fs.failsafe_spans()] == [(0.5, 1.0)], f"failsafe spans {fs.failsafe_spans()}")
    check(sum(1 for y in ys if y != y) == 10 and all(y == 0.1 for y in ys if y == y),
          f"error_x in failsafe drawn as {ys}")
    check(len(fig_fs.axes[0].patches) == 1, "the failsafe span is shaded")
    check(fig_fs._suptitle.get_text() == "fs: 1.8 s shown (0.2 to 2.0 s)",
          f"title {fig_fs._suptitle.get_text()!r}")

    # 5. A message the script has never heard of, added to a copy of the DBC.
    extra_dbc = os.path.join(work, "extra.dbc")
    with open(dbc) as f:
        text_dbc = f.read()
    text_dbc = text_dbc.replace(
        "\nBA_DEF_ ",
        '\nBO_ 2032 CheckExtra: 8 Firmware\n'
        ' SG_ crc : 0|8@1+ (1,0) [0|255] "" Vector__XXX\n'
        ' SG_ counter : 8|4@1+ (1,0) [0|15] "" Vector__XXX\n'
        ' SG_ level : 16|16@1- (0.01,0) [-100|100] "m" Vector__XXX\n\nBA_DEF_ ', 1)
    text_dbc += '\nBA_ "DataId" BO_ 2032 4080;\n'
    with open(extra_dbc, "w") as f:
        f.write(text_dbc)
    extra_log = os.path.join(work, "extra.log")
    with open(extra_log, "w") as f:
        for k in range(20):
            raw = (k * 150 - 1000) & 0xFFFF  # level = 1.5 k - 10 m
            data = bytearray([0, k % 16, raw & 0xFF, raw >> 8, 0, 0, 0, 0])
            data[0] = auv_plot.frame_crc(4080, data[1:])
            f.write(f"({1765500000 + 0.1 * k:.6f}) vcan0 7F0#{bytes(data).hex().upper()}\n")
    extra_frames = auv_plot.load_dbc(extra_dbc)
    extra = auv_plot.Series(auv_plot.select_signals(extra_frames, ["CheckExtra.*"]))
    extra_decoder = auv_plot.FrameDecoder(extra_frames)
    auv_plot.read_log(extra_log, extra_decoder, extra)
    _, extra_lines = auv_plot.build_figure(extra_frames, extra, "extra")
    ys = list(extra_lines["CheckExtra.level"].get_ydata()) if "CheckExtra.level" in extra_lines else []
    check(len(ys) == 20 and all(abs(y - (1.5 * k - 10)) < 1e-9 for k, y in enumerate(ys)),
          f"extra DBC message: {ys[:5]}..., {extra_decoder.rejected}")
    extra_png = os.path.join(work, "extra.png")
    run = subprocess.run([sys.executable, plot_py, "--dbc", extra_dbc, extra_log, "CheckExtra.level",
                          "--png", extra_png], capture_output=True, text=True)
    check(run.returncode == 0 and os.path.getsize(extra_png) > 5_000, f"extra --png: {run.stderr}")

    for e in errors[:40]:
        print("MISMATCH " + e)
    print(f"{os.path.basename(log)}: {len(rows)} csv rows ({len(accepted)} accepted), {len(grid)} "
          f"--signals rows, {len(columns)} signal columns: "
          f"{'agree' if not errors else str(len(errors)) + ' mismatches'}")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
