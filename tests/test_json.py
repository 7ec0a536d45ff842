"""Every ``--json`` output is strict JSON (RFC 8259): no NaN or Infinity, a number that is not
finite is null, and labels such as mu = "inf" stay strings.

The commands are read from the parser itself, so a new command with ``--json`` that this test
does not run fails it.
"""

import json
import shutil

import numpy as np
import pytest
from test_scaling import sample

from fricjam import cli
from fricjam.cli.parser import build_parser


def strict(text):
    """Parse ``text`` as strict JSON: the constants NaN, Infinity and -Infinity are refused."""

    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def json_commands():
    """The command paths (e.g. ("study", "run")) whose parser has a --json flag."""
    def walk(parser, path):
        actions = parser._actions  # argparse keeps no public list of a parser's options
        if any("--json" in a.option_strings for a in actions):
            yield path
        for a in actions:
            if getattr(a, "choices", None) and hasattr(a, "_name_parser_map"):
                for name, sub in a._name_parser_map.items():
                    yield from walk(sub, path + (name,))

    return set(walk(build_parser(), ()))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, tiny_study):
    """A mu = inf packing, a frictional one and its modes file, synthetic modes of two states
    for omega*, and the tiny study."""
    from fricjam.analysis.modes import Modes
    from fricjam.io import save_modes

    root = tmp_path_factory.mktemp("json")
    for mu in ("inf", "1"):
        assert cli.main(["pack", "--n", "64", "--mu", mu, "--pressure", "1e-3", "--seed", "2",
                         "--out", str(root / mu), "--quiet"]) == 0
    rng = np.random.default_rng(3)
    states = []
    for w_star, p in ((0.2, 1e-3), (0.6, 1e-2)):
        modes = []
        for _ in range(4):
            lam = np.concatenate([[0.0, 0.0], (np.sort(sample(w_star, 4000, rng)) * p ** (1 / 6)) ** 2])
            modes.append(Modes(eigenvalues=lam, imag=np.zeros_like(lam), n_dof=len(lam),
                               complete=True, norm=1.0,
                               meta={"mu": 0.5, "pressure": p, "pressure_target": p,
                                     "variant": "leiden", "friction": "packing",
                                     "mobilized": "stick", "network": {"z": 3.5, "delta_z": 0.5}}))
        states.append(str(save_modes(modes, root / f"m{p}.h5")))
    study = root / "tiny"  # a copy: the session's tiny study stays as the other tests expect it
    shutil.copytree(tiny_study, study)
    assert cli.main(["study", "collect", str(study)]) == 0
    return {"inf": str(next((root / "inf").glob("*.h5"))), "one": str(next((root / "1").glob("*.h5"))),
            "states": states, "study": str(study), "root": root}


def arguments(path, f):
    """The arguments that run the command ``path`` on the inputs ``f`` with --json."""
    out = f["root"] / "out"
    return {
        ("pack",): ["pack", "--n", "64", "--mu", "inf", "--pressure", "1e-3", "--seed", "5",
                    "--out", str(out), "--quiet"],
        ("info",): ["info", f["inf"], f["one"]],
        ("modes",): ["modes", f["one"], "--out", str(f["root"] / "modes.h5"), "--quiet"],
        # KPM: the bin above the spectral top has no density (it was NaN)
        ("dos",): ["dos", f["inf"], "--method", "kpm", "--moments", "64", "--quiet"],
        ("moduli",): ["moduli", f["inf"], f["one"], "--quiet"],
        ("strain",): ["strain", f["one"], "--quiet"],
        ("omega-star",): ["omega-star", *f["states"], "--bootstrap", "10", "--quiet"],
        ("study", "run"): ["study", "run", "--out", f["study"], "--quiet", "--no-report"],
        ("study", "status"): ["study", "status", f["study"]],
        ("study", "collect"): ["study", "collect", f["study"]],
        ("fit",): ["fit", f["study"]],
    }[path]


def test_every_json_command_is_covered():
    """The table above runs every command that has --json (a new one must be added to it)."""
    assert json_commands() == {("pack",), ("info",), ("modes",), ("dos",), ("moduli",),
                               ("strain",), ("omega-star",), ("study", "run"),
                               ("study", "status"), ("study", "collect"), ("fit",)}


@pytest.mark.parametrize("path", sorted(json_commands()), ids=" ".join)
def test_json_output_is_strict(path, inputs, capsys):
    args = arguments(path, inputs)
    if path == ("study", "run"):  # resuming the finished tiny study
        args = ["study", "run", str(inputs["root"] / "tiny.toml"), *args[2:]]
        from conftest import TINY

        (inputs["root"] / "tiny.toml").write_text(
            "\n".join(f"{k} = {json.dumps(v)}" for k, v in TINY.items()) + "\n")
    capsys.readouterr()
    code = cli.main([*args, "--json"])
    assert code == 0, capsys.readouterr().err
    data = strict(capsys.readouterr().out)
    if path in (("pack",), ("info",)):
        rows = data["packings"] if path == ("pack",) else data
        assert rows[0]["mu"] == "inf"  # a label, not a number


def test_a_non_finite_number_is_null(capsys):
    """What print_json does with each kind of value: NaN and infinities null, numpy scalars and
    arrays as numbers and lists, paths as strings."""
    from pathlib import Path

    from fricjam.cli.common import print_json

    print_json({"nan": float("nan"), "inf": np.inf, "x": np.float64(0.5), "n": np.int64(3),
                "a": np.array([1.0, np.nan]), "mu": "inf", "path": Path("a/b")})
    assert strict(capsys.readouterr().out) == {"nan": None, "inf": None, "x": 0.5, "n": 3,
                                               "a": [1.0, None], "mu": "inf", "path": "a/b"}
