"""TOML manifest -> validated ``Manifest`` (the format is documented in docs/manifest.md).

Each ``_parse_*`` function validates one section through ``Table`` (which names the file and key
path in every error) and returns frozen data. Nothing here writes files or starts anything.
"""

from __future__ import annotations

import itertools
import tomllib
from dataclasses import replace
from pathlib import Path

from pipeline.errors import ConfigError, ManifestError, suggest
from pipeline.manifest.external import (
    check_sampler_options, resolve_clip_ref, sampler_option_names,
)
from pipeline.manifest.model import (
    AUTO, AUTO_SIGMAS, DEFAULT_FOOTSTEP_M, SAMPLERS, SCHEDULE_SAMPLERS, SIGMA_PARAMS, SINGLE,
    UNSCHEDULED_SAMPLERS, VARY_PARAMS, Manifest, RunSettings, ScheduleDef, StateDef,
    TransitionDef,
)
from pipeline.limits import (
    MAX_BATCH_SIZE, MAX_CONTROL_POINTS, MAX_MANIFEST_BYTES, MAX_REPEATS, MAX_SAMPLES,
    MAX_SCHEDULE_VALUES, MAX_SEED, MAX_STATES, MAX_TRANSITIONS, over,
)
from pipeline import defaults as policy
from pipeline.manifest import motion_defaults
from pipeline.manifest.reader import NAME_RE, Table, check_number, describe, wrap as _wrap
from pipeline.manifest.scene import parse_boxes as _parse_boxes
from pipeline.manifest.scene import parse_environment as _parse_environment
from pipeline.manifest.scene import reason as _reason
from pipeline.motion.balance import BalanceGains
from pipeline.motion.guesses import GUESSES, CrossfadeGuess
from pipeline.motion.tail import TrackedTail
from pipeline.retries import AUTO, check_retries
from pipeline.motion.params import MAX_DURATION
from pipeline.motion.spec import Sigmas, check_strength

TOP_KEYS = ("name", "description", "rig", "seed", "footstep", "defaults", "states",
            "transitions", "environment", "schedules", "sampler", "pipeline", "export")
SETTINGS_KEYS = ("samples", "random_samples", "batch_size", "control_points", "sigma",
                 "velocity_window", "head_penalty", "chest_penalty", "min_duration", "balance",
                 "guess", "tail", "strength")
DEFAULTS_KEYS = SETTINGS_KEYS + ("samplers", "repeats", "warm_start", "retries")
GOAL_KEYS = ("root_offset", "footsteps", "heading")
PAIR_KEYS = ("from", "to", "name", "allow_same", "warm_start") + GOAL_KEYS + SETTINGS_KEYS
ALL_PAIRS_KEYS = ("pairs", "states", "warm_start") + GOAL_KEYS + SETTINGS_KEYS
SCHEDULE_KEYS = ("name", "vary", "values", "samplers", "repeats", "transitions")


def read_toml(path: Path) -> dict:
    """Parse a TOML file; syntax errors become a ManifestError naming the file."""
    try:
        size = path.stat().st_size
        if size > MAX_MANIFEST_BYTES:
            raise ManifestError(over(size, MAX_MANIFEST_BYTES, "bytes for a manifest file"),
                                source=str(path))
        with open(path, "rb") as fh:
            text = fh.read().decode("utf-8")
        return tomllib.loads(text)
    except FileNotFoundError:
        raise ManifestError("no such manifest file", source=str(path)) from None
    except UnicodeDecodeError:
        raise ManifestError("not a UTF-8 text file", source=str(path)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ManifestError(f"not valid TOML: {exc}", source=str(path)) from None
    except OSError as exc:
        raise ManifestError(f"cannot read: {exc.strerror}", source=str(path)) from None


def parse_manifest(data: dict, source: Path) -> Manifest:
    """Validate a parsed manifest ``data`` read from ``source`` (paths resolve beside it)."""
    top = Table(data, "", str(source))
    if not data:
        raise top.error("the manifest is empty (expected name, [states.NAME] tables and "
                        "[[transitions]])")
    top.finish(TOP_KEYS)
    base = source.resolve().parent
    footstep = top.number("footstep", DEFAULT_FOOTSTEP_M, positive=True)
    defaults = top.table("defaults", {})
    defaults.finish(DEFAULTS_KEYS)
    base_settings = _parse_settings(defaults, RunSettings())
    warm = defaults.boolean("warm_start", True)
    states = _parse_states(top.table("states"), base)
    transitions = _parse_transitions(top, states, base_settings, footstep, warm)
    schedules = _parse_schedules(top, transitions)
    rig = top.name("rig", "humanoid30")
    transitions = tuple(motion_defaults.resolve(tr, states, rig, str(source))
                        for tr in transitions)
    return Manifest(
        name=top.name("name"),
        source=str(source.resolve()),
        base_dir=str(base),
        rig=rig,
        seed=top.integer("seed", 0, minimum=0, maximum=MAX_SEED, what="(a 63-bit seed)"),
        footstep=footstep,
        states=tuple(states.values()),
        transitions=transitions,
        schedules=schedules,
        environment=_parse_environment(top.table("environment", {}), base),
        allow_start_overlap=_reason(top.table("environment", {}), "allow_start_overlap"),
        samplers=_parse_samplers(defaults, "samplers", UNSCHEDULED_SAMPLERS),
        repeats=defaults.integer("repeats", 1, minimum=1, maximum=MAX_REPEATS, what="repeats"),
        retries=check_retries(defaults.raw("retries", AUTO),
                              lambda message: defaults.error(message, "retries")),
        sampler_options=_parse_sampler_options(top.table("sampler", {})),
        description=top.string("description", ""),
        **_parse_export(top.table("export", {})),
    )


def _parse_export(t: Table) -> dict:
    """``[export] end``: the exported clip's end treatment (``pipeline.clipend.options``);
    ``cut``: where it is cut (``pipeline.export.cut``); ``skeleton``: "rig" or "source"
    (``pipeline.clips.character``); ``via``: whether a transition out of or into a seat may
    ship through a still state (``pipeline.export.via``)."""
    from pipeline.clipend.options import CUTS, END_TREATMENTS
    from pipeline.clips.character import DEFAULT_SKELETON, SKELETONS

    t.finish(("end", "cut", "skeleton", "via"))
    skeleton = t.string("skeleton", DEFAULT_SKELETON,
                        expected=" or ".join(f'"{k}"' for k in SKELETONS))
    if skeleton not in SKELETONS:
        raise t.error(f"expected {' or '.join(repr(k) for k in SKELETONS)}, got {skeleton!r}",
                      "skeleton")
    end = t.string("end", policy.END, expected=" or ".join(f'"{e}"' for e in END_TREATMENTS))
    if end not in END_TREATMENTS:
        raise t.error(f"expected {' or '.join(repr(e) for e in END_TREATMENTS)}, got {end!r}",
                      "end")
    cut = t.string("cut", policy.CUT, expected=" or ".join(f'"{c}"' for c in CUTS))
    if cut not in CUTS:
        raise t.error(f"expected {' or '.join(repr(c) for c in CUTS)}, got {cut!r}", "cut")
    return {"export_end": end, "export_cut": cut, "export_skeleton": skeleton,
            "export_via": t.boolean("via", True)}


def _parse_settings(t: Table, base: RunSettings) -> RunSettings:
    sigmas, auto = base.sigmas, {n: n in base.auto_sigmas for n in sorted(AUTO_SIGMAS)}
    if t.has("sigma"):
        st = t.table("sigma")
        st.finish(Sigmas.NAMES)
        for n in auto:  # AUTO_SIGMAS may be "auto" (pipeline.defaults)
            if st.has(n):
                auto[n] = st.raw(n) == AUTO
        values = {n: getattr(sigmas, n) if auto.get(n) else
                  st.number(n, getattr(sigmas, n), positive=True, allow_inf=True)
                  for n in Sigmas.NAMES}
        sigmas = Sigmas(**values)
    s = RunSettings(
        samples=t.integer("samples", base.samples, minimum=1, maximum=MAX_SAMPLES,
                          what="evaluations per run"),
        random_samples=t.integer("random_samples", base.random_samples, minimum=0),
        batch_size=t.integer("batch_size", base.batch_size, minimum=1, maximum=MAX_BATCH_SIZE,
                             what="samples per batch"),
        control_points=t.integer("control_points", base.control_points, minimum=1,
                                 maximum=MAX_CONTROL_POINTS,
                                 what="control points (each adds up to 0.5 s of simulation)"),
        sigmas=sigmas,
        velocity_window=t.number("velocity_window", base.velocity_window, positive=True),
        head_penalty=t.number("head_penalty", base.head_penalty),
        chest_penalty=t.number("chest_penalty", base.chest_penalty),
        min_duration=t.number("min_duration", base.min_duration),
        balance=_parse_layer(t, "balance", base.balance, BalanceGains, "gains"),
        guess=_parse_guess(t, base.guess),
        tail=_parse_layer(t, "tail", base.tail, TrackedTail, "tail parameters"),
        strength=_parse_strength(t, base.strength),
        auto_sigmas=frozenset(n for n, on in auto.items() if on),
    )
    _check_min_duration(t, s)
    if s.random_samples > s.samples:
        key = "random_samples" if t.has("random_samples") else "samples"
        raise t.error(f"the budget (samples = {s.samples}) must be >= random_samples "
                      f"({s.random_samples})", key)
    return s


def _setting(t: Table, key: str, base, parse):
    """``base`` when ``t`` does not set ``key``, ``AUTO`` for "auto", else ``parse(value)``."""
    if not t.has(key):
        return base
    value = t.raw(key)
    return AUTO if value == AUTO else parse(value)


def _parse_layer(t: Table, key: str, base, cls, what: str):
    """``key = "auto" | false | true | { NAME = ..., ... }``: off (None), ``cls()`` or ``cls``
    with the table's values over its defaults (``cls.NAMES``): the balance layer's gains and
    the tracked tail's parameters (``pipeline.motion.tail``)."""
    def parse(value):
        if isinstance(value, bool):
            return cls() if value else None
        if not isinstance(value, dict):
            raise t.error(f"expected \"auto\", true, false or a table of {what}, got "
                          f"{describe(value)}", key)
        sub = t.table(key)
        sub.finish(cls.NAMES)
        defaults = cls()
        return _wrap(sub, lambda: cls(**{n: sub.number(n, getattr(defaults, n))
                                         for n in cls.NAMES}))
    return _setting(t, key, base, parse)


def _parse_guess(t: Table, base):
    """``guess = "auto" | "thesis" | "crossfade" | { delay = ..., blend = ..., lead = ...,
    torque = ... }`` (a table: the crossfade guess with those parameters)."""
    def parse(value):
        names = (AUTO,) + GUESSES
        if isinstance(value, str) and value in GUESSES:
            return None if value == "thesis" else CrossfadeGuess()
        if not isinstance(value, dict):
            raise t.error(f"expected one of {', '.join(names)} or a table of crossfade "
                          f"parameters{suggest(value, names) if isinstance(value, str) else ''}"
                          f", got {describe(value)}", "guess")
        gt = t.table("guess")
        params = ("delay", "blend", "lead", "torque")
        gt.finish(params)
        defaults = CrossfadeGuess()
        return _wrap(gt, lambda: CrossfadeGuess(**{n: gt.number(n, getattr(defaults, n))
                                                   for n in params}))
    return _setting(t, "guess", base, parse)


def _parse_strength(t: Table, base):
    """``strength = "auto" | a number`` (x the rig's torque_max, ``TransitionSpec``)."""
    def parse(value):
        try:
            return check_strength(value)
        except ConfigError as exc:
            raise t.error(f"{exc.message} or \"auto\"", "strength") from None
    return _setting(t, "strength", base, parse)


def _check_min_duration(t: Table, s: RunSettings) -> None:
    """min_duration: seconds >= 0, shorter than the longest trajectory K points can make."""
    longest = MAX_DURATION * s.control_points
    if s.min_duration < 0:
        raise t.error(f"expected a number of seconds >= 0, got {s.min_duration:g}",
                      "min_duration")
    if s.min_duration >= longest:
        key = "min_duration" if t.has("min_duration") else "control_points"
        raise t.error(f"min_duration = {s.min_duration:g} s must be shorter than the longest "
                      f"trajectory {s.control_points} control points can make "
                      f"({MAX_DURATION:g} s each = {longest:g} s)", key)


def _parse_states(t: Table, base: Path) -> dict[str, StateDef]:
    if not t.data:
        raise t.error("expected at least one state ([states.NAME] with clip = ...)")
    if len(t.data) > MAX_STATES:
        raise t.error(over(len(t.data), MAX_STATES, "states"))
    states = {}
    for name in t.data:
        st = t.table(name)
        if not NAME_RE.match(name):
            raise st.error("state names must start with a letter and use letters, digits, "
                           "'_', '.', '-'")
        st.finish(("clip", "at", "bone_map", "boxes"))
        clip = resolve_clip_ref(st, base)
        states[name] = StateDef(name, clip, st.number("at", 0.0), _parse_bone_map(st),
                                _parse_boxes(st))
    return states


def _parse_bone_map(st: Table) -> tuple[tuple[str, str], ...]:
    """A state's ``bone_map``: a table of file bone = rig bone, or the name of an example map
    (``bone_map = "robot-expressive"``), as (file bone, rig bone) pairs."""
    from pipeline.clips.bonemaps import EXAMPLE_MAPS

    value = st.raw("bone_map", {})
    if isinstance(value, str):
        if value not in EXAMPLE_MAPS:
            raise st.error(f"no example bone map {value!r}{suggest(value, list(EXAMPLE_MAPS))}; "
                           f"expected a table of file bone = rig bone or one of: "
                           f"{', '.join(EXAMPLE_MAPS)}", "bone_map")
        return tuple(sorted(EXAMPLE_MAPS[value].items()))
    t = st.table("bone_map", {})
    return tuple(sorted((key, t.string(key, expected="a rig bone name")) for key in t.data))


def _parse_transitions(top: Table, states: dict[str, StateDef], base: RunSettings,
                       footstep: float, warm: bool = True) -> tuple[TransitionDef, ...]:
    tables = top.tables("transitions")
    if not tables:
        raise top.error("expected at least one [[transitions]] entry", "transitions")
    out: dict[str, TransitionDef] = {}
    for t in (t for t in tables if not t.has("pairs")):  # explicit pairs first ...
        tr = replace(_one_pair(t, states, base, footstep),
                     warm_start=t.boolean("warm_start", warm))
        if tr.name in out:
            raise t.error(f"transition {tr.name!r} is defined twice (give one a name = ...)")
        out[tr.name] = tr
    explicit = {(tr.source, tr.target) for tr in out.values()}
    for t in (t for t in tables if t.has("pairs")):  # ... then "all" fills in the rest
        for tr in _all_pairs(t, states, base, footstep):
            if (tr.source, tr.target) not in explicit and tr.name not in out:
                out[tr.name] = replace(tr, warm_start=t.boolean("warm_start", warm))
    if len(out) > MAX_TRANSITIONS:
        raise top.error(over(len(out), MAX_TRANSITIONS, "transitions"), "transitions")
    return tuple(out.values())


def _one_pair(t: Table, states: dict[str, StateDef], base: RunSettings,
              footstep: float) -> TransitionDef:
    t.finish(PAIR_KEYS)
    src, dst = _state_ref(t, "from", states), _state_ref(t, "to", states)
    allow = t.raw("allow_same", "")
    if isinstance(allow, bool):
        allow = "allowed" if allow else ""
    elif not isinstance(allow, str):
        raise t.error(f"expected true or a reason string, got {describe(allow)}", "allow_same")
    if src == dst and not allow:
        raise t.error(f"from and to are both {src!r}; a transition from a state to itself needs "
                      "allow_same = \"<reason>\"", "to")
    offset, heading = _goal(t, footstep)
    return TransitionDef(t.name("name", f"{src}-{dst}"), src, dst, offset, heading,
                         _parse_settings(t, base), allow)


def _all_pairs(t: Table, states: dict[str, StateDef], base: RunSettings,
               footstep: float) -> list[TransitionDef]:
    t.finish(ALL_PAIRS_KEYS)
    if t.raw("pairs") != "all":
        raise t.error(f"expected \"all\", got {describe(t.raw('pairs'))}", "pairs")
    names = t.strings("states", tuple(states)) if t.has("states") else tuple(states)
    for n in names:
        if n not in states:
            raise t.error(f"unknown state {n!r}{suggest(n, list(states))}", "states")
    if len(names) < 2:
        raise t.error("pairs = \"all\" needs at least two states", "states")
    if len(names) * (len(names) - 1) > MAX_TRANSITIONS:  # checked before making the pairs
        raise t.error(over(len(names) * (len(names) - 1), MAX_TRANSITIONS,
                           f"transitions ({len(names)} states make that many pairs)"), "pairs")
    offset, heading = _goal(t, footstep)
    settings = _parse_settings(t, base)
    return [TransitionDef(f"{a}-{b}", a, b, offset, heading, settings)
            for a, b in itertools.permutations(names, 2)]


def _state_ref(t: Table, key: str, states: dict[str, StateDef]) -> str:
    name = t.string(key, expected="a state name")
    if name not in states:
        raise t.error(f"unknown state {name!r}{suggest(name, list(states))}; states: "
                      f"{', '.join(states)}", key)
    return name


def _goal(t: Table, footstep: float) -> tuple[tuple[float, float], float]:
    if t.has("root_offset") and t.has("footsteps"):
        raise t.error("give root_offset or footsteps, not both", "footsteps")
    if t.has("footsteps"):
        offset = (t.number("footsteps") * footstep, 0.0)
    else:
        offset = t.numbers("root_offset", 2, (0.0, 0.0))
    return offset, t.number("heading", 0.0)


def _parse_samplers(t: Table, key: str, default: tuple[str, ...]) -> tuple[str, ...]:
    names = t.strings(key, default)
    for n in names:
        if n not in SAMPLERS:
            raise t.error(f"unknown sampler {n!r}{suggest(n, SAMPLERS)}; expected one of "
                          f"{', '.join(SAMPLERS)}", key)
    if len(set(names)) != len(names):
        raise t.error(f"samplers listed twice in {list(names)}", key)
    return names


def _parse_schedules(top: Table, transitions: tuple[TransitionDef, ...]
                     ) -> tuple[ScheduleDef, ...]:
    out: dict[str, ScheduleDef] = {}
    for t in top.tables("schedules"):
        t.finish(SCHEDULE_KEYS)
        name = t.name("name")
        if name == SINGLE or name in out:
            raise t.error(f"schedule name {name!r} is reserved or used twice", "name")
        vary = t.string("vary", expected="a parameter name")
        if vary not in VARY_PARAMS:
            raise t.error(f"unknown parameter {vary!r}{suggest(vary, VARY_PARAMS)}; expected "
                          f"one of {', '.join(VARY_PARAMS)}", "vary")
        names = tuple(tr.name for tr in transitions)
        chosen = t.strings("transitions", names, names=True)
        for n in chosen:
            if n not in names:
                raise t.error(f"unknown transition {n!r}{suggest(n, list(names))}",
                              "transitions")
        out[name] = ScheduleDef(name, vary, _schedule_values(t, vary),
                                _parse_samplers(t, "samplers", SCHEDULE_SAMPLERS),
                                t.integer("repeats", 1, minimum=1, maximum=MAX_REPEATS,
                                          what="repeats"), chosen)
    return tuple(out.values())


def _schedule_values(t: Table, vary: str) -> tuple[float, ...]:
    raw = t.raw("values")
    if not isinstance(raw, list) or not raw:
        raise t.error(f"expected a non-empty array of numbers, got {describe(raw)}", "values")
    if len(raw) > MAX_SCHEDULE_VALUES:
        raise t.error(over(len(raw), MAX_SCHEDULE_VALUES, "values (steps) in a schedule"),
                      "values")
    is_sigma = vary in SIGMA_PARAMS
    return tuple(check_number(v, t, "values", positive=is_sigma, allow_inf=is_sigma)
                 for v in raw)


def _parse_sampler_options(t: Table) -> tuple[tuple[str, float | int], ...]:
    """``[sampler]``: extra SamplerConfig fields (n_random and batch_size come from the run
    settings ``random_samples`` and ``batch_size``)."""
    valid = sampler_option_names()
    if valid is not None:
        t.finish(valid)
    options = []
    for key in t.data:
        value = t.raw(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise t.error(f"expected a number, got {describe(value)}", key)
        options.append((key, value))
    check_sampler_options(t, options)
    return tuple(sorted(options))
