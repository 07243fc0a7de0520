"""Genomes -> fitness on one engine: the pipeline of the harness, in one place.

genes -> network parameters -> command sequences -> backend rollout -> trajectory
-> scores. The evaluator owns its simulation (one engine instance, its worker
threads); close it, or use it as a context manager.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import backends
from backends.base import Termination
from backends.parallel import ParallelRollout
from robots.legs import LegError, alternation_weights, default_feet, leg_hips
from robots.model import read

from .config import ConfigError, EvalConfig
from .controller import ClosedLoopPolicy, MotorMap, Networks, command_sequences
from .fitness import Scores, concat_scores, score
from .genome import MAX_NEURONS, Genome, bias_mode_of, decode, split_sensor_genes
from .sensors import SensorMap
from .walker import WalkerRule, foot_geometry, ground_points, leg_length

# Individuals per engine call when a population is scored (score_genes): memory and the time an
# interrupt waits are then bounded by this many episodes, whatever the population (MuJoCo
# looks at an interrupt between its rollout calls, each of which takes the whole batch).
MAX_BATCH = 256


@dataclass
class Evaluation:
    scores: Scores
    trajectory: object  # backends.base.Trajectory
    outputs: np.ndarray  # (T, B, N) network outputs during the episode


@dataclass(frozen=True)
class Setup:
    """What an evaluation needs of the robot and the settings, apart from an engine: built
    (and so every limit of the settings and the robot checked) before any engine loads,
    and by ``evolve`` before its store is created."""

    robot: object  # robots.model.Robot
    motor: MotorMap
    feet: tuple
    hip_index: tuple
    hip_weights: np.ndarray
    foot_geometry: object
    sensor_map: SensorMap
    leg_length: float | None  # m, hip joint to floor standing (the Froude number's L)


def setup(cfg: EvalConfig) -> Setup:
    """The robot read and checked against the settings; one clear error naming the file or
    the setting otherwise."""
    urdf = cfg.robot_path()
    robot = read(urdf)  # validated: one clear error before any engine sees the file
    names = list(robot.actuated)
    if len(names) > MAX_NEURONS:  # the network has one neuron per actuated joint
        raise ConfigError(
            f"{urdf}: {len(names)} actuated joints; the network has one neuron per actuated "
            f"joint and a genome holds at most {MAX_NEURONS}"
        )
    motor = MotorMap.build(cfg.actuator.model, robot.limits, cfg.controller, robot.actuated, dt=cfg.world.dt)
    feet = tuple(robot.merged[f][0] if f in robot.merged else f for f in cfg.fitness.foot_links) or default_feet(robot)
    bad = [f for f in feet if f not in robot.subtree or not robot.shapes(f)]
    if not feet or bad:
        raise backends.BackendError(
            f"{urdf}: the walker rule needs foot links with collision shapes "
            f"(fitness.foot_links, default: links named '*foot*', else the ends of the legs); "
            f"{'not usable: ' + ', '.join(bad) if bad else 'none found'}"
        )
    try:
        hips = cfg.fitness.hip_joints or leg_hips(robot, feet)
    except LegError as exc:
        raise ConfigError(str(exc)) from None
    missing = [h for h in hips if h not in names]
    if missing:
        raise backends.BackendError(
            f"{urdf}: fitness.hip_joints {missing} are not actuated joints (actuated: {', '.join(names)})"
        )
    if cfg.controller.initial_state and len(cfg.controller.initial_state) != len(names):
        raise ConfigError(
            f"controller.initial_state has {len(cfg.controller.initial_state)} values; "
            f"{urdf} has {len(names)} actuated joints (one neuron each)"
        )
    geometry = foot_geometry(robot, feet)
    leg = leg_length(robot, feet, hips, geometry)
    return Setup(
        robot,
        motor,
        feet,
        tuple(names.index(h) for h in hips),
        alternation_weights(robot, hips),
        geometry,
        SensorMap.build(cfg.controller.sensors, robot, feet, geometry, leg, cfg.world.gravity),
        leg,
    )


def engine_key(backend: str, cfg: EvalConfig) -> tuple:
    """What an engine's simulation is built from: evaluators with equal keys can share one."""
    return backend, cfg.robot_path(), cfg.world, cfg.actuator


class Evaluator:
    def __init__(
        self,
        backend: str,
        cfg: EvalConfig,
        threads: int | None = None,
        early_termination: bool = True,
        sim=None,
    ):
        """``sim``: an engine simulation of the same robot, world and actuator (``engine_key``),
        taken over from an evaluator that is done with it (the ensemble's conditions from one
        generation to the next), instead of loading one: no engine and no worker processes
        started again."""
        self.cfg = cfg
        self.early_termination = early_termination
        self.backend_name = backend
        self.backend = backends.get(backend)
        self.urdf = cfg.robot_path()
        s = setup(cfg)
        self.robot, self.motor, self.feet, self.sensor_map = s.robot, s.motor, s.feet, s.sensor_map
        self.hip_index, self.hip_weights, self._foot_geometry = s.hip_index, s.hip_weights, s.foot_geometry
        self.leg_length, self.rule = s.leg_length, WalkerRule(version=cfg.walker_rule)
        self.sim = self.backend.load(self.urdf, cfg.world, cfg.actuator, threads=threads) if sim is None else sim

    @property
    def engine_key(self) -> tuple:
        return engine_key(self.backend_name, self.cfg)

    def alternation(self, joint_pos: np.ndarray) -> np.ndarray:
        """(..., T) the signal whose sign changes count as stepping (alternation_weights)."""
        return joint_pos[..., list(self.hip_index)] @ self.hip_weights

    @property
    def foot_geometry(self) -> list:
        """Each foot's collision shapes (walker.foot_geometry), in ``feet``'s order."""
        return self._foot_geometry

    @property
    def sensor_names(self) -> tuple:
        return self.sensor_map.names

    @property
    def n_joints(self) -> int:
        return len(self.robot.actuated)

    def version(self) -> str:
        return self.backend.version()

    def evaluate_networks(
        self,
        nets: Networks,
        record_links: bool = False,
        sensor_weights: np.ndarray | None = None,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
        noise: np.ndarray | None = None,
    ) -> Evaluation:
        """Episodes end at the fall (the fitness reads nothing after it, so the scores are those
        of the full episodes: tested), unless ``self.early_termination`` is off or
        ``record_links`` asks for the whole episode (drawings). Link frames are always
        recorded: the walker rule reads the feet. With sensors (the closed loop),
        ``sensor_weights`` (B, S, N) and the engine's closed-loop path. ``forces`` and
        ``initial``: pushes and posed starts (``evaluate_commands``); ``noise`` (B, T, J): added
        to the commands of each control step; in either loop."""
        if self.sensor_map.count:
            T = self.cfg.physics_steps
            policy = ClosedLoopPolicy(
                nets,
                sensor_weights,
                self.cfg.controller,
                self.motor,
                self.sensor_map,
                self.cfg.world.dt,
                T,
                noise=noise,
            )
            traj = self.sim.closed_loop(
                policy, nets.batch, T, termination=self.termination(record_links), forces=forces, initial=initial
            )
            return Evaluation(self.score_trajectory(traj), traj, policy.outputs)
        commands, outputs = command_sequences(nets, self.cfg.controller, self.motor, self.cfg.physics_steps)
        if noise is not None:
            commands = commands + noise
        scores, traj = self.evaluate_commands(commands, full=record_links, forces=forces, initial=initial)
        return Evaluation(scores, traj, outputs)

    def evaluate_commands(
        self,
        commands: np.ndarray,
        full: bool = False,
        forces: np.ndarray | None = None,
        initial: np.ndarray | None = None,
    ):
        """(B, T, J) joint commands -> (Scores, Trajectory); ``full``: no early termination;
        ``forces`` (B, T, 3): pushes on the base; ``initial`` (B, J): joint angles at t = 0
        (backends.base.Simulation.rollout)."""
        traj = self.sim.rollout(
            commands, record_links=True, termination=self.termination(full), forces=forces, initial=initial
        )
        return self.score_trajectory(traj), traj

    def termination(self, full: bool = False) -> Termination | None:
        """Where an episode ends early under these settings (None: run to the end; ``full`` asks for it)."""
        fit = self.cfg.fitness
        return Termination(fit.fall_height, fit.fall_tilt) if self.early_termination and not full else None

    def score_trajectory(self, traj) -> Scores:
        """A rollout's scores under these settings (any policy's: harness.studies.reference)."""
        return score(
            traj,
            self.cfg.fitness,
            self.hip_index,
            self.ground_points(traj),
            rule=self.rule,
            hip_weights=self.hip_weights,
            leg_length=self.leg_length,
            gravity=self.cfg.world.gravity,
            version=self.cfg.fitness_version,
        )

    def ground_points(self, traj) -> np.ndarray:
        """(B, T+1, F, 3): each foot's lowest collision point over the episode."""
        idx = [list(traj.link_names).index(f) for f in self.feet]
        return ground_points(traj.link_pos[:, :, idx], traj.link_quat[:, :, idx], self._foot_geometry)

    def networks(self, genes: np.ndarray, strategy: str, coef: float) -> Networks:
        """Decode (B, G) genes for this robot's motors."""
        w, b, t = decode(genes, self.n_joints, strategy)
        mode = bias_mode_of(strategy)
        return Networks(w, b, t, mode, coef if mode == "adaptive" else 0.0)

    def commands(self, nets: Networks) -> np.ndarray:
        """(B, T, J) joint commands of the episode (the first half of evaluate_networks)."""
        return command_sequences(nets, self.cfg.controller, self.motor, self.cfg.physics_steps)[0]

    def evaluate_genes(self, genes: np.ndarray, strategy: str, coef: float, **disturbances) -> Evaluation:
        """(B, G) genes: the network's, then (closed loop) the sensor weights'; ``disturbances``:
        evaluate_networks' forces, initial and noise."""
        net, v = split_sensor_genes(genes, self.n_joints, strategy, self.sensor_map.count)
        return self.evaluate_networks(self.networks(net, strategy, coef), sensor_weights=v, **disturbances)

    def score_genes(self, genes: np.ndarray, strategy: str, coef: float, batch: int = MAX_BATCH) -> Scores:
        """(B, G) genes -> their Scores, ``batch`` individuals per engine call (each episode is
        independent of its batch, so the scores are those of one call: tested); the
        trajectories are dropped as each call is scored."""
        genes = np.asarray(genes)
        if len(genes) <= batch:
            return self.evaluate_genes(genes, strategy, coef).scores
        return concat_scores(
            [self.evaluate_genes(genes[i : i + batch], strategy, coef).scores for i in range(0, len(genes), batch)]
        )

    def evaluate_genome(self, genome: Genome, record_links: bool = False) -> Evaluation:
        return self.evaluate_genomes([genome], record_links)

    def evaluate_genomes(self, genomes: list, record_links: bool = False, **disturbances) -> Evaluation:
        """Genomes (of one bias mode and coef) as one batch: row b of the scores is genomes[b];
        ``disturbances``: evaluate_networks' forces, initial and noise."""
        for genome in genomes:
            if genome.weights.shape[0] != self.n_joints:
                raise backends.BackendError(
                    f"genome has {genome.weights.shape[0]} neurons but {self.urdf} has {self.n_joints} actuated joints"
                )
            if tuple(genome.sensors) != self.sensor_names:
                raise backends.BackendError(
                    f"genome senses {list(genome.sensors) or 'nothing (open loop)'} but the evaluation's sensors "
                    f"({self.cfg.controller.sensors}) are {list(self.sensor_names) or 'none'}"
                )
        v = None if genomes[0].sensor_weights is None else np.stack([g.sensor_weights for g in genomes])
        return self.evaluate_networks(
            Networks.of_genomes(genomes), record_links=record_links, sensor_weights=v, **disturbances
        )

    def abort(self) -> None:
        """Abandon a batch in progress (an interrupt, from another thread): worker processes
        are killed (ParallelRollout); an in-process batch stops where its engine next looks at
        ``sim.abandon`` (a control step; MuJoCo's next rollout call; the ODE shim's next episode)
        and raises backends.base.Abandoned."""
        if isinstance(self.sim, ParallelRollout):
            self.sim.abort()
        self.sim.abandon.set()  # a ParallelRollout's is its own simulation's: a batch of one runs here

    def rearm(self) -> None:
        """Undo an ``abort`` that came when no batch was running (the next batch runs)."""
        self.sim.abandon.clear()

    def close(self) -> None:
        self.sim.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
