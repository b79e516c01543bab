#!/usr/bin/env python3
"""Proof by deliberate faults: applies each fault of faults.py, one at a time, to a separate git
worktree of the current commit (never to your own files), rebuilds only the fault's targets
(ccache, -j2), runs the tests that must catch it (ctest -R, with a timeout) and prints a table:
fault, the tests that failed, or SURVIVED. Not part of CI: run it by hand (docs/TESTING.md).

  tests/mutations/run.py [--worktree /work/wt/tests-mut] [--only NAME,NAME] [--timeout 300]

Exit status 0 when every fault was caught, 1 when one survived or its build failed."""
import argparse
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
from faults import FAULTS  # noqa: E402


def sh(cmd, cwd, timeout=None, env=None):
    return subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=timeout, env=env)


def ccache_env():
    env = dict(os.environ)
    env.update({"CCACHE_BASEDIR": "/work", "CCACHE_NOHASHDIR": "1"})
    env.setdefault("CCACHE_DIR", "/root/.cache/ccache")
    return env


def prepare(worktree, env):
    head = sh(["git", "rev-parse", "HEAD"], SOURCE).stdout.strip()
    if not os.path.isdir(worktree):
        r = sh(["git", "worktree", "add", "--detach", worktree, head], SOURCE)
        if r.returncode:
            sys.exit("git worktree add failed: " + r.stdout)
    sh(["git", "checkout", "--detach", "--force", head], worktree)
    sh(["git", "reset", "--hard", head], worktree)
    r = sh(["cmake", "--preset", "ci", "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DCMAKE_C_COMPILER_LAUNCHER=ccache"],
           worktree, env=env)
    if r.returncode:
        sys.exit("configure failed: " + r.stdout[-3000:])
    return head


def failed_tests(output):
    # "Not Run" (a missing program) is not a catch: it is reported as such by try_fault.
    # A value-parameterised test's name is followed by its parameter ("  # GetParam() = ...").
    names = re.findall(r"^\s*\d+ - (\S+)(?:\s+# GetParam\(\) = .*?)? \((Failed|Timeout|SEGFAULT|Subprocess aborted|Exception)",
                       output, re.M)
    return sorted({n for n, _ in names})


def try_fault(fault, worktree, env, timeout, log):
    name, path, old, new, targets, tests = fault
    full = os.path.join(worktree, path)
    with open(full) as f:
        text = f.read()
    if text.count(old) != 1:
        return "STALE", f"'old' found {text.count(old)} times in {path}"
    try:
        with open(full, "w") as f:
            f.write(text.replace(old, new))
        b = sh(["cmake", "--build", "--preset", "ci", "-j2", "--target", *targets], worktree, timeout=1800, env=env)
        log.write(f"=== {name}: build\n{b.stdout[-4000:]}\n")
        if b.returncode:
            return "BUILD FAILED", "the faulty source does not compile: make the fault compile"
        t = sh(["ctest", "--preset", "ci", "-R", tests, "--timeout", str(timeout), "--output-on-failure"],
               worktree, timeout=timeout * 4 + 120, env=env)
        log.write(f"=== {name}: ctest -R {tests}\n{t.stdout[-20000:]}\n")
        if "No tests were found" in t.stdout:
            return "NO TESTS", f"no test matches {tests}"
        if re.search(r"\(Not Run\)", t.stdout):
            return "NOT RUN", "a test's program is missing: add it to the fault's targets"
        caught = failed_tests(t.stdout)
        if t.returncode and caught:
            return "caught", ", ".join(caught[:4]) + (f" (+{len(caught) - 4})" if len(caught) > 4 else "")
        return "SURVIVED", f"{tests} all passed"
    except subprocess.TimeoutExpired:
        return "caught", "timeout (the tests hung)"
    finally:
        with open(full, "w") as f:
            f.write(text)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--worktree", default="/work/wt/tests-mut")
    p.add_argument("--only", default="")
    p.add_argument("--timeout", type=int, default=300, help="per test, seconds")
    a = p.parse_args()
    env = ccache_env()
    head = prepare(a.worktree, env)
    only = set(filter(None, a.only.split(",")))
    faults = [f for f in FAULTS if not only or f[0] in only]
    rows, start = [], time.monotonic()
    with open(os.path.join(a.worktree, "mutations.log"), "w") as log:
        for f in faults:
            t0 = time.monotonic()
            verdict, detail = try_fault(f, a.worktree, env, a.timeout, log)
            rows.append((f[0], f[1], verdict, detail, time.monotonic() - t0))
            print(f"{f[0]:38s} {verdict:9s} {detail}  [{rows[-1][4]:.0f} s]", flush=True)
    print(f"\ncommit {head[:10]}, {len(rows)} faults, {time.monotonic() - start:.0f} s\n")
    print("| fault | file | result | failing tests |\n|---|---|---|---|")
    for name, path, verdict, detail, _ in rows:
        print(f"| {name} | {path} | {verdict} | {detail} |")
    bad = [r for r in rows if r[2] != "caught"]
    print(f"\n{len(rows) - len(bad)} of {len(rows)} caught")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
