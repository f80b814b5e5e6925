"""sftc benchmark's trajectories figure plots the example runs as the campaign simulated
them (run_campaign(keep_signals=...)), the same runs a re-simulation gives."""

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import sftc.campaign  # noqa: E402
from sftc.benchmark import example_runs, plot_trajectories  # noqa: E402
from sftc.campaign import Campaign, CampaignResults, run_campaign, simulate_run  # noqa: E402

CAMPAIGN = Campaign(configs=("dual-sensor", "paper"), estimators=("uio", "ekf", "none"),
                    faults=("bias", "paper"), seeds=3, t_final=0.5)


@pytest.fixture(scope="module")
def kept():
    return run_campaign(CAMPAIGN, progress=False, keep_signals=example_runs(CAMPAIGN))


def lines(fig):
    """Every plotted line of a figure: (axes index, label, x, y)."""
    return [(i, ln.get_label(), np.asarray(ln.get_xdata()), np.asarray(ln.get_ydata()))
            for i, ax in enumerate(fig.axes) for ln in ax.get_lines()]


def test_the_example_runs_are_those_of_the_figure():
    assert example_runs(CAMPAIGN, 2) == [(c, e, "paper", 2) for c in CAMPAIGN.configs
                                         for e in CAMPAIGN.estimators]


def test_kept_signals_plot_without_simulating_again(kept, monkeypatch):
    assert set(kept.signals) == set(example_runs(CAMPAIGN))
    assert all("signals" not in r for r in kept)  # taken off the rows

    def no_simulation(*args, **kwargs):
        raise AssertionError("the example run was simulated again")

    monkeypatch.setattr(sftc.campaign, "simulate_run", no_simulation)
    fig = plot_trajectories(kept, CAMPAIGN)
    # per configuration: true fault + uio + ekf estimates; reference + three loops
    assert [len(ax.get_lines()) for ax in fig.axes] == [3, 3, 4, 4]
    assert not any(ax.texts for ax in fig.axes)  # no example reported as failed


def test_the_plotted_data_are_those_of_a_resimulation(kept):
    new = lines(plot_trajectories(kept, CAMPAIGN))
    # without kept signals the figure simulates every example run again (simulate_run)
    old = lines(plot_trajectories(CampaignResults(list(kept), campaign=CAMPAIGN), CAMPAIGN))
    assert [(i, lab) for i, lab, _, _ in new] == [(i, lab) for i, lab, _, _ in old]
    for (i, lab, x, y), (_, _, x0, y0) in zip(new, old):
        np.testing.assert_array_equal(x, x0)
        # the campaign simulated seed 0 in a batch of three, the re-simulation alone: the
        # batched estimator's products round differently (a few 1e-16 mm measured on the
        # EKF); the closed loop is stable, so that rounding stays far below 1e-9 of the
        # signal, while another run (other noise, 2 um) differs by about 1e-3 of it
        scale = max(np.abs(y0).max(), 1e-3)
        np.testing.assert_allclose(y, y0, rtol=0, atol=1e-9 * scale, err_msg=f"{i} {lab}")


def test_another_run_would_be_caught(kept):
    """The comparison above can fail: seed 1 is not seed 0 at that tolerance."""
    other = simulate_run(CAMPAIGN, "dual-sensor", "ekf", "paper", 1)["signals"].position[0]
    mine = kept.signals[("dual-sensor", "ekf", "paper", 0)]["position"]
    assert np.abs(other - mine).max() > 1e-6 * np.abs(mine).max()


def test_kept_signals_are_not_written_and_come_back_from_an_executor(tmp_path):
    c = Campaign(configs=("dual-sensor",), estimators=("uio",), faults=("bias",), seeds=2,
                 t_final=0.3)
    path = tmp_path / "runs.jsonl"
    with ThreadPoolExecutor(1) as ex:
        res = run_campaign(c, executor=ex, progress=False, results=str(path),
                           keep_signals=[("dual-sensor", "uio", "bias", 1)])
    assert list(res.signals) == [("dual-sensor", "uio", "bias", 1)]
    sig = res.signals[("dual-sensor", "uio", "bias", 1)]
    ref = simulate_run(c, "dual-sensor", "uio", "bias", 1)
    assert sig["position"].shape == sig["timepts"].shape == ref["timepts"].shape
    assert sig["shat"].shape == sig["true_fault"].shape == ref["true_fault"].shape
    assert "signals" not in path.read_text()
    assert all("signals" not in json.loads(line) for line in path.read_text().splitlines())


def test_keep_signals_must_name_runs_of_the_campaign():
    c = Campaign(configs=("dual-sensor",), estimators=("uio",), faults=("bias",), seeds=1,
                 t_final=0.1)
    with pytest.raises(ValueError, match=r"keep_signals must hold runs of the campaign.*"
                                         r"'ekf', 'bias', 0"):
        run_campaign(c, progress=False, keep_signals=[("dual-sensor", "ekf", "bias", 0)])
    with pytest.raises(ValueError, match="keep_signals.*found 'dual-sensor'"):
        run_campaign(c, progress=False, keep_signals=["dual-sensor"])


def test_the_box_collections_draw_what_boxplot_draws():
    """sftc.benchmark._boxes against matplotlib's own ax.boxplot (the oracle): the same
    box corners, whisker and cap segments, medians and fliers, to the last bit (both
    take matplotlib.cbook.boxplot_stats' numbers), the same x range; a NaN-only sample
    draws nothing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sftc.benchmark import _boxes

    rng = np.random.default_rng(7)
    data = [rng.lognormal(size=n) for n in (1, 5, 40)] + [[np.nan]] + [
        np.r_[rng.normal(size=30), 25.0]]  # one sample with a flier
    pos = [0, 1, 3, 4, 6]
    fig, (ax, ref) = plt.subplots(2)
    _boxes(ax, data, pos, ["C0", "C1", "C2", "C3", "C4"])
    bp = ref.boxplot(data, positions=pos, widths=0.7, patch_artist=True,
                     flierprops={"markersize": 2})
    boxes, whiskers, medians = ax.collections
    drawn = [i for i, d in enumerate(data) if np.isfinite(d).any()]
    assert len(boxes.get_paths()) == len(drawn) == 4
    for k, i in enumerate(drawn):
        # boxplot's box path: the rectangle's 4 corners (closed: first point again)
        want = bp["boxes"][i].get_path().vertices[:4]
        got = boxes.get_paths()[k].vertices[:4]
        assert {tuple(v) for v in got} == {tuple(v) for v in want}
        segs = [np.asarray(s) for s in whiskers.get_segments()[4 * k:4 * k + 4]]
        for seg, line in zip(segs, bp["whiskers"][2 * i:2 * i + 2] + bp["caps"][2 * i:2 * i + 2]):
            np.testing.assert_array_equal(seg, np.c_[line.get_xdata(), line.get_ydata()])
        med = bp["medians"][i]
        np.testing.assert_array_equal(np.asarray(medians.get_segments()[k]),
                                      np.c_[med.get_xdata(), med.get_ydata()])
    fliers = ax.get_lines()[0]
    np.testing.assert_array_equal(fliers.get_ydata(), np.concatenate(
        [bp["fliers"][i].get_ydata() for i in drawn]))
    assert fliers.get_ydata().tolist().count(25.0) == 1
    assert ax.get_xlim() == ref.get_xlim()
    np.testing.assert_allclose(boxes.get_facecolors()[:, 3], 0.6)
    plt.close(fig)
