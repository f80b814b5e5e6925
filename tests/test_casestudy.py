import json
import subprocess
import sys

import numpy as np
import pytest

from sftc import casestudy


@pytest.fixture(scope="module")
def paper():
    return casestudy.run_configuration("paper")


def _case(res, sftc, d):
    return next(c for c in res["cases"] if c["sftc"] == sftc and c["disturbance"] == d)


def test_paper_goals(paper):
    """Issue goals: paper config with SFTC, max|y_r - x| <= 0.03 (d = 0), <= 0.06 (d)."""
    for d, bound in ((False, 0.03), (True, 0.06)):
        case = _case(paper, True, d)
        assert not case["certified"]
        assert all(w["max_abs_error"] <= bound for w in case["windows"]), case["windows"]
    # the 9-15 s window the paper reports as 0.7515 is as good as the others here
    assert _case(paper, True, False)["windows"][3]["max_abs_error"] < 0.03


def test_paper_exact_model_reconstructs_fault(paper):
    """Exact model, known initial state, d = 0: the open-loop observer's shat = s."""
    assert _case(paper, True, False)["fault_estimate_rmse"] < 1e-9
    # with the disturbance the open-loop observer drifts (NOTES: an error stays for ever)
    assert _case(paper, True, True)["fault_estimate_rmse"] > 1e-3


def test_paper_without_sftc_follows_fault(paper):
    case = _case(paper, False, False)
    assert case["fault_rejection"] > 0.9
    assert case["windows"][2]["max_abs_error"] > 1.5


def test_dual_sensor_configuration_is_certified():
    cfg = casestudy.build_configuration("dual-sensor")
    assert cfg.certified and cfg.observer.certificate.ok
    assert cfg.observer.gamma > 0


def test_unknown_configuration():
    with pytest.raises(ValueError, match="configuration must be one of 'paper'"):
        casestudy.build_configuration("triple")


def test_reproduce_quick_smoke(tmp_path):
    """`sftc reproduce --quick` end to end; checks the issue's goals in the JSON."""
    out = tmp_path / "out"
    js = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, "-m", "sftc.cli", "reproduce", "--quick",
                           "--no-theorem2", "--out", str(out), "--json", str(js)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "### paper" in proc.stdout and "Table 2" in proc.stdout
    data = json.loads(js.read_text())
    assert {"cases", "paper"} <= set(data)
    assert len(data["cases"]) == 4 * len(casestudy.CONFIGURATIONS)
    for c in data["cases"]:
        assert {"config", "disturbance", "sftc", "certified", "windows", "fault_rejection",
                "fault_estimate_rmse"} <= set(c)
        assert [(w["t0"], w["t1"]) for w in c["windows"]] == [(0.2, 5.0), (5.0, 9.0),
                                                              (0.2, 9.0), (9.0, 15.0)]
    dual = [c for c in data["cases"] if c["config"] == "dual-sensor"]
    for c in dual:
        assert c["certified"]
        if c["sftc"]:
            assert c["fault_rejection"] <= 0.05
        else:
            assert c["fault_rejection"] >= 0.5
    assert (out / "report.md").exists()


def test_dual_sensor_figure_shows_absolute_position_estimate(tmp_path, monkeypatch):
    """Issue 14 finding 8: the estimate was drawn as a deviation from the 1.5 mm operating
    point next to the absolute position (it read as a broken estimator)."""
    pytest.importorskip("matplotlib")
    from sftc import plot

    res = casestudy.run_configuration("dual-sensor")
    sig, est = res["signals"], res["position_estimate"]
    on = [c["run"] for c in res["cases"] if c["sftc"]]
    # absolute: within the observer's error of the true position (not 1.5 mm below it)
    assert np.max(np.abs(est[on] - sig.position[on])) < 0.05
    drawn = {}
    real_save = plot._plt().Figure.savefig

    def spy(fig, path, **kw):
        for ax in fig.axes:
            for line in ax.get_lines():
                drawn.setdefault((str(path), line.get_label()), []).append(line.get_ydata())
        return real_save(fig, path, **kw)

    monkeypatch.setattr(plot._plt().Figure, "savefig", spy)
    plot.case_study_figures(res, str(tmp_path), "dual")
    key = next(k for k in drawn if "fig5" in k[0] and k[1].startswith("estimated position"))
    np.testing.assert_allclose(drawn[key][0], est[res["cases"][1]["run"]])


@pytest.mark.parametrize("kw, exc, match", [
    ({"params": "x"}, TypeError, "params must be an MMPParameters or None; found str"),
    ({"nsensors": "2"}, ValueError, "nsensors must be an int >= 1; found '2'"),
    ({"nsensors": 0}, ValueError, "nsensors must be an int >= 1; found 0"),
    ({"nsensors": 2.7}, ValueError, "nsensors must be an int >= 1; found 2.7"),
    # substeps=0 silently became the default (``substeps or DEFAULT_SUBSTEPS``)
    ({"substeps": 0}, ValueError, "substeps must be None .* or an int >= 1; found 0"),
    ({"substeps": 2.5}, ValueError, "substeps must be None .* or an int >= 1; found 2.5"),
])
def test_mmp_plant_refuses_bad_arguments(kw, exc, match):
    with pytest.raises(exc, match=match):
        casestudy.MMPPlant(**kw)


def test_case_study_entry_points_refuse_bad_arguments():
    with pytest.raises(ValueError, match="substeps must be None .* found 'x'"):
        casestudy.build_configuration("paper", substeps="x")
    with pytest.raises(TypeError, match="params must be an MMPParameters or None"):
        casestudy.dual_sensor_model(params=1)
    with pytest.raises(TypeError, match="configs must be a sequence of configuration "
                                        "names; found NoneType"):
        casestudy.run_case_study(None)
    with pytest.raises(ValueError, match="workers must be None or an int >= 1; found 'x'"):
        casestudy.run_case_study(("paper",), workers="x")
