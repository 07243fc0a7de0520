"""Genes in [-1, 1] <-> CTRNN parameters, and the genome file.

Mapping (linear, as in Beer's TSearch): weights and biases = 16 * g, time constants
= 0.5 + 4.5 * (g + 1) / 2. Gene order: the N*N weights row-major (w_ji at j*N + i),
then N biases when they are free (bias mode 'fixed'), then N time constants.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from backends.base import WORLDS  # every world a run can be evolved in

from .ctrnn import center_crossing_biases
from .files import write_atomic

WEIGHT_RANGE = 16.0
BIAS_RANGE = 16.0
TAU_RANGE = (0.5, 5.0)
SENSOR_RANGE = 4.0  # closed loop: sensor weights in +-4 (harness.core.sensors)
FORMAT = "gaitbench-genome"
VERSION = 1
STRATEGIES = ("random", "center-crossing", "cc-seeded", "adaptive")
MAX_NEURONS = 64  # a genome file holds at most this many neurons (one per actuated joint)


class GenomeError(ValueError):
    """A genome file that cannot be used; the message names the file and field."""


def bias_mode_of(strategy: str) -> str:
    """How the network treats biases for a GA strategy."""
    return {"random": "fixed", "cc-seeded": "fixed", "center-crossing": "center-crossing", "adaptive": "adaptive"}[
        strategy
    ]


def n_genes(n_neurons: int, strategy: str) -> int:
    """48 for six neurons with free biases, 42 when they are derived or adapted."""
    free_biases = bias_mode_of(strategy) == "fixed"
    return n_neurons * n_neurons + (n_neurons if free_biases else 0) + n_neurons


def neurons_for(genes: int, strategy: str) -> int:
    """The N with n_genes(N, strategy) == genes."""
    per = 2 if bias_mode_of(strategy) == "fixed" else 1  # N*N + per*N genes
    n = int(round((-per + (per * per + 4 * genes) ** 0.5) / 2))
    if n_genes(n, strategy) != genes:
        raise ValueError(f"{genes} genes fit no network for strategy {strategy!r}")
    return n


def decode(genes, n_neurons: int, strategy: str):
    """genes (*batch, G) -> (weights (*batch, N, N), biases (*batch, N), taus (*batch, N)).

    For 'center-crossing' and 'adaptive' the biases are Eq. 2's (for 'adaptive' they
    are the initial biases that Eq. 3 then moves).
    """
    g = np.asarray(genes, dtype=np.float64)
    n = n_neurons
    expected = n_genes(n, strategy)
    if g.shape[-1] != expected:
        raise ValueError(f"strategy {strategy!r} with {n} neurons needs {expected} genes, got {g.shape[-1]}")
    weights = WEIGHT_RANGE * g[..., : n * n].reshape(g.shape[:-1] + (n, n))
    if bias_mode_of(strategy) == "fixed":
        biases = BIAS_RANGE * g[..., n * n : n * n + n]
    else:
        biases = center_crossing_biases(weights)
    lo, hi = TAU_RANGE
    taus = lo + (hi - lo) * (g[..., -n:] + 1.0) / 2.0
    return weights, biases, taus


def center_crossing_genes(genes, n_neurons: int) -> np.ndarray:
    """Set the bias genes of 48-gene genomes to Eq. 2's biases (clipped to +-16): 'cc-seeded'."""
    g = np.array(genes, dtype=np.float64, copy=True)
    n = n_neurons
    weights = WEIGHT_RANGE * g[..., : n * n].reshape(g.shape[:-1] + (n, n))
    g[..., n * n : n * n + n] = np.clip(center_crossing_biases(weights) / BIAS_RANGE, -1.0, 1.0)
    return g


@dataclass
class Genome:
    """A decoded network plus what it was evolved for and where it came from."""

    weights: np.ndarray  # (N, N), weights[j, i] = w_ji
    biases: np.ndarray  # (N,), initial biases for 'adaptive'
    taus: np.ndarray  # (N,)
    bias_mode: str  # 'fixed' | 'center-crossing' | 'adaptive'
    coef: float = 0.0
    dt: float = 0.1
    strategy: str = "random"
    robot: str = ""
    world: str = "planar"
    evaluation: dict = field(default_factory=dict)  # the EvalConfig it was scored with
    provenance: dict = field(default_factory=dict)  # engine, version, seed, generation, fitness, run_id
    sensors: tuple = ()  # closed loop: the sensor names (harness.core.sensors), () = open loop
    sensor_weights: np.ndarray | None = None  # (S, N), v[s, i] from sensor s to neuron i

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "network": {
                "neurons": int(self.weights.shape[0]),
                "weights_convention": "weights[j][i] is w_ji, from neuron j to neuron i",
                "weights": self.weights.tolist(),
                "biases": self.biases.tolist(),
                "taus": self.taus.tolist(),
                "bias_mode": self.bias_mode,
                "coef": self.coef,
                "dt": self.dt,
                **(
                    {
                        "sensors": list(self.sensors),
                        "sensor_weights_convention": "sensor_weights[s][i] is v_si, from sensor s to neuron i",
                        "sensor_weights": self.sensor_weights.tolist(),
                    }
                    if self.sensors
                    else {}
                ),
            },
            "strategy": self.strategy,
            "robot": self.robot,
            "world": self.world,
            "evaluation": self.evaluation,
            "provenance": self.provenance,
        }

    def save(self, path: Path | str) -> Path:
        """Written whole or not at all (harness.core.files)."""
        return write_atomic(path, json.dumps(self.to_json(), indent=2))


def _field(doc: dict, key: str, where: str, kind=None):
    if key not in doc:
        raise GenomeError(f"{where}: missing field '{key}'")
    value = doc[key]
    if kind is not None and not isinstance(value, kind):
        raise GenomeError(f"{where}.{key}: expected {getattr(kind, '__name__', kind)}, got {type(value).__name__}")
    return value


def _array(doc: dict, key: str, where: str, shape: tuple) -> np.ndarray:
    raw = _field(doc, key, where)
    try:
        arr = np.asarray(raw)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.dtype.kind not in "iuf":  # strings, booleans, null, ragged lists: not numbers
        raise GenomeError(f"{where}.{key}: not an array of numbers") from None
    arr = arr.astype(np.float64)
    if arr.shape != shape:
        raise GenomeError(f"{where}.{key}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise GenomeError(f"{where}.{key}: contains non-finite values")
    return arr


def load(path: Path | str) -> Genome:
    """Read and validate a genome file; errors name the file and the offending field."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise GenomeError(f"{path}: not a genome file (a directory or a special file)")
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise GenomeError(f"{path}: no such genome file") from None
    except RecursionError:
        raise GenomeError(f"{path}: JSON nested too deeply") from None
    except OSError as exc:
        raise GenomeError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise GenomeError(f"{path}: not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise GenomeError(f"{path}: top level must be an object")
    where = str(path)
    if doc.get("format") != FORMAT:
        raise GenomeError(f"{where}.format: expected {FORMAT!r}, got {doc.get('format')!r}")
    if doc.get("version") != VERSION:
        raise GenomeError(f"{where}.version: this gaitbench reads version {VERSION}, got {doc.get('version')!r}")
    net = _field(doc, "network", where, dict)
    nw = f"{where}.network"
    n = _field(net, "neurons", nw, int)
    if not 1 <= n <= MAX_NEURONS:
        raise GenomeError(f"{nw}.neurons: must be in [1, {MAX_NEURONS}], got {n}")
    weights = _array(net, "weights", nw, (n, n))
    biases = _array(net, "biases", nw, (n,))
    taus = _array(net, "taus", nw, (n,))
    bias_mode = _field(net, "bias_mode", nw, str)
    if bias_mode not in ("fixed", "center-crossing", "adaptive"):
        raise GenomeError(f"{nw}.bias_mode: must be fixed, center-crossing or adaptive, got {bias_mode!r}")
    if np.any(np.abs(weights) > WEIGHT_RANGE + 1e-9):
        raise GenomeError(f"{nw}.weights: values must lie in +-{WEIGHT_RANGE:g}")
    if bias_mode == "fixed" and np.any(np.abs(biases) > BIAS_RANGE + 1e-9):
        raise GenomeError(f"{nw}.biases: values must lie in +-{BIAS_RANGE:g}")
    if bias_mode != "fixed" and not np.allclose(biases, center_crossing_biases(weights), atol=1e-9):
        raise GenomeError(f"{nw}.biases: bias mode {bias_mode!r} needs Eq. 2's center-crossing biases")
    lo, hi = TAU_RANGE
    if np.any(taus < lo - 1e-9) or np.any(taus > hi + 1e-9):
        raise GenomeError(f"{nw}.taus: values must lie in [{lo:g}, {hi:g}]")
    coef = _field(net, "coef", nw, (int, float))
    dt = _field(net, "dt", nw, (int, float))
    if not (0.0 <= coef <= 1.0):
        raise GenomeError(f"{nw}.coef: must be in [0, 1], got {coef}")
    if not (0.0 < dt <= 1.0):
        raise GenomeError(f"{nw}.dt: must be in (0, 1], got {dt}")
    sensors, sensor_weights = (), None
    if "sensors" in net:
        names = _field(net, "sensors", nw, list)
        if not names or not all(isinstance(x, str) for x in names):
            raise GenomeError(f"{nw}.sensors: expected a non-empty list of sensor names")
        sensor_weights = _array(net, "sensor_weights", nw, (len(names), n))
        if np.any(np.abs(sensor_weights) > SENSOR_RANGE + 1e-9):
            raise GenomeError(f"{nw}.sensor_weights: values must lie in +-{SENSOR_RANGE:g}")
        sensors = tuple(names)
    strategy = _field(doc, "strategy", where, str)
    if strategy not in STRATEGIES:
        raise GenomeError(f"{where}.strategy: must be one of {', '.join(STRATEGIES)}, got {strategy!r}")
    world = _field(doc, "world", where, str)
    if world not in WORLDS:
        raise GenomeError(f"{where}.world: must be one of {', '.join(WORLDS)}, got {world!r}")
    return Genome(
        weights,
        biases,
        taus,
        bias_mode,
        float(coef),
        float(dt),
        strategy,
        str(_field(doc, "robot", where, str)),
        world,
        dict(_field(doc, "evaluation", where, dict)),
        dict(_field(doc, "provenance", where, dict) if "provenance" in doc else {}),
        sensors,
        sensor_weights,
    )


def split_sensor_genes(genes, n_neurons: int, strategy: str, n_sensors: int):
    """(network genes, (*batch, S, N) sensor weights): the sensor genes come after the
    network's, each in [-1, 1] mapped to +-SENSOR_RANGE."""
    g = np.asarray(genes, dtype=np.float64)
    k = n_genes(n_neurons, strategy)
    if g.shape[-1] != k + n_sensors * n_neurons:
        raise ValueError(
            f"{n_sensors} sensors and {n_neurons} neurons need {k + n_sensors * n_neurons} genes, got {g.shape[-1]}"
        )
    v = SENSOR_RANGE * g[..., k:].reshape(g.shape[:-1] + (n_sensors, n_neurons))
    return g[..., :k], v


def genome_from_genes(
    genes, n_neurons: int, strategy: str, coef: float, dt: float, sensors: tuple = (), **meta
) -> Genome:
    net, v = split_sensor_genes(genes, n_neurons, strategy, len(sensors))
    w, b, t = decode(net, n_neurons, strategy)
    return Genome(
        w,
        b,
        t,
        bias_mode_of(strategy),
        float(coef) if strategy == "adaptive" else 0.0,
        dt,
        strategy,
        sensors=tuple(sensors),
        sensor_weights=v if sensors else None,
        **meta,
    )


SYMMETRIES = ("none", "bilateral")


def mirror_of(names) -> list[int]:
    """The left-right mirror of each joint, by name ('left'/'right' or 'l_'/'r_' swapped): a
    permutation m with m[m[i]] == i; a joint with neither in its name is its own mirror."""
    names = list(names)
    swap = {
        "left": "right",
        "right": "left",
        "Left": "Right",
        "Right": "Left",
        "l_": "r_",
        "r_": "l_",
        "L_": "R_",
        "R_": "L_",
    }
    pattern = re.compile(r"left|right|Left|Right|(?:^|(?<=_))[lrLR]_")
    out = []
    for i, n in enumerate(names):
        twin = pattern.sub(lambda m: swap[m.group(0)], n)
        if twin == n:
            out.append(i)
        elif twin in names:
            out.append(names.index(twin))
        else:
            raise ValueError(f"bilateral symmetry: joint {n!r} has no mirror {twin!r} among {', '.join(names)}")
    return out


def gene_index(symmetry: str, n_neurons: int, strategy: str, mirror=None, extra_genes: int = 0):
    """The genotype map: None ('none': the genes are the network's), or for 'bilateral' an
    index array with full = compact[..., index] (full: the network genes of ``decode``, then
    ``extra_genes`` free ones). Mirrored neurons share their genes: w(m j -> m i) = w(j -> i),
    the same bias and time constant, so the network is left-right symmetric and a gait's two
    legs are the same controller (about half the genes: 24 instead of 48 for six neurons)."""
    if symmetry == "none":
        return None
    if symmetry != "bilateral":
        raise ValueError(f"unknown symmetry {symmetry!r}; known: {', '.join(SYMMETRIES)}")
    n, m = n_neurons, list(mirror)
    keys = [("w", min((j, i), (m[j], m[i]))) for j in range(n) for i in range(n)]
    if bias_mode_of(strategy) == "fixed":
        keys += [("b", min(i, m[i])) for i in range(n)]
    keys += [("t", min(i, m[i])) for i in range(n)]
    keys += [("x", k) for k in range(extra_genes)]
    ids: dict = {}
    return np.array([ids.setdefault(k, len(ids)) for k in keys])


def compact_positions(index) -> np.ndarray:
    """For each compact gene, the first full position that copies it (full -> compact)."""
    index = np.asarray(index)
    return np.array([int(np.flatnonzero(index == k)[0]) for k in range(int(index.max()) + 1)])
