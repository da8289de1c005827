"""fmeanet.calibrate, OnlineCalibrator and simulate_events, against `fmeanet calibrate` and
`fmeanet simulate-events` on the same inputs."""
import json

import numpy as np
import pytest

import fmeanet
from conftest import run

TRUE = fmeanet.Graph.preset("paper-true").tables()
PRIOR = fmeanet.Graph.preset("paper-misspecified").tables()


@pytest.fixture(scope="module")
def log(tmp_path_factory, fmeanet_cli):
    path = tmp_path_factory.mktemp("log") / "events.jsonl"
    run([fmeanet_cli, "simulate-events", "--truth", "paper-true", "--n", "3000", "--seed", "7",
         "--out", str(path)])
    return path


def test_simulate_events_equals_the_cli(log):
    ours = fmeanet.simulate_events(TRUE, 3000, seed=7)
    theirs = fmeanet.load_event_log(str(log), TRUE).events
    assert len(ours) == len(theirs) == 3000
    assert ours == theirs
    assert fmeanet.format_event(TRUE, ours[0]) == log.read_text().splitlines()[0]
    assert fmeanet.simulate_events(TRUE, 50, seed=8) != ours[:50]
    with pytest.raises(ValueError, match="diagnostic: "):
        fmeanet.simulate_events(TRUE, 10, mode_accuracy=1.5)


def test_refuses_a_log_with_no_usable_event(log):
    # As `fmeanet calibrate`: with no event in the data term the "calibrated" tables would be
    # the prior itself.
    with pytest.raises(ValueError, match="no usable event: 0 events read"):
        fmeanet.calibrate(PRIOR, [])
    events = fmeanet.load_event_log(str(log), TRUE).events
    with pytest.raises(ValueError, match=r"3000 events read, \d+ below tau_conf 1"):
        fmeanet.calibrate(PRIOR, events, tau_conf=1.0)
    graph, report = fmeanet.calibrate(PRIOR, events)  # the same log, gated as usual
    assert report.data.events_in_data > 0


@pytest.mark.parametrize("cli_flags,options", [
    ([], {}),
    (["--prior-strength", "5", "--tau-conf", "0.6", "--accuracy", "0.9"],
     {"prior_strength": 5.0, "tau_conf": 0.6, "mode_accuracy": 0.9, "effect_accuracy": 0.9}),
    (["--solver", "nlopt", "--max-step", "0.1"], {"backend": "nlopt", "max_step": 0.1}),
])
def test_same_tables_as_the_cli(tmp_path, log, fmeanet_cli, cli_flags, options):
    out, report_path = tmp_path / "cal.json", tmp_path / "report.json"
    run([fmeanet_cli, "calibrate", "--prior", "paper-misspecified", "--events", str(log),
         "--out", str(out), "--report", str(report_path)] + cli_flags)
    cli = fmeanet.Graph.load(str(out))
    graph, report = fmeanet.calibrate(fmeanet.Graph.preset("paper-misspecified"), str(log),
                                      **options)
    assert graph.name == cli.name
    np.testing.assert_array_equal(graph.tables().w_cm, cli.tables().w_cm)
    np.testing.assert_array_equal(graph.tables().w_me, cli.tables().w_me)
    assert graph == cli
    cli_report = json.loads(report_path.read_text())
    for key in ("options", "objective", "events"):
        assert report.json[key] == cli_report[key], key
    assert report.converged
    assert report.events == 3000
    assert report.backend in str(report)  # the readable report of format_report


def test_intervals_are_the_clis(tmp_path, log, fmeanet_cli):
    report_path = tmp_path / "report.json"
    run([fmeanet_cli, "calibrate", "--prior", "paper-misspecified", "--events", str(log),
         "--out", str(tmp_path / "cal.json"), "--report", str(report_path),
         "--intervals", "0.9"])
    cli = json.loads(report_path.read_text())["intervals"]
    _, report = fmeanet.calibrate(PRIOR, str(log), intervals=0.9)
    assert report.intervals == cli
    assert report.json["intervals"] == cli
    assert report.intervals["level"] == 0.9
    _, plain = fmeanet.calibrate(PRIOR, str(log))
    assert plain.intervals is None and "intervals" not in plain.json


def test_gated_accuracy_is_what_simulate_events_prints(tmp_path, fmeanet_cli):
    out, _ = run([fmeanet_cli, "simulate-events", "--truth", "paper-true", "--n", "10",
                  "--mode-accuracy", "0.8", "--effect-accuracy", "0.7",
                  "--out", str(tmp_path / "e.jsonl")])
    mode, effect, passing = fmeanet.gated_accuracy(TRUE, mode_accuracy=0.8, effect_accuracy=0.7)
    assert f"{100 * passing:.1f}% of them pass" in out
    assert f"a reported mode is right with probability {mode:.3f}" in out
    assert f"an effect with {effect:.3f}" in out
    with pytest.raises(ValueError, match="diagnostic model"):
        fmeanet.gated_accuracy(TRUE, mode_accuracy=1.5)


def test_event_forms_give_the_same_tables(log):
    by_path = fmeanet.calibrate(PRIOR, str(log))[0].tables()
    dicts = [json.loads(line) for line in log.read_text().splitlines()]
    by_dicts = fmeanet.calibrate(PRIOR, dicts)[0].tables()
    events = fmeanet.load_event_log(str(log), PRIOR).events
    by_events = fmeanet.calibrate(PRIOR, events)[0].tables()
    arrays = {"cause": np.array([e.cause for e in events]),
              "mode": np.array([e.mode for e in events]),
              "effect": np.array([e.effect for e in events]),
              "confidence": np.array([e.confidence for e in events]),
              "confirmed_mode": np.array([e.confirmed_mode for e in events]),
              "confirmed_effect": np.array([e.confirmed_effect for e in events])}
    assert (arrays["confirmed_mode"] >= 0).any()  # the log is audited: the accuracy estimated
    by_arrays = fmeanet.calibrate(PRIOR, arrays)[0].tables()
    for t in (by_dicts, by_events, by_arrays):
        np.testing.assert_array_equal(t.w_cm, by_path.w_cm)
        np.testing.assert_array_equal(t.w_me, by_path.w_me)


def test_calibration_moves_toward_the_truth(log):
    _, report = fmeanet.calibrate(PRIOR, str(log), reference=TRUE)
    assert report.to_reference.max_abs < report.prior_to_reference.max_abs
    assert report.moved
    assert report.change_cm.shape == (6, 5)


def test_option_errors_have_the_cpp_message(log, fmeanet_cli, tmp_path):
    _, err = run([fmeanet_cli, "calibrate", "--prior", "paper-misspecified", "--events",
                  str(log), "--out", str(tmp_path / "x.json"), "--prior-strength", "-1"],
                 expect_rc=1)
    cli_message = err.strip().split("--prior-strength: ", 1)[1]
    with pytest.raises(ValueError) as e:
        fmeanet.calibrate(PRIOR, str(log), prior_strength=-1.0)
    assert str(e.value) == "calibration options: " + cli_message
    with pytest.raises(ValueError, match="unknown calibration option 'prior_strenght'.*"
                                         "prior_strength"):
        fmeanet.calibrate(PRIOR, str(log), prior_strenght=1.0)
    with pytest.raises(ValueError, match="ceres"):
        fmeanet.calibrate(PRIOR, str(log), backend="gurobi")
    with pytest.raises(ValueError, match="calibration option tau_conf: expected a number"):
        fmeanet.calibrate(PRIOR, str(log), tau_conf="high")


def test_event_errors_name_the_event(tmp_path):
    events = [{"cause": PRIOR.cause_ids[0], "mode": PRIOR.mode_ids[0]},
              {"cause": PRIOR.cause_ids[0], "mode": "fly"}]
    with pytest.raises(ValueError, match=r"<events>:2: .*fly"):
        fmeanet.calibrate(PRIOR, events)
    with pytest.raises(ValueError, match="cause"):
        fmeanet.calibrate(PRIOR, {"cause": np.array([0, 9]), "mode": np.array([0, 1])})
    with pytest.raises(ValueError, match=r"events\[\"mode\"\]: expected a 1-D integer array"):
        fmeanet.calibrate(PRIOR, {"cause": np.array([0, 1]), "mode": np.array([0.5, 1.0])})
    missing = tmp_path / "none.jsonl"
    with pytest.raises(ValueError, match="none.jsonl"):
        fmeanet.calibrate(PRIOR, str(missing))
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"cause": "%s", "mode": "%s"}\n{"cause": 3\n' % (PRIOR.cause_ids[0],
                                                                    PRIOR.mode_ids[0]))
    with pytest.raises(ValueError, match="bad.jsonl:2"):
        fmeanet.calibrate(PRIOR, str(bad))
    _, report = fmeanet.calibrate(PRIOR, str(bad), skip_bad=True)
    assert report.events == 1


def test_online_updates_reach_the_offline_optimum():
    events = fmeanet.simulate_events(TRUE, 2000, seed=11, mode_accuracy=1.0, effect_accuracy=1.0)
    online = fmeanet.OnlineCalibrator(PRIOR, buffer_capacity=5000)
    online.add(events)
    assert len(online) == online.size == 2000 and online.capacity == 5000
    first = online.update()
    assert first.max_change_from_start <= 0.02 + 1e-12  # the online step bound
    for _ in range(200):
        report = online.update()
    offline = fmeanet.calibrate(PRIOR, events)[0].tables()
    np.testing.assert_allclose(online.tables.w_cm, offline.w_cm, atol=1e-6)
    np.testing.assert_allclose(online.tables.w_me, offline.w_me, atol=1e-6)
    assert report.converged and "options" in report.json
    small = fmeanet.OnlineCalibrator(PRIOR, buffer_capacity=10)
    small.add(events[:25])
    assert small.size == 10 and small.total_added == 25
    assert small.buffered_events() == events[15:25]
    with pytest.raises(ValueError):
        fmeanet.OnlineCalibrator(PRIOR, buffer_capacity=0)


def test_event_log_round_trip_and_checks(tmp_path):
    events = fmeanet.simulate_events(TRUE, 100, seed=3)
    belief = fmeanet.Event(cause_belief=np.full(6, 1 / 6), mode=1, confidence=0.8)
    events.append(belief)
    path = tmp_path / "e.jsonl"
    fmeanet.save_event_log(str(path), TRUE, events)
    assert fmeanet.load_event_log(str(path), TRUE).events == events
    with pytest.raises(ValueError, match=r"events\[0\]: event: mode 9"):
        fmeanet.format_event(TRUE, fmeanet.Event(cause=0, mode=9))
    with pytest.raises(ValueError, match=r"events\[1\]: event: cause 7"):
        fmeanet.save_event_log(str(path), TRUE, [events[0], fmeanet.Event(cause=7)])
    assert fmeanet.load_event_log(str(path), TRUE).events == events  # left as it was
    parsed = fmeanet.parse_event_log(path.read_text(), TRUE, source="mine")
    assert parsed.lines_read == 101 and parsed.events == events
    with pytest.raises(ValueError, match="mine:1:"):
        fmeanet.parse_event_log("{}\n", TRUE, source="mine")
