"""The paper's genetic algorithm with an ask/tell interface (pycma style).

Each generation: rank by fitness, keep the best ``truncation`` fraction as parents,
replicate them in rank order to refill the population, add Gaussian noise of
variance ``mutation_variance`` to each gene with probability ``mutation_probability``,
clip to [-1, 1]; the best ``elites`` individuals are copied unchanged. No crossover.
The whole state (population, generation, best, random generator) is one
JSON-serialisable record, so a run resumes bit for bit.
"""

from __future__ import annotations

import numpy as np

from .config import GAConfig
from .genome import center_crossing_genes, compact_positions, n_genes


def gene_space(cfg: GAConfig, n_neurons: int, extra_genes: int, index):
    """(the network's genes, the genotype map, its compact positions, the genes searched): a
    genotype map (genome.gene_index) makes the search speak fewer genes than the network has."""
    full = n_genes(n_neurons, cfg.strategy) + extra_genes
    keep = None if index is None else compact_positions(index)
    return full, index, keep, full if index is None else len(keep)


def initial_genes(cfg: GAConfig, n_neurons: int, rng, shape: tuple, index, keep) -> np.ndarray:
    """Draws of generation 0, ``shape`` (count, genes searched): genes uniform in [-1, 1];
    ``cc-seeded``: Eq. 2 on the network's genes (symmetric weights: symmetric biases)."""
    pop = rng.uniform(-1.0, 1.0, size=shape)
    if cfg.strategy == "cc-seeded":
        full = pop if index is None else pop[:, index]
        pop = center_crossing_genes(full, n_neurons)
        pop = pop if keep is None else pop[:, keep]
    return pop


class GA:
    def __init__(
        self,
        cfg: GAConfig,
        n_neurons: int,
        rng: np.random.Generator,
        extra_genes: int = 0,
        index: np.ndarray | None = None,
    ):
        """``extra_genes``: genes after the network's (the closed loop's sensor weights).
        ``index``: a genotype map (genome.gene_index) when the GA searches fewer genes than
        the network has (bilateral symmetry); ask and tell then speak the compact genes."""
        self.cfg = cfg
        self.n_neurons = n_neurons
        self.full_genes, self._index, self._keep, self.n_genes = gene_space(cfg, n_neurons, extra_genes, index)
        self.rng = rng
        self.generation = 0
        self.evaluations = 0
        self.best_genes = None
        self.best_fitness = -np.inf
        self.population = self._initial_population()

    def _initial_population(self) -> np.ndarray:
        shape = (self.cfg.population, self.n_genes)
        return initial_genes(self.cfg, self.n_neurons, self.rng, shape, self._index, self._keep)

    def seed(self, population: np.ndarray) -> None:
        """Start from ``population`` (population, genes) instead of the random one (a curriculum:
        another run's population); the generator is left as it is."""
        population = np.asarray(population, dtype=np.float64)
        if population.shape != (self.cfg.population, self.n_genes) or not np.all(np.abs(population) <= 1.0):
            raise ValueError(
                f"a seed population must be ({self.cfg.population}, {self.n_genes}) genes in "
                f"[-1, 1], got {population.shape}"
            )
        self.population = population.copy()

    def ask(self) -> np.ndarray:
        """The population to evaluate, (population, genes); a copy."""
        return self.population.copy()

    def tell(self, genes: np.ndarray, fitness: np.ndarray) -> None:
        """Rank ``genes`` by ``fitness`` (higher is better) and breed the next population."""
        genes = np.asarray(genes, dtype=np.float64)
        fitness = np.asarray(fitness, dtype=np.float64)
        P = self.cfg.population
        if genes.shape != (P, self.n_genes) or fitness.shape != (P,):
            raise ValueError(
                f"tell expects genes ({P}, {self.n_genes}) and fitness ({P},), got {genes.shape} and {fitness.shape}"
            )
        if not np.all(np.isfinite(fitness)):
            raise ValueError("fitness must be finite (score diverged individuals with the worst fitness)")
        order = np.argsort(-fitness, kind="stable")
        if fitness[order[0]] > self.best_fitness:
            self.best_fitness = float(fitness[order[0]])
            self.best_genes = genes[order[0]].copy()
        n_parents = max(1, int(round(self.cfg.truncation * P)))
        parents = genes[order[:n_parents]]
        children = parents[np.arange(P - self.cfg.elites) % n_parents]
        mask = self.rng.random(children.shape) < self.cfg.mutation_probability
        noise = self.rng.normal(0.0, np.sqrt(self.cfg.mutation_variance), size=children.shape)
        children = np.clip(children + mask * noise, -1.0, 1.0)
        self.population = np.concatenate([genes[order[: self.cfg.elites]], children], axis=0)
        self.generation += 1
        self.evaluations += P

    def stop(self) -> dict:
        """Why the run should stop: {} while generations remain."""
        if self.generation >= self.cfg.generations:
            return {"generations": self.generation}
        return {}

    # -- state -------------------------------------------------------------
    def state(self) -> dict:
        return {
            "generation": self.generation,
            "evaluations": self.evaluations,
            "population": self.population.tolist(),
            "best_genes": None if self.best_genes is None else self.best_genes.tolist(),
            "best_fitness": None if not np.isfinite(self.best_fitness) else self.best_fitness,
            "rng": self.rng.bit_generator.state,
        }

    def restore(self, state: dict) -> None:
        self.generation = int(state["generation"])
        self.evaluations = int(state["evaluations"])
        self.population = np.asarray(state["population"], dtype=np.float64)
        self.best_genes = None if state["best_genes"] is None else np.asarray(state["best_genes"])
        self.best_fitness = -np.inf if state["best_fitness"] is None else float(state["best_fitness"])
        self.rng.bit_generator.state = state["rng"]
