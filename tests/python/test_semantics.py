"""fmeanet.Graph, Tables, inference, diagnosis, attribution, the worksheet, corruption, distances."""
import json

import numpy as np
import pytest

import fmeanet
from conftest import run


def rover():
    g = fmeanet.Graph("rover")
    slip = g.mode("slip")
    stall = g.mode("stall")
    delay = g.effect("delay", 0.05)
    damage = g.effect("damage", 1.0, "Damage")
    g.cause("slippery_terrain").leads_to(slip, 0.7).leads_to(stall, 0.3)
    g.cause("loose_gravel").leads_to(slip, 0.2).leads_to(stall, 0.8)
    slip.leads_to(delay, 1.0)
    stall.leads_to(delay, 0.4).leads_to(damage, 0.6)
    return g


def random_belief(n, k, seed):
    b = np.random.default_rng(seed).random((n, k))
    return b / b.sum(axis=1, keepdims=True)


def test_builder_reads_like_the_cpp_one():
    g = rover()
    g.validate()
    assert g.cause_ids == ["slippery_terrain", "loose_gravel"]
    assert g.mode_ids == ["slip", "stall"]
    assert g.effect_ids == ["delay", "damage"]
    assert g.num_links == 7
    assert g.link_p("loose_gravel", "stall") == 0.8
    assert g.link_p("slippery_terrain", "damage") is None
    t = g.tables()
    np.testing.assert_array_equal(t.w_cm, [[0.7, 0.3], [0.2, 0.8]])
    np.testing.assert_array_equal(t.w_me, [[1.0, 0.0], [0.4, 0.6]])
    np.testing.assert_array_equal(t.severity, [0.05, 1.0])
    np.testing.assert_array_equal(t.me_support, [[True, False], [True, True]])
    assert t.check() == ""


def test_json_round_trip_and_save(tmp_path):
    g = rover()
    again = fmeanet.Graph.parse(g.to_json())
    assert again == g
    path = tmp_path / "rover.json"
    g.save(str(path))
    assert fmeanet.Graph.load(str(path)) == g
    assert json.loads(path.read_text())["name"] == "rover"
    assert fmeanet.Graph.from_tables(g.tables()).tables().w_cm.tolist() == g.tables().w_cm.tolist()
    assert "slippery_terrain" in g.to_dot()


@pytest.mark.parametrize("preset", ["paper-true", "paper-misspecified"])
def test_presets(preset):
    assert preset in fmeanet.preset_names()
    t = fmeanet.Graph.preset(preset).tables()
    assert (t.num_causes, t.num_modes, t.num_effects) == (6, 5, 4)
    np.testing.assert_allclose(t.w_cm.sum(axis=1), 1.0, atol=1e-9)
    np.testing.assert_allclose(t.cause_severity(), t.w_cm @ t.w_me @ t.severity, rtol=1e-12)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(fmeanet.GraphError, match="paper-true"):
        fmeanet.Graph.preset("no-such")


def test_table_arrays_are_read_only_views_of_one_buffer():
    t = fmeanet.Graph.preset("paper-true").tables()
    a, b = t.w_cm, t.w_cm
    assert a.ctypes.data == b.ctypes.data  # the same C++ matrix, not two copies
    assert np.shares_memory(a, b)
    assert not a.flags.writeable
    with pytest.raises(ValueError):
        a[0, 0] = 0.5
    del t  # the array keeps the tables alive
    assert a.shape == (6, 5) and abs(a.sum() - 6.0) < 1e-9
    # graph.tables() is a new copy each call
    g = fmeanet.Graph.preset("paper-true")
    assert not np.shares_memory(g.tables().w_cm, fmeanet.Graph.preset("paper-true").tables().w_cm)


def test_replace_checks_the_tables():
    t = rover().tables()
    r = t.replace(w_cm=np.array([[0.5, 0.5], [0.1, 0.9]]))
    np.testing.assert_array_equal(r.w_cm, [[0.5, 0.5], [0.1, 0.9]])
    np.testing.assert_array_equal(t.w_cm, [[0.7, 0.3], [0.2, 0.8]])  # the original unchanged
    with pytest.raises(ValueError, match="tables: "):
        t.replace(w_cm=np.array([[0.5, 0.6], [0.1, 0.9]]))
    with pytest.raises(ValueError, match=r"w_cm: expected shape \(2, 2\), got \(3,\)"):
        t.replace(w_cm=np.zeros(3))


def test_validate_raises_the_cli_message(tmp_path, fmeanet_cli):
    bad = {"name": "bad", "causes": [{"id": "c"}], "modes": [{"id": "m"}, {"id": "n"}],
           "effects": [{"id": "e", "severity": 1.0}],
           "links": [{"from": "c", "to": "m", "p": 0.5}, {"from": "c", "to": "n", "p": 0.4},
                     {"from": "m", "to": "e", "p": 1.0}]}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(bad))
    _, err = run([fmeanet_cli, "graph", "validate", str(path)], expect_rc=1)
    assert err.startswith("fmeanet: error: ")
    with pytest.raises(fmeanet.GraphError) as e:
        fmeanet.Graph.load(str(path))
    assert isinstance(e.value, ValueError)
    assert str(e.value) == err[len("fmeanet: error: "):].rstrip("\n")
    assert "0.9" in str(e.value)  # the row sum of cause c
    # the builder: every problem at once
    g = fmeanet.Graph("g")
    g.cause("c").leads_to(g.mode("m"), 1.5)
    with pytest.raises(fmeanet.GraphError) as e:
        g.validate()
    assert "1.5" in str(e.value)
    with pytest.raises(fmeanet.GraphError, match="id"):
        g.cause("Bad Id")


@pytest.mark.parametrize("shape", ["rover", "paper-true"])
def test_forward_batched(shape):
    t = rover().tables() if shape == "rover" else fmeanet.Graph.preset(shape).tables()
    b = random_belief(17, t.num_causes, 1)
    out = fmeanet.forward(t, b)
    np.testing.assert_allclose(out.mode_belief, b @ t.w_cm, rtol=1e-12)
    np.testing.assert_allclose(out.effect_belief, b @ t.w_cm @ t.w_me, rtol=1e-12)
    np.testing.assert_allclose(out.risk, b @ t.w_cm @ t.w_me @ t.severity, rtol=1e-12)
    one = fmeanet.forward(t, b[3])
    np.testing.assert_allclose(one.risk, out.risk[3:4], rtol=1e-12)
    with pytest.raises(ValueError, match=r"cause_belief: expected shape \(n, %d\)" % t.num_causes):
        fmeanet.forward(t, np.ones((4, t.num_causes + 1)))


def test_diagnosis_is_bayes_rule():
    t = fmeanet.Graph.preset("paper-true").tables()
    prior = random_belief(1, 6, 2)[0]
    p = fmeanet.cause_given_mode(t, prior, 2)
    expected = prior * t.w_cm[:, 2]
    assert p.ok
    np.testing.assert_allclose(p.posterior, expected / expected.sum(), rtol=1e-12)
    assert p.evidence == pytest.approx(expected.sum())
    by_id = fmeanet.cause_given_mode(t, prior, t.mode_ids[2])
    np.testing.assert_array_equal(by_id.posterior, p.posterior)
    pe = fmeanet.cause_given_effect(t, prior, "damage")
    e = t.effect_ids.index("damage")
    expected = prior * (t.w_cm @ t.w_me)[:, e]
    np.testing.assert_allclose(pe.posterior, expected / expected.sum(), rtol=1e-12)
    pm = fmeanet.mode_given_effect(t, prior, e)
    expected = (prior @ t.w_cm) * t.w_me[:, e]
    np.testing.assert_allclose(pm.posterior, expected / expected.sum(), rtol=1e-12)
    with pytest.raises(ValueError, match="unknown mode 'nope'"):
        fmeanet.cause_given_mode(t, prior, "nope")
    with pytest.raises(ValueError, match="mode = 9, expected a mode index 0..4 or a mode id"):
        fmeanet.cause_given_mode(t, prior, 9)
    with pytest.raises(ValueError, match="cause_prior sums to"):
        fmeanet.cause_given_mode(t, prior * 2, 0)


def test_attribution_and_gradient():
    t = fmeanet.Graph.preset("paper-true").tables()
    b = random_belief(1, 6, 3)[0]
    paths = fmeanet.attribute_risk(t, b)
    risk = fmeanet.forward(t, b).risk[0]
    assert sum(p.contribution for p in paths) == pytest.approx(risk, rel=1e-12)
    assert sum(p.share for p in paths) == pytest.approx(1.0, rel=1e-12)
    assert all(a.contribution >= c.contribution for a, c in zip(paths, paths[1:]))
    top = paths[0]
    assert top.probability == pytest.approx(b[top.cause] * t.w_cm[top.cause, top.mode]
                                            * t.w_me[top.mode, top.effect])
    batch = random_belief(5, 6, 4)
    d_cm, d_me = fmeanet.risk_gradient(t, batch)
    # risk = sum_b b W_cm W_me s: linear in each table
    np.testing.assert_allclose(d_cm, np.outer(batch.sum(0), t.w_me @ t.severity), rtol=1e-12)
    np.testing.assert_allclose(d_me, np.outer(batch.sum(0) @ t.w_cm, t.severity), rtol=1e-12)


def test_worksheet():
    t = fmeanet.Graph.preset("paper-true").tables()
    rows = fmeanet.fmea_ranking(t)
    assert rows and all(a.criticality >= b.criticality for a, b in zip(rows, rows[1:]))
    r = rows[0]
    assert r.occurrence == pytest.approx(t.w_cm[r.cause, r.mode] * t.w_me[r.mode, r.effect])
    assert r.criticality == pytest.approx(r.severity * r.occurrence)
    assert len(rows) == int(np.count_nonzero(t.w_cm[:, :, None] * t.w_me[None, :, :]))
    text = fmeanet.format_ranking(t, rows, 5)
    assert t.cause_ids[r.cause] in text
    prior = np.full(6, 1 / 6)
    weighted = fmeanet.fmea_ranking(t, prior)
    assert weighted[0].occurrence == pytest.approx(rows[0].occurrence / 6)


def test_corrupt_and_distance():
    t = fmeanet.Graph.preset("paper-true").tables()
    c = fmeanet.corrupt(t, "row-perm", seed=3)
    assert c.description.startswith("row-perm")
    assert c.changed and all(e.table == "w_cm" for e in c.changed)
    np.testing.assert_allclose(c.tables.w_cm.sum(axis=1), 1.0)
    assert sorted(map(tuple, c.tables.w_cm.round(12))) == sorted(map(tuple, t.w_cm.round(12)))
    again = fmeanet.corrupt(t, "row-perm", seed=3)
    np.testing.assert_array_equal(again.tables.w_cm, c.tables.w_cm)
    d = fmeanet.distance(c.tables, t)
    np.testing.assert_allclose(d.cm.l1, np.abs(c.tables.w_cm - t.w_cm).sum(axis=1), rtol=1e-12)
    assert d.max_abs == pytest.approx(np.abs(c.tables.w_cm - t.w_cm).max())
    assert fmeanet.distance(t, t).max_abs == 0.0
    with pytest.raises(ValueError, match="link-flip"):
        fmeanet.corrupt(t, "scramble")
    with pytest.raises(ValueError, match="severity_factor"):
        fmeanet.corrupt(t, "severity", severity_factor=0.5)
    with pytest.raises(ValueError, match="tables of different shapes"):
        fmeanet.distance(t, rover().tables())


def test_graph_converts_to_tables_where_tables_are_expected():
    g = fmeanet.Graph.preset("paper-true")
    b = random_belief(2, 6, 5)
    np.testing.assert_array_equal(fmeanet.forward(g, b).risk, fmeanet.forward(g.tables(), b).risk)


def test_a_node_of_another_graph_is_refused():
    g, h = fmeanet.Graph("g"), fmeanet.Graph("h")
    c = g.cause("c")
    with pytest.raises(ValueError, match="belongs to another graph"):
        c.leads_to(h.mode("m"), 1.0)
    assert g.num_links == 0 and g.mode_ids == []
