#!/usr/bin/env python3
"""Sorts a fuzz run's findings: ours, the library's, or not reproducible alone.

    python3 tools/fuzz_triage.py NAME [--build build-san] [--work runs/fuzz/NAME] [--show N]

Replays every finding libFuzzer saved for harness NAME (crash-*, leak-*, timeout-*, oom-* in
runs/fuzz/NAME) on its own, in a fresh process, with leak checks on, and reads the sanitizer report:
- **library**: every report's first frame outside the sanitizer runtime lies in a shared library
  that is not ours (libhdf5 for the HDF5 harnesses): a leak allocated by libhdf5, an overflow inside
  its parser. docs/reliability.md documents that class; our guards stop what they can before it.
- **ours**: some report's first such frame is in our code (the harness binary links all of tddm):
  a bug to fix, with the input kept as a regression.
- **clean alone**: the input replays without a report. libFuzzer ran many inputs in one process,
  and a leak or a slow run can come from the library's state left by earlier inputs.
Prints one line per finding and a summary line; exit 1 when any finding is ours.
"""
import argparse
import glob
import os
import re
import subprocess
import sys

SANITIZER_FRAME = re.compile(r"in (?:(?:__interceptor_|__asan_|__lsan_|__sanitizer_|__ubsan_)\w+|"
                             r"(?:__sanitizer|__asan|__lsan|__ubsan|fuzzer)::|malloc|calloc|realloc|"
                             r"free|operator new|operator delete|posix_memalign|aligned_alloc)\b")
REPORT_START = re.compile(r"^(Direct leak|Indirect leak|==\d+==ERROR|SUMMARY|ALARM|==\d+== ERROR)")


def stacks(text):
    """The report's stacks: lists of frame lines, one per leak block or error."""
    out, cur = [], None
    for line in text.splitlines():
        if REPORT_START.match(line.strip()):
            if cur:
                out.append(cur)
            cur = []
        elif cur is not None and re.match(r"^\s*#\d+ 0x", line):
            cur.append(line.strip())
        elif cur is not None and cur and not line.strip():
            out.append(cur)
            cur = None
    if cur:
        out.append(cur)
    return out


# Frames that decide nothing: the C and C++ runtimes run on behalf of whoever called them (a memcpy
# in libc, a std::vector's allocation inlined from a libstdc++ header), so the next frame decides.
RUNTIME_FRAME = re.compile(r"/(?:libc|libm|libstdc\+\+|libgcc_s|ld-linux[^/]*)\.so|/usr/include/|/usr/lib/gcc/|"
                           r"/usr/bin/\.\./lib/gcc/|\bcsu/|\bsysdeps/")  # glibc's own sources are relative paths


def owner(stack, binary):
    """'ours', the library's file name, or None when every frame is the sanitizer's or the runtime's."""
    for frame in stack:
        if SANITIZER_FRAME.search(frame) or RUNTIME_FRAME.search(frame):
            continue
        if binary in frame or "/work/" in frame or " in tddm::" in frame:
            return "ours"
        m = re.search(r"\((/[^+()]+)\+0x", frame)
        if m:
            return os.path.basename(m.group(1))
        m = re.search(r" (/\S+):\d+", frame)  # symbolized frame with a source path
        if m:
            return "ours" if "/work/" in m.group(1) else os.path.basename(m.group(1))
        return "ours"
    return None


def replay(binary, path):
    env = dict(os.environ, OMP_NUM_THREADS="1", ASAN_OPTIONS="allocator_may_return_null=1:detect_leaks=1")
    try:
        run = subprocess.run([binary, "-runs=1", "-rss_limit_mb=4096", "-timeout=20", path], capture_output=True,
                             text=True, errors="replace", env=env, timeout=120)
    except subprocess.TimeoutExpired:
        return None, "timed out after 120 s"
    return run.returncode, run.stderr + run.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name")
    ap.add_argument("--build", default="build-san")
    ap.add_argument("--work")
    ap.add_argument("--show", type=int, default=3, help="print the stacks of this many of our findings")
    args = ap.parse_args()
    binary = os.path.join(args.build, "tests", "fuzz", f"fuzz_{args.name}")
    work = args.work or os.path.join("runs", "fuzz", args.name)
    if not os.access(binary, os.X_OK):
        sys.exit(f"fuzz_triage: {binary}: no such harness (build it: cmake --build {args.build} --target fuzz_{args.name})")
    findings = sorted(p for kind in ("crash", "leak", "timeout", "oom") for p in glob.glob(os.path.join(work, f"{kind}-*")))
    counts, shown = {}, 0
    for path in findings:
        rc, text = replay(binary, path)
        if rc is None:
            verdict = "timeout alone"
        elif rc == 0:
            verdict = "clean alone"
        else:
            owners = {owner(s, os.path.basename(binary)) for s in stacks(text)} - {None}
            if "ours" in owners:
                verdict = "ours"
            elif owners:
                verdict = "library " + ",".join(sorted(owners))
            else:
                verdict = "unknown (no stack)"
        counts[verdict] = counts.get(verdict, 0) + 1
        print(f"{os.path.basename(path)}: {verdict}")
        if verdict in ("ours", "unknown (no stack)") and shown < args.show:
            shown += 1
            print("\n".join("    " + line for line in text.splitlines() if "NEW_FUNC" not in line)[-4000:])
    summary = ", ".join(f"{v} {k}" for k, v in sorted(counts.items())) or "none"
    print(f"triage {args.name}: {len(findings)} findings: {summary}")
    return 1 if counts.get("ours") else 0


if __name__ == "__main__":
    sys.exit(main())
