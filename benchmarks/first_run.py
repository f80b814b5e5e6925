"""The main command of the README on a fresh machine: install, first run, second run.

Copies the committed tree (``git archive HEAD``) to a temporary directory, makes a fresh
virtual environment there and times, one after the other,

1. ``python -m pip install ".[all]"`` (pip's cache as this machine has it: wheels are not
   downloaded again when cached);
2. the first ``sftc reproduce --out sftc-reproduce --json sftc-reproduce/results.json``:
   numba compiles every kernel the case study uses and caches it on disk;
3. the same command again (the compiled kernels come from numba's cache).

Writes ``benchmarks/results/first_run.json`` (the three wall times, the parts of each run
that ``sftc reproduce`` reports -- the case study, the rest being the Theorem-2 analysis
and the figures -- with the machine and the fresh venv's package versions)
and copies the first run's ``results.json`` to ``benchmarks/results/reproduce.json``:
the case-study numbers of the README are generated from it (``benchmarks/figures.py``).

Usage: python benchmarks/first_run.py [--python python3] [--keep DIR] [--results FILE]
                                      [--reproduce FILE]
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _results  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMMAND = "sftc reproduce --out sftc-reproduce --json sftc-reproduce/results.json"


def timed(cmd, cwd, env):
    """Run ``cmd`` (a shell command); return its wall time in seconds and its output;
    raise on a non-zero exit."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, shell=True, cwd=cwd, env=env, check=True,
                          stdout=subprocess.PIPE, text=True)
    return time.perf_counter() - t0, done.stdout


def parts(report):
    """(whole, case study) seconds from the last line of ``sftc reproduce``'s report,
    "Simulated in T s (case study C s)."; the rest of T is the Theorem-2 analysis."""
    m = re.search(r"Simulated in ([0-9.]+) s \(case study ([0-9.]+) s\)", report)
    return (float(m.group(1)), float(m.group(2))) if m else (None, None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--python", default="python3", help="interpreter of the new venv")
    ap.add_argument("--keep", metavar="DIR",
                    help="work in DIR (kept) instead of a temporary directory")
    ap.add_argument("--reproduce", metavar="FILE", default=None,
                    help="where to copy the first run's results.json (command line: "
                         "default benchmarks/results/reproduce.json; '' copies none)")
    _results.add_argument(ap, "first_run")
    args = ap.parse_args(argv)
    work = args.keep or tempfile.mkdtemp(prefix="sftc-first-run-")
    os.makedirs(work, exist_ok=True)
    src, venv = os.path.join(work, "src"), os.path.join(work, "venv")
    os.makedirs(src, exist_ok=True)
    archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", src], input=archive, check=True)
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, check=True,
                            capture_output=True, text=True).stdout.strip()
    subprocess.run([args.python, "-m", "venv", venv], check=True)
    env = dict(os.environ, VIRTUAL_ENV=venv,
               PATH=os.path.join(venv, "bin") + os.pathsep + os.environ["PATH"])
    env.pop("PYTHONPATH", None)
    env.pop("NUMBA_CACHE_DIR", None)  # numba caches next to the installed package
    out = {"commit": commit, "command": COMMAND}
    out["install_s"], _ = timed('python -m pip install -q ".[all]"', src, env)
    code = ("import importlib.metadata as m, json; v = {}\n"
            f"for n in {_results.PACKAGES!r}:\n"
            "    try: v[n] = m.version(n)\n"
            "    except m.PackageNotFoundError: v[n] = None\n"
            "print(json.dumps(v))")
    out["fresh_venv_packages"] = json.loads(subprocess.run(
        [os.path.join(venv, "bin", "python"), "-c", code], cwd=work, env=env, check=True,
        capture_output=True, text=True).stdout)
    out["first_run_s"], text = timed(COMMAND, src, env)
    whole, case = parts(text)
    out["first_run_reported_s"], out["first_run_case_study_s"] = whole, case
    first = os.path.join(src, "sftc-reproduce", "results.json")
    keep = os.path.join(work, "first-results.json")
    shutil.copy(first, keep)
    out["second_run_s"], text = timed(COMMAND, src, env)
    whole, case = parts(text)
    out["second_run_reported_s"], out["second_run_case_study_s"] = whole, case
    out["install_and_first_run_s"] = out["install_s"] + out["first_run_s"]
    print(", ".join(f"{k} {v:.1f} s" for k, v in out.items()
                    if k.endswith("_s") and v is not None))
    target = args.reproduce if args.reproduce is not None else (
        str(_results.RESULTS / "reproduce.json") if argv is None else "")
    if target:
        shutil.copy(keep, target)
        print(f"wrote {target}")
    _results.write(_results.path(args, argv, "first_run"), out)
    if not args.keep:
        shutil.rmtree(work)
    return out


if __name__ == "__main__":
    main()
