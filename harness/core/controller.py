"""Network parameters -> joint command sequences (the open-loop path).

The network needs no sensors, so a whole population's command sequences are
computed first, batched in numpy, and the physics rolls them out afterwards.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .config import ControllerConfig
from .ctrnn import simulate


@dataclass(frozen=True)
class MotorMap:
    """Output o in (0, 1) -> command, per joint: command = offset + scale * o."""

    offset: np.ndarray  # (J,)
    scale: np.ndarray  # (J,)

    @classmethod
    def build(cls, model: str, limits, cfg: ControllerConfig) -> "MotorMap":
        lower = np.array([l[0] for l in limits])
        upper = np.array([l[1] for l in limits])
        if model == "velocity":
            v_max = (upper - lower) / cfg.reach_time
            return cls(-v_max, 2.0 * v_max)  # v_max * (2o - 1)
        lo = np.maximum(lower, -cfg.spring_band)
        hi = np.minimum(upper, cfg.spring_band)
        return cls(lo, hi - lo)

    def __call__(self, outputs: np.ndarray) -> np.ndarray:
        return self.offset + self.scale * outputs


@dataclass(frozen=True)
class Networks:
    """A batch of decoded networks: weights (B, N, N), biases, taus (B, N)."""

    weights: np.ndarray
    biases: np.ndarray
    taus: np.ndarray
    bias_mode: str
    coef: float

    @classmethod
    def of_genome(cls, genome) -> "Networks":
        """A batch of one: the decoded network of a Genome (harness.core.genome)."""
        return cls(genome.weights[None], genome.biases[None], genome.taus[None], genome.bias_mode, genome.coef)

    @property
    def batch(self) -> int:
        return self.weights.shape[0]


def network_outputs(nets: Networks, cfg: ControllerConfig, physics_steps: int):
    """Run warm-up plus the episode for every network: CTRNNTrajectory (S+1, B, N)."""
    net_steps = cfg.warmup + -(-physics_steps // cfg.physics_per_network_step)
    n = nets.weights.shape[-1]
    return simulate(nets.weights, nets.biases, nets.taus, np.zeros(n), net_steps, dt=cfg.network_dt,
                    bias_mode=nets.bias_mode, coef=nets.coef)


def command_sequences(nets: Networks, cfg: ControllerConfig, motor: MotorMap, physics_steps: int):
    """(B, T, J) joint commands and the (T, B, N) outputs that made them.

    Physics step t is driven by the network after warmup + 1 + t // k steps
    (k = physics_per_network_step).
    """
    traj = network_outputs(nets, cfg, physics_steps)
    idx = cfg.warmup + 1 + np.arange(physics_steps) // cfg.physics_per_network_step
    outputs = traj.outputs[idx]  # (T, B, N)
    commands = motor(np.transpose(outputs, (1, 0, 2)))
    return np.ascontiguousarray(commands), outputs
