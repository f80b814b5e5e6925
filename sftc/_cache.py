"""Where sftc keeps what it compiles: a per-user cache directory, never the package.

The compiled kernels (numba, the ``fast`` extra) of :mod:`sftc._kernels`,
:mod:`sftc.plants.mmp._kernels` and :mod:`sftc.baselines._batched_kernels` are cached on
disk so that compiling them (seconds to a minute) is paid once. numba's own ``cache=True``
writes into a ``__pycache__`` beside the source when that is writable, that is inside
the installed package: a later ``pip install -e`` of the same checkout then leaves
``site-packages/sftc/...`` behind as a namespace package that shadows the editable
install. So sftc's kernels are decorated with :func:`njit`, which gives each of them a
numba cache whose locator is sftc's directory:

- ``$SFTC_CACHE_DIR`` when set, else the platform's user cache directory
  (:func:`user_cache_dir`: ``$XDG_CACHE_HOME/sftc`` or ``~/.cache/sftc`` on Linux,
  ``~/Library/Caches/sftc`` on macOS, ``%LOCALAPPDATA%\\sftc\\Cache`` on Windows);
- numba's caches under ``numba/<sftc version>/<folder>_<sha1 of the folder's path>/``
  (the last part as numba names its own per-source subfolders): different sftc versions
  and different installations never share a file, and within one, numba's index checks
  the source file's stamp and numba's version;
- generated kernel sources (:func:`sftc._kernels.specialized`) under ``kernels/``.

Only sftc's functions are affected: no numba setting is changed. A user's own numba
settings come first: ``NUMBA_CACHE_DIR`` (numba's user-provided locator is tried before
sftc's) and, on numba >= 0.62, ``NUMBA_CACHE_LOCATOR_CLASSES``.

The locator subclasses numba's private caching classes (``numba.core.caching``, the same
from numba 0.59 to 0.68). Anything that fails there, a change in numba or a cache
directory that cannot be written, leaves the kernels compiled in memory only, with one
:class:`KernelCacheWarning` per process.
"""

import os
import sys
import warnings

from .exceptions import KernelCacheWarning

#: The environment variable that overrides :func:`user_cache_dir`.
ENV_VAR = "SFTC_CACHE_DIR"


def user_cache_dir(platform=None, environ=None, home=None):
    """The platform's per-user cache directory for sftc.

    Parameters
    ----------
    platform : str, optional
        ``sys.platform`` by default.
    environ : mapping, optional
        ``os.environ`` by default (``XDG_CACHE_HOME``, ``LOCALAPPDATA``).
    home : str, optional
        The user's home directory, ``~`` expanded by default.

    Returns
    -------
    str
        ``$XDG_CACHE_HOME/sftc`` (when that is an absolute path, as the XDG base
        directory specification requires) or ``~/.cache/sftc`` on Linux and other
        POSIX systems, ``~/Library/Caches/sftc`` on macOS,
        ``%LOCALAPPDATA%\\sftc\\Cache`` (or ``~\\AppData\\Local\\sftc\\Cache``) on
        Windows.
    """
    platform = sys.platform if platform is None else platform
    environ = os.environ if environ is None else environ
    home = os.path.expanduser("~") if home is None else home
    if platform.startswith("win"):
        base = environ.get("LOCALAPPDATA") or os.path.join(home, "AppData", "Local")
        return os.path.join(base, "sftc", "Cache")
    if platform == "darwin":
        return os.path.join(home, "Library", "Caches", "sftc")
    xdg = environ.get("XDG_CACHE_HOME", "")
    base = xdg if os.path.isabs(xdg) else os.path.join(home, ".cache")
    return os.path.join(base, "sftc")


def cache_root():
    """``$SFTC_CACHE_DIR`` (made absolute) when set and not empty, else :func:`user_cache_dir`."""
    chosen = os.environ.get(ENV_VAR)
    if chosen:
        return os.path.abspath(os.path.expanduser(chosen))
    return user_cache_dir()


def kernel_source_dir():
    """Where generated kernel sources are written: ``<cache_root>/kernels``."""
    return os.path.join(cache_root(), "kernels")


def numba_cache_dir():
    """Where numba caches sftc's kernels: ``<cache_root>/numba/<sftc version>``."""
    from ._version import __version__

    return os.path.join(cache_root(), "numba", __version__)


_WARNED = False


def _warn(reason, advice=None):
    global _WARNED
    if not _WARNED:
        _WARNED = True
        if advice is None:
            advice = (f"sftc's directory is {numba_cache_dir()}; if it cannot be written, "
                      f"set {ENV_VAR} to one that can")
        warnings.warn(f"sftc's compiled kernels are not cached on disk ({reason}); each "
                      f"process compiles them again. {advice}.", KernelCacheWarning,
                      stacklevel=4)


_CACHE_CLASS = None  # None: not built yet; False: numba's internals differ


def _build_cache_class():
    """A ``numba.core.caching.FunctionCache`` whose locators are numba's user-provided
    one (``NUMBA_CACHE_DIR``) and then sftc's directory (:func:`numba_cache_dir`)."""
    from numba.core import caching

    # _UserProvidedCacheLocator until numba 0.61
    user = getattr(caching, "UserProvidedCacheLocator", None)
    if user is None:
        user = caching._UserProvidedCacheLocator

    class SftcCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        """numba's user-provided locator with :func:`numba_cache_dir` as the directory:
        the source stamp and disambiguator of numba's source-file-backed locators."""

        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = os.path.join(numba_cache_dir(),
                                            self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self):
            return self._cache_path

    class SftcCacheImpl(caching.CompileResultCacheImpl):
        _locator_classes = [user, SftcCacheLocator]

    class SftcFunctionCache(caching.FunctionCache):
        _impl_class = SftcCacheImpl

        # numba raises when the directory it checked at decoration time can no longer
        # be read or written (it guards only Windows' EACCES): compile, don't cache
        def load_overload(self, sig, target_context):
            try:
                return super().load_overload(sig, target_context)
            except OSError as exc:
                self._lost(exc)
                return None

        def save_overload(self, sig, data):
            try:
                super().save_overload(sig, data)
            except OSError as exc:
                self._lost(exc)

        def _lost(self, exc):
            self.disable()
            _warn(f"cannot use {self.cache_path}: {exc}")

    return SftcFunctionCache


def _cache_class():
    global _CACHE_CLASS
    if _CACHE_CLASS is None:
        try:
            _CACHE_CLASS = _build_cache_class()
        except Exception as exc:  # any change of numba's private caching API
            _CACHE_CLASS = False
            import numba

            _warn(f"{exc!r}", f"numba {numba.__version__}'s caching internals differ from "
                  "those of numba 0.59-0.68, which this sftc knows")
    return _CACHE_CLASS or None


def njit(py_func, **options):
    """``numba.njit(**options)(py_func)`` cached in sftc's directory (see the module).

    Parameters
    ----------
    py_func : function
        A module-level function (numba caches only functions backed by a source file).
    **options
        Options of ``numba.njit`` (``fastmath=``, ``parallel=``, ...); not ``cache=``.

    Returns
    -------
    numba dispatcher
        Without an on-disk cache (and one :class:`KernelCacheWarning` per process) when
        no directory can be written or numba's caching internals differ; the function
        itself under ``NUMBA_DISABLE_JIT=1``.
    """
    if "cache" in options:
        raise TypeError("njit: the cache is sftc's; do not pass cache=")
    import numba

    disp = numba.njit(**options)(py_func)
    if not hasattr(disp, "enable_caching"):  # NUMBA_DISABLE_JIT: the Python function
        return disp
    cls = _cache_class()
    if cls is None:
        return disp
    try:
        cache = cls(py_func)
    except Exception as exc:  # no writable directory (RuntimeError), or numba changed
        _warn(str(exc))
    else:
        disp._cache = cache  # what numba's Dispatcher.enable_caching() assigns
    return disp
