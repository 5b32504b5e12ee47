"""Fuzzed scenario files and sweep specs: every one ends in a result or a one-line error.

Seeded mutations of the built-in files (values replaced by extremes, wrong types, deleted or
unknown keys, reshaped matrices, other encodings, truncated or deeply nested text) go through
``icf run FILE --t-final 0.05`` (the file is parsed and checked in full first, then 50 ms are
simulated; such a short run ends with the outcome ``incomplete``, exit status 4), mutations
of their controller specs without a plant (and of the example rig spec) through ``icf check``,
and mutations of the sweep spec through its parser, each under a 10 s alarm.

Two sweeps are exhaustive rather than sampled: every matrix and vector entry of every built-in
scenario (and of the example rig spec) is set to a value near the limits of the float range,
and every function-valued key and plant model is given every kind of name.
"""

from __future__ import annotations

import copy
import signal
import tomllib
from contextlib import contextmanager
from importlib import resources
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from intuitive_control import sweep
from intuitive_control.checks import ConfigError
from intuitive_control.cli import main
from intuitive_control.config import PLANT_MODELS, builtin_names
from intuitive_control.config.limits import LIMITS
from intuitive_control.config.schema import SCHEMA
from intuitive_control.plants import NONLINEARITIES

SCENARIOS = builtin_names()
SEED = 20261216
N_SCENARIO_MUTATIONS = 240
N_CONTROLLER_SPEC_MUTATIONS = 160
N_SPEC_MUTATIONS = 60
#: Keys of a scenario file that only a simulated plant uses.
_SIMULATED = ("plant", "measurement", "t_final")
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my-rig.toml"

EXTREMES = [
    1e300,
    -1e300,
    1e9,
    -1.0,
    0,
    0.5,
    3,
    True,
    "text",
    [],
    [[[1.0]]],
    {"x": 1},
    float("nan"),
    float("inf"),
]


def _builtin(folder: str, name: str) -> dict:
    res = resources.files("intuitive_control.config") / folder / f"{name}.toml"
    return tomllib.loads(res.read_text(encoding="utf-8"))


def _paths(d, prefix=()):
    """Every (path, value) of nested tables, lists of tables and matrices."""
    for key, v in d.items():
        path = (*prefix, key)
        yield path, v
        if isinstance(v, dict):
            yield from _paths(v, path)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for i, item in enumerate(v):
                yield from _paths(item, (*path, i))
        elif isinstance(v, list) and v and isinstance(v[0], list):
            for i, row in enumerate(v):
                for j in range(len(row)):
                    yield (*path, i, j), row[j]


def _set(d, path, value):
    for p in path[:-1]:
        d = d[p]
    d[path[-1]] = value


def _delete(d, path):
    for p in path[:-1]:
        d = d[p]
    if isinstance(d, dict):
        del d[path[-1]]
    else:
        d.pop(path[-1])


def _mutate(data: dict, rng: np.random.Generator) -> dict | bytes:
    d = copy.deepcopy(data)
    paths = list(_paths(d))
    kind = rng.integers(0, 10)
    path, value = paths[rng.integers(len(paths))]
    if kind <= 4:  # an extreme or wrong-typed value
        _set(d, path, EXTREMES[rng.integers(len(EXTREMES))])
    elif kind == 5:  # a number scaled by an absurd factor
        if isinstance(value, int | float) and not isinstance(value, bool):
            _set(d, path, value * float(10.0 ** rng.choice([-300, -9, 9, 300])))
        else:
            _delete(d, path)
    elif kind == 6:
        _delete(d, path)
    elif kind == 7:  # an unknown key
        target = d
        for p in path[:-1]:
            target = target[p]
        if isinstance(target, dict):
            target["unknown_key"] = 1.0
        else:
            _set(d, path, "1.0")
    elif kind == 8:  # a matrix loses a row, or a row an entry
        mats = [(p, v) for p, v in paths if isinstance(v, list) and v and isinstance(v[0], list)]
        if mats:
            p, v = mats[rng.integers(len(mats))]
            v = copy.deepcopy(v)
            if rng.random() < 0.5:
                v.pop()
            else:
                v[0].pop()
            _set(d, p, v)
        else:
            _delete(d, path)
    else:  # bytes: another encoding, a truncation, a flipped byte, or deep nesting
        text = tomli_w.dumps(d).encode("utf-8")
        how = rng.integers(0, 4)
        if how == 0:
            return tomli_w.dumps(d).encode("utf-16")
        if how == 1:
            return text[: rng.integers(1, len(text))]
        if how == 2:
            b = bytearray(text)
            b[rng.integers(len(b))] = int(rng.integers(128, 256))
            return bytes(b)
        depth = int(rng.integers(10, 5000))
        return text + b"\ndeep = " + b"[" * depth + b"1" + b"]" * depth + b"\n"
    return d


@contextmanager
def alarm(seconds: int):
    def expired(signum, frame):
        raise TimeoutError(f"no answer within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _write(tmp_path, k: int, mutated) -> str:
    path = tmp_path / f"m{k}.toml"
    if isinstance(mutated, bytes):
        path.write_bytes(mutated)
    else:
        path.write_text(tomli_w.dumps(mutated), encoding="utf-8")
    return str(path)


def test_fuzzed_scenarios_end_in_a_result_or_a_one_line_error(tmp_path, capsys):
    rng = np.random.default_rng(np.random.SeedSequence(SEED))
    originals = {name: _builtin("scenarios", name) for name in SCENARIOS}
    outcomes = {0: 0, 1: 0, 2: 0, 3: 0, 4: 0}
    for k in range(N_SCENARIO_MUTATIONS):
        name = SCENARIOS[k % len(SCENARIOS)]
        path = _write(tmp_path, k, _mutate(originals[name], rng))
        with alarm(10):
            rc = main(["run", path, "-q", "--t-final", "0.05"])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc in outcomes, (path, rc)
        outcomes[rc] += 1
        if rc == 2:
            assert len(err) == 1 and err[0].startswith("icf: error: "), (path, err)
    # most mutations break the file; some stay valid and run (50 ms: outcome incomplete)
    assert outcomes[2] >= N_SCENARIO_MUTATIONS // 2
    assert outcomes[4] >= 10


def _controller_spec(data: dict) -> dict:
    """A scenario's data without what only a simulated plant uses."""
    d = {k: copy.deepcopy(v) for k, v in data.items() if k not in _SIMULATED}
    sim = {k: v for k, v in d.pop("simulation", {}).items() if k == "sample_rate"}
    return {**d, "simulation": sim} if sim else d


def test_fuzzed_controller_specs_check_or_fail_with_one_line(tmp_path, capsys):
    originals = [_controller_spec(_builtin("scenarios", name)) for name in SCENARIOS]
    originals.append(tomllib.loads(EXAMPLE.read_text(encoding="utf-8")))
    for k, data in enumerate(originals):  # every unmutated spec checks, and does not run
        path = _write(tmp_path, 1000 + k, data)
        assert main(["check", path]) == 0, capsys.readouterr().err
        assert main(["run", path]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "nothing to simulate" in err[0], err
    rng = np.random.default_rng(np.random.SeedSequence([SEED, 2]))
    outcomes = {0: 0, 2: 0}
    for k in range(N_CONTROLLER_SPEC_MUTATIONS):
        path = _write(tmp_path, k, _mutate(originals[k % len(originals)], rng))
        with alarm(10):
            rc = main(["check", path])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc in outcomes, (path, rc)
        outcomes[rc] += 1
        if rc == 2:
            assert len(err) == 1 and err[0].startswith("icf: error: "), (path, err)
    assert outcomes[2] >= N_CONTROLLER_SPEC_MUTATIONS // 2
    assert outcomes[0] >= 10


def test_fuzzed_sweep_specs_parse_or_fail_with_one_line(tmp_path):
    rng = np.random.default_rng(np.random.SeedSequence([SEED, 1]))
    original = _builtin("sweeps", "helicopter-sampling")
    errors = 0
    for k in range(N_SPEC_MUTATIONS):
        path = _write(tmp_path, k, _mutate(original, rng))
        with alarm(10):
            try:
                sweep.load_spec(path)
            except ConfigError as exc:
                errors += 1
                assert "\n" not in str(exc)
    assert errors >= N_SPEC_MUTATIONS // 3


#: Numbers near the ends of the float range, and at and just beyond ``LIMITS.max_entry``.
FLOAT_EXTREMES = (
    1.7976931348623157e308,  # the largest float
    -1.7976931348623157e308,
    1e308,
    -1e308,
    LIMITS.max_entry * (1 + 1e-9),  # just beyond the limit
    -LIMITS.max_entry * (1 + 1e-9),
    LIMITS.max_entry,  # at the limit: accepted
    -LIMITS.max_entry,
    5e-324,  # the smallest subnormal
    -5e-324,
    2.2250738585072014e-308,  # the smallest normal
    1e-308,
    -1e-308,
)


def _array_entries(data: dict):
    """``(path, key)`` of every matrix and vector entry of a file (a scalar weight counts: it
    is that times the identity), with the dotted key a message names."""
    for path, v in _paths(data):
        if path[0] == "weights" and len(path) == 3:
            key = f"weights {path[1] + 1}.{path[2]}"
            if isinstance(v, list) and v and isinstance(v[0], list):
                continue  # a matrix: its entries come next
            if isinstance(v, list):
                yield from (((*path, i), key) for i in range(len(v)))
            elif isinstance(v, int | float) and not isinstance(v, bool):
                yield path, key
        elif isinstance(path[-1], int) and len(path) >= 4 and path[0] == "weights":
            yield path, f"weights {path[1] + 1}.{path[2]}"
        elif isinstance(path[-1], int):
            yield path, ".".join(path[:-2])
        elif isinstance(v, list) and v and all(isinstance(e, int | float) for e in v):
            yield from (((*path, i), ".".join(path)) for i in range(len(v)))


def _one_line(rc: int, err: str, path: str) -> None:
    lines = err.strip().splitlines()
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith("icf: error: "), (path, lines)
    assert "Traceback" not in err, (path, err)


def test_float_extremes_in_every_matrix_entry_end_in_a_result_or_a_one_line_error(tmp_path, capsys):
    """Every matrix and vector entry of every built-in scenario through ``icf run`` (and of the
    example rig spec through ``icf check``), each set to one of :data:`FLOAT_EXTREMES` in turn:
    entry ``k`` of the sweep takes value ``k mod 13``, so each matrix meets many of them (all 13
    on every entry would be about 2800 runs). Beyond ``LIMITS.max_entry`` the answer is one line
    naming the key; at it and below (subnormals included) a result or one such line."""
    files = [(name, _builtin("scenarios", name), "run") for name in SCENARIOS]
    files.append(("my-rig", tomllib.loads(EXAMPLE.read_text(encoding="utf-8")), "check"))
    counts = {"entries": 0, "refused beyond the limit": 0, "within the limit": 0}
    outcomes = dict.fromkeys(range(5), 0)
    k = 0
    for name, data, command in files:
        for path, key in _array_entries(data):
            extreme = FLOAT_EXTREMES[k % len(FLOAT_EXTREMES)]
            d = copy.deepcopy(data)
            _set(d, path, extreme)
            file = _write(tmp_path, k, d)
            args = [command, file] + (["-q", "--t-final", "0.05"] if command == "run" else [])
            with alarm(10):
                rc = main(args)
            err = capsys.readouterr().err
            _one_line(rc, err, f"{name} {path} = {extreme!r}")
            outcomes[rc] += 1
            counts["entries"] += 1
            if abs(extreme) > LIMITS.max_entry:
                assert rc == 2 and f"{key} has an entry of" in err, (name, path, err)
                counts["refused beyond the limit"] += 1
            else:
                counts["within the limit"] += 1
            k += 1
    # six built-ins and the rig spec: over 200 entries, each value on more than 15 of them
    assert counts["entries"] >= 200, counts
    assert counts["refused beyond the limit"] >= 6 * counts["entries"] // 13, counts
    assert outcomes[4] + outcomes[0] >= 10, outcomes  # small entries leave runnable files


#: Strings a function-valued key may be given: nonexistent modules and attributes, malformed
#: references, real callables of the wrong shape, non-callables and callables that raise.
FUNCTION_NAMES = {
    "wrong shape": ["math:sin", "numpy:sum", "builtins:print", "os:getcwd", "builtins:len"],
    "not Lipschitz": ["numpy:sin", "builtins:abs", "numpy:exp"],
    "not callable": ["math:pi", "sys:version", "os:sep"],
    "raises": ["sys:exit", "operator:not_", "builtins:next"],
    "missing": [
        "no_such_module:f",
        "math:no_such_function",
        "intuitive_control:nothing",
        "numpy:linalg.norm",  # an attribute, not a dotted path
    ],
    "malformed": ["", ":", "math:", ":sin", "..:x", "sin-x1:", "SIN-X1", " sin-x1", "sin x1"],
}


def _function_keys() -> list[tuple[str, str]]:
    return [
        (table, key)
        for table, fields in SCHEMA.items()
        for key, field in fields.items()
        if field.kind == "function"
    ]


def test_every_name_of_a_function_valued_key_ends_in_a_result_or_a_one_line_error(tmp_path, capsys):
    """``[plant] f`` (the only function-valued key of the schema) takes a registered name or
    ``"module:function"``; ``[plant] model`` a name of ``PLANT_MODELS``. Every registered
    name and every string of :data:`FUNCTION_NAMES` goes into every built-in scenario through
    ``icf check`` and ``icf run``: the registered ones run where they belong, everything else
    is one line naming the key."""
    assert _function_keys() == [("plant", "f")]
    good_f = [*NONLINEARITIES, "numpy:zeros_like"]  # the zero function is Lipschitz too
    cases = [("f", v, "good") for v in good_f]
    cases += [("f", v, kind) for kind, names in FUNCTION_NAMES.items() for v in names]
    cases += [("f", v, "not a string") for v in (1.0, True, ["sin-x1"])]
    cases += [("model", v, "good") for v in PLANT_MODELS]
    cases += [("model", v, "unknown") for v in ("", "Linear", "math:sin", "no-such-model")]
    counts: dict[str, int] = {}
    lipschitz = "harrier-lipschitz"
    k = 0
    for name in SCENARIOS:
        data = _builtin("scenarios", name)
        for key, v, kind in cases:
            d = copy.deepcopy(data)
            d["plant"][key] = v
            file = _write(tmp_path, 5000 + k, d)
            k += 1
            with alarm(10):
                checked = main(["check", file])
                _one_line(checked, capsys.readouterr().err, f"check {name} plant.{key} = {v!r}")
                rc = main(["run", file, "-q", "--t-final", "0.05"])
            err = capsys.readouterr().err
            _one_line(rc, err, f"{name} plant.{key} = {v!r}")
            assert checked in (0, 2) and (checked == 2) == (rc == 2), (name, key, v, err)
            belongs = kind == "good" and (
                (key == "f" and name == lipschitz)
                or (key == "model" and v == data["plant"].get("model", _default_model(data)))
            )
            if belongs:
                assert rc == 4, (name, key, v, err)
            else:
                assert rc == 2 and (f"plant.{key}" in err or "[plant]" in err), (name, key, v, err)
            counts[f"{key} {kind}"] = counts.get(f"{key} {kind}", 0) + 1
    assert counts["f good"] == len(good_f) * len(SCENARIOS)
    assert sum(counts.values()) == len(cases) * len(SCENARIOS)


def _default_model(data: dict) -> str:
    return "rigid-body" if data["case"] == "rigid-body" else "linear"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("simulation", "t_max", 1e300), "samples"),
        (("t_final", None, 1e300), "samples"),
        (("simulation", "sample_rate", 1e9), "simulation.sample_rate must be <="),
        (("excitation", "n_sines", 1e9), "excitation.n_sines must be <="),
        (("optimize", "window", 1e300), "optimize.window"),
        (("optimize", "window", 1e-9), "shorter than the input hold"),
        (("reference", "gamma", True), "reference.gamma must be a number"),
    ],
)
def test_limits_refuse_before_allocating(tmp_path, change, message):
    data = _builtin("scenarios", "harrier-unknown-ab")
    table, key, value = change
    if key is None:
        data[table] = value
    else:
        data.setdefault(table, {})[key] = value
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    with alarm(10), pytest.raises(ConfigError, match=message):
        from intuitive_control.config import load_scenario

        load_scenario(str(path))


def test_true_is_not_a_matrix_entry():
    from intuitive_control.config import parse_scenario

    data = _builtin("scenarios", "harrier-unknown-ab")
    data["plant"]["A"][0][0] = True
    with pytest.raises(ConfigError, match=r"plant\.A must contain numbers only"):
        parse_scenario(data)


@pytest.mark.parametrize(
    ("raw", "message"),
    [
        ('name = "x"\n'.encode("utf-16"), "not UTF-8 text .it looks like UTF-16."),
        (b'name = "\xff"\n', "not UTF-8 text"),
        (b"a = " + b"[" * 3000 + b"]" * 3000 + b"\n", "nested 3000 deep"),
    ],
)
def test_encodings_and_nesting(tmp_path, raw, message):
    from intuitive_control.config import load_scenario

    path = tmp_path / "s.toml"
    path.write_bytes(raw)
    with pytest.raises(ConfigError, match=message):
        load_scenario(str(path))


def test_byte_order_mark_is_accepted(tmp_path):
    from intuitive_control.config import load_scenario

    res = resources.files("intuitive_control.config") / "scenarios" / "harrier-known-b.toml"
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + res.read_bytes())
    assert load_scenario(str(path)).spec.name == "harrier-known-b"
