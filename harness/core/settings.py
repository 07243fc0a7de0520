"""Configurations as data: ``to_dict`` gives the resolved configuration stored with every run
and every genome file; ``from_dict`` builds it back, rejecting unknown keys and wrong types
by name; ``override`` applies ``--set SECTION.FIELD=VALUE``; ``differences`` names what two
configurations set differently."""

from __future__ import annotations

import dataclasses
import json
import math

from .config import ConfigError


def to_dict(cfg) -> dict:
    return dataclasses.asdict(cfg)


def from_dict(cls, data: dict, section: str = ""):
    """Build ``cls`` from a dict, recursing into nested dataclasses; unknown keys are errors."""
    if not isinstance(data, dict):
        raise ConfigError(f"{section or cls.__name__}: expected a mapping, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise ConfigError(f"unknown key(s) in {section or 'config'}: {', '.join(unknown)}")
    kwargs = {}
    for name, value in data.items():
        f = fields[name]
        sub = f.default_factory if f.default_factory is not dataclasses.MISSING else None
        where = f"{section}.{name}" if section else name
        if sub is not None and dataclasses.is_dataclass(sub):
            kwargs[name] = from_dict(sub, value, where)
        else:
            default = f.default if f.default is not dataclasses.MISSING else (sub() if sub else None)
            kwargs[name] = _typed(value, default, where)
    return cls(**kwargs)


def _typed(value, default, where: str):
    """``value`` as the type of the field's default: a number is never a string or a bool, an
    integer never 1.5; a tuple of strings comes as a list of strings (JSON). Ranges are the
    dataclasses' own checks."""

    def bad(expected: str):
        return ConfigError(f"{where}: expected {expected}, got {type(value).__name__} {value!r:.60}")

    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise bad("true or false")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad("a number")
        value = float(value)
        if not math.isfinite(value):
            raise bad("a finite number")
    elif isinstance(default, str):
        if not isinstance(value, str):
            raise bad("a string")
    elif isinstance(default, tuple):  # names, or numbers (the dataclass checks which)
        if not isinstance(value, (list, tuple)) or not (
            all(isinstance(v, str) for v in value)
            or all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise bad("a list of names or a list of numbers")
        value = tuple(value)
    return value


def parse_setting(item: str, option: str = "--set") -> tuple:
    """'section.field=VALUE' -> ('section.field', value): VALUE as JSON (3, 0.8, true,
    ["a", "b"]), else the string; one message naming ``option`` when there is no '='."""
    key, sep, raw = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"{option} {item!r}: expected SECTION.FIELD=VALUE, e.g. fitness.alternation_power=3")
    try:
        return key.strip(), json.loads(raw)
    except json.JSONDecodeError:
        return key.strip(), raw


def override(cfg, settings, option: str = "--set"):
    """``cfg`` (a config dataclass) with 'section.field=VALUE' settings applied, e.g.
    'fitness.alternation_power=3' or 'controller.spring_band=0.8'. VALUE is JSON (3, 0.8,
    true, ["a", "b"]), else taken as a string; every value is type- and range-checked as a
    stored configuration is."""
    d = to_dict(cfg)
    for item in settings:
        key, value = parse_setting(item, option)
        node, parts = d, key.split(".")
        for i, part in enumerate(parts):
            here = node.get(part) if isinstance(node, dict) else None
            last = i == len(parts) - 1
            if part not in node or (last and isinstance(here, dict)) or (not last and not isinstance(here, dict)):
                choices = sorted(k if not isinstance(v, dict) else k + "." for k, v in node.items())
                raise ConfigError(
                    f"{option} {key}: no such setting; {'.'.join(parts[:i]) or 'top level'} has {', '.join(choices)}"
                )
            if last:
                node[part] = value
            else:
                node = here
    try:
        return from_dict(type(cfg), d)
    except ValueError as exc:  # ConfigError, or a backend spec's BackendError
        raise ConfigError(f"{option}: {exc}") from None


def differences(cfg, base) -> list[str]:
    """'section.field=VALUE' for every field where ``cfg`` differs from ``base`` (the same
    dataclass): how a table labels a configuration that is not the default."""
    out = []

    def walk(a, b, prefix):
        for k in a:
            if isinstance(a[k], dict) and isinstance(b.get(k), dict):
                walk(a[k], b[k], f"{prefix}{k}.")
            elif a[k] != b.get(k):
                out.append(f"{prefix}{k}={json.dumps(a[k])}")

    walk(to_dict(cfg), to_dict(base), "")
    return out
