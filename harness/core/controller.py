"""Network parameters -> joint command sequences (the open-loop path).

The network needs no sensors, so a whole population's command sequences are
computed first, batched in numpy, and the physics rolls them out afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from backends.base import RATE_MODELS

from .config import ConfigError, ControllerConfig
from .ctrnn import euler_step, simulate


@dataclass(frozen=True)
class MotorMap:
    """Output o in (0, 1) -> command, per joint: command = offset + scale * o; over the first
    ``ramp`` control steps (ControllerConfig.soft_start) the command at step t is
    rest + (t / ramp) (command - rest), rest the command that holds every joint at 0 (standing)."""

    offset: np.ndarray  # (J,)
    scale: np.ndarray  # (J,)
    rest: np.ndarray | None = None  # (J,): the spring's target 0 (inside its band), the velocity's 0
    ramp: int = 0  # control steps

    @classmethod
    def build(cls, model: str, limits, cfg: ControllerConfig, names=(), dt: float | None = None) -> MotorMap:
        """``names``: the joints' (for ControllerConfig.invert_outputs: those joints take 1 - o);
        ``dt``: the control step (s), needed for a soft start."""
        lower = np.array([l[0] for l in limits])
        upper = np.array([l[1] for l in limits])
        if model in RATE_MODELS:
            v_max = (upper - lower) / cfg.reach_time
            offset, scale = -v_max, 2.0 * v_max  # v_max * (2o - 1)
        else:
            lo = np.maximum(lower, -cfg.spring_band)
            hi = np.minimum(upper, cfg.spring_band)
            offset, scale = lo, hi - lo
        unknown = [n for n in cfg.invert_outputs if n not in list(names)]
        if unknown:
            raise ConfigError(
                f"controller.invert_outputs: {', '.join(unknown)} not actuated joints "
                f"(actuated: {', '.join(names) or 'none given'})"
            )
        flip = np.array([n in cfg.invert_outputs for n in names], dtype=bool) if len(names) else False
        rest = np.zeros_like(offset) if model in RATE_MODELS else np.clip(0.0, offset, offset + scale)
        if cfg.soft_start and dt is None:
            raise ValueError("MotorMap.build: a soft start needs the control step dt")
        ramp = int(round(cfg.soft_start / dt)) if cfg.soft_start else 0
        return cls(
            np.where(flip, offset + scale, offset),
            np.where(flip, -scale, scale),  # offset + scale (1 - o)
            rest,
            ramp,
        )

    def __call__(self, outputs: np.ndarray) -> np.ndarray:
        return self.offset + self.scale * outputs

    def at(self, outputs: np.ndarray, t) -> np.ndarray:
        """The commands of control step(s) t (an int, or (T,) broadcast against outputs' axis -2 when
        outputs is (B, T, J)): the motor map, softened toward ``rest`` while t < ramp."""
        commands = self(outputs)
        if not self.ramp:
            return commands
        share = np.minimum(1.0, np.asarray(t, dtype=np.float64) / self.ramp)[..., None]
        return self.rest + share * (commands - self.rest)


@dataclass(frozen=True)
class Networks:
    """A batch of decoded networks: weights (B, N, N), biases, taus (B, N)."""

    weights: np.ndarray
    biases: np.ndarray
    taus: np.ndarray
    bias_mode: str
    coef: float

    @classmethod
    def of_genome(cls, genome) -> Networks:
        """A batch of one: the decoded network of a Genome (harness.core.genome)."""
        return cls.of_genomes([genome])

    @classmethod
    def of_genomes(cls, genomes) -> Networks:
        """One batch of the decoded networks of Genomes that share a bias mode and coef (Eq. 3)."""
        kinds = {(g.bias_mode, g.coef) for g in genomes}
        if len(kinds) != 1:
            raise ValueError(f"one batch needs one bias mode and coef; got {sorted(kinds)}")
        ((mode, coef),) = kinds
        return cls(
            np.stack([g.weights for g in genomes]),
            np.stack([g.biases for g in genomes]),
            np.stack([g.taus for g in genomes]),
            mode,
            coef,
        )

    @property
    def batch(self) -> int:
        return self.weights.shape[0]


def network_outputs(nets: Networks, cfg: ControllerConfig, physics_steps: int):
    """Run warm-up plus the episode for every network: CTRNNTrajectory (S+1, B, N)."""
    net_steps = cfg.warmup + -(-physics_steps // cfg.physics_per_network_step)
    return simulate(
        nets.weights,
        nets.biases,
        nets.taus,
        initial_state(cfg, nets.weights.shape[-1]),
        net_steps,
        dt=cfg.network_dt,
        bias_mode=nets.bias_mode,
        coef=nets.coef,
    )


def initial_state(cfg: ControllerConfig, n: int) -> np.ndarray:
    """y at the start of the warm-up: ControllerConfig.initial_state, or zeros."""
    if not cfg.initial_state:
        return np.zeros(n)
    if len(cfg.initial_state) != n:
        raise ValueError(f"controller.initial_state has {len(cfg.initial_state)} values for {n} neurons")
    return np.asarray(cfg.initial_state, dtype=np.float64)


def command_sequences(nets: Networks, cfg: ControllerConfig, motor: MotorMap, physics_steps: int):
    """(B, T, J) joint commands and the (T, B, N) outputs that made them.

    Physics step t is driven by the network after warmup + 1 + t // k steps
    (k = physics_per_network_step).
    """
    traj = network_outputs(nets, cfg, physics_steps)
    idx = cfg.warmup + 1 + np.arange(physics_steps) // cfg.physics_per_network_step
    outputs = traj.outputs[idx]  # (T, B, N)
    commands = motor.at(np.transpose(outputs, (1, 0, 2)), np.arange(physics_steps))
    return np.ascontiguousarray(commands), outputs


class ClosedLoopPolicy:
    """Networks with sensor inputs as a backends.base.Policy: at each control step the
    sensors of the step's sample (harness.core.sensors) enter Eq. 1 as I_i = sum_s v_si s_s,
    the networks take one Euler step (every ``physics_per_network_step`` control steps, as
    the open loop) and their outputs are the commands. The warm-up runs open loop, as in
    ``network_outputs``, so that with zero sensor weights the commands are the open loop's
    exactly. ``outputs`` (T, B, N) holds what each network gave (in this process). ``noise``
    (B, T, J): added to each control step's commands (motor noise, as on the open loop's table)."""

    def __init__(
        self,
        nets: Networks,
        sensor_weights: np.ndarray,
        cfg: ControllerConfig,
        motor: MotorMap,
        sensors,
        dt: float,
        steps: int,
        noise: np.ndarray | None = None,
    ):
        n = nets.weights.shape[-1]
        warm = simulate(
            nets.weights,
            nets.biases,
            nets.taus,
            initial_state(cfg, n),
            cfg.warmup,
            dt=cfg.network_dt,
            bias_mode=nets.bias_mode,
            coef=nets.coef,
        )
        self.w, self.rate, self.v = nets.weights, cfg.network_dt / nets.taus, np.asarray(sensor_weights)
        self.y, self.theta, self.o = warm.states[-1].copy(), warm.biases[-1].copy(), warm.outputs[-1].copy()
        self.coef = nets.coef if nets.bias_mode == "adaptive" else None
        self.cfg, self.motor, self.sensors, self.dt = cfg, motor, sensors, dt
        self.previous = np.full((nets.batch, 2), np.nan)  # pitch, centre of mass x (sensors.read)
        self.outputs = np.full((steps, nets.batch, n), np.nan)
        self.noise = None if noise is None else np.asarray(noise, dtype=np.float64)

    def __call__(self, indices, t, sample):
        i = np.asarray(indices)
        if len(i) == len(self.y) and (i == np.arange(len(i))).all():
            i = slice(None)  # every episode, in order (no fall yet): views instead of gathered copies
        s, self.previous[i] = self.sensors.read(sample, self.previous[i], self.dt)
        if t % self.cfg.physics_per_network_step == 0:
            ext = np.einsum("bs,bsn->bn", s, self.v[i])
            self.y[i], self.theta[i], self.o[i] = euler_step(
                self.w[i], self.y[i], self.theta[i], self.o[i], self.rate[i], ext, self.coef
            )
        self.outputs[t, i] = self.o[i]
        command = self.motor.at(self.o[i], t)
        return command if self.noise is None else command + self.noise[i, t]

    def subset(self, indices) -> ClosedLoopPolicy:
        i = np.asarray(indices)
        sub = object.__new__(ClosedLoopPolicy)
        sub.__dict__.update(self.__dict__)
        for name in ("w", "rate", "v", "y", "theta", "o", "previous"):
            setattr(sub, name, getattr(self, name)[i].copy())
        sub.outputs = self.outputs[:, i].copy()
        sub.noise = None if self.noise is None else self.noise[i].copy()
        return sub
