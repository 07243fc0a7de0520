"""Typed, frozen, strict configuration: one dataclass per section, the single source of each
setting's default, unit and range (harness.core.settings turns them into data and back)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from backends.base import ActuatorSpec, WorldSpec

from .genome import STRATEGIES
from .sensors import SENSOR_SETS
from .walker import WALKER_RULE_VERSION, WALKER_RULES

PROFILE_NAMES = ("fair", "paper")  # harness.core.profiles
OPTIMIZERS = ("ga", "cma", "sep-cma")  # the paper's GA; CMA-ES, full and diagonal (harness.core.cmaes)

ROBOTS_DIR = Path(__file__).resolve().parents[2] / "robots"
FITNESS_VERSION = 3  # bump on any change to the fitness or the fall rule (CHANGELOG.md)
# The versions this harness computes: 3, and 4 (3 times the walk factor: what walker rule
# version 3 rejects costs fitness; harness.core.fitness.walk_factor). 3 stays the default.
FITNESS_VERSIONS = (3, 4)


class ConfigError(ValueError):
    """A configuration value out of range or unknown; the message names the option."""


@dataclass(frozen=True)
class ControllerConfig:
    """How network outputs o in (0, 1) become joint commands.

    warmup: network steps run before the network takes the joints (paper: ~100).
    physics_per_network_step: physics steps each network step is held for (1 = the
      paper's one network step of dt 0.1 per physics step of 0.01 s).
    velocity: command v_max * (2o - 1), v_max = joint range / reach_time.
    spring: target angle lo + o * (hi - lo) in the band [max(lower, -band), min(upper, band)]
      around the standing posture (all joints 0).
    sensors: closed loop (proprioception into Eq. 1's input; harness.core.sensors).
    invert_outputs: joints whose command takes 1 - o instead of o (not the paper's): with a
      left-right symmetric network (ga.symmetry) and one side inverted, the network's
      symmetric, in-phase solution drives the legs in anti-phase.
    initial_state: y at the start of the warm-up, one value per neuron (() = all 0, the
      paper's). A left-right symmetric network (ga.symmetry) started symmetric stays
      symmetric, legs in phase: e.g. (1, 1, 1, -1, -1, -1) starts the legs apart.
    soft_start: seconds over which the commands rise linearly from the one that holds the
      standing posture (all joints 0) to the network's (0 = at once, the paper's): the network's
      first command otherwise lands on a robot standing still as a step, and the opening hop or
      leg swing it sets off is where the engines part most.
    """

    warmup: int = 100
    network_dt: float = 0.1  # the CTRNN's Euler step (Eq. 1), in network time
    physics_per_network_step: int = 1
    reach_time: float = 1.0  # s, velocity model: v_max = joint range / reach_time
    spring_band: float = 0.8  # rad, half-width of the spring model's band (0.5 let no knee clear the swing foot)
    sensors: str = "none"  # one of SENSOR_SETS: 'none' is the open loop, the paper's (harness.core.sensors)
    initial_state: tuple = ()
    invert_outputs: tuple = ()  # joints driven by 1 - o (a mirrored network's legs in anti-phase)
    soft_start: float = 0.0  # s (0: the network's commands from the first control step, the paper's)

    def __post_init__(self):
        if not all(isinstance(v, str) for v in self.invert_outputs):
            raise ConfigError(f"controller.invert_outputs must be joint names, got {self.invert_outputs!r}")
        if not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 100
            for v in self.initial_state
        ):
            raise ConfigError(f"controller.initial_state must be finite numbers in +-100, got {self.initial_state!r}")
        if self.sensors not in SENSOR_SETS:
            raise ConfigError(f"controller.sensors must be one of {', '.join(SENSOR_SETS)}, got {self.sensors!r}")
        if not 0 <= self.warmup <= 100000:
            raise ConfigError(f"controller.warmup must be in [0, 100000], got {self.warmup}")
        if not 0 < self.network_dt <= 1:
            raise ConfigError(f"controller.network_dt must be in (0, 1], got {self.network_dt}")
        if not (isinstance(self.physics_per_network_step, int) and self.physics_per_network_step >= 1):
            raise ConfigError(
                f"controller.physics_per_network_step must be an integer >= 1, got {self.physics_per_network_step}"
            )
        if not self.reach_time > 0:
            raise ConfigError(f"controller.reach_time must be > 0, got {self.reach_time}")
        if not self.spring_band > 0:
            raise ConfigError(f"controller.spring_band must be > 0, got {self.spring_band}")
        if not (
            isinstance(self.soft_start, (int, float))
            and not isinstance(self.soft_start, bool)
            and 0 <= self.soft_start <= 60
        ):
            raise ConfigError(f"controller.soft_start must be in [0, 60] s, got {self.soft_start!r}")


@dataclass(frozen=True)
class FitnessConfig:
    """Fitness and the fall rule (all heights relative to the standing pose at t = 0).

    Fall: the centre of mass drops below fall_height * its standing height, or the
    base tilts more than fall_tilt rad from upright. The episode is scored up to the
    fall. Fitness = max(0, forward distance of the base up to the fall; with
    progress 'halves', twice the smaller of the distances covered in the two halves of the
    time up to the fall (or the end): nothing for a lunge at the start, at the end or into
    a fall)
    * (1 if it stayed up, else fall_factor * the fraction of the episode it was up)
    * max(0, 1 - low_penalty * fraction of the episode with the centre of mass below
    low_height * standing height) (the paper's penalty for a sagging centre of gravity)
    * min(1, (1 + c) / (1 + alternation_target)) ** alternation_power, c the sign changes of
    (left hip - right hip) (a stepping factor against shuffles and scoots; target 0 disables
    it; a power above 1 makes it closer to a gate)
    * the mean over the scored samples of clip(2 - e / end_height_tolerance, 0, 1), e =
    |base height - standing base height| (full credit within the tolerance, none beyond
    twice it; 0 disables it)
    * the walker rule's foot and leg factors (version 3): planted feet (median stance slip against
    slip_limit m/s), both feet stepping (against step_target steps), no prop leg (each hip's range
    against hip_range_target rad); and the optional shape factors, each off by default (0): the hips'
    anti-phase share (antiphase_target), the feet's duty balance (duty_balance_target), the hips'
    crossing share (crossing_target, against hobbles), the share with no foot down (flight_limit,
    against hops and runs). Each factor's law is in fitness._legs.
    + alive_bonus * the fraction of the episode it was up (a gradient toward
    staying up while nobody walks yet).
    """

    fall_height: float = 0.7  # a fall: the centre of mass below this x its standing height
    fall_tilt: float = 1.0  # rad, a fall: the base tilted more than this from upright
    low_height: float = 0.9  # the centre of mass below this x standing counts as sagging
    low_penalty: float = 1.0  # the upright factor loses this x the share of sagging samples
    fall_factor: float = 0.5  # a fallen robot's survival factor: this x the share of the episode it was up
    alternation_target: int = 4  # hip sign changes for the stepping factor's full credit (0 disables it)
    alternation_power: float = 1.0  # the stepping factor raised to this (> 1: closer to a gate)
    progress: str = "halves"  # 'halves' (twice the smaller half's distance) or 'total' (the whole distance)
    end_height_tolerance: float = 0.1  # m, the posture factor's full-credit band around standing height
    alive_bonus: float = 0.2  # added x the share of the episode the robot stayed up
    slip_limit: float = 0.1  # m/s, the planted-feet factor's median stance slip
    step_target: int = 3  # steps per foot for the both-feet-step factor's full credit
    hip_range_target: float = 0.25  # rad, each hip's range for the no-prop-leg factor's full credit
    antiphase_target: float = 0.0  # hips' anti-phase share (fitness.antiphase) for full credit; 0 disables
    duty_balance_target: float = 0.0  # smaller / larger foot duty factor for full credit; 0 disables
    crossing_target: float = 0.0  # the hips' crossing share (fitness.crossing) for full credit; 0 disables
    flight_limit: float = 0.0  # share with no foot down (walker.FootStats.flight) kept at full credit; 0 disables
    hip_joints: tuple = ()  # () = the first two actuated joints named '*hip*' (else the first two)
    foot_links: tuple = ()  # () = the links named '*foot*'

    def __post_init__(self):
        if not 0 < self.fall_height < 1:
            raise ConfigError(f"fitness.fall_height must be in (0, 1), got {self.fall_height}")
        if not 0 < self.fall_tilt <= math.pi:
            raise ConfigError(f"fitness.fall_tilt must be in (0, pi], got {self.fall_tilt}")
        if not self.fall_height <= self.low_height <= 1:
            raise ConfigError(f"fitness.low_height must be in [fall_height, 1], got {self.low_height}")
        if self.progress not in ("total", "halves"):
            raise ConfigError(f"fitness.progress must be 'total' or 'halves', got {self.progress!r}")
        if not self.alive_bonus >= 0:
            raise ConfigError(f"fitness.alive_bonus must be >= 0, got {self.alive_bonus}")
        if not self.end_height_tolerance >= 0:
            raise ConfigError(f"fitness.end_height_tolerance must be >= 0, got {self.end_height_tolerance}")
        if not 0 <= self.fall_factor <= 1:
            raise ConfigError(f"fitness.fall_factor must be in [0, 1], got {self.fall_factor}")
        if not (math.isfinite(self.alternation_power) and self.alternation_power >= 1):
            raise ConfigError(f"fitness.alternation_power must be >= 1, got {self.alternation_power}")
        if not self.slip_limit >= 0:
            raise ConfigError(f"fitness.slip_limit must be >= 0 m/s, got {self.slip_limit}")
        if not (isinstance(self.step_target, int) and self.step_target >= 0):
            raise ConfigError(f"fitness.step_target must be an integer >= 0, got {self.step_target!r}")
        if not self.hip_range_target >= 0:
            raise ConfigError(f"fitness.hip_range_target must be >= 0 rad, got {self.hip_range_target}")
        for key in ("antiphase_target", "duty_balance_target", "crossing_target", "flight_limit"):  # shares in [0, 1]
            if not 0 <= getattr(self, key) <= 1:
                raise ConfigError(f"fitness.{key} must be in [0, 1], got {getattr(self, key)}")
        for key in ("hip_joints", "foot_links"):
            if not all(isinstance(v, str) for v in getattr(self, key)):
                raise ConfigError(f"fitness.{key} must be a list of names, got {getattr(self, key)!r}")
        if not self.low_penalty >= 0:
            raise ConfigError(f"fitness.low_penalty must be >= 0, got {self.low_penalty}")
        object.__setattr__(self, "hip_joints", tuple(self.hip_joints))
        object.__setattr__(self, "foot_links", tuple(self.foot_links))


@dataclass(frozen=True)
class EvalConfig:
    """Everything that decides the fitness of one genome on one engine."""

    robot: str = ""  # URDF path; '' = the paper's biped for the world ('fixed' uses the 3d one)
    world: WorldSpec = field(default_factory=WorldSpec)
    actuator: ActuatorSpec = field(default_factory=ActuatorSpec)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    duration: float = 8.0  # s, the episode (the paper's 8 s)
    fitness_version: int = FITNESS_VERSION  # 3, or 4 (3 x the walk factor); a stored result of another is refused
    walker_rule: int = WALKER_RULE_VERSION  # the walker rule applied: 2, or 3 (a walk by biomechanics' definition)
    profile: str = "fair"  # 'fair', or 'paper' (the paper's setting: harness.core.profiles)

    def __post_init__(self):
        if self.fitness_version not in FITNESS_VERSIONS:
            raise ConfigError(
                f"fitness_version {self.fitness_version!r} was computed by another version of the "
                f"fitness; this harness computes version {' or '.join(map(str, FITNESS_VERSIONS))} "
                f"(default {FITNESS_VERSION})"
            )
        if self.profile not in PROFILE_NAMES:
            raise ConfigError(f"profile {self.profile!r}: one of {', '.join(PROFILE_NAMES)}")
        if self.walker_rule not in WALKER_RULES:
            raise ConfigError(
                f"walker_rule {self.walker_rule!r}: this harness classifies walkers with rule "
                f"version {' or '.join(map(str, WALKER_RULES))} (default {WALKER_RULE_VERSION})"
            )
        if not 0 < self.duration <= 600:
            raise ConfigError(f"duration must be in (0, 600] s, got {self.duration}")
        steps = self.duration / self.world.dt
        if abs(steps - round(steps)) > 1e-6:
            raise ConfigError(f"duration {self.duration} s is not a whole number of physics steps of {self.world.dt} s")

    @property
    def physics_steps(self) -> int:
        return int(round(self.duration / self.world.dt))

    def robot_path(self) -> Path:
        if self.robot:
            return Path(self.robot)
        return ROBOTS_DIR / ("biped_planar.urdf" if self.world.world == "planar" else "biped_3d.urdf")


@dataclass(frozen=True)
class GAConfig:
    """The paper's GA: truncation to the best 25 %, Gaussian mutation in gene space, elitism."""

    strategy: str = "center-crossing"  # the main job's (the walker census's best cell); the paper's is adaptive
    population: int = 100  # individuals per generation
    generations: int = 100  # generations after generation 0
    truncation: float = 0.25  # the best share replicated to refill the population
    mutation_variance: float = 0.05  # variance of the Gaussian mutation, in gene space
    mutation_probability: float = 0.2  # each gene of a copy is mutated with this probability
    elites: int = 1  # best individuals copied unchanged
    coef: float = 0.005  # Eq. 3, adaptive strategy only
    neurons: int = 0  # 0 = one per actuated joint
    symmetry: str = "none"  # 'bilateral': mirrored joints share genes (genome.gene_index)
    optimizer: str = "ga"  # 'ga' (the paper's), 'cma' or 'sep-cma' (CMA-ES, harness.core.cmaes)

    def __post_init__(self):
        if self.strategy not in STRATEGIES:
            raise ConfigError(f"ga.strategy must be one of {', '.join(STRATEGIES)}, got {self.strategy!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ConfigError(f"ga.optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.population == 0 and self.optimizer == "ga":
            raise ConfigError("ga.population 0 (the optimiser's default from the dimension) is CMA-ES's only")
        if not (self.population == 0 or 2 <= self.population <= 100000):
            raise ConfigError(f"ga.population must be in [2, 100000] (CMA-ES: or 0), got {self.population}")
        if not 0 <= self.generations <= 100000:
            raise ConfigError(f"ga.generations must be in [0, 100000], got {self.generations}")
        if not 0 < self.truncation <= 1:
            raise ConfigError(f"ga.truncation must be in (0, 1], got {self.truncation}")
        if not self.mutation_variance >= 0:
            raise ConfigError(f"ga.mutation_variance must be >= 0, got {self.mutation_variance}")
        if not 0 <= self.mutation_probability <= 1:
            raise ConfigError(f"ga.mutation_probability must be in [0, 1], got {self.mutation_probability}")
        if not 0 <= self.elites < max(self.population, 2):
            raise ConfigError(f"ga.elites must be in [0, population), got {self.elites}")
        if self.symmetry not in ("none", "bilateral"):
            raise ConfigError(f"ga.symmetry must be none or bilateral, got {self.symmetry!r}")
        if not 0 <= self.coef <= 1:
            raise ConfigError(f"ga.coef must be in [0, 1], got {self.coef}")


class SelectRule(NamedTuple):
    """How a champion selected on other engines is ranked (harness.run.select), as it is named."""

    words: str  # what its genome file's provenance says, {combine} the run's combine rule
    suffix: str  # its genome file name's suffix (champion-on-ENGINES{suffix}.json)


SELECT_RULES = {
    "fitness": SelectRule("{combine}", ""),
    "walkers": SelectRule("walkers first, then {combine}", "-walkers"),
}
SELECT_BY = tuple(SELECT_RULES)


@dataclass(frozen=True)
class RunConfig:
    """One evolution. backend: one engine, or several joined by ',' (every individual is
    scored on each; ``combine`` makes one fitness of them). randomize: domain randomisation
    ('friction=0.6:1.2,mass=0.9:1.1', harness.core.ensemble), ``conditions`` draws per
    generation. init_from: generation 0 is another stored run's next population (the one its
    GA bred after its last generation) instead of a random one: evolve on one engine, then go
    on on others (harness.run.evolve.build_ga)."""

    backend: str = "mujoco"
    seed: int = 4  # the main job's seed (not chosen by trying seeds: docs, findings, walkers)
    ga: GAConfig = field(default_factory=GAConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    combine: str = "min"
    randomize: str = ""
    conditions: int = 1
    init_from: str = ""  # 'STORE.sqlite:RUN': start from that run's next population (a curriculum)
    select_on: str = ""  # engines 'a,b': the champion is chosen by a walk there (harness.run.select)
    select_by: str = "fitness"  # ... ranked by its fitness there, or 'walkers': walkers first (harness.run.select)

    def __post_init__(self):
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2**63):
            raise ConfigError(f"seed must be an integer in [0, 2^63), got {self.seed!r}")
        if self.init_from and not re.fullmatch(r".+:\d+", self.init_from):
            raise ConfigError(f"--init-from must be STORE.sqlite:RUN_ID, got {self.init_from!r}")
        if self.select_by not in SELECT_BY:
            raise ConfigError(f"--select-by must be {' or '.join(SELECT_BY)}, got {self.select_by!r}")
        if self.select_by != "fitness" and not self.select_on:
            raise ConfigError(f"--select-by {self.select_by} ranks a walk on other engines: give them with --select-on")

    @property
    def engines(self) -> tuple:
        return tuple(self.backend.split(","))
