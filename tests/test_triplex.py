"""The triplex case-study configuration (issue 11 item 4): the whole 15-s scenario once."""

import numpy as np
import pytest

from sftc.casestudy.triplex import FALSE_ALARM, build_triplex
from sftc.metrics import isolation_metrics


@pytest.fixture(scope="module")
def triplex():
    from sftc.casestudy import run_case_study

    return run_case_study(("triplex",))["triplex"]


def test_the_bank_isolates_the_unknown_faulty_sensor_and_compensates_it(triplex):
    cases = {(c["sftc"], c["disturbance"]): c for c in triplex["cases"]}
    assert len(cases) == 4
    faulty = triplex["faulty_sensor"]
    assert faulty == int(np.random.default_rng(0).integers(3))  # drawn with the seed
    assert f"sensor {faulty}" in triplex["config"]["notes"][0]
    for (on, dd), c in cases.items():
        assert c["faulty_sensor"] == faulty and c["isolated_correctly"]
        assert c["time_to_isolate"] <= 0.1
        assert c["isolation_accuracy"] > 0.99 and c["wrong_isolation"] < 1e-3
        # the bank's rate on the fault-free physical loop, noise model only: near target
        assert 0.5 * FALSE_ALARM <= c["false_alarm_rate"] <= 2 * FALSE_ALARM
        if on:
            assert c["fault_rejection"] <= 0.05 and c["goals"]["met"]
        else:
            assert c["fault_rejection"] > 0.9  # the fault reaches the position unchecked


def test_the_report_states_isolation_and_isolability(triplex):
    from sftc.casestudy.reproduce import tables, to_json

    text = tables({"triplex": triplex})
    assert "isolated correctly True" in text and "goals met: True" in text
    doc = to_json({"triplex": triplex})
    assert set(doc["certificates"]["triplex"]) == {"member[0]", "member[1]", "member[2]"}
    assert {"isolated_correctly", "time_to_isolate", "fault_rejection"} <= set(doc["cases"][0])


def test_dual_sensor_report_says_its_sensors_are_not_isolable():
    from sftc.casestudy import build_configuration

    notes = build_configuration("dual-sensor").notes
    assert any("isolability of its two sensors: Not isolable" in n and "third sensor" in n
               for n in notes)
    assert "Isolable" in build_triplex().notes[0]


def test_isolation_metrics():
    t = np.arange(8) * 0.5
    s = np.array([0, 0, 1, 1, 1, 1, 0, 0.0])
    m = isolation_metrics(t, np.array([-1, -1, -1, 1, 0, 0, 0, -1]), s, 0, 1.0)
    assert m["isolated_correctly"] and m["time_to_isolate"] == 1.0
    assert m["isolation_accuracy"] == 0.5 and m["wrong_isolation"] == 1 / 8
    m = isolation_metrics(t, np.array([-1, -1, 1, 1, 1, 0, -1, -1]), s, 0, 1.0)
    assert not m["isolated_correctly"]
    m = isolation_metrics(t, np.full(8, -1), s, 2, 1.0)
    assert not m["isolated_correctly"] and np.isnan(m["time_to_isolate"])


def test_bad_arguments_are_refused_before_the_design():
    from sftc.casestudy.triplex import triplex_model

    with pytest.raises(ValueError, match="substeps must be None .* or an int >= 1; found 0"):
        build_triplex(substeps=0)
    with pytest.raises(TypeError, match="params must be an MMPParameters or None; found int"):
        triplex_model(params=5)



def test_isolation_metrics_refuses_bad_arguments():
    t = np.arange(6) * 0.1
    s = np.array([0, 0, 1, 1, 1, 0.0])
    with pytest.raises(ValueError, match=r"isolated must be 6 ints \(as timepts\)"):
        isolation_metrics(t, np.array([-1, 2]), s, 2, 0.2)  # was an IndexError
    with pytest.raises(ValueError, match=r"s must have shape \(6,\)"):
        isolation_metrics(t, np.full(6, -1), s[:4], 2, 0.2)
    with pytest.raises(ValueError, match="faulty must be a sensor index, an int >= 0; "
                                         "found -1"):
        isolation_metrics(t, np.full(6, -1), s, -1, 0.2)
    with pytest.raises(ValueError, match="onset must be finite; found nan"):
        isolation_metrics(t, np.full(6, -1), s, 2, float("nan"))
