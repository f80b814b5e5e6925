"""The results files of the benchmark scripts: ``benchmarks/results/<name>.json``.

Every script of ``benchmarks/`` writes its measured keys there when it is run from the
command line (``--results FILE`` elsewhere, ``--results ''`` not at all), together with
the machine it ran on (:func:`machine`). The files are committed: the figures of the
README and of the documentation are generated from them (``benchmarks/figures.py``) and
checked against them (``tests/test_figures.py``). Called as a function
(``main([...])``, e.g. by the gallery or by another benchmark), a script writes no
results file unless it is given ``--results``.
"""

import importlib.metadata
import json
import os
import platform
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"

#: the packages whose versions a results file records
PACKAGES = ("sftc", "numpy", "scipy", "control", "cvxpy", "clarabel", "scs", "cvxopt",
            "picos", "numba", "filterpy", "dask")


def machine():
    """Date (UTC), cpu count, load averages when written, platform, Python and the
    versions of :data:`PACKAGES` (None when not installed)."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    try:  # how busy the (shared) machine was: 1-, 5- and 15-minute load averages
        load = [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):  # not on every platform
        load = None
    return {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "cpu_count": os.cpu_count(), "loadavg": load, "platform": platform.platform(),
            "machine": platform.machine(), "python": platform.python_version(),
            "packages": versions}


def add_argument(parser, name, note="", option="--results"):
    """The ``--results FILE`` option of a script (see :func:`path`); ``option`` names it
    otherwise where ``--results`` means something else (``campaign.py``)."""
    parser.add_argument(
        option, metavar="FILE", default=None, dest="results_file",
        help=f"write the results as JSON to FILE (run from the command line: default "
             f"benchmarks/results/{name}.json{note}; '' writes none)")


def path(args, argv, name):
    """Where to write: ``--results`` if given ('' for nowhere), else
    ``benchmarks/results/<name>.json`` when the script runs from the command line
    (``argv is None``), else nowhere."""
    if args.results_file is not None:
        return args.results_file or None
    return str(RESULTS / f"{name}.json") if argv is None else None


def write(file, data):
    """Write ``data`` with the machine and the command line to ``file`` (None: skip);
    return the document written."""
    doc = {"machine": machine(), "command": " ".join(["python"] + sys.argv), **data}
    if file:
        os.makedirs(os.path.dirname(os.path.abspath(file)), exist_ok=True)
        with open(file, "w") as fh:
            json.dump(doc, fh, indent=1, default=float)
            fh.write("\n")
        print(f"wrote {file}")
    return doc
