"""Streaming results store of a campaign: one JSON Lines file, append-only, resumable.

File format (``FORMAT``, version ``VERSION``)
    UTF-8 JSON Lines, strict JSON (no ``NaN`` tokens). Line 1 is the header::

        {"format": "sftc-campaign-results", "version": 1, "sftc": "<version>",
         "created": "<UTC ISO time>", "campaign": {<campaign_description(campaign)>}}

    Every other line is one run's result dict (:data:`sftc.campaign.RESULT_FIELDS`),
    NaN written as ``null`` and +-inf as the strings ``"Infinity"`` / ``"-Infinity"``;
    :func:`read_results` restores them, so a run read back equals the run written.

Durability
    :class:`ResultsWriter` appends the runs of one finished task with a single
    ``os.write`` on an ``O_APPEND`` descriptor followed by ``os.fsync``: a ``kill -9``
    (or a crash) loses at most the tasks in flight, and can leave at most one partial
    last line. Reading ignores a partial (or otherwise unparseable) line with a
    :class:`ResultsFileWarning`, never an exception; resuming first truncates a partial
    last line so that new runs start on a line of their own.

Keys
    A run is identified by :func:`sftc.campaign.run_key` (configuration, estimator, fault,
    seed, campaign key). :func:`read_results` keeps the first line of each key, so a run
    written twice (a Dask task retried after its worker died, a resumed task) counts
    once.
"""

import datetime
import json
import math
import os
import warnings

__all__ = ["FORMAT", "VERSION", "ResultsFileError", "ResultsMismatchError",
           "ResultsFileWarning", "ResultsWriter", "campaign_description", "read_results",
           "check_results", "open_results"]

FORMAT = "sftc-campaign-results"
VERSION = 1

#: result fields that are text; every other field's ``null`` is read back as NaN
_TEXT_FIELDS = ("config", "estimator", "fault", "campaign_key", "status", "error")


class ResultsFileError(ValueError):
    """A results file that is not one (no or a foreign header, unknown version).

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "x.jsonl")
    >>> with open(path, "w") as fh:
    ...     _ = fh.write("hello\\n")
    >>> try:
    ...     read_results(path)
    ... except ResultsFileError as e:
    ...     print("not a results header" in str(e), isinstance(e, ValueError))
    True True
    """


class ResultsMismatchError(ValueError):
    """Resuming into a results file written by a campaign with other parameters.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> other = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.4)
    >>> try:
    ...     open_results(path, other, resume=True)
    ... except ResultsMismatchError as e:
    ...     print("t_final: file 0.3, campaign 0.4" in str(e))
    True
    """


class ResultsFileWarning(UserWarning):
    """A line of a results file was ignored (truncated by a crash, or corrupt).

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> with open(path, "a") as fh:                 # a line truncated by a crash
    ...     _ = fh.write('{"trunc')
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     header, runs = read_results(path)
    >>> [w.category.__name__ for w in caught], len(runs)
    (['ResultsFileWarning'], 1)
    """


def campaign_description(campaign):
    """Everything a campaign's results depend on, as plain JSON-able data.

    :meth:`Campaign.params` plus the cross product's axes (``configs``,
    ``estimators``, ``seeds``), normalised through JSON (tuples become lists).

    Examples
    --------
    >>> from sftc.campaign import Campaign
    >>> d = campaign_description(Campaign(configs=("paper",), seeds=2, t_final=0.3))
    >>> d["configs"], d["seeds"], d["t_final"]
    (['paper'], [0, 1], 0.3)
    """
    d = campaign.params()
    d.update(configs=list(campaign.configs), estimators=list(campaign.estimators),
             seeds=list(campaign.seeds))
    return json.loads(json.dumps(d, sort_keys=True, default=str))


def _encode(value):
    if isinstance(value, dict):
        return {str(k): _encode(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_encode(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalar
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    return value


def _decode_run(row):
    out = {}
    for k, v in row.items():
        if k not in _TEXT_FIELDS:
            if v is None:
                v = math.nan
            elif v == "Infinity":
                v = math.inf
            elif v == "-Infinity":
                v = -math.inf
        out[k] = v
    return out


def _dumps(obj):
    return json.dumps(_encode(obj), allow_nan=False, separators=(",", ":"))


def run_key(result):
    """The key of one run (config, estimator, fault, seed, key).

    ``(config, estimator, fault, seed, campaign_key)``.

    Examples
    --------
    >>> run_key({"config": "paper", "estimator": "uio", "fault": "bias", "seed": 3,
    ...          "campaign_key": "abc"})
    ('paper', 'uio', 'bias', 3, 'abc')
    """
    return (result["config"], result["estimator"], result["fault"], int(result["seed"]),
            result["campaign_key"])


class _Content:
    """What :func:`read_results` found (internal)."""

    def __init__(self, header, runs, good_end, size, ignored):
        self.header = header
        self.runs = runs
        self.good_end = good_end  # byte offset after the last complete line
        self.size = size
        self.ignored = ignored  # [(line number, reason)]


def _scan(path):
    with open(path, "rb") as fh:
        data = fh.read()
    lines = data.split(b"\n")
    tail = lines.pop()  # bytes after the last newline: b"" unless truncated
    header, runs, seen, ignored = None, [], set(), []
    good_end = 0
    for i, raw in enumerate(lines, start=1):
        good_end += len(raw) + 1
        if not raw.strip():
            if i == 1:
                raise ResultsFileError(f"{path}: line 1 is not a results header (empty)")
            continue
        try:
            obj = json.loads(raw.decode("utf-8"))
            if not isinstance(obj, dict):
                raise ValueError("not a JSON object")
        except (ValueError, UnicodeDecodeError) as exc:
            if i == 1:
                raise ResultsFileError(f"{path}: line 1 is not a results header ({exc})") \
                    from None
            ignored.append((i, f"not valid JSON ({exc})"))
            continue
        if i == 1:
            if obj.get("format") != FORMAT:
                raise ResultsFileError(f"{path} is not an sftc results file: its first line "
                                       f"has format {obj.get('format')!r}, expected {FORMAT!r}")
            if obj.get("version") != VERSION:
                raise ResultsFileError(f"{path}: results format version "
                                       f"{obj.get('version')!r}; this sftc reads version "
                                       f"{VERSION}")
            header = obj
            continue
        try:
            run = _decode_run(obj)
            key = run_key(run)
        except (KeyError, TypeError, ValueError) as exc:
            ignored.append((i, f"not a run ({type(exc).__name__}: {exc})"))
            continue
        if key not in seen:  # duplicates (a retried task) count once
            seen.add(key)
            runs.append(run)
    if tail.strip():
        n = len(lines) + 1
        if header is None and n == 1:
            ignored.append((1, "truncated header"))
        else:
            ignored.append((n, "truncated last line (the campaign was interrupted)"))
    return _Content(header, runs, good_end, len(data), ignored)


def _warn(path, ignored):
    for line, reason in ignored:
        warnings.warn(f"{path}: line {line} ignored: {reason}", ResultsFileWarning,
                      stacklevel=3)


def read_results(path):
    """Read a results file: ``(header, runs)``.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    header : dict or None
        The header line (None for a file killed before its header was complete).
    runs : list of dict
        One dict per distinct run key, in file order (first occurrence kept).

    Raises
    ------
    ResultsFileError
        If the first line is not an sftc results header, or of another version.

    Warns
    -----
    ResultsFileWarning
        For each ignored line (a truncated last line, a corrupt line).

    See Also
    --------
    run_campaign : Writes the file with results=.
    open_results : Create or resume a results file.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> header, runs = read_results(path)
    >>> header["campaign"]["t_final"], [(r["seed"], r["status"]) for r in runs]
    (0.3, [(0, 'ok')])
    """
    content = _scan(path)
    _warn(path, content.ignored)
    return content.header, content.runs


def _differences(found, wanted):
    """Human-readable differences of two campaign descriptions (internal)."""
    out = []
    for k in sorted(set(found) | set(wanted)):
        a, b = found.get(k, "<absent>"), wanted.get(k, "<absent>")
        if a == b:
            continue
        if k == "faults" and isinstance(a, list) and isinstance(b, list):
            fa = {f.get("name"): f for f in a if isinstance(f, dict)}
            fb = {f.get("name"): f for f in b if isinstance(f, dict)}
            for name in sorted(set(fa) | set(fb)):
                if fa.get(name) != fb.get(name):
                    out.append(f"fault {name!r}: file {fa.get(name, '<absent>')}, "
                               f"campaign {fb.get(name, '<absent>')}")
            if list(fa) != list(fb) and not any(o.startswith("fault ") for o in out):
                out.append(f"faults: file {list(fa)}, campaign {list(fb)}")
            continue
        if k == "seeds" and isinstance(a, list) and isinstance(b, list):
            a = f"{len(a)} seeds {a[:3]}{'...' if len(a) > 3 else ''}"
            b = f"{len(b)} seeds {b[:3]}{'...' if len(b) > 3 else ''}"
        out.append(f"{k}: file {a}, campaign {b}")
    return out


class ResultsWriter:
    """Append-only, fsync'ed writer of a results file.

    Use :func:`open_results` to create one; ``done`` holds the runs already in the
    file (``{run_key: result}``) when resuming.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> isinstance(w, ResultsWriter), w.done, len(read_results(path)[1])
    (True, {}, 1)
    """

    def __init__(self, path, fd, done):
        self.path = path
        self._fd = fd
        self.done = done

    def append(self, runs):
        """Append runs (one line each) in one write, then fsync.

        Examples
        --------
        >>> import os, tempfile
        >>> from sftc.campaign import Campaign
        >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
        >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
        >>> with open_results(path, c) as w:
        ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
        ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
        ...     w.append([])                              # nothing to write
        >>> [(r["seed"], r["status"]) for r in read_results(path)[1]]
        [(0, 'ok')]
        """
        runs = list(runs)
        if not runs:
            return
        data = "".join(_dumps(r) + "\n" for r in runs).encode("utf-8")
        view = memoryview(data)
        while view:
            n = os.write(self._fd, view)
            view = view[n:]
        os.fsync(self._fd)

    def close(self):
        """Close the file (idempotent).

        Examples
        --------
        >>> import os, tempfile
        >>> from sftc.campaign import Campaign
        >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
        >>> w = open_results(os.path.join(tempfile.mkdtemp(), "runs.jsonl"), c)
        >>> w.close()
        >>> w.close()                                     # a second call is harmless
        """
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _fsync_dir(path):
    try:
        fd = os.open(os.path.dirname(os.path.abspath(path)) or ".", os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def check_results(path, campaign, *, resume=False):
    """Check that a results file can take a campaign, without writing.

    Returns the file's scanned content to resume, or None when the file is to be
    (re)created: it does not exist, is empty, or holds only a truncated header.
    Raises as :func:`open_results`.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> len(check_results(path, c, resume=True).runs)
    1
    >>> check_results(os.path.join(tempfile.mkdtemp(), "new.jsonl"), c) is None
    True
    """
    path = os.fspath(path)
    if not (os.path.exists(path) and os.path.getsize(path) > 0):
        return None
    content = _scan(path)
    if content.header is None and not content.runs:
        return None  # killed while writing the header: start afresh
    if not resume:
        raise FileExistsError(f"results file {path} exists; resume it (--resume) or "
                              "choose another file (finished runs are never overwritten)")
    diffs = _differences(content.header["campaign"], campaign_description(campaign))
    if diffs:
        raise ResultsMismatchError(
            f"cannot resume {path}: it was written by a campaign with other parameters ("
            + "; ".join(diffs) + "). Use another results file, or the campaign of the file.")
    return content


def open_results(path, campaign, *, resume=False):
    """Open a results file for a campaign; return a :class:`ResultsWriter`.

    Parameters
    ----------
    path : str or os.PathLike
    campaign : Campaign
    resume : bool
        False: the file must not exist (or be empty); it is created with its header.
        True: an existing file's header must describe the same campaign
        (:func:`campaign_description`); its runs become ``ResultsWriter.done``,
        a truncated last line is cut off (with a warning). A missing file is created.

    Raises
    ------
    FileExistsError
        If the file has runs and ``resume`` is False (finished work is never
        overwritten).
    ResultsMismatchError
        If resuming a file written with other campaign parameters; the message lists
        each difference.
    ResultsFileError
        If the file is not an sftc results file.

    Examples
    --------
    >>> import os, tempfile
    >>> from sftc.campaign import Campaign
    >>> c = Campaign(configs=("paper",), faults=("bias",), seeds=1, t_final=0.3)
    >>> path = os.path.join(tempfile.mkdtemp(), "runs.jsonl")
    >>> with open_results(path, c) as w:
    ...     w.append([{"config": "paper", "estimator": "uio", "fault": "bias",
    ...                "seed": 0, "campaign_key": c.key("bias"), "status": "ok"}])
    >>> with open_results(path, c, resume=True) as w:   # the run is already done
    ...     len(w.done)
    1
    """
    path = os.fspath(path)
    content = check_results(path, campaign, resume=resume)
    exists = content is not None
    done = {}
    if exists:
        _warn(path, content.ignored)
        keys = {f.name: campaign.key(f.name) for f in campaign.faults}
        for r in content.runs:
            if keys.get(r["fault"]) == r["campaign_key"]:
                done[run_key(r)] = r
        if content.good_end < content.size:  # cut a truncated last line off
            with open(path, "r+b") as fh:
                fh.truncate(content.good_end)
                fh.flush()
                os.fsync(fh.fileno())
    if not exists:
        from ._version import __version__

        header = {"format": FORMAT, "version": VERSION, "sftc": __version__,
                  "created": datetime.datetime.now(datetime.timezone.utc).isoformat(
                      timespec="seconds"),
                  "campaign": campaign_description(campaign)}
        with open(path, "wb") as fh:
            fh.write((_dumps(header) + "\n").encode("utf-8"))
            fh.flush()
            os.fsync(fh.fileno())
        _fsync_dir(path)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    return ResultsWriter(path, fd, done)
