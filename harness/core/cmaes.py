"""CMA-ES (Hansen's pycma) behind the GA's ask/tell interface, for ``--optimizer cma``.

The same genome encodings as the GA: the search starts at one draw of the GA's generation 0
(uniform genes in [-1, 1]; ``cc-seeded``: its biases made center-crossing), with a step size
of a quarter of the gene range (sigma0 = 0.5 on [-1, 1]: pycma's advice is that the optimum
lie within x0 +- 3 sigma0, and from any x0 in the box that covers it). Bounds are pycma's
recommended ``BoundTransform`` (every asked genome is in [-1, 1]). The population, when the
settings leave it to the optimiser (``ga.population`` 0), is pycma's default 4 + floor(3 ln N),
N the genes searched. ``ga.optimizer`` ``sep-cma`` keeps the covariance diagonal (Ros and
Hansen 2008: linear cost in N, faster learning in high dimension).

Randomness: every normal draw comes from the run's generator (pycma's ``randn`` option), never
from numpy's global one; the whole optimiser, its generator included, is one pickled record in
the stored state, so a run resumes bit for bit. pycma is pinned (pyproject.toml): a pickle is
read by the version that wrote it.
"""

from __future__ import annotations

import base64
import math
import pickle

import numpy as np

from .config import GAConfig
from .ga import gene_space, initial_genes

SIGMA0 = 0.5  # a quarter of the gene range [-1, 1]


def default_population(n: int) -> int:
    """pycma's default population size for ``n`` genes (Hansen 2016, the tutorial's lambda)."""
    return 4 + int(3 * math.log(n))


class _Normal:
    """pycma's ``randn(lam, n)`` drawn from a generator the run owns (picklable with it)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape):
        return self.rng.standard_normal(shape)


class CMA:
    """The GA's interface (ask, tell, stop, state, restore, generation, evaluations, best)."""

    def __init__(
        self,
        cfg: GAConfig,
        n_neurons: int,
        rng: np.random.Generator,
        extra_genes: int = 0,
        index: np.ndarray | None = None,
    ):
        import cma  # imported here: the GA's runs and the CLI's start do not pay for it

        self.cfg = cfg
        self.n_neurons = n_neurons
        self.full_genes, self._index, self._keep, self.n_genes = gene_space(cfg, n_neurons, extra_genes, index)
        self.population_size = cfg.population or default_population(self.n_genes)
        self.generation = 0
        self.evaluations = 0
        self.best_genes = None
        self.best_fitness = -np.inf
        x0 = initial_genes(cfg, n_neurons, rng, (1, self.n_genes), index, self._keep)  # one of the GA's generation 0
        opts = {
            "popsize": self.population_size,
            "bounds": [-1.0, 1.0],
            "randn": _Normal(rng),
            "seed": np.nan,  # 'do nothing' to numpy's global generator
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
            "maxiter": np.inf,  # the run's generations decide (stop)
            "tolfun": 0,
            "tolfunhist": 0,
            "tolflatfitness": np.inf,  # a population of fallen robots scores flat: go on
            "tolstagnation": np.inf,
            "tolx": 0,
        }
        if cfg.optimizer == "sep-cma":
            opts["CMA_diagonal"] = True
        self.es = cma.CMAEvolutionStrategy(x0[0], SIGMA0, opts)
        self._asked = None

    def seed(self, population: np.ndarray) -> None:
        raise ValueError("--init-from starts the GA from another run's population; CMA-ES has none to start from")

    def ask(self) -> np.ndarray:
        """The population to evaluate, (population, genes); asking again before tell returns it again."""
        if self._asked is None:
            self._asked = np.asarray(self.es.ask(), dtype=np.float64)
        return self._asked.copy()

    def tell(self, genes: np.ndarray, fitness: np.ndarray) -> None:
        """Update the search distribution with ``fitness`` (higher is better) of the asked ``genes``."""
        genes = np.asarray(genes, dtype=np.float64)
        fitness = np.asarray(fitness, dtype=np.float64)
        P = self.population_size
        if self._asked is None or genes.shape != (P, self.n_genes) or not np.array_equal(genes, self._asked):
            raise ValueError("tell expects the genes of the last ask, in its order")
        if fitness.shape != (P,) or not np.all(np.isfinite(fitness)):
            raise ValueError(f"tell expects {P} finite fitness values (score diverged individuals with the worst)")
        best = int(np.argmax(fitness))
        if fitness[best] > self.best_fitness:
            self.best_fitness = float(fitness[best])
            self.best_genes = genes[best].copy()
        self.es.tell(list(genes), list(-fitness))  # pycma minimises
        self._asked = None
        self.generation += 1
        self.evaluations += P

    def stop(self) -> dict:
        """Why the run should stop: {} while generations remain (pycma's own criteria are off:
        the run's budget is its generations, as the GA's)."""
        if self.generation >= self.cfg.generations:
            return {"generations": self.generation}
        return {}

    # -- state -------------------------------------------------------------
    def state(self) -> dict:
        """JSON-serialisable: the counters, the best, and the pickled optimiser (its generator in it)."""
        if self._asked is not None:
            raise RuntimeError("the state is taken between a tell and the next ask")
        return {
            "optimizer": self.cfg.optimizer,
            "generation": self.generation,
            "evaluations": self.evaluations,
            "best_genes": None if self.best_genes is None else self.best_genes.tolist(),
            "best_fitness": None if not np.isfinite(self.best_fitness) else self.best_fitness,
            "es": base64.b64encode(pickle.dumps(self.es)).decode("ascii"),
        }

    def restore(self, state: dict) -> None:
        self.generation = int(state["generation"])
        self.evaluations = int(state["evaluations"])
        self.best_genes = None if state["best_genes"] is None else np.asarray(state["best_genes"])
        self.best_fitness = -np.inf if state["best_fitness"] is None else float(state["best_fitness"])
        self.es = pickle.loads(base64.b64decode(state["es"]))
        self._asked = None
