"""GA invariants: elitism, mutation statistics, truncation, resumable state."""

import numpy as np
import pytest

from harness.core.config import GAConfig
from harness.core.ctrnn import center_crossing_biases
from harness.core.ga import GA


def sphere(genes):
    return -np.sum((genes - 0.3) ** 2, axis=1)


def test_elitism_never_loses_the_best():
    ga = GA(GAConfig(strategy="random", population=40), 6, np.random.default_rng(0))
    best = -np.inf
    for _ in range(30):
        x = ga.ask()
        f = sphere(x)
        assert f.max() >= best  # the elite is in the population, unchanged
        best = f.max()
        ga.tell(x, f)
    assert ga.best_fitness == best


def test_mutation_statistics():
    cfg = GAConfig(strategy="random", population=2000, mutation_probability=0.3, mutation_variance=0.05)
    ga = GA(cfg, 6, np.random.default_rng(1))
    ga.population = np.zeros_like(ga.population)  # no clipping near 0
    x = ga.ask()
    ga.tell(x, np.arange(len(x), dtype=float))
    children = ga.population[1:]
    delta = children.ravel()
    mutated = delta != 0.0
    n = delta.size
    p_hat = mutated.mean()
    assert abs(p_hat - 0.3) < 4 * np.sqrt(0.3 * 0.7 / n)
    var = delta[mutated].var()
    m = mutated.sum()
    assert abs(var - 0.05) < 4 * 0.05 * np.sqrt(2 / m)
    assert abs(delta[mutated].mean()) < 4 * np.sqrt(0.05 / m)


def test_children_come_from_the_best_quarter():
    cfg = GAConfig(strategy="random", population=100, mutation_probability=0.0)
    ga = GA(cfg, 6, np.random.default_rng(2))
    x = ga.ask()
    f = np.random.default_rng(3).normal(size=100)
    ga.tell(x, f)
    top = {tuple(r) for r in x[np.argsort(-f)[:25]]}
    assert all(tuple(r) in top for r in ga.population)
    np.testing.assert_array_equal(ga.population[0], x[np.argmax(f)])


def test_genes_stay_in_range():
    cfg = GAConfig(strategy="adaptive", population=50, mutation_probability=1.0, mutation_variance=4.0)
    ga = GA(cfg, 6, np.random.default_rng(4))
    for _ in range(3):
        x = ga.ask()
        ga.tell(x, sphere(x))
    assert ga.population.min() >= -1.0 and ga.population.max() <= 1.0


def test_state_round_trip_is_bit_exact():
    import json

    cfg = GAConfig(strategy="random", population=30)
    a = GA(cfg, 6, np.random.default_rng(5))
    for _ in range(3):
        x = a.ask()
        a.tell(x, sphere(x))
    saved = json.loads(json.dumps(a.state()))
    b = GA(cfg, 6, np.random.default_rng(999))
    b.restore(saved)
    for _ in range(3):
        xa, xb = a.ask(), b.ask()
        np.testing.assert_array_equal(xa, xb)
        a.tell(xa, sphere(xa))
        b.tell(xb, sphere(xb))


def test_tell_rejects_bad_shapes_and_nan():
    ga = GA(GAConfig(strategy="random", population=10), 6, np.random.default_rng(0))
    x = ga.ask()
    with pytest.raises(ValueError, match="tell expects"):
        ga.tell(x[:5], np.zeros(5))
    with pytest.raises(ValueError, match="finite"):
        ga.tell(x, np.full(10, np.nan))


def test_cc_seeded_symmetric_population_holds_center_crossing_biases():
    from harness.core.genome import decode, gene_index

    index = gene_index("bilateral", 6, "cc-seeded", [3, 4, 5, 0, 1, 2])
    cfg = GAConfig(strategy="cc-seeded", population=8, mutation_variance=0.0)
    ga = GA(cfg, 6, np.random.default_rng(1), index=index)
    assert ga.ask().shape == (8, 24)
    w, b, _ = decode(ga.ask()[:, index], 6, "cc-seeded")
    np.testing.assert_allclose(b, np.clip(center_crossing_biases(w), -16, 16), atol=1e-12)
