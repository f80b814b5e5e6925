"""sftc's compiled kernels are cached in a per-user directory, never in the package.

The numba tests run a small kernel in a fresh interpreter (the cache locator is chosen
when a kernel is decorated, once per process) with ``SFTC_CACHE_DIR`` in a temporary
directory, and read back numba's own statistics and the files written.
"""

import json
import os
import subprocess
import sys

import pytest

import sftc
from sftc import _cache

PACKAGE_DIR = os.path.dirname(os.path.abspath(sftc.__file__))

# Compiles sftc._kernels' "uio_record" and "uio_step", checks the first against a numpy
# loop of the same recursion (19), and prints what numba and the warnings say.
SCRIPT = r"""
import json, sys, warnings
import numpy as np
import abc
import numba.core.caching as caching
for change in sys.argv[1:]:  # simulate a numba whose private caching API changed
    if change == "new-abstract-method":  # locators must implement one more method
        caching._CacheLocator.get_origin = abc.abstractmethod(lambda self: None)
        abc.update_abstractmethods(caching._CacheLocator)
    elif change != "lost-dir":  # a class renamed or removed
        delattr(caching, change)
from sftc import _cache, _kernels
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always", _cache.KernelCacheWarning)
    rec = _kernels.get("uio_record")
    _kernels.get("uio_step")
    if "lost-dir" in sys.argv[1:]:  # the directory is gone between decoration and save
        import shutil
        shutil.rmtree(rec.stats.cache_path)
        open(rec.stats.cache_path, "w").close()
    rng = np.random.default_rng(0)
    nb, p, m, T = 3, 2, 1, 6
    SA, L1, Cb = 0.3 * rng.standard_normal((nb, nb)), rng.standard_normal((nb, p)), \
        rng.standard_normal((p, nb))
    SB, L = rng.standard_normal((nb, m)), rng.standard_normal((nb, p))
    Y, U, z0 = rng.standard_normal((p, T)), rng.standard_normal((m, T)), rng.standard_normal(nb)
    Z = np.empty((nb, T))
    rec(SA, L1, Cb, SB, L, Y, U, z0, Z)
    z, ref = z0.copy(), np.empty((nb, T))
    for k in range(T):
        ref[:, k] = z
        z = SA @ z - L1 @ (Cb @ z) + SB @ U[:, k] + L @ Y[:, k]
st = rec.stats
print(json.dumps({
    "err": float(np.max(np.abs(Z - ref))),
    "cache_path": st.cache_path,
    "hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
    "warnings": [str(w.message) for w in caught
                 if issubclass(w.category, _cache.KernelCacheWarning)],
    "other_warnings": [f"{w.category.__name__}: {w.message}" for w in caught
                       if not issubclass(w.category, _cache.KernelCacheWarning)],
}))
"""


def _numba_files(root):
    """{path: mtime} of numba's index and data files below ``root``."""
    out = {}
    for d, _, files in os.walk(root):
        for f in files:
            if f.endswith((".nbi", ".nbc")):
                path = os.path.join(d, f)
                out[path] = os.stat(path).st_mtime_ns
    return out


def _run(sftc_cache_dir, numba_cache_dir=None, change=()):
    pytest.importorskip("numba")
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES", "NUMBA_DISABLE_JIT")}
    env["SFTC_CACHE_DIR"] = str(sftc_cache_dir)
    if numba_cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(numba_cache_dir)
    before = _numba_files(PACKAGE_DIR)
    # run from the folder holding this sftc, so that `python -c` imports the same one
    proc = subprocess.run([sys.executable, "-c", SCRIPT, *change], env=env,
                          cwd=os.path.dirname(PACKAGE_DIR), capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    # a numpy loop of three 3 x 3 products and sums per step: rounding, ~1e-15
    assert out["err"] < 1e-12, out
    # nothing written into the installed package, whatever the locator chose
    assert _numba_files(PACKAGE_DIR) == before
    return out


# ---------------------------------------------------------------------------------------
# the directory (no numba needed)
# ---------------------------------------------------------------------------------------

def test_user_cache_dir_follows_each_platform():
    home = "/home/u"
    assert _cache.user_cache_dir("linux", {}, home) == os.path.join(home, ".cache", "sftc")
    assert _cache.user_cache_dir("linux", {"XDG_CACHE_HOME": "/xdg"}, home) == \
        os.path.join("/xdg", "sftc")
    # the XDG specification: a relative XDG_CACHE_HOME is invalid and ignored
    assert _cache.user_cache_dir("linux", {"XDG_CACHE_HOME": "rel"}, home) == \
        os.path.join(home, ".cache", "sftc")
    assert _cache.user_cache_dir("freebsd13", {}, home) == os.path.join(home, ".cache", "sftc")
    assert _cache.user_cache_dir("darwin", {"XDG_CACHE_HOME": "/xdg"}, home) == \
        os.path.join(home, "Library", "Caches", "sftc")
    assert _cache.user_cache_dir("win32", {"LOCALAPPDATA": "C:/L"}, home) == \
        os.path.join("C:/L", "sftc", "Cache")
    assert _cache.user_cache_dir("win32", {}, home) == \
        os.path.join(home, "AppData", "Local", "sftc", "Cache")


def test_sftc_cache_dir_overrides_and_is_made_absolute(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SFTC_CACHE_DIR", "rel")
    assert _cache.cache_root() == str(tmp_path / "rel")
    assert _cache.numba_cache_dir() == str(tmp_path / "rel" / "numba" / sftc.__version__)
    assert _cache.kernel_source_dir() == str(tmp_path / "rel" / "kernels")
    monkeypatch.setenv("SFTC_CACHE_DIR", "")  # empty: as unset
    assert _cache.cache_root() == _cache.user_cache_dir()
    monkeypatch.delenv("SFTC_CACHE_DIR")
    assert _cache.cache_root() == _cache.user_cache_dir()


def test_njit_refuses_a_cache_option():
    pytest.importorskip("numba")
    with pytest.raises(TypeError, match="cache="):
        _cache.njit(test_njit_refuses_a_cache_option, cache=True)


# ---------------------------------------------------------------------------------------
# numba's files (a fresh interpreter each)
# ---------------------------------------------------------------------------------------

def test_kernel_cache_is_written_to_and_read_from_sftc_cache_dir(tmp_path):
    first = _run(tmp_path)
    version_dir = os.path.join(str(tmp_path), "numba", sftc.__version__)
    # numba's per-source subfolder: the folder's name and the sha1 of its path
    assert os.path.dirname(first["cache_path"]) == version_dir
    assert os.path.basename(first["cache_path"]).startswith("sftc_")
    assert (first["hits"], first["misses"], first["warnings"]) == (0, 1, [])
    files = _numba_files(str(tmp_path))
    assert any(f.endswith(".nbi") and "_uio_record" in f for f in files)
    assert any(f.endswith(".nbc") and "_uio_record" in f for f in files)
    assert all(f.startswith(version_dir + os.sep) for f in files)
    # a second process loads the compiled kernel instead of compiling it
    second = _run(tmp_path)
    assert (second["hits"], second["misses"]) == (1, 0)
    assert second["cache_path"] == first["cache_path"]


def test_numba_cache_dir_set_by_the_user_comes_first(tmp_path):
    out = _run(tmp_path / "sftc", numba_cache_dir=tmp_path / "numba")
    assert out["cache_path"].startswith(str(tmp_path / "numba") + os.sep)
    assert out["warnings"] == []
    assert _numba_files(str(tmp_path / "numba"))
    assert not os.path.exists(tmp_path / "sftc" / "numba")


def test_unwritable_cache_dir_compiles_without_cache_and_warns_once(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    # a directory below a regular file cannot be made, even by root
    out = _run(blocker / "cache")
    assert len(out["warnings"]) == 1, out  # two kernels, their helpers: one warning
    assert "not cached on disk" in out["warnings"][0]
    assert out["hits"] == 0
    assert _numba_files(str(tmp_path)) == {}


def test_cache_dir_lost_after_decoration_compiles_and_warns_once(tmp_path):
    out = _run(tmp_path, change=("lost-dir",))
    assert len(out["warnings"]) == 1, out
    assert "cannot use" in out["warnings"][0]
    assert (out["hits"], out["misses"]) == (0, 1)
    assert _numba_files(str(tmp_path)) == {}


@pytest.mark.parametrize("change", ["_CacheLocator", "_SourceFileBackedLocatorMixin",
                                    "CompileResultCacheImpl", "new-abstract-method"])
def test_changed_numba_internals_leave_kernels_compiled_without_cache(tmp_path, change):
    out = _run(tmp_path, change=(change,))
    assert len(out["warnings"]) == 1, out
    assert "not cached on disk" in out["warnings"][0]
    assert out["hits"] == 0
    assert _numba_files(str(tmp_path)) == {}
