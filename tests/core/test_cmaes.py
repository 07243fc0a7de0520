"""CMA-ES behind the GA's interface: bounds, its default population, its own generator only,
a bit-identical resume from its stored (JSON) state, and an optimum found on an analytic
function."""

import json

import numpy as np
import pytest

from harness.core.cmaes import CMA, default_population
from harness.core.config import ConfigError, GAConfig
from harness.core.genome import n_genes

N_NEURONS = 3  # center-crossing: 3 x 3 weights + 3 time constants = 12 genes


def _cma(seed=7, **kw):
    cfg = GAConfig(optimizer=kw.pop("optimizer", "cma"), population=kw.pop("population", 0), generations=40, **kw)
    return CMA(cfg, N_NEURONS, np.random.default_rng(seed))


def _sphere(genes, target=0.3):
    return -np.sum((genes - target) ** 2, axis=1)  # higher is better, the best at every gene 0.3


def test_the_default_population_is_pycmas_and_every_genome_is_in_bounds():
    es = _cma()
    n = n_genes(N_NEURONS, "center-crossing")
    assert es.n_genes == n and es.population_size == default_population(n) == 4 + int(3 * np.log(n))
    for _ in range(5):
        genes = es.ask()
        assert genes.shape == (es.population_size, n) and np.all(np.abs(genes) <= 1.0)
        es.tell(genes, _sphere(genes, target=0.99))  # the optimum near a bound pulls samples onto it


def test_it_draws_from_the_runs_generator_only_and_the_same_seed_asks_the_same():
    np.random.seed(1)
    before = np.random.get_state()[1].copy()
    a, b = _cma(seed=3), _cma(seed=3)
    for _ in range(3):
        ga, gb = a.ask(), b.ask()
        assert np.array_equal(ga, gb)
        a.tell(ga, _sphere(ga))
        b.tell(gb, _sphere(gb))
    assert not np.array_equal(_cma(seed=4).ask(), _cma(seed=3).ask())
    assert np.array_equal(np.random.get_state()[1], before)  # numpy's global generator untouched


@pytest.mark.parametrize("optimizer", ["cma", "sep-cma"])
def test_a_run_restored_from_its_json_state_continues_bit_for_bit(optimizer):
    whole, cut = _cma(optimizer=optimizer), _cma(optimizer=optimizer)
    for _ in range(6):
        genes = whole.ask()
        whole.tell(genes, _sphere(genes))
    for _ in range(3):
        genes = cut.ask()
        cut.tell(genes, _sphere(genes))
    resumed = _cma(seed=99, optimizer=optimizer)  # another seed: everything comes from the state
    resumed.restore(json.loads(json.dumps(cut.state())))
    for _ in range(3):
        genes = resumed.ask()
        resumed.tell(genes, _sphere(genes))
    counters = lambda es: {k: v for k, v in es.state().items() if k != "es"}  # noqa: E731 (the pickle holds timings)
    assert counters(resumed) == counters(whole)
    for _ in range(3):
        genes = whole.ask()
        assert np.array_equal(resumed.ask(), genes)
        resumed.tell(genes, _sphere(genes))
        whole.tell(genes, _sphere(genes))
    assert counters(resumed) == counters(whole)


def test_it_finds_the_optimum_of_a_sphere_and_sep_cma_keeps_a_diagonal_covariance():
    found = {}
    for optimizer in ("cma", "sep-cma"):
        es = found[optimizer] = _cma(optimizer=optimizer)
        for _ in range(150):
            genes = es.ask()
            es.tell(genes, _sphere(genes))
        assert es.best_fitness > -1e-6, optimizer  # within 1e-3 of 0.3 on every gene
        assert np.allclose(es.best_genes, 0.3, atol=1e-3)
    full = found["cma"].es.sm.covariance_matrix
    assert np.abs(full - np.diag(np.diag(full))).max() > 0  # the full one learns correlations
    assert found["sep-cma"].es.opts["CMA_diagonal"] is True and found["sep-cma"].es.sm.covariance_matrix is None


def test_tell_takes_only_the_asked_genes_and_the_ga_has_no_default_population():
    es = _cma()
    genes = es.ask()
    with pytest.raises(ValueError, match="last ask"):
        es.tell(genes[::-1], _sphere(genes))
    with pytest.raises(ValueError, match="finite"):
        es.tell(genes, np.full(len(genes), np.nan))
    with pytest.raises(ConfigError, match="CMA-ES's only"):
        GAConfig(population=0)
    with pytest.raises(ConfigError, match="ga.optimizer"):
        GAConfig(optimizer="de")
