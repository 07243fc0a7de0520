"""Gene mapping, gene counts and the genome file (round trip and validation)."""

import json

import numpy as np
import pytest

from harness.core.ctrnn import center_crossing_biases
from harness.core.genome import GenomeError, center_crossing_genes, decode, genome_from_genes, load, n_genes


@pytest.mark.parametrize(
    "strategy,count", [("random", 48), ("cc-seeded", 48), ("center-crossing", 42), ("adaptive", 42)]
)
def test_gene_counts(strategy, count):
    assert n_genes(6, strategy) == count


def test_linear_mapping_endpoints():
    g = np.concatenate([np.full(36, -1.0), np.full(6, 1.0), np.full(6, -1.0)])
    w, b, tau = decode(g, 6, "random")
    assert np.all(w == -16) and np.all(b == 16) and np.all(tau == 0.5)
    w, b, tau = decode(np.ones(42), 6, "center-crossing")
    assert np.all(tau == 5.0)
    np.testing.assert_allclose(b, center_crossing_biases(w))
    # row-major: gene j*N + i is w_ji
    g = np.zeros(48)
    g[1 * 6 + 4] = 0.5
    w, _, _ = decode(g, 6, "random")
    assert w[1, 4] == 8.0 and np.count_nonzero(w) == 1


def test_cc_seeded_genes_hold_center_crossing_biases():
    rng = np.random.default_rng(0)
    g = center_crossing_genes(rng.uniform(-0.2, 0.2, (5, 48)), 6)
    w, b, _ = decode(g, 6, "cc-seeded")
    np.testing.assert_allclose(b, center_crossing_biases(w), atol=1e-12)  # small weights: no clipping


def _genome(strategy="adaptive"):
    rng = np.random.default_rng(3)
    return genome_from_genes(
        rng.uniform(-1, 1, n_genes(6, strategy)),
        6,
        strategy,
        0.005,
        0.1,
        robot="",
        world="planar",
        evaluation={},
        provenance={"seed": 3},
    )


@pytest.mark.parametrize("strategy", ["random", "center-crossing", "cc-seeded", "adaptive"])
def test_round_trip(tmp_path, strategy):
    g = _genome(strategy)
    back = load(g.save(tmp_path / "g.json"))
    np.testing.assert_array_equal(back.weights, g.weights)
    np.testing.assert_array_equal(back.biases, g.biases)
    np.testing.assert_array_equal(back.taus, g.taus)
    assert (back.bias_mode, back.coef, back.strategy, back.provenance) == (
        g.bias_mode,
        g.coef,
        g.strategy,
        g.provenance,
    )


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.pop("network"), r"missing field 'network'"),
        (lambda d: d.update(version=99), r"\.version"),
        (lambda d: d["network"].update(weights=[[0.0] * 6] * 5), r"network\.weights: expected shape \(6, 6\)"),
        (lambda d: d["network"].update(taus=[9.0] * 6), r"network\.taus: values must lie in \[0\.5, 5\]"),
        (lambda d: d["network"].update(biases=[1.0] * 6), r"network\.biases: .*center-crossing"),
        (lambda d: d["network"].update(bias_mode="sometimes"), r"network\.bias_mode"),
        (lambda d: d["network"].update(coef="x"), r"network\.coef: expected"),
        (lambda d: d.update(world="moon"), r"\.world"),
    ],
)
def test_validation_names_the_field(tmp_path, edit, match):
    path = _genome().save(tmp_path / "g.json")
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(GenomeError, match=match) as info:
        load(path)
    assert str(path) in str(info.value)


def test_not_json(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{ not json")
    with pytest.raises(GenomeError, match="broken.json: not valid JSON"):
        load(path)


@pytest.mark.parametrize("strategy", ["random", "center-crossing", "cc-seeded", "adaptive"])
def test_neurons_for_inverts_n_genes(strategy):
    from harness.core.genome import neurons_for

    for n in (1, 2, 5, 6, 10):
        assert neurons_for(n_genes(n, strategy), strategy) == n


def test_bilateral_genotype_gives_a_mirror_symmetric_network():
    from harness.core.genome import compact_positions, gene_index, mirror_of

    names = ["left_hip", "left_knee", "left_ankle", "right_hip", "right_knee", "right_ankle"]
    m = mirror_of(names)
    assert m == [3, 4, 5, 0, 1, 2]
    assert mirror_of(["l_hip", "r_hip", "waist"]) == [1, 0, 2]  # a joint on the midline mirrors itself
    with pytest.raises(ValueError, match="no mirror"):
        mirror_of(["left_hip", "right_knee"])
    rng = np.random.default_rng(5)
    for strategy, size in [("adaptive", 21), ("cc-seeded", 24), ("random", 24)]:
        index = gene_index("bilateral", 6, strategy, m)
        assert index.max() + 1 == size and len(index) == n_genes(6, strategy)
        compact = rng.uniform(-1, 1, (4, size))
        w, b, t = decode(compact[:, index], 6, strategy)
        np.testing.assert_array_equal(w[:, m][:, :, m], w)  # w(m j -> m i) == w(j -> i)
        np.testing.assert_allclose(b[:, m], b, rtol=0, atol=1e-12)  # Eq. 2 sums in another order: last bits
        np.testing.assert_array_equal(t[:, m], t)
        np.testing.assert_array_equal(compact[:, index][:, compact_positions(index)], compact)  # a bijection back
    assert gene_index("none", 6, "adaptive") is None
    # closed loop: the sensor genes stay free, after the network's
    index = gene_index("bilateral", 6, "adaptive", m, extra_genes=10)
    assert index.max() + 1 == 31 and list(index[-10:]) == list(range(21, 31))
