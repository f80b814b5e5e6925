"""Sphinx configuration of the sftc documentation.

Build from the repository root (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

or ``docs/build.sh``. Everything the build generates goes to ``docs/_build`` (HTML,
doctrees, the case-study numbers computed by the gallery), ``docs/auto_examples`` (the
executed gallery) and ``docs/gen_modules`` (autosummary stubs and gallery
back-references); all three are in ``.gitignore``. Nothing else in the source tree is
written.
"""

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))  # document the checkout, not a stale installed copy

# headless: the gallery and every figure use the Agg backend
os.environ.setdefault("MPLBACKEND", "Agg")

import sftc  # noqa: E402

project = "sftc"
author = "sftc developers"
copyright = "sftc developers, BSD-3-Clause"
version = release = sftc.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "sftc_docs",  # docs/_ext/sftc_docs.py: tables from the library, the intersphinx filter
]

# Optional: MyST renders Markdown files written by other tools (docs/results/*.md). Without
# it those files are shown verbatim (see the sftc-markdown directive in sftc_docs).
try:
    import myst_parser  # noqa: F401
except ImportError:
    pass
else:
    extensions.append("myst_parser")
    myst_enable_extensions = ["dollarmath"]
    suppress_warnings = ["myst.header"]  # a results page may start at any heading level

source_suffix = {".rst": "restructuredtext"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = [
    "_build", "Thumbs.db", ".DS_Store",
    # Markdown written by the campaign/benchmark tools is included, not a page itself
    "results/**",
    "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
    "auto_examples/*.json", "auto_examples/*.md5",
]
default_role = "py:obj"
pygments_style = "sphinx"
nitpicky = True  # every reference must resolve (docs/build.sh builds with -n -W)
# External names: they resolve through intersphinx when the inventories can be fetched,
# and render as plain text when they cannot (no network); only those are exempt. Every
# sftc name must resolve (sftc_docs also accepts any import path of a documented object).
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|control|cvxpy|scipy|filterpy|matplotlib|picos|dask|numba|tqdm"
               r"|pandas|collections|concurrent|multiprocessing|os|pathlib|typing|numbers"
               r"|tomllib|json|argparse|logging|warnings|dataclasses)(\..*)?"),
    (r"py:.*", r"(int|float|str|bool|dict|list|tuple|set|bytes|object|callable|None|True"
               r"|False|Exception|ValueError|TypeError|ImportError|RuntimeError"
               r"|AttributeError|KeyError|UserWarning|FloatingPointError|TimeoutError"
               r"|NotImplementedError|OSError|StopIteration)"),
    # a private mixin base of the Kalman filters (their to_iosystem), shown as a base class
    (r"py:class", r"sftc\.baselines\._iosystem\.KalmanIOSystem"),
]

# -- HTML ---------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"sftc {release}"
html_static_path = ["_static"]
html_css_files = ["sftc.css"]
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "secondary_sidebar_items": ["page-toc", "sourcelink"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version", "theme-version"],
}
html_sidebars = {"index": [], "getting_started": [], "benchmarks": []}
html_show_sourcelink = True

# -- autodoc / autosummary / numpydoc -----------------------------------------------------
autosummary_generate = True
autosummary_imported_members = False
autosummary_ignore_module_all = False  # modules are documented by their __all__
# the module template links the names that sftc re-exports to their sftc.<name> page
autosummary_context = {"sftc_toplevel": [n for n in sftc.__all__ if not n.startswith("_")]}
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"
autoclass_content = "class"
add_module_names = False

numpydoc_show_class_members = False  # the class template lists the methods itself
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = True
numpydoc_xref_aliases = {
    # numpydoc's defaults for these are :ref:/:term: roles or "python:"-prefixed
    # references into the python and numpy inventories: without the inventories the
    # first warn (and fail -W) and the second render as "python:float". Plain object
    # references resolve the same way when the inventories are there and degrade to the
    # bare name when they are not.
    "None": "None",
    "True": "True",
    "False": "False",
    "int": "int",
    "float": "float",
    "str": "str",
    "string": "str",
    "dict": "dict",
    "list": "list",
    "tuple": "tuple",
    "callable": "callable",
    "bool": "bool",
    "boolean": "bool",
    "array_like": "numpy.typing.ArrayLike",
    "array-like": "numpy.typing.ArrayLike",
    "iterable": "collections.abc.Iterable",
    "sequence": "collections.abc.Sequence",
    "generator": "collections.abc.Generator",
    "scalar": "numbers.Number",
    "StateSpace": "control.StateSpace",
    "control.StateSpace": "control.StateSpace",
    "TimeResponseData": "control.TimeResponseData",
    "control.TimeResponseData": "control.TimeResponseData",
    "NonlinearIOSystem": "control.NonlinearIOSystem",
    "ndarray": "numpy.ndarray",
    "Generator": "numpy.random.Generator",
    "numpy.random.Generator": "numpy.random.Generator",
    "DescriptorSystem": "sftc.DescriptorSystem",
    "Disk": "sftc.Disk",
    "Certificate": "sftc.Certificate",
    "UIOConditionsReport": "sftc.UIOConditionsReport",
    "UnknownInputObserver": "sftc.UnknownInputObserver",
    "LipschitzUIO": "sftc.LipschitzUIO",
    "FaultSignal": "sftc.faults.FaultSignal",
    "Scenario": "sftc.Scenario",
    "PID": "sftc.PID",
    "MMPParameters": "sftc.plants.mmp.MMPParameters",
    "ClosedLoopSignals": "sftc.simulate.ClosedLoopSignals",
    "Calibration": "sftc.residual_tests.Calibration",
    "MMPPlant": "sftc.casestudy.MMPPlant",
}
numpydoc_xref_ignore = {
    "optional", "default", "or", "of", "shape", "type", "N", "T", "n", "p", "q", "m",
    "d", "x", "object", "nd", "nx", "nu", "M", "h", "N0", "T0", "N1", "T1",
}

# -- intersphinx --------------------------------------------------------------------------
# Links to python-control, numpy, scipy, cvxpy, filterpy, matplotlib and Python. The
# inventories (objects.inv) are fetched over the network at build time and cached in the
# doctree directory for `intersphinx_cache_limit` days. Without network (CI runners
# behind a registry-only proxy, offline laptops) a fetch fails fast; Sphinx then logs
# "failed to reach any of the inventories" as an *untyped* warning, which
# `suppress_warnings` cannot select (Sphinx 7-9 give that message no type/subtype) and
# which -W would turn into a failure. sftc_docs therefore downgrades exactly that message
# to an info line (it is still printed); every other warning stays an error. References
# to external objects then render as plain text instead of links; nothing else changes.
# Set SFTC_DOCS_INTERSPHINX=0 to skip the fetch altogether.
intersphinx_mapping = {
    "python": ("https://docs.python.org/3", None),
    "numpy": ("https://numpy.org/doc/stable", None),
    "scipy": ("https://docs.scipy.org/doc/scipy", None),
    "control": ("https://python-control.readthedocs.io/en/0.10.2", None),
    "cvxpy": ("https://www.cvxpy.org", None),
    "filterpy": ("https://filterpy.readthedocs.io/en/latest", None),
    "matplotlib": ("https://matplotlib.org/stable", None),
}
if os.environ.get("SFTC_DOCS_INTERSPHINX", "1") == "0":
    intersphinx_mapping = {}
intersphinx_timeout = 10
intersphinx_cache_limit = 30
# documents and labels of other projects never shadow ours (objects of every domain still
# resolve through the inventories)
intersphinx_disabled_reftypes = ["std:doc", "std:label"]

# -- sphinx-gallery -----------------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": str(DOCS / "auto_examples"),
    "filename_pattern": r".*\.py$",  # execute every example
    "ignore_pattern": r"__init__\.py|/_",
    "within_subsection_order": "sftc_docs.ExampleOrder",
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "abort_on_example_error": False,  # run all, then fail the build listing every error
    "only_warn_on_example_error": False,
    "remove_config_comments": True,
    "doc_module": ("sftc",),
    "backreferences_dir": str(DOCS / "gen_modules" / "backreferences"),
    "download_all_examples": False,
    # sg_execution_times.rst would be written into docs/ (the source tree); the per
    # example times are printed in the build log instead
    "write_computation_times": False,
    "show_memory": False,
    "min_reported_time": 1,
    "capture_repr": ("_repr_html_", "__repr__"),
    "plot_gallery": "True",
}
