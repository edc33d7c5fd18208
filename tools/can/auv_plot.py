#!/usr/bin/python3
"""auv-plot: plot AUV CAN signals by their DBC names, from a candump log or a live interface.

    auv-plot docs/logs/sample.log 'ControllerError.*' 'ThrusterSetpoints0.thrust_*' --png out.png
    auv-plot --interface vcan0 'ControllerError.*' 'ThrusterSetpoints0.*' --window-s 20
    auv-plot --list docs/logs/sample.log           (the signals the DBC knows)

Everything comes from the DBC (protocol/auv.dbc by default): message and signal names, scaling,
units, value names, and the E2E data ID (the DataId attribute) the CRC is computed over. No
message is known to this script by name, so a message added to the DBC is plotted like any
other. A frame is plotted only when auv-can-decode would accept it: a known ID, DLC 8, the CRC-8
SAE J1850 over (data ID, bytes 1..7) in byte 0, the rolling counter advancing by 1..N per ID per
interface (N = --max-counter-delta, default 1, as auv-can-decode), and every raw value inside
the signal's [min, max]; the refused frames are counted on stderr. Live, only the chosen
messages are decoded (the others are counted as skipped), so a slow machine keeps up.

Patterns are Message.signal with shell wildcards (fnmatch); the header signals crc and counter
match only when named explicitly. One subplot per message and unit: signals of one message share
an axis only when they have the same unit (x, y, z in m; yaw in rad on its own axis), and an
enumerated signal (value names on the ticks: armed, mode) always has its own. Lines on one axis
differ in line style and marker as well as colour, so equal values (two thrusters with the same
setpoint) stay visible. The spans where ControllerStatus.mode is failsafe are shaded red on every
axis (ControllerStatus is read for this even when not plotted), and ControllerError and
ControllerSigma are not drawn there (the firmware sends 0, which would look like perfect
tracking); the spans where a plotted sensor message says its sample is invalid (valid = 0,
bottom_lock = 0) are shaded grey on that message's axes. --from-s / --to-s keep a time window
(seconds since the first frame). The title gives the real duration shown. Live, the figure keeps
the last --window-s seconds and redraws every --refresh-s; with --png it records for
--duration-s and writes the picture instead (no display needed). A log is drawn whole, or
written with --png (matplotlib's Agg backend: no display). matplotlib builds its font cache on
first use (minutes in an emulated guest): toolchain/setup-host.sh builds it at set-up.

Exit status: 0 done, 1 bus error or nothing to plot, 2 bad usage or input.
Dependencies (Debian 12): python3-can, python3-canmatrix, python3-matplotlib.
"""
import argparse
import fnmatch
import logging
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                "..", "..", "protocol", "gen"))
from frame_crc import frame_crc  # noqa: E402 (protocol/gen/frame_crc.py, the one copy)

# matplotlib's font list, built once by toolchain/setup-host.sh (building it takes minutes in the
# emulated vcan guest): copied into this user's matplotlib cache when that has none.
SHARED_MPL_CACHE = os.environ.get("AUV_MPL_SHARED_CACHE", "/var/cache/auv/matplotlib")


def seed_font_cache():
    """Before matplotlib is imported: give an empty matplotlib cache (MPLCONFIGDIR, else
    $XDG_CACHE_HOME/matplotlib or ~/.cache/matplotlib) the shared font list, if there is one."""
    import glob
    import shutil
    shared = sorted(glob.glob(os.path.join(SHARED_MPL_CACHE, "fontlist-v*.json")))
    if not shared:
        return
    target = os.environ.get("MPLCONFIGDIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "matplotlib")
    try:
        if not glob.glob(os.path.join(target, "fontlist-v*.json")):
            os.makedirs(target, exist_ok=True)
            for f in shared:
                shutil.copy(f, target)
    except OSError:
        pass  # a read-only home: matplotlib then builds its own (slowly), nothing else changes


DEFAULT_DBC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs",
                           "auv.dbc")
HEADER_SIGNALS = ("crc", "counter")


class UsageError(Exception):
    """Bad input: exit status 2."""


def load_dbc(path):
    """{CAN ID: canmatrix Frame} of a DBC file."""
    logging.getLogger("canmatrix").setLevel(logging.ERROR)
    import canmatrix.formats  # noqa: E402 (after the logger is quietened)
    if not os.path.isfile(path):
        raise UsageError(f"no DBC file {path}")
    try:
        db = canmatrix.formats.loadp_flat(path)
    except Exception as e:  # canmatrix raises a variety of parser errors
        raise UsageError(f"cannot read DBC {path}: {e}") from e
    return {f.arbitration_id.id: f for f in db.frames}


def all_signals(frames):
    """Every 'Message.signal' of the DBC, in ID order."""
    return [f"{f.name}.{s.name}" for _, f in sorted(frames.items()) for s in f.signals]


def select_signals(frames, patterns):
    """The signals the patterns name, in DBC order; UsageError for a pattern matching nothing."""
    names = all_signals(frames)
    chosen = []
    for pattern in patterns:
        hits = [n for n in names
                if fnmatch.fnmatchcase(n, pattern)
                and (n.split(".", 1)[1] not in HEADER_SIGNALS or n == pattern)]
        if not hits:
            raise UsageError(f"no DBC signal matches '{pattern}' (auv-plot --list shows them)")
        chosen.extend(h for h in hits if h not in chosen)
    return [n for n in names if n in chosen]


def raw_limits(sig):
    lo = round((float(sig.min) - float(sig.offset)) / float(sig.factor))
    hi = round((float(sig.max) - float(sig.offset)) / float(sig.factor))
    return lo, hi


# The event-driven Command link refuses only a repeated counter (hal/link_receiver.hpp,
# counter_rule; docs/protocol.md, "End-to-end protection").
DUPLICATE_ONLY = {"Command"}
# The topside session start (hal/link_receiver.hpp, topside_session_gap_ns): a topside frame
# after this much silence on its ID starts a new sequence (a new console process).
TOPSIDE_SENDER = "Topside"
COMMAND_SESSION_GAP_S = 0.25
PERIODIC_SESSION_GAP_CYCLES = 1.2


class FrameDecoder:
    """The checks of hal's LinkReceiver (docs/protocol.md) over DBC-decoded values."""

    def __init__(self, frames, max_counter_delta=1, check_counters=True, only=None):
        """only: message names to decode (live: the others are skipped unread, so a slow machine
        keeps up with the bus); None decodes every frame."""
        self.frames = frames
        self.only_ids = None if only is None else {
            i for i, f in frames.items() if f.name in only}
        self.skipped = 0
        self.max_delta = max_counter_delta
        self.check_counters = check_counters
        self.link = {}
        self.last_topside_time = {}
        self.rejected = {}
        self.accepted = 0

    def _reject(self, reason):
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        return None

    def _counter_rule(self, msg, frame, counter, data, reason):
        """The rolling-counter rule of protocol/src/link_receiver.cpp (docs/protocol.md, "End-to-end
        protection"): a refused frame never moves the sequence; a frame that continues the one
        before the last is accepted (the last was a stray); two frames in a row agreeing on a new
        sequence restart it. Returns the frame's reason (None: accepted)."""
        key = (msg.channel, msg.arbitration_id)
        in_range = reason is None
        st = self.link.get(key)
        if st is None:
            st = self.link[key] = {"last": None, "before": None, "candidate": None, "data": None,
                                   "chained": True}
        if TOPSIDE_SENDER in getattr(frame, "transmitters", []):
            cycle_ms = float(frame.attributes.get("GenMsgCycleTime", 0) or 0)
            gap_s = (PERIODIC_SESSION_GAP_CYCLES * cycle_ms * 1e-3 if cycle_ms > 0
                     else COMMAND_SESSION_GAP_S)
            previous = self.last_topside_time.get(key)
            self.last_topside_time[key] = msg.timestamp
            if (previous is not None and st["last"] is not None
                    and msg.timestamp - previous > gap_s):
                st["last"] = None  # a new console session

        def delta(start):
            return (counter - start) % 16

        last, before, candidate = st["last"], st["before"], st["candidate"]
        if last is None:
            if in_range:  # the first frame on the ID starts the sequence
                st.update(last=counter, before=None, data=data, chained=True)
        elif frame.name in DUPLICATE_ONLY:
            # any other counter than the last is accepted
            if delta(last) == 0:
                reason = "repeated_counter"
            st["last"] = counter
        elif in_range and 1 <= delta(last) <= self.max_delta:
            # a jump after a jump keeps the frame before the last (strays in a row)
            if delta(last) == 1 or st["chained"] or before is None:
                st["before"] = last
            st.update(last=counter, data=data, candidate=None, chained=delta(last) == 1)
        elif (in_range and before is not None and delta(before) == 1
              and not (delta(last) == 0 and data == st["data"])):
            # the last was a stray
            st.update(last=counter, data=data, candidate=None, chained=True)
        elif in_range and candidate is not None and delta(candidate) == 1:
            st.update(before=last, last=counter, data=data, candidate=None,
                      chained=True)  # a restart
        elif in_range:  # an out-of-range frame touches nothing
            reason = "repeated_counter" if delta(last) == 0 else "skipped_counter"
            st["candidate"] = counter
        return reason

    def decode(self, msg):
        """(frame name, {signal: physical value}) of an accepted python-can message, else None."""
        if self.only_ids is not None and msg.arbitration_id not in self.only_ids:
            self.skipped += 1
            return None
        if msg.is_error_frame or msg.is_remote_frame or msg.is_extended_id:
            return self._reject("unsupported_frame")
        frame = self.frames.get(msg.arbitration_id)
        if frame is None:
            return self._reject("unknown_id")
        if msg.dlc != frame.size:
            return self._reject("wrong_length")
        data = bytes(msg.data)
        data_id = frame.attributes.get("DataId")
        if data_id is not None:
            data_id = int(data_id)
            if frame_crc(data_id, data[1:]) != data[0]:
                return self._reject("bad_crc")
        decoded = frame.decode(data)
        values = {name: float(s.phys_value) for name, s in decoded.items()}
        reason = None
        for name, s in decoded.items():
            lo, hi = raw_limits(s.signal)
            if not lo <= int(s.raw_value) <= hi:
                reason = "out_of_range"
                break
        if self.check_counters and "counter" in decoded:
            reason = self._counter_rule(msg, frame, int(decoded["counter"].raw_value), data,
                                        reason)
        if reason is not None:
            return self._reject(reason)
        self.accepted += 1
        return frame.name, values


STATUS_MESSAGE = "ControllerStatus"
FAILSAFE_MODE = 4  # ControllerStatus.mode raw value "failsafe" (protocol/auv.dbc)
VALIDITY_SIGNALS = ("valid", "bottom_lock")
# Tracking telemetry that is not meaningful in failsafe (not drawn there).
MASKED_IN_FAILSAFE = ("ControllerError", "ControllerSigma")


class Series:
    """Time series of the chosen signals: {Message.signal: ([t_s], [value])}, plus the
    ControllerStatus mode and each chosen message's validity over time (for shading)."""

    def __init__(self, names):
        self.names = names
        self.by_message = {}
        for n in names:
            m, s = n.split(".", 1)
            self.by_message.setdefault(m, []).append(s)
        self.data = {n: ([], []) for n in names}
        self.mode = ([], [])      # ControllerStatus.mode samples
        self.validity = {}        # message: ([t_s], [0/1])
        self.t0 = None
        self.t_last = None

    def add(self, timestamp, decoded):
        """One frame (decoded None when refused); times count from the first frame of all."""
        if self.t0 is None:
            self.t0 = timestamp
        self.t_last = timestamp - self.t0
        if decoded is None:
            return
        name, values = decoded
        t_s = timestamp - self.t0
        if name == STATUS_MESSAGE and "mode" in values:
            self.mode[0].append(t_s)
            self.mode[1].append(values["mode"])
        if name in self.by_message:
            for key in VALIDITY_SIGNALS:
                if key in values:
                    vt, vv = self.validity.setdefault(name, ([], []))
                    vt.append(t_s)
                    vv.append(values[key])
        for s in self.by_message.get(name, ()):
            t, v = self.data[f"{name}.{s}"]
            t.append(t_s)
            v.append(values[s])

    def _cut(self, keep):
        for t, v in list(self.data.values()) + [self.mode] + list(self.validity.values()):
            pairs = [(a, b) for a, b in zip(t, v) if keep(a)]
            t[:] = [a for a, _ in pairs]
            v[:] = [b for _, b in pairs]

    def trim(self, window_s):
        """Keep the last window_s seconds (live)."""
        if self.t_last is not None:
            cut = self.t_last - window_s
            self._cut(lambda t: t >= cut)

    def window(self, from_s=None, to_s=None):
        """Keep from_s <= t <= to_s (seconds since the first frame)."""
        self._cut(lambda t: (from_s is None or t >= from_s) and (to_s is None or t <= to_s))

    def span(self):
        """(first, last) time of any kept sample, or None."""
        ts = [t for t, _ in list(self.data.values()) + [self.mode] if t]
        if not ts:
            return None
        return min(t[0] for t in ts), max(t[-1] for t in ts)

    def spans(self, times, values, predicate):
        """[(start, end)] where predicate(value) holds, each sample valid until the next: the span
        is start <= t < end (a span still open at the last sample ends just after it)."""
        out = []
        start = None
        for i, (t, v) in enumerate(zip(times, values)):
            if predicate(v) and start is None:
                start = t
            elif not predicate(v) and start is not None:
                out.append((start, t))
                start = None
        if start is not None:
            out.append((start, times[-1] + 1e-9))
        return out

    def failsafe_spans(self):
        return self.spans(*self.mode, lambda v: round(v) == FAILSAFE_MODE)

    def invalid_spans(self, message):
        t, v = self.validity.get(message, ([], []))
        return self.spans(t, v, lambda x: x < 0.5)


def read_log(path, decoder, series):
    import can
    if path != "-" and not os.path.isfile(path):
        raise UsageError(f"no log file {path}")
    try:
        for msg in can.CanutilsLogReader(sys.stdin if path == "-" else path):
            series.add(msg.timestamp, decoder.decode(msg))
    except (ValueError, IndexError) as e:
        raise UsageError(f"{path}: not a candump log ({e})") from e


def axis_groups(frames, series):
    """[(message, [signals], unit)]: one axis per message and unit; an enumerated signal alone."""
    by_name = {f.name: f for f in frames.values()}
    groups = []
    for m in series.by_message:
        frame = by_name[m]
        per_unit = {}
        for s in series.by_message[m]:
            sig = frame.signal_by_name(s)
            if sig.values:
                groups.append((m, [s], ""))
            else:
                per_unit.setdefault(sig.unit or "", []).append(s)
        for unit, signals in per_unit.items():
            groups.append((m, signals, unit))
    return groups


def figure_size(series, frames=None):
    n = len(axis_groups(frames, series)) if frames is not None else len(series.by_message)
    return (10, max(1.9 * n, 3.0))


LINE_STYLES = ("-", "--", "-.", ":")
MARKERS = ("", "o", "s", "^", "v", "D", "x", "+")


def plotted_values(series, name):
    """(t, v) of one signal as drawn: NaN inside failsafe for the tracking telemetry."""
    t, v = series.data[name]
    if name.split(".", 1)[0] not in MASKED_IN_FAILSAFE:
        return t, v
    spans = series.failsafe_spans()
    if not spans:
        return t, v
    nan = float("nan")
    return t, [nan if any(a <= x < b for a, b in spans) else y for x, y in zip(t, v)]


def duration_title(prefix, series):
    span = series.span()
    if span is None:
        return f"{prefix}: no data"
    return f"{prefix}: {span[1] - span[0]:.1f} s shown ({span[0]:.1f} to {span[1]:.1f} s)"


def build_figure(frames, series, title, fig=None):
    """One subplot per message and unit (axis_groups), drawn on `fig` (default: a new Figure
    without a display). Returns (figure, {Message.signal: Line2D})."""
    if fig is None:
        from matplotlib.figure import Figure
        fig = Figure(figsize=figure_size(series, frames), dpi=100)
    groups = axis_groups(frames, series)
    axes = fig.subplots(len(groups), 1, sharex=True, squeeze=False)[:, 0]
    lines = {}
    by_name = {f.name: f for f in frames.values()}
    failsafe = series.failsafe_spans()
    for ax, (m, signals, unit) in zip(axes, groups):
        frame = by_name[m]
        value_ticks = {}
        for k, s in enumerate(signals):
            sig = frame.signal_by_name(s)
            t, v = plotted_values(series, f"{m}.{s}")
            marker = MARKERS[k % len(MARKERS)] or None
            (lines[f"{m}.{s}"],) = ax.plot(
                t, v, label=s, linewidth=1.0, linestyle=LINE_STYLES[k % len(LINE_STYLES)],
                marker=marker, markevery=max(1, len(t) // 15) if t else 1, markersize=4,
                markerfacecolor="none", drawstyle="steps-post" if sig.values else "default")
            for raw, text in (sig.values or {}).items():
                value_ticks[float(raw) * float(sig.factor) + float(sig.offset)] = str(text)
        for a, b in failsafe:
            ax.axvspan(a, b, color="red", alpha=0.15, linewidth=0)
        for a, b in series.invalid_spans(m):
            ax.axvspan(a, b, color="grey", alpha=0.25, linewidth=0)
        if value_ticks:
            ax.set_yticks(sorted(value_ticks))
            ax.set_yticklabels([value_ticks[k] for k in sorted(value_ticks)], fontsize=7)
        label = m if len(signals) > 1 or not value_ticks else f"{m}.{signals[0]}"
        ax.set_ylabel(label + (f" [{unit}]" if unit else ""), fontsize=8)
        ax.grid(True, linewidth=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=min(4, len(signals)))
    axes[-1].set_xlabel("time since the first frame [s]"
                        + ("; red: failsafe" if failsafe else "")
                        + ("; grey: sample invalid"
                           if any(series.invalid_spans(m) for m in series.by_message) else ""))
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig, lines


def save_png(fig, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    FigureCanvasAgg(fig)
    fig.savefig(path)


def report(decoder, series, out=sys.stderr):
    points = sum(len(t) for t, _ in series.data.values())
    rej = " ".join(f"{k}={v}" for k, v in sorted(decoder.rejected.items())) or "none"
    skipped = f", {decoder.skipped} of other messages skipped" if decoder.skipped else ""
    print(f"auv-plot: {decoder.accepted} frames accepted, rejected: {rej}{skipped}; "
          f"{len(series.names)} signals, {points} points", file=out)
    return points


def live(args, frames, decoder, series):
    import can
    try:
        bus = can.interface.Bus(channel=args.interface, interface="socketcan")
    except (OSError, can.CanError) as e:
        print(f"auv-plot: CAN interface {args.interface}: {e}", file=sys.stderr)
        return 1
    try:
        if args.png:
            end = time.monotonic() + args.duration_s
            while time.monotonic() < end:
                msg = bus.recv(timeout=0.1)
                if msg is not None:
                    series.add(msg.timestamp, decoder.decode(msg))
            series.trim(args.window_s)
            series.window(args.from_s, args.to_s)
            if report(decoder, series) == 0:
                print(f"auv-plot: nothing to plot from {args.interface}", file=sys.stderr)
                return 1
            save_png(build_figure(frames, series,
                                  duration_title(f"{args.interface}, recorded live", series))[0],
                     args.png)
            return 0
        import matplotlib.pyplot as plt
        from matplotlib.animation import FuncAnimation
        if plt.get_backend().lower() == "agg":
            print("auv-plot: no display (matplotlib backend Agg): use --png FILE", file=sys.stderr)
            return 2
        fig, lines = build_figure(frames, series,
                                  f"{args.interface}: live, the last {args.window_s:g} s",
                                  plt.figure(figsize=figure_size(series, frames)))

        def update(_frame):
            while True:
                msg = bus.recv(timeout=0.0)
                if msg is None:
                    break
                series.add(msg.timestamp, decoder.decode(msg))
            series.trim(args.window_s)
            for name, line in lines.items():
                line.set_data(*plotted_values(series, name))
            for ax in fig.axes:
                ax.relim()
                ax.autoscale_view()
            return list(lines.values())

        anim = FuncAnimation(fig, update, interval=int(args.refresh_s * 1000),
                             cache_frame_data=False)
        plt.show()
        del anim
        return 0
    finally:
        bus.shutdown()


def main(argv=None):
    seed_font_cache()
    ap = argparse.ArgumentParser(
        prog="auv-plot", description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("source", nargs="?", help="candump log (candump -l / -L format)")
    ap.add_argument("signals", nargs="*", help="Message.signal patterns, e.g. 'ControllerError.*'")
    ap.add_argument("-i", "--interface", help="plot live from this SocketCAN interface")
    ap.add_argument("--dbc", default=DEFAULT_DBC, help="DBC file (default: protocol/auv.dbc)")
    ap.add_argument("--png", help="write the figure to this PNG file (no display needed)")
    ap.add_argument("--window-s", type=float, default=30.0, help="live: rolling window")
    ap.add_argument("--refresh-s", type=float, default=0.2, help="live: redraw period")
    ap.add_argument("--from-s", type=float, help="time window: from this time (s since the first frame)")
    ap.add_argument("--to-s", type=float, help="time window: up to this time (s since the first frame)")
    ap.add_argument("--duration-s", type=float, default=10.0,
                    help="live with --png: record this long, then write the picture")
    ap.add_argument("--max-counter-delta", type=int, default=1,
                    help="largest accepted rolling-counter step (1..15), as auv-can-decode")
    ap.add_argument("--no-counter-check", action="store_true", help="do not check counters")
    ap.add_argument("--list", action="store_true", help="list the DBC's signals and exit")
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # argparse exits 2 on bad usage, 0 on --help
        return e.code if isinstance(e.code, int) else 2
    # Live, every positional is a pattern.
    patterns = list(args.signals)
    if args.interface and args.source:
        patterns.insert(0, args.source)
        args.source = None
    try:
        if not 1 <= args.max_counter_delta <= 15:
            raise UsageError("--max-counter-delta must be 1..15")
        for opt in ("window_s", "refresh_s", "duration_s"):
            if not getattr(args, opt) > 0:
                raise UsageError(f"--{opt.replace('_', '-')} must be positive")
        frames = load_dbc(args.dbc)
        if args.list:
            for frame_id, f in sorted(frames.items()):
                for s in f.signals:
                    unit = f" [{s.unit}]" if s.unit else ""
                    print(f"{f.name}.{s.name}{unit}  (0x{frame_id:03X})")
            return 0
        if bool(args.source) == bool(args.interface):
            raise UsageError("give either a candump log or --interface")
        if not patterns:
            raise UsageError("name at least one signal, e.g. 'ControllerError.*'")
        series = Series(select_signals(frames, patterns))
        if args.from_s is not None and args.to_s is not None and args.to_s <= args.from_s:
            raise UsageError("--to-s must be after --from-s")
        decoder = FrameDecoder(frames, args.max_counter_delta, not args.no_counter_check,
                               set(series.by_message) | {STATUS_MESSAGE}
                               if args.interface else None)
        if args.interface:
            return live(args, frames, decoder, series)
        read_log(args.source, decoder, series)
        series.window(args.from_s, args.to_s)
    except UsageError as e:
        print(f"auv-plot: {e}", file=sys.stderr)
        return 2
    if report(decoder, series) == 0:
        print(f"auv-plot: none of the chosen signals in {args.source}", file=sys.stderr)
        return 1
    if args.png:
        save_png(build_figure(frames, series,
                              duration_title(os.path.basename(args.source), series))[0], args.png)
        print(f"auv-plot: wrote {args.png}", file=sys.stderr)
        return 0
    import matplotlib.pyplot as plt
    if plt.get_backend().lower() == "agg":
        print("auv-plot: no display (matplotlib backend Agg): use --png FILE", file=sys.stderr)
        return 2
    build_figure(frames, series, duration_title(os.path.basename(args.source), series),
                 plt.figure(figsize=figure_size(series, frames)))
    plt.show()
    return 0


if __name__ == "__main__":
    sys.exit(main())
