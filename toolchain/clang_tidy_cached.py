#!/usr/bin/env python3
"""clang-tidy over a compile database, skipping the translation units already known to be clean.

    toolchain/clang_tidy_cached.py -p BUILD_DIR --root ROOT --files REGEX --header-filter REGEX
        [--cache DIR] [-j N] [--config-file F]... [--extra-arg ARG]... [--log FILE]

Runs clang-tidy-22 on every entry of BUILD_DIR/compile_commands.json whose file matches REGEX,
N at a time. A translation unit that came out clean is recorded in the cache under a key that
hashes everything its result depends on: the clang-tidy version, the --config-file contents (the
.clang-tidy files), the header filter and extra arguments, the compile command, and the contents
of every file the unit includes (the compiler's own dependency list, `-M`, so a header's NOLINT
or a system header's update changes the key). A unit whose key is recorded is not analysed
again; a unit with findings is never recorded. Paths under ROOT are written relative in the key,
so two clones of the same tree share the cache. Without --cache every unit is analysed.

A unit is clean when clang-tidy exits 0 (the checks of WarningsAsErrors make it fail). Warnings
of checks left out of WarningsAsErrors (none in the root .clang-tidy today) do not fail it: they
are kept with the unit's key, printed once each at the end (with --notes FILE, written there)
and counted.
Exit 0 when every unit is clean, 1 on any finding or clang-tidy error (the output of every
failing unit goes to the log and its warning lines to stderr), 2 on a bad database.
"""

import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import shlex
import subprocess
import sys
import threading

TIDY = "clang-tidy-22"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-p", dest="build_dir", required=True)
    p.add_argument("--root", required=True)
    p.add_argument("--files", required=True, help="regex over the database's file paths")
    p.add_argument("--header-filter", required=True)
    p.add_argument("--cache", help="folder of the clean units' keys (created if missing)")
    p.add_argument("-j", dest="jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--config-file", action="append", default=[])
    p.add_argument("--extra-arg", action="append", default=[])
    p.add_argument("--log", help="where the failing units' output goes (default stderr)")
    p.add_argument("--notes", help="where the warnings that do not fail a unit go (default stdout)")
    return p.parse_args()


def entry_args(entry):
    if "arguments" in entry:
        return list(entry["arguments"])
    return shlex.split(entry["command"])


def dependency_args(args):
    """The compile command turned into one that prints the unit's dependencies (-M) to stdout."""
    out = []
    skip = False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
            continue
        if a in ("-c", "-MD", "-MMD") or a.startswith("-o"):
            continue
        out.append(a)
    return out + ["-M"]


class Hasher:
    """File-content hashes, each file read once per run."""

    def __init__(self):
        self._lock = threading.Lock()
        self._hashes = {}

    def file(self, path):
        with self._lock:
            h = self._hashes.get(path)
        if h is None:
            with open(path, "rb") as f:
                h = hashlib.sha256(f.read()).hexdigest()
            with self._lock:
                self._hashes[path] = h
        return h


def unit_key(entry, args, common, root, hasher):
    """The key of one unit's clean result, or None when its dependencies cannot be listed."""
    dep = subprocess.run(dependency_args(args), cwd=entry["directory"], capture_output=True,
                         text=True, check=False)
    if dep.returncode != 0:
        return None
    text = dep.stdout.replace("\\\n", " ")
    deps = sorted(set(text.split(":", 1)[1].split())) if ":" in text else []
    h = hashlib.sha256(common)
    rel = root.rstrip("/") + "/"
    h.update("\0".join(a.replace(rel, "") for a in args).encode())
    h.update(entry["file"].replace(rel, "").encode())
    for d in deps:
        path = os.path.normpath(os.path.join(entry["directory"], d))
        h.update(path.replace(rel, "").encode())
        h.update(hasher.file(path).encode())
    return h.hexdigest()


def main():
    a = parse_args()
    db_path = os.path.join(a.build_dir, "compile_commands.json")
    try:
        with open(db_path, encoding="utf-8") as f:
            db = json.load(f)
    except (OSError, ValueError) as e:
        print(f"clang_tidy_cached.py: cannot read {db_path}: {e}", file=sys.stderr)
        return 2
    pattern = re.compile(a.files)
    units = [e for e in db if pattern.search(e["file"])]
    root = os.path.abspath(a.root)

    version = subprocess.run([TIDY, "--version"], capture_output=True, text=True,
                             check=True).stdout
    common = hashlib.sha256()
    common.update(version.encode())
    for cfg in sorted(a.config_file):
        with open(cfg, "rb") as f:
            common.update(cfg.replace(root + "/", "").encode() + b"\0" + f.read())
    common.update(a.header_filter.replace(root + "/", "").encode())
    common.update("\0".join(a.extra_arg).encode())
    common_digest = common.digest()
    if a.cache:
        os.makedirs(a.cache, exist_ok=True)
    hasher = Hasher()
    log_lock = threading.Lock()
    log = open(a.log, "w", encoding="utf-8") if a.log else sys.stderr

    def run(entry):
        args = entry_args(entry)
        key = unit_key(entry, args, common_digest, root, hasher) if a.cache else None
        marker = os.path.join(a.cache, key) if key else None
        if marker and os.path.exists(marker):
            with open(marker, encoding="utf-8") as f:
                return "cached", entry["file"], f.read().split("\n", 1)[1]
        cmd = [TIDY, "-p", a.build_dir, "--quiet", f"--header-filter={a.header_filter}"]
        cmd += [f"--extra-arg={x}" for x in a.extra_arg] + [entry["file"]]
        r = subprocess.run(cmd, capture_output=True, text=True, check=False)
        output = r.stdout + r.stderr
        clean = r.returncode == 0 and not re.search(r"error:", r.stdout)
        if clean:
            output = r.stdout  # the warnings that do not fail a unit (no progress lines)
        if clean and marker:
            tmp = f"{marker}.{os.getpid()}.tmp"
            with open(tmp, "w", encoding="utf-8") as f:
                f.write(entry["file"].replace(root + "/", "") + "\n" + output)
            os.replace(tmp, marker)
        return ("clean" if clean else "findings"), entry["file"], output

    counts = {"cached": 0, "clean": 0, "findings": 0}
    notes = set()
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        for status, path, output in pool.map(run, units):
            counts[status] += 1
            if status != "findings":
                notes.update(re.findall(r"^\S+: warning:.*$", output, re.M))
            else:
                with log_lock:
                    log.write(f"=== {path}\n{output}\n")
                for line in sorted(set(re.findall(r"^.*(?:warning|error):.*$", output, re.M))):
                    print(line, file=sys.stderr)
    if log is not sys.stderr:
        log.close()
    note_lines = sorted(n.replace(root + "/", "") for n in notes)
    if a.notes:
        with open(a.notes, "w", encoding="utf-8") as f:
            f.write("".join(n + "\n" for n in note_lines))
    else:
        for n in note_lines:
            print(n)
    print(f"clang-tidy: {len(units)} units: {counts['clean']} analysed clean, "
          f"{counts['cached']} clean in the cache, {counts['findings']} with findings; "
          f"{len(note_lines)} warnings that do not fail (checks outside WarningsAsErrors)"
          + (f" in {a.notes}" if a.notes else ""))
    return 1 if counts["findings"] else 0


if __name__ == "__main__":
    sys.exit(main())
