"""Local Sphinx extension of the sftc documentation.

- ``.. sftc-parameter-table::`` renders :class:`sftc.plants.mmp.MMPParameters` (every
  field, its default value and its source from ``PARAMETER_SOURCES``), so the page cannot
  drift from the code.
- ``.. sftc-reproduction::`` renders the case-study numbers that the gallery examples
  computed *in this build* beside the paper's Tables 2 and 3. The examples write them
  as JSON to ``<doctreedir>/sftc_artifacts`` (environment variable
  ``SFTC_DOCS_ARTIFACTS``), outside the source tree; sphinx-gallery runs the examples at
  ``builder-inited``, before any page is read.
- ``.. sftc-markdown:: path`` includes a Markdown file written by another tool (e.g.
  ``docs/results/benchmark.md``) through MyST when it is installed, verbatim otherwise,
  and a note when the file does not exist yet.
- ``.. sftc-figure:: path`` is ``.. figure::`` for generated images (gallery output),
  with a note instead of a broken image when the gallery was not executed.
- ``.. sftc-compute::`` runs Python code at build time and ``:sftc:`expr``` inserts a value
  it computed, so that numbers in the text come from the library, never typed;
- ``.. sftc-solver-table::``, ``.. sftc-extras-table::`` and ``.. sftc-cli::`` render the
  back-ends, the extras of ``pyproject.toml`` and the command line's argument parsers;
  ``.. sftc-reproduction::`` also renders the reproduction verdict and the certificates;
- a Python reference written with any valid import path of a documented object
  resolves to its page (``sftc.simulate.simulate_closed_loop`` -> ``sftc.simulate_closed_loop``);
- module docstrings are kept away from numpydoc (it would drop their free-form sections
  such as "Conventions"), and the one untyped intersphinx warning for unreachable
  inventories is downgraded to an info line (see ``conf.py``).
"""

import json
import logging
import math
import os
import re
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles

# -- gallery order ------------------------------------------------------------------------
EXAMPLE_ORDER = [
    "plot_design_two_sensors.py",
    "plot_diagnose_ill_posed.py",
    "plot_lipschitz_uio.py",
    "plot_interconnect.py",
    "plot_paper_reproduction.py",
    "plot_mmp_physical.py",
    "plot_baselines.py",
    "plot_campaign_dask.py",
    "plot_design_benchmark.py",
]


class ExampleOrder:
    """sphinx-gallery ``within_subsection_order``: the order of :data:`EXAMPLE_ORDER`,
    then any other example by file name."""

    def __init__(self, src_dir):
        self.src_dir = src_dir

    def __call__(self, filename):
        name = os.path.basename(filename)
        rank = EXAMPLE_ORDER.index(name) if name in EXAMPLE_ORDER else len(EXAMPLE_ORDER)
        return (rank, name)

    def __repr__(self):  # stable repr: sphinx-gallery hashes the configuration
        return "sftc_docs.ExampleOrder"


# -- intersphinx without network ------------------------------------------------------------
class _UnreachableInventoryFilter(logging.Filter):
    """Turn "failed to reach any of the inventories" into an info record.

    Sphinx logs it without a warning type, so ``suppress_warnings`` cannot select it;
    every other record passes unchanged.
    """

    def filter(self, record):
        msg = str(getattr(record, "msg", ""))
        if record.levelno == logging.WARNING and msg.startswith(
                "failed to reach any of the inventories"):
            record.levelno, record.levelname = logging.INFO, "INFO"
            record.nonl = False  # warnings carry nonl=True; info lines need the newline
            record.msg = ("intersphinx (no network?): " + msg
                          + "\n  external references render as plain text.")
        return True


def _install_intersphinx_filter():
    for name in ("sphinx.sphinx.ext.intersphinx", "sphinx.sphinx.ext.intersphinx._load"):
        logger = logging.getLogger(name)
        if not any(isinstance(f, _UnreachableInventoryFilter) for f in logger.filters):
            logger.addFilter(_UnreachableInventoryFilter())


# -- numpydoc and module docstrings --------------------------------------------------------
_NUMPYDOC_TAG = ["..", "    !! processed by numpydoc !!"]


def _skip_numpydoc_for_modules(app, what, name, obj, options, lines):
    """Module docstrings are free-form reST with their own section titles; numpydoc
    would drop every section it does not know. Mark them as already processed."""
    if what == "module":
        lines += _NUMPYDOC_TAG


#: Known reST defects in docstrings of modules that are being edited by others, patched
#: at build time so that -W passes: (object name, bad lines, replacement lines). Each
#: entry is a no-op once the docstring is fixed at the source; remove it then.
DOCSTRING_PATCHES = []  # (module, bad lines, good lines): none needed now


def _patch_docstrings(app, what, name, obj, options, lines):
    for target, bad, good in DOCSTRING_PATCHES:
        if name != target:
            continue
        for i in range(len(lines) - len(bad) + 1):
            if lines[i:i + len(bad)] == bad:
                lines[i:i + len(bad)] = good
                break


def _show_short_values(app, what, name, obj, options, lines):
    """Module constants are documented with ``:no-value:`` (some are long tables); show
    the value of the short ones (numbers, strings, small tuples) in their text."""
    if what != "data":
        return
    import numpy as np

    if isinstance(obj, np.ndarray):
        if obj.size > 12:
            return
        text = np.array2string(obj, separator=", ")
    elif isinstance(obj, (bool, int, float, str, tuple)):
        text = repr(obj)
    else:
        return
    if len(text) <= 100 and "\n" not in text:
        lines += ["", f"Value: ``{text}``"]


# -- helpers -------------------------------------------------------------------------------
def _parse(directive, text):
    """Parse reST ``text`` (a list of lines) into nodes, section titles allowed."""
    node = nodes.container()
    nested_parse_with_titles(directive.state, StringList(text, source="sftc_docs"), node)
    return node.children


def _note(directive, text, kind="note"):
    return _parse(directive, [f".. {kind}::", "", "   " + text])


def _esc(text):
    return str(text).replace("*", r"\*").replace("|", r"\|").replace("`", r"\`")


def _list_table(header, rows, widths=None, title=None, cls="sftc-table"):
    lines = [f".. list-table:: {title or ''}".rstrip(), "   :header-rows: 1",
             f"   :class: {cls}"]
    if widths:
        lines.append("   :widths: " + " ".join(str(w) for w in widths))
    lines.append("")
    for row in [header] + rows:
        lines.append(f"   * - {row[0]}")
        for cell in row[1:]:
            lines.append(f"     - {cell}")
    lines.append("")
    return lines


# -- sftc-parameter-table -----------------------------------------------------------------
class ParameterTable(Directive):
    """Table of :class:`sftc.plants.mmp.MMPParameters` with ``PARAMETER_SOURCES``."""

    has_content = False
    option_spec = {"fields": directives.unchanged}

    def run(self):
        import dataclasses

        from sftc.plants import mmp

        params = mmp.MMPParameters()
        wanted = self.options.get("fields")
        wanted = None if wanted is None else [w.strip() for w in wanted.split(",")]
        rows = []
        for f in dataclasses.fields(params):
            if wanted is not None and f.name not in wanted:
                continue
            value = getattr(params, f.name)
            source = mmp.PARAMETER_SOURCES.get(f.name, "")
            rows.append([f"``{f.name}``", f"{value:.6g}", _esc(source) or "(no source given)"])
        return _parse(self, _list_table(["field", "value (SI)", "source"], rows,
                                        widths=[12, 12, 76]))


# -- sftc-reproduction --------------------------------------------------------------------
WINDOWS = ("0.2-5 s", "5-9 s", "0.2-9 s", "9-15 s")
CONFIG_EXAMPLE = {
    "paper": "sphx_glr_auto_examples_plot_paper_reproduction.py",
    "paper-mismatch": "sphx_glr_auto_examples_plot_mmp_physical.py",
    "dual-sensor": "sphx_glr_auto_examples_plot_mmp_physical.py",
}


def _artifacts_dir(env):
    return Path(env.app.doctreedir) / "sftc_artifacts"


def _load_reproduction(env):
    cases, certificates, paper = [], {}, None
    folder = _artifacts_dir(env)
    for path in sorted(folder.glob("reproduction-*.json")):
        env.note_dependency(str(path))
        data = json.loads(path.read_text())
        cases += data["cases"]
        certificates.update(data.get("certificates", {}))
        paper = data.get("paper", paper)
    return cases, certificates, paper


def _f(x, nd=4):
    return "nan" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def _by_sftc(cases, config, disturbance):
    """The runs of one configuration and disturbance setting, keyed by SFTC on/off."""
    return {c["sftc"]: c for c in cases
            if c["config"] == config and c["disturbance"] == disturbance}


class Reproduction(Directive):
    """The case-study numbers of this build beside the paper's Tables 2 and 3.

    Options: ``:configs:`` (comma-separated, default all three), ``:kind:`` ``summary``
    (one row per configuration and disturbance) or ``detail`` (per window).
    """

    has_content = False
    option_spec = {"configs": directives.unchanged,
                   "kind": lambda a: directives.choice(a, ("summary", "detail", "verdict",
                                                           "certificates"))}

    def run(self):
        from sftc.casestudy import PAPER_VALUES

        env = self.state.document.settings.env
        configs = [c.strip() for c in self.options.get(
            "configs", "paper,paper-mismatch,dual-sensor").split(",")]
        kind = self.options.get("kind", "summary")
        cases, certs, _ = _load_reproduction(env)
        have = {c["config"] for c in cases}
        missing = [c for c in configs if c not in have]
        out = []
        if kind == "verdict":
            out += self._verdict(cases, configs, have, PAPER_VALUES)
        elif kind == "certificates":
            out += self._certificates(certs, configs)
        elif kind == "summary":
            rows = []
            for name in configs:
                if name not in have:
                    continue
                for dd in (False, True):
                    by = _by_sftc(cases, name, dd)
                    on, off = by[True], by[False]
                    cert = "**certified**" if on["certified"] else "not certified"
                    errs = ", ".join(_f(w["max_abs_error"], 3) for w in on["windows"])
                    lit = ", ".join(_f(w["e_ckmax"], 3) for w in on["windows"])
                    pv = ", ".join(str(v) for v in PAPER_VALUES[(True, dd)]["e_ckmax"])
                    rows.append([f"``{name}``", cert, "on" if dd else "0", lit, pv, errs,
                                 f"{on['fault_rejection']:.4f} / {off['fault_rejection']:.3f}",
                                 _f(on["fault_estimate_rmse"], 4)])
            if rows:
                out += _parse(self, _list_table(
                    ["configuration", "observer", "d",
                     "e_ckmax (60) with SFTC (mm), windows 0.2-5, 5-9, 0.2-9, 9-15 s",
                     "paper e_ckmax (60) with SFTC (mm)",
                     "max \\|y_r - x\\| with SFTC (mm), same windows",
                     "fault_rejection with / without SFTC",
                     "fault-estimate RMSE with SFTC (mm)"], rows,
                    widths=[12, 9, 4, 19, 17, 19, 11, 9]))
        else:
            for name in configs:
                if name not in have:
                    continue
                for dd in (False, True):
                    by = _by_sftc(cases, name, dd)
                    rows = []
                    for w, wname in enumerate(WINDOWS):
                        row = [wname]
                        for on in (False, True):
                            win = by[on]["windows"][w]
                            pv = PAPER_VALUES[(on, dd)]
                            row += [_f(win["e_ckmax"]), str(pv["e_ckmax"][w])]
                            if on:
                                row += [_f(win["performance"], 2), str(pv["performance"][w])]
                            row += [_f(win["max_abs_error"])]
                        rows.append(row)
                    title = (f"``{name}``, d {'on' if dd else '= 0'} "
                             f"(paper: Table {'3' if dd else '2'})")
                    out += _parse(self, _list_table(
                        ["window", "without SFTC: e_ckmax (60)", "paper", "max \\|y_r - x\\|",
                         "with SFTC: e_ckmax (60)", "paper", "\\(61) %", "paper %",
                         "max \\|y_r - x\\|"], rows, title=title))
                    out += _parse(self, [
                        f"fault_rejection without / with SFTC: "
                        f"{by[False]['fault_rejection']:.4f} / {by[True]['fault_rejection']:.4f};"
                        f" fault-estimate RMSE on [0.2, 15] s: "
                        f"{by[False]['fault_estimate_rmse']:.4f} / "
                        f"{by[True]['fault_estimate_rmse']:.4f} mm.", ""])
        if missing:
            refs = sorted({CONFIG_EXAMPLE.get(m, "") for m in missing} - {""})
            out += _note(self, "Not computed in this build (the gallery was not executed) "
                         f"for: {', '.join(missing)}. Run the gallery "
                         f"({', '.join(f':ref:`{r}`' for r in refs)}) or "
                         "``sftc reproduce``.")
        return out

    #: a window value counts as reproduced when it is within this factor of the paper's
    TOLERANCE = 0.25

    def _verdict(self, cases, configs, have, paper_values):
        tol = self.TOLERANCE
        rows, counts = [], {}
        for name in configs:
            if name not in have:
                continue
            for dd in (False, True):
                for on in (False, True):
                    case = _by_sftc(cases, name, dd)[on]
                    pv = paper_values[(on, dd)]["e_ckmax"]
                    cells, good = [], 0
                    for w, ref in zip(case["windows"], pv):
                        ours = w["max_abs_error"]
                        ok = math.isfinite(ours) and abs(ours - ref) <= tol * abs(ref)
                        good += ok
                        cells.append(f"{_f(ours, 3)} / {ref} {'(yes)' if ok else '(**no**)'}")
                    counts[(name, dd, on)] = good
                    rows.append([f"``{name}``", "on" if dd else "0", "with" if on else "without",
                                 f"Table {'3' if dd else '2'}"] + cells)
        if not rows:
            return []
        out = _parse(self, _list_table(
            ["configuration", "d", "SFTC", "paper"] + [
                f"{wn}: ours / paper (mm)" for wn in WINDOWS], rows,
            widths=[12, 4, 7, 7, 17, 17, 17, 17]))
        total = 4 * len(counts)
        good = sum(counts.values())
        out += _parse(self, [
            f"Reproduced (our max \\|y_r - x\\| within {tol:.0%} of the paper's printed "
            f"e_ckmax): {good} of {total} window values.", ""])
        return out

    def _certificates(self, certs, configs):
        rows = []
        for name in configs:
            c = certs.get(name)
            if c is None:
                continue
            lmis = ", ".join(f"{k} {v:.2g}" for k, v in c.get("lmi_max_eig_equilibrated",
                                                             {}).items()) or "-"
            rows.append([
                f"``{name}``", "**yes**" if c["ok"] else "no",
                f"{c['backend']}/{c['solver']}", f"``{c['status']}``",
                _f(c["cond_P"], 0) if math.isfinite(c["cond_P"]) else "- (no P)",
                f"{c['cond_P']:.2g}" if math.isfinite(c["cond_P"]) else "-",
                lmis, f"{c['pole_distance']:.3g}",
                "-" if c.get("gamma") is None else f"{c['gamma']:.3g}",
                _esc("; ".join(c.get("failures", []))) or "-"])
        for r in rows:
            del r[4]
        if not rows:
            return []
        return _parse(self, _list_table(
            ["configuration", "certified", "back-end", "solver status", "cond(P)",
             "largest equilibrated eigenvalue per LMI (must be <= -1e-9)",
             "max \\|pole - c\\| / r (must be < 1)", "gamma", "failed checks"], rows,
            widths=[11, 7, 10, 11, 8, 17, 9, 7, 20]))


# -- sftc-solver-table ---------------------------------------------------------------------
class SolverTable(Directive):
    """Back-ends, their solvers and default limits, from :mod:`sftc.lmi.backends`."""

    has_content = False

    def run(self):
        import inspect

        from sftc.lmi import backends as bk

        classes = {"cvxpy": bk.CvxpyBackend, "picos": bk.PicosBackend}
        install = {("cvxpy", "CLARABEL"): "with cvxpy (core dependency)",
                   ("cvxpy", "SCS"): "extra ``scs``", ("cvxpy", "CVXOPT"): "extra ``cvxopt``",
                   ("picos", "CVXOPT"): "extra ``picos``"}
        rows = []
        for name, solvers in bk.SOLVERS.items():
            sig = inspect.signature(classes[name].__init__).parameters
            limits = (f"{sig['max_iters'].default} iterations, "
                      f"{sig['time_limit'].default:g} s")
            for i, solver in enumerate(solvers):
                rows.append([f"``{name}``", f"``{solver}``" + (" (default)" if i == 0 else ""),
                             limits, install.get((name, solver), "")])
        return _parse(self, _list_table(
            ["backend=", "solver=", "default limits (max_iters, time_limit)",
             "install"], rows, widths=[14, 22, 34, 30]))


# -- sftc-compute / :sftc:`name` ---------------------------------------------------------
def _namespace(env):
    """The page's namespace of computed values (reset for every page)."""
    ns = env.temp_data.setdefault("sftc_values", {})
    # the gallery's case-study numbers of this build (see sftc-reproduction)
    ns.setdefault("sftc_artifacts", _artifacts_dir(env))
    return ns


class Compute(Directive):
    """Run Python code at build time; the names it defines are the page's values.

    ``:sftc:`name``` (or ``:sftc:`expression``` in that namespace) inserts ``str()`` of the
    value, so that numbers in the text come from the library, not from the keyboard. The
    code is not shown. An exception fails the build with the page and the code's line.
    """

    has_content = True

    def run(self):
        env = self.state.document.settings.env
        code = "\n".join(self.content)
        ns = _namespace(env)
        try:
            exec(compile(code, f"<sftc-compute in {env.docname}>", "exec"), ns)
        except Exception as exc:  # a wrong number must not be printed: fail loudly
            raise self.error(f"sftc-compute failed: {type(exc).__name__}: {exc}")
        return []


def _value_role(name, rawtext, text, lineno, inliner, options=None, content=None):
    env = inliner.document.settings.env
    ns = _namespace(env)
    try:
        value = eval(text, ns)
    except Exception as exc:
        msg = inliner.reporter.error(
            f":sftc:`{text}`: {type(exc).__name__}: {exc} (define it in an sftc-compute "
            "block above)", line=lineno)
        return [inliner.problematic(rawtext, rawtext, msg)], [msg]
    text = str(value)
    if "``" in text:  # a value that formats names as literals: parse that markup
        parsed, messages = inliner.parse(text, lineno, _Memo(inliner),
                                         inliner.parent)
        return parsed, messages
    return [nodes.Text(text)], []


class _Memo:
    """The state :meth:`docutils.parsers.rst.states.Inliner.parse` needs."""

    def __init__(self, inliner):
        self.document = inliner.document
        self.reporter = inliner.reporter
        self.language = inliner.language


# -- sftc-cli -------------------------------------------------------------------------------
class CommandLine(Directive):
    """Reference of the ``sftc`` command line, generated from :func:`sftc.cli.build_parser`
    (every subcommand: usage, description, each argument with its default and help)."""

    has_content = False

    @staticmethod
    def _rows(parser):
        import argparse

        rows = []
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            if action.option_strings:
                names = ", ".join(f"``{s}``" for s in action.option_strings)
                if action.nargs != 0:
                    metavar = action.metavar or (
                        "{" + ",".join(map(str, action.choices)) + "}" if action.choices
                        else action.dest.upper())
                    names += f" ``{metavar}``"
            else:
                names = f"``{action.metavar or action.dest}``"
            default = action.default
            if default in (None, argparse.SUPPRESS) or action.nargs == 0:
                default = ""
            else:
                default = f"``{default!r}``"
            help_ = (action.help or "").replace("%(default)s", str(action.default))
            if action.choices and action.option_strings and action.metavar:
                help_ += " (one of " + ", ".join(f"``{c}``" for c in action.choices) + ")"
            rows.append([names, default, _esc(help_)])
        return rows

    def run(self):
        import argparse

        from sftc.cli import build_parser

        root = build_parser()
        out = []
        parsers = [("sftc", root, None)]
        for action in root._actions:
            if isinstance(action, argparse._SubParsersAction):
                helps = {ca.dest: ca.help for ca in action._choices_actions}
                parsers += [(f"sftc {name}", sub, helps.get(name))
                            for name, sub in action.choices.items()]
        for title, parser, summary in parsers:
            lines = [title, "-" * len(title), "", ".. code-block:: text", ""]
            lines += ["   " + ln for ln in parser.format_usage().strip().splitlines()]
            lines.append("")
            for text in (summary, parser.description):
                if text:
                    lines += [text[0].upper() + text[1:].rstrip(".") + ".", ""]
            rows = self._rows(parser)
            if rows:
                lines += _list_table(["argument", "default", "meaning"], rows,
                                     widths=[30, 15, 55])
            if parser.epilog:
                lines += [".. code-block:: text", ""]
                lines += ["   " + ln for ln in parser.epilog.strip().splitlines()] + [""]
            out += _parse(self, lines)
        return out


# -- sftc-extras-table ----------------------------------------------------------------------
#: what each extra is for (the packages come from pyproject.toml)
EXTRA_PURPOSE = {
    "picos": 'the picos back-end (with CVXOPT): ``design_uio(..., backend="picos")``',
    "cvxopt": "the CVXOPT solver for cvxpy",
    "scs": "the SCS solver for cvxpy",
    "ekf": "filterpy, for the EKF/UKF baselines",
    "plot": "matplotlib, for the figures of ``sftc reproduce`` (:mod:`sftc.plot`)",
    "dask": "dask.distributed, for fault campaigns on a cluster",
    "fast": "numba: compiled kernels for closed-loop simulations and the MMP stepper",
    "progress": "tqdm progress bars",
    "pandas": "pandas, for results as data frames",
    "docs": "what this documentation needs to build",
    "test": "pytest and hypothesis",
    "all": "every extra except ``docs`` and ``test``",
}


class ExtrasTable(Directive):
    """The optional extras of ``pyproject.toml`` with their packages."""

    has_content = False

    def run(self):
        try:
            import tomllib
        except ImportError:  # Python 3.10
            import tomli as tomllib
        env = self.state.document.settings.env
        path = Path(env.srcdir).parent / "pyproject.toml"
        env.note_dependency(str(path))
        extras = tomllib.loads(path.read_text())["project"]["optional-dependencies"]
        rows = []
        for name, reqs in extras.items():
            pkgs = ", ".join(f"``{r}``" for r in reqs)
            rows.append([f"``{name}``", EXTRA_PURPOSE.get(name, ""), pkgs])
        return _parse(self, _list_table(["extra", "adds", "requirements"], rows,
                                        widths=[12, 48, 40]))


# -- references by any import path of a documented object ----------------------------------
def _import_path(path):
    """The object at dotted ``path`` (a module, then attributes), or None."""
    import importlib

    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except Exception:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _documented_index(env):
    """id(object) -> documented name, for the sftc objects of the py domain (cached)."""
    import inspect

    cache = getattr(env, "_sftc_documented", None)
    objects = env.get_domain("py").objects
    if cache is not None and cache[0] == len(objects):
        return cache[1]
    index = {}
    for name in sorted(objects, key=len):  # shortest (sftc.<name>) wins
        if not name.startswith("sftc"):
            continue
        obj = _import_path(name)
        if obj is None or not (inspect.isclass(obj) or inspect.isroutine(obj)
                               or inspect.ismodule(obj) or isinstance(obj, property)):
            continue
        index.setdefault(id(obj), name)
    env._sftc_documented = (len(objects), index)
    return index


def _resolve_alias(app, env, node, contnode):
    """Resolve a Python reference written with another valid import path of a documented
    object (``sftc.simulate.simulate_closed_loop`` for the documented
    ``sftc.simulate_closed_loop``, a name relative to the current module). A target that
    does not import, or that imports to an object without documentation (a private
    module), stays unresolved and warns."""
    import inspect

    from sphinx.util.nodes import make_refnode

    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    mod, cls = node.get("py:module"), node.get("py:class")
    candidates = []
    if mod and cls:
        candidates.append(f"{mod}.{cls}.{target}")
    if mod:
        candidates.append(f"{mod}.{target}")
    # the module that defines the object whose docstring holds the reference (its page
    # may be sftc.<name>, where relative names would otherwise be looked up in sftc)
    source = re.search(r"docstring of ([\w.]+)", str(node.source or ""))
    owner = _import_path(source.group(1)) if source else None
    if owner is None and mod and cls:
        owner = _import_path(f"{mod}.{cls}")
    if owner is not None:
        home = owner.__name__ if inspect.ismodule(owner) else getattr(owner, "__module__", None)
        if home:
            qual = getattr(owner, "__qualname__", "")
            if inspect.isclass(owner):
                candidates.append(f"{home}.{qual}.{target}")
            elif "." in qual:  # a method: its class
                candidates.append(f"{home}.{qual.rpartition('.')[0]}.{target}")
            candidates.append(f"{home}.{target}")
            if "." in home:
                candidates.append(f"{home.rpartition('.')[0]}.{target}")
    candidates += [target, f"sftc.{target}"]
    objects = env.get_domain("py").objects
    index = _documented_index(env)
    for cand in candidates:
        if not cand.startswith("sftc"):
            continue
        if cand in objects:  # documented under this very name (constants, attributes)
            entry = objects[cand]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id,
                                contnode, cand)
        obj = _import_path(cand)
        if obj is None:
            continue
        name = index.get(id(obj))
        if name is None:
            # a member (method, attribute) of a documented class: resolve the owner
            owner, _, member = cand.rpartition(".")
            owner_obj = _import_path(owner)
            owner_name = index.get(id(owner_obj)) if owner_obj is not None else None
            if owner_name and f"{owner_name}.{member}" in objects:
                name = f"{owner_name}.{member}"
        if name is None or name not in objects:
            continue
        entry = objects[name]
        return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id,
                            contnode, name)
    return None


# -- sftc-markdown -------------------------------------------------------------------------
_MD_IMAGE = re.compile(r"(!\[[^\]]*\]\()([^)\s]+)(\))")


_MD_VALUE = re.compile(r"\{\{(.+?)\}\}", re.S)


class ResultsNamespace(dict):
    """Values for ``{{ expression }}`` in a Markdown results page: every
    ``benchmark_<name>.json`` beside it is ``<name>`` (e.g. ``default``, ``noise_free``),
    with helpers to pick a result row and format numbers."""

    def __init__(self, folder):
        super().__init__()
        for path in sorted(Path(folder).glob("*.json")):
            key = path.stem.removeprefix("benchmark_")
            if key.isidentifier():
                self[key] = json.loads(path.read_text())

        def row(data, config, fault, estimator):
            for r in data["results"]:
                if (r["config"], r["fault"], r["estimator"]) == (config, fault, estimator):
                    return r
            raise KeyError(f"no result row {config}/{fault}/{estimator}")

        def rows(data, **match):
            return [r for r in data["results"]
                    if all(r[k] == v for k, v in match.items())]

        def stat(data, config, fault, estimator, key):
            value = row(data, config, fault, estimator)[key]
            return value["mean"] if isinstance(value, dict) else value

        def span(values, nd=2, unit=""):
            values = list(values)
            lo, hi = min(values), max(values)
            return (f"{lo:.{nd}g}{unit}" if f"{lo:.{nd}g}" == f"{hi:.{nd}g}"
                    else f"{lo:.{nd}g}-{hi:.{nd}g}{unit}")

        def total_runs(data):
            return sum(r["runs"] for r in data["results"])

        def total_failed(data):
            return sum(r["failed"] for r in data["results"])

        def thousands(n):
            return f"{int(n):,}".replace(",", " ")

        def _lines(name):
            return (Path(folder) / f"benchmark_{name}.md").read_text().splitlines()

        def block(name, start):
            """The contiguous block of lines of benchmark_<name>.md from the first line
            that starts with ``start`` (a generated table)."""
            lines = _lines(name)
            i = next(k for k, ln in enumerate(lines) if ln.startswith(start))
            j = next((k for k in range(i, len(lines)) if not lines[k].strip()), len(lines))
            return "\n".join(lines[i:j])

        def matching(name, start):
            """Every line of benchmark_<name>.md that starts with ``start``, one paragraph
            each."""
            return "\n\n".join(ln for ln in _lines(name) if ln.startswith(start))

        def vals(data, key, **match):
            return [r[key]["mean"] if isinstance(r[key], dict) else r[key]
                    for r in rows(data, **match)]

        def per_fault(data, key, num, den, config, faults, nd=2):
            """"fault ratio, ..." of key between estimators ``num`` and ``den``."""
            out = []
            for f in faults:
                a, b = stat(data, config, f, num, key), stat(data, config, f, den, key)
                out.append(f"{f} {a / b:.{nd}g}")
            return ", ".join(out)

        import numpy as np

        from sftc.plants import mmp

        self.update(vals=vals, per_fault=per_fault,
                    paper_L1_max=float(np.abs(np.asarray(mmp.PAPER_L1)).max()),
                    paper_F_max=float(np.abs(np.asarray(mmp.PAPER_F_N)).max()))
        self.update(row=row, rows=rows, stat=stat, span=span, total_runs=total_runs,
                    total_failed=total_failed, thousands=thousands, block=block,
                    matching=matching)


def _fill_values(text, folder, source):
    if "{{" not in text:
        return text
    ns = ResultsNamespace(folder)

    def value(match):
        expr = match.group(1).strip()
        try:
            return str(eval(expr, ns))
        except Exception as exc:
            raise ValueError(f"{source}: {{{{ {expr} }}}}: {type(exc).__name__}: {exc}")

    return _MD_VALUE.sub(value, text)


class Markdown(Directive):
    """Include a Markdown file written by another tool (MyST if available, else verbatim).

    Options ``:start-after:`` / ``:end-before:`` select a part of the file (as for
    ``include``). A leading level-1 heading is dropped (the page has its own), and image
    paths relative to the Markdown file are rewritten so that they resolve from the
    including page. The directive content is shown when the file does not exist.
    """

    required_arguments = 1
    has_content = True
    option_spec = {"start-after": directives.unchanged, "end-before": directives.unchanged}

    def _text(self, path, srcdir):
        text = path.read_text()
        if "start-after" in self.options and self.options["start-after"] in text:
            text = text.split(self.options["start-after"], 1)[1]
        if "end-before" in self.options and self.options["end-before"] in text:
            text = text.split(self.options["end-before"], 1)[0]
        lines = text.strip("\n").splitlines()
        if lines and lines[0].startswith("# "):
            lines = lines[1:]

        def fix(match):
            target = match.group(2)
            if "://" in target or target.startswith(("/", "#", "data:")):
                return match.group(0)
            absolute = (path.parent / target).resolve()
            try:
                rel = absolute.relative_to(Path(srcdir).resolve())
            except ValueError:
                return match.group(0)
            return f"{match.group(1)}/{rel.as_posix()}{match.group(3)}"

        return _MD_IMAGE.sub(fix, "\n".join(lines)) + "\n"

    def run(self):
        env = self.state.document.settings.env
        rel, path = env.relfn2path(self.arguments[0])
        path = Path(path)
        if not path.is_file():
            text = " ".join(self.content) or f"``{rel}`` has not been generated yet."
            return _note(self, text)
        env.note_dependency(str(path))
        for dep in path.parent.glob("*.json"):
            env.note_dependency(str(dep))
        try:
            text = _fill_values(self._text(path, env.srcdir), path.parent, rel)
        except ValueError as exc:
            raise self.error(str(exc))
        if "myst_parser" in env.app.extensions:
            # parse the prepared text with MyST: write it outside the source tree and
            # include it (include resolves relative paths against the including page)
            folder = _artifacts_dir(env) / "markdown"
            folder.mkdir(parents=True, exist_ok=True)
            copy = folder / (rel.replace("/", "_").replace("..", "up") or "file.md")
            if not copy.is_file() or copy.read_text() != text:
                copy.write_text(text)
            source = self.state.document.current_source
            target = os.path.relpath(copy, os.path.dirname(source))
            self.state_machine.insert_input(
                [f".. include:: {target}", "   :parser: myst_parser.sphinx_", ""], source)
            return []
        literal = nodes.literal_block(text.strip(), text.strip())
        literal["language"] = "markdown"
        return _note(self, f"From ``{path.name}`` (Markdown; install ``myst-parser`` to render "
                     "it):") + [literal]


# -- sftc-figure ---------------------------------------------------------------------------
class GeneratedFigure(Directive):
    """``.. figure::`` for an image generated during the build (gallery output)."""

    required_arguments = 1
    has_content = True
    option_spec = {"width": directives.unchanged, "alt": directives.unchanged}

    def run(self):
        env = self.state.document.settings.env
        rel, path = env.relfn2path(self.arguments[0])
        if not Path(path).is_file():
            return _note(self, f"Figure ``{rel}`` is produced by the gallery, which was not "
                         "executed in this build.")
        lines = [f".. figure:: /{rel}"]
        for key in ("width", "alt"):
            if key in self.options:
                lines.append(f"   :{key}: {self.options[key]}")
        lines.append("")
        lines += ["   " + c for c in self.content]
        return _parse(self, lines)


# -- API completeness ------------------------------------------------------------------------
#: public modules deliberately left out of the API reference (command-line front ends,
#: documented on the Getting started page)
UNDOCUMENTED_MODULES = {"sftc.cli", "sftc.benchmark"}


def _check_api_complete(app, env):
    """Warn (an error under -W) when a public name or module has no API page."""
    import importlib
    import pkgutil

    import sftc
    from sphinx.util import logging as sphinx_logging

    log = sphinx_logging.getLogger(__name__)
    docs = set(env.found_docs)
    for name in sftc.__all__:
        if not name.startswith("_") and f"gen_modules/sftc.{name}" not in docs:
            log.warning(f"sftc.{name} is in sftc.__all__ but has no API page; add it to "
                        "docs/api.rst", type="sftc", subtype="api")
    for mod in pkgutil.walk_packages(sftc.__path__, "sftc."):
        if any(part.startswith("_") for part in mod.name.split(".")):
            continue
        if mod.name in UNDOCUMENTED_MODULES or mod.name == "sftc.plants":
            continue
        if f"gen_modules/{mod.name}" in docs:
            continue
        # an implementation module whose public names its package re-exports (and
        # documents), e.g. sftc.baselines.kalman
        module = importlib.import_module(mod.name)
        parent = importlib.import_module(mod.name.rpartition(".")[0])
        names = set(getattr(module, "__all__", ()))
        if (names and names <= set(getattr(parent, "__all__", ()))
                and f"gen_modules/{parent.__name__}" in docs):
            continue
        log.warning(f"module {mod.name} has no API page; add it to the module list of "
                    "docs/api.rst", type="sftc", subtype="api")


def _artifacts_env(app):
    folder = Path(app.doctreedir) / "sftc_artifacts"
    folder.mkdir(parents=True, exist_ok=True)
    os.environ["SFTC_DOCS_ARTIFACTS"] = str(folder)


def _public_bases(app, name, obj, options, bases):
    """Show a private base class (``_AugmentedKalman``) as its own public bases."""
    i = 0
    while i < len(bases):
        if bases[i].__name__.startswith("_"):
            bases[i:i + 1] = [b for b in bases[i].__bases__ if b not in bases] or []
        else:
            i += 1
    if not bases:
        bases.append(object)


def _tagged_math_unwrapped(app, doctree):
    """Display math with an explicit ``\\tag{..}`` (the paper's equation numbers, sftc's
    (S1), ...) is emitted as plain ``\\[ .. \\]``: Sphinx wraps any block containing
    ``\\\\`` (a matrix row) in ``split``, where MathJax refuses ``\\tag``."""
    for node in doctree.findall(nodes.math_block):
        text = node.astext()
        if "\\tag{" not in text or node.get("no-wrap", node.get("nowrap", False)):
            continue
        parts = [part.strip() for part in text.split("\n\n") if part.strip()]
        node["no-wrap"] = node["nowrap"] = True  # Sphinx 9 reads no-wrap, older nowrap
        node.children = [nodes.Text("\n".join(f"\\[{part}\\]" for part in parts))]


def setup(app):
    _install_intersphinx_filter()
    _artifacts_env(app)
    app.connect("autodoc-process-docstring", _skip_numpydoc_for_modules, priority=400)
    app.connect("autodoc-process-docstring", _show_short_values, priority=400)
    app.connect("autodoc-process-docstring", _patch_docstrings, priority=300)
    app.connect("env-check-consistency", _check_api_complete)
    app.connect("missing-reference", _resolve_alias)
    app.connect("autodoc-process-bases", _public_bases)
    app.connect("doctree-read", _tagged_math_unwrapped)
    app.add_directive("sftc-parameter-table", ParameterTable)
    app.add_directive("sftc-reproduction", Reproduction)
    app.add_directive("sftc-markdown", Markdown)
    app.add_directive("sftc-figure", GeneratedFigure)
    app.add_directive("sftc-solver-table", SolverTable)
    app.add_directive("sftc-compute", Compute)
    app.add_role("sftc", _value_role)
    app.add_directive("sftc-cli", CommandLine)
    app.add_directive("sftc-extras-table", ExtrasTable)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
