"""Campaign files: a :class:`sftc.campaign.Campaign` written in TOML.

The top-level keys are the fields of :class:`~sftc.campaign.Campaign` (all optional;
omitted ones take the dataclass defaults); ``faults`` is an array whose items are a
fault kind (a string) or a table ``{name, kind, params}`` (:class:`FaultSpec`; ``name``
defaults to ``kind``, ``params`` are the generator's keyword arguments)::

    configs = ["paper"]
    estimators = ["uio", "ekf", "none"]
    seeds = 20                 # or a list of seeds
    t_final = 0.5

    [[faults]]
    kind = "bias"

    [[faults]]
    name = "big-bias"
    kind = "bias"
    params = { magnitude = 2.0 }

The file is parsed by :mod:`tomllib` (``tomli`` on Python 3.10) and validated before
any run: each error names the field (``faults[1].params.magnitud``) and the allowed
values or type. Only library fault kinds (:data:`sftc.faults.FAULTS`) and registered
estimators are accepted; nothing in the file is evaluated or imported.
"""

import dataclasses
import inspect
import math
import os

__all__ = ["CampaignFileError", "load_campaign", "campaign_from_dict"]


class CampaignFileError(ValueError):
    """An invalid campaign file; the message names the file and the field.

    Examples
    --------
    >>> try:
    ...     campaign_from_dict({"seeds": "x"})
    ... except CampaignFileError as e:
    ...     print(str(e)[:22], isinstance(e, ValueError))
    campaign: seeds: must True
    """


def _toml():
    try:
        import tomllib
    except ImportError:  # Python 3.10
        try:
            import tomli as tomllib
        except ImportError:
            raise ImportError("campaign files need tomllib (Python >= 3.11) or tomli: "
                              "pip install tomli") from None
    return tomllib


#: expected TOML type of each Campaign field: (python types, description)
_NUM = ((int, float), "a number")
_TYPES = {
    "configs": ((list,), "an array of names"),
    "estimators": ((list,), "an array of names"),
    "faults": ((list,), "an array of fault kinds or {name, kind, params} tables"),
    "seeds": ((int, list), "a number of seeds or an array of seeds"),
    "t_final": _NUM, "dt": _NUM, "disturbance_amplitude": _NUM,
    "measurement_noise": _NUM, "threshold": _NUM, "grace": _NUM, "fault_rate": _NUM,
    "disturbance": ((bool,), "true or false"),
    "randomize_faults": ((bool,), "true or false"),
    "batch_size": ((int,), "an integer"),
    "gap": ((str,), "a string"),
    "substeps": ((int,), "an integer"),
    "filter_substeps": ((int,), "an integer"),
    "kalman": ((str,), "a string"),
}


def _type_name(value):
    return {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)


def _fault_params(kind):
    """Allowed parameter names of a library fault kind (internal)."""
    from ..faults import FAULTS

    sig = inspect.signature(FAULTS[kind])
    return [n for n, p in sig.parameters.items()
            if n not in ("timepts", "seed") and p.kind in (p.POSITIONAL_OR_KEYWORD,
                                                            p.KEYWORD_ONLY)]


def _fault(i, item):
    from ._spec import FaultSpec
    from ..faults import FAULTS

    where = f"faults[{i}]"
    kinds = ", ".join(map(repr, FAULTS))
    if isinstance(item, str):
        item = {"kind": item}
    if not isinstance(item, dict):
        raise CampaignFileError(f"{where}: must be a fault kind ({kinds}) or a table "
                                f"{{name, kind, params}}; found {_type_name(item)}")
    unknown = sorted(set(item) - {"name", "kind", "params"})
    if unknown:
        raise CampaignFileError(f"{where}: unknown key {unknown[0]!r}; allowed keys: "
                                "'name', 'kind', 'params'")
    if "kind" not in item:
        raise CampaignFileError(f"{where}.kind: missing; one of {kinds}")
    kind = item["kind"]
    if not isinstance(kind, str) or kind not in FAULTS:
        raise CampaignFileError(f"{where}.kind: must be one of {kinds}; found {kind!r}")
    name = item.get("name", kind)
    if not isinstance(name, str) or not name:
        raise CampaignFileError(f"{where}.name: must be a non-empty string; found {name!r}")
    params = item.get("params", {})
    if not isinstance(params, dict):
        raise CampaignFileError(f"{where}.params: must be a table; found "
                                f"{_type_name(params)}")
    allowed = _fault_params(kind)
    for k, v in params.items():
        if k not in allowed:
            raise CampaignFileError(f"{where}.params.{k}: unknown parameter of the "
                                    f"{kind!r} fault; allowed: {', '.join(allowed)}")
        if isinstance(v, bool) or not isinstance(v, (int, float, str)) or (
                isinstance(v, float) and not math.isfinite(v)):
            raise CampaignFileError(f"{where}.params.{k}: must be a finite number (or a "
                                    f"string option); found {v!r}")
    return FaultSpec(name, kind, dict(params))


def campaign_from_dict(doc, source="campaign"):
    """Validate a parsed campaign document and build the :class:`Campaign`.

    Parameters
    ----------
    doc : dict
        As parsed from TOML (see the module docstring).
    source : str
        Prefix of error messages (the file name).

    Raises
    ------
    CampaignFileError
        Naming the field: unknown keys (with the allowed ones), wrong types, values
        outside the allowed ones (listed), and every check of :class:`Campaign`.

    Examples
    --------
    >>> c = campaign_from_dict({"configs": ["paper"], "seeds": 2, "faults": ["bias"]})
    >>> c.seeds, c.faults[0].name
    ((0, 1), 'bias')
    >>> campaign_from_dict({"seed": 2})
    Traceback (most recent call last):
    ...
    sftc.campaign._file.CampaignFileError: campaign: unknown key 'seed'; allowed keys: ...
    """
    from ..casestudy import CONFIGURATIONS
    from ._estimators import _FACTORIES
    from ._spec import Campaign

    fields = [f.name for f in dataclasses.fields(Campaign)]
    if not isinstance(doc, dict):
        raise CampaignFileError(f"{source}: must be a table of campaign fields")
    try:
        unknown = [k for k in doc if k not in fields]
        if unknown:
            raise CampaignFileError(f"unknown key {unknown[0]!r}; allowed keys: "
                                    f"{', '.join(fields)}")
        kw = {}
        for k, v in doc.items():
            types, want = _TYPES.get(k, ((object,), "any value"))
            if not isinstance(v, types) or (isinstance(v, bool) and bool not in types
                                            and object not in types):
                raise CampaignFileError(f"{k}: must be {want}; found {_type_name(v)} {v!r}")
            kw[k] = v
        for k, allowed in (("configs", tuple(CONFIGURATIONS)),
                           ("estimators", tuple(_FACTORIES))):
            for i, v in enumerate(kw.get(k, ())):
                if v not in allowed:
                    raise CampaignFileError(f"{k}[{i}]: must be one of "
                                            f"{', '.join(map(repr, allowed))}; found {v!r}")
            if k in kw:
                kw[k] = tuple(kw[k])
        if "seeds" in kw:
            seeds = kw["seeds"]
            if isinstance(seeds, int):
                if seeds < 1:
                    raise CampaignFileError(f"seeds: must be a positive number of seeds; "
                                            f"found {seeds}")
                seeds = range(seeds)
            else:
                for i, s in enumerate(seeds):
                    if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                        raise CampaignFileError(f"seeds[{i}]: must be a non-negative "
                                                f"integer; found {s!r}")
            kw["seeds"] = tuple(seeds)
        if "faults" in kw:
            kw["faults"] = tuple(_fault(i, f) for i, f in enumerate(kw["faults"]))
            if not kw["faults"]:
                raise CampaignFileError("faults: must hold at least one fault")
        return Campaign(**kw)
    except CampaignFileError as exc:
        if str(exc).startswith(f"{source}:"):
            raise
        raise CampaignFileError(f"{source}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise CampaignFileError(f"{source}: {exc}") from None


def load_campaign(path):
    """Read and validate a TOML campaign file; return its :class:`Campaign`.

    Raises
    ------
    CampaignFileError
        For a TOML syntax error (with its line and column) or an invalid field.
    FileNotFoundError
        If there is no such file.

    See Also
    --------
    Campaign : The campaign it returns.
    run_campaign : Run it.

    Examples
    --------
    >>> import os, tempfile
    >>> path = os.path.join(tempfile.mkdtemp(), "campaign.toml")
    >>> with open(path, "w") as fh:
    ...     _ = fh.write('configs = ["paper"]\\nfaults = ["bias"]\\nseeds = 2\\n')
    >>> c = load_campaign(path)
    >>> c.configs, c.seeds, c.faults[0].name
    (('paper',), (0, 1), 'bias')
    """
    tomllib = _toml()
    with open(os.fspath(path), "rb") as fh:
        try:
            doc = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise CampaignFileError(f"{path}: not valid TOML: {exc}") from None
    return campaign_from_dict(doc, source=str(path))
