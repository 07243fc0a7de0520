"""Hostile inputs, generated (Hypothesis): mutated genome files, mutated URDFs and option
values. For every one the command exits 0, or exits 2 with one line on stderr; never a
traceback, and a failed ``evolve`` leaves no store behind.

Bounded for CI (``HYPOTHESIS_PROFILE`` unset: tens of examples per property, a minute or
two); ``HYPOTHESIS_PROFILE=long`` tries many more. Commands run in-process through click's
runner: an uncaught exception is a traceback, an engine crash takes pytest down with it.
"""

import contextlib
import copy
import json
import os
import sqlite3
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from click.testing import CliRunner
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from harness.cli import main
from harness.core.config import EvalConfig
from harness.core.genome import genome_from_genes, n_genes
from harness.core.settings import to_dict

settings.register_profile(
    "ci", max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("long", max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

URDF = os.path.join(os.path.dirname(__file__), "..", "..", "robots", "biped_planar.urdf")


def run(*args):
    """(exit code, stderr lines); fails the test on a traceback or on a multi-line error."""
    r = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=True)
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise AssertionError(f"traceback for {args}: {r.exception!r}") from r.exception
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.exit_code in (0, 2), (args, r.exit_code, r.stderr)
    if r.exit_code == 2:
        assert len(lines) == 1 and lines[0].startswith("gaitbench: error: "), (args, r.stderr)
    _count(f"{args[0]}: exit {r.exit_code}")
    return r.exit_code, lines


def _count(outcome: str) -> None:
    """Tallied by --hypothesis-show-statistics (only inside a property)."""
    try:
        event(outcome)
    except InvalidArgument:
        pass


def base_genome() -> dict:
    rng = np.random.default_rng(3)
    g = genome_from_genes(
        rng.uniform(-1, 1, n_genes(6, "adaptive")),
        6,
        "adaptive",
        0.005,
        0.1,
        robot="",
        world="planar",
        evaluation=to_dict(EvalConfig()),
        provenance={"seed": 3},
    )
    return g.to_json()


HOSTILE = st.one_of(
    st.sampled_from(["", "abc", "9.81", "nan", "-1", "1e400", "null", "{}", "[]", "adaptive", "../..", "/tmp"]),
    st.booleans(),
    st.none(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.lists(st.integers(-3, 3), max_size=3),
    st.just({"a": 1}),
)


def paths(doc, prefix=()):
    """Every key path of a JSON document (dict keys and list indices)."""
    out = [prefix] if prefix else []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc[:3]):
            out += paths(v, prefix + (i,))
    return out


@st.composite
def mutated_genomes(draw):
    doc = base_genome()
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(paths(doc)))
        parent = doc
        for k in where[:-1]:
            parent = parent[k]
        op = draw(st.sampled_from(["replace", "delete", "add"]))
        if op == "delete" and isinstance(parent, dict):
            del parent[where[-1]]
            note(f"{'.'.join(map(str, where))} deleted")
        elif op == "add" and isinstance(parent, dict):
            value = copy.deepcopy(draw(HOSTILE))  # never the same object twice (a cycle is no JSON)
            parent["unexpected_" + str(draw(st.integers(0, 9)))] = value
            note(f"{'.'.join(map(str, where[:-1]))}: a key added ({value!r})")
        else:
            value = parent[where[-1]] = copy.deepcopy(draw(HOSTILE))
            note(f"{'.'.join(map(str, where))} = {value!r}")
        if where[-1] not in (parent if isinstance(parent, dict) else range(len(parent))):
            break
    return doc


@contextlib.contextmanager
def fresh():
    """A new folder per example (pytest's tmp_path is shared by all of a test's examples)."""
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


@given(doc=mutated_genomes())
@settings(print_blob=False)
def test_mutated_genome_files_fail_cleanly(doc):
    with fresh() as tmp:
        _eval_genome(tmp, doc)


def _eval_genome(tmp_path, doc):
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))  # NaN and Infinity are written as JSON's non-standard literals
    code, lines = run("eval", path, "--backend", "mujoco")
    if code == 2:
        assert str(path) in lines[0] or "--" in lines[0], lines[0]


def test_unmutated_genome_walks(tmp_path):
    """The property above is not vacuous: the base genome evaluates (exit 0)."""
    path = tmp_path / "g.json"
    path.write_text(json.dumps(base_genome()))
    assert run("eval", path, "--backend", "mujoco")[0] == 0


ATTRIBUTE_VALUES = st.sampled_from(
    [
        "",
        "x",
        "nan",
        "inf",
        "-inf",
        "-1",
        "0",
        "1e308",
        "-1e308",
        "1 2",
        "1 2 3 4",
        "0 0 0",
        "1e-300",
        "pelvis",
        "world",
        "continuous",
        "floating",
        "fixed",
    ]
)


@st.composite
def mutated_urdfs(draw):
    tree = ET.parse(URDF)
    elements = list(tree.getroot().iter())
    for _ in range(draw(st.integers(1, 3))):
        el = draw(st.sampled_from(elements))
        op = draw(st.sampled_from(["set", "set", "drop-attribute", "remove", "duplicate"]))
        label = f"<{el.tag} {' '.join(f'{k}={v!r}' for k, v in el.attrib.items())}>"
        if op == "set" and el.attrib:
            key, value = draw(st.sampled_from(sorted(el.attrib))), draw(ATTRIBUTE_VALUES)
            el.set(key, value)
            note(f"{label}: {key} = {value!r}")
        elif op == "drop-attribute" and el.attrib:
            key = draw(st.sampled_from(sorted(el.attrib)))
            del el.attrib[key]
            note(f"{label}: {key} dropped")
        elif op in ("remove", "duplicate") and el is not tree.getroot():
            note(f"{label} {op}d")
            parent = next(p for p in tree.getroot().iter() if el in list(p))
            if op == "remove":
                parent.remove(el)
            else:
                parent.append(copy.deepcopy(el))
            elements = list(tree.getroot().iter())
    return ET.tostring(tree.getroot(), encoding="unicode")


@given(text=mutated_urdfs(), engine=st.sampled_from(["mujoco", "ode", "bullet", "dart"]))
def test_mutated_urdfs_fail_cleanly(text, engine):
    """check-urdf says what is wrong (exit 1, one line per problem, each naming the file) or ok;
    what it passes, every engine takes or refuses in one line."""
    with fresh() as tmp:
        _check_and_eval(tmp, text, engine)


def _check_and_eval(tmp_path, text, engine):
    path = tmp_path / "r.urdf"
    path.write_text(text)
    r = CliRunner().invoke(main, ["check-urdf", str(path)], catch_exceptions=True)
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert r.exit_code in (0, 1), r.stderr
    _count(f"check-urdf: exit {r.exit_code}")
    if r.exit_code == 1:
        assert all(line.startswith(str(path)) for line in r.stderr.splitlines() if line.strip()), r.stderr
        return
    genome = tmp_path / "g.json"
    genome.write_text(json.dumps(base_genome()))
    run("eval", genome, "--robot", path, "--backend", engine)


NUMBERS = st.one_of(
    st.sampled_from(["abc", "", "nan", "inf", "-inf", "1.5", "1e99", "-0"]),
    st.integers(-5, 3).map(str),
    st.floats(-100, 100, allow_nan=False).map(lambda v: f"{v:.3g}"),
)


@given(
    options=st.fixed_dictionaries(
        {},
        optional={
            "--generations": NUMBERS,
            "--population": NUMBERS,
            "--seed": NUMBERS,
            "--threads": NUMBERS,
            "--coef": NUMBERS,
            "--mutation-probability": NUMBERS,
            "--slope": NUMBERS,
            "--conditions": NUMBERS,
            "--backend": st.sampled_from(["mujoco", "MUJOCO", "ode,", "nope", "all,all", ""]),
            "--randomize": st.sampled_from(
                [
                    "friction=0.6:1.2",
                    "friction=2:1",
                    "mass=0:1",
                    "gravity=1:2",
                    "friction",
                    "slope=-50:50",
                    "friction=nan:1",
                    "",
                ]
            ),
            "--strategy": st.sampled_from(["adaptive", "cc-seeded", "nope"]),
            "--preset": st.sampled_from(["open-loop", "nope", ""]),
            "--set": st.sampled_from(
                [
                    "fitness.alternation_power=3",
                    "fitness.nope=1",
                    "controller.warmup=1.5",
                    "x",
                    "world.dt=0",
                    "fitness=1",
                    'controller.sensors="nope"',
                    "fitness.hip_joints=[1]",
                    'fitness.foot_links=["pelvis"]',
                    "controller.spring_band=-1",
                ]
            ),
        },
    )
)
def test_evolve_options_fail_cleanly_and_write_nothing(options):
    """Valid values are kept small so that a run that starts finishes in seconds."""
    with fresh() as tmp:
        _evolve(tmp, options)


def _evolve(tmp_path, options):
    opts = dict(options)
    for key in ("--generations", "--population", "--conditions"):
        value = opts.get(key)
        if value is not None and value.lstrip("-").isdigit() and int(value) > 0:
            opts[key] = str(min(int(value), 2 if key != "--population" else 4))
    if "--population" not in opts:
        opts["--population"] = "4"
    if "--generations" not in opts:
        opts["--generations"] = "1"
    opts.setdefault("--preset", "open-loop")  # the walker preset walks every champion on four engines: its own test
    if opts.get("--backend", "mujoco") not in ("mujoco", "MUJOCO", "nope", ""):
        opts["--backend"] = opts["--backend"].replace("all", "mujoco")
    db = tmp_path / "db.sqlite"
    args = ["evolve", "--db", db, "--out", tmp_path, "--quiet", "--no-report"]
    for k, v in opts.items():
        args += [k, v]
    code, _ = run(*args)
    if code == 2:
        assert not db.exists(), "a failed evolve left a store behind"


def test_option_property_is_not_vacuous(tmp_path):
    db = tmp_path / "db.sqlite"
    code, _ = run(
        "evolve", "--db", db, "--out", tmp_path, "--quiet", "--no-report", "--generations", "1", "--population", "4"
    )
    assert code == 0
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT status FROM runs").fetchall() == [("finished",)]
