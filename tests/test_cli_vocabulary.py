"""One CLI vocabulary: the loop options mean the same in every command, one output tail, `files` of one shape."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from singletrack.cli import main

LOOP_COMMANDS = [["spectrum"], ["frequency"], ["maneuver", "step"], ["chart"], ["basin"], ["phase"]]
LOOP_OPTIONS = ("--open-loop", "--closed-loop", "--gain", "--poles", "--delay")


def _run(args):
    return CliRunner().invoke(main, args, catch_exceptions=False)


@pytest.mark.parametrize("cmd", LOOP_COMMANDS, ids=lambda c: " ".join(c))
def test_every_loop_command_takes_the_same_loop_options(cmd):
    r = _run([*cmd, "--help"])
    assert r.exit_code == 0
    for opt in LOOP_OPTIONS:
        assert opt in r.output, f"{' '.join(cmd)} lacks {opt}"


@pytest.mark.parametrize("cmd", LOOP_COMMANDS, ids=lambda c: " ".join(c))
def test_two_loop_choices_are_refused_naming_both(cmd):
    r = _run([*cmd, "--open-loop", "--closed-loop"])
    assert r.exit_code == 2
    assert "--open-loop" in r.output and "--closed-loop" in r.output
    assert "Traceback" not in r.output


@pytest.mark.parametrize("cmd", [["spectrum"], ["chart"], ["phase"]], ids=lambda c: " ".join(c))
def test_closed_loop_without_a_controller_names_the_key(cmd, tmp_path):
    bare = tmp_path / "bare.toml"
    bare.write_text('[vehicle]\nvx = 20.0\nm = 1500.0\nIz = 2500.0\nl1 = 1.2\nl2 = 1.4\n'
                    '[tire]\nFz = 3500.0\nL = 0.1\nsigma0 = 300.0\nmu = 1.0\n')
    r = _run([*cmd, str(bare), "--closed-loop"])
    assert r.exit_code == 2, r.output
    assert "controller.gain" in r.output and "--closed-loop" in r.output


def test_delay_in_open_loop_is_refused_in_every_kind_of_command():
    for cmd in (["spectrum", "--open-loop"], ["phase"], ["chart"]):
        r = _run([*cmd, "--delay", "0.05"])
        assert r.exit_code == 2, (cmd, r.output)
        assert "--delay" in r.output


def test_files_is_a_name_to_path_mapping_in_every_command(tmp_path):
    outs = {
        "simulate": ["simulate", "--set", "simulation.t_end=0.05", "--out", str(tmp_path / "sim"), "--no-plot",
                     "--json"],
        "frequency": ["frequency", "--out", str(tmp_path / "fr"), "--json"],
        "spectrum": ["spectrum", "--out", str(tmp_path / "sp"), "--json"],
        "phase": ["phase", "--n", "2", "--t-end", "0.2", "--no-full", "--out", str(tmp_path / "ph"), "--json"],
    }
    for name, args in outs.items():
        r = _run(args)
        assert r.exit_code == 0, (name, r.output[-500:])
        files = json.loads(r.output)["files"]
        assert isinstance(files, dict) and files, name
        for key, path in files.items():
            assert path.endswith(key), (name, key, path)


def test_the_text_report_lists_what_was_written(tmp_path):
    r = _run(["frequency", "--out", str(tmp_path / "fr")])
    assert r.exit_code == 0
    assert f"wrote {tmp_path / 'fr' / 'bode.png'}" in r.output
    assert f"wrote {tmp_path / 'fr' / 'frequency.nc'}" in r.output


@pytest.mark.parametrize("args, option, key", [
    (["analyze", "--delta1", "5"], "--delta1", "input.delta1"),
    (["spectrum", "--delta1", "5"], "--delta1", "input.delta1"),
    (["frequency", "--delta2", "3"], "--delta2", "input.delta2"),
    (["equilibria", "--delta1", "5"], "--delta1", "input.delta1"),
    (["phase", "--delta1", "-10"], "--delta1", "input.delta1"),
    (["basin", "--closed-loop", "--saturation", "10"], "--saturation", "controller.saturation"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else None)
def test_an_angle_typed_in_degrees_exits_2_naming_the_option_the_key_and_the_slip(args, option, key):
    """Every angle option goes through the check of the config key it sets (``analyze --delta1 5``
    used to analyse an operating point 5 rad from straight ahead and exit 1)."""
    r = _run(args)
    assert r.exit_code == 2, r.output
    assert option in r.output and key in r.output and "degrees" in r.output
    assert "Traceback" not in r.output


def test_a_neutral_steer_car_is_neither_under_nor_oversteer_and_round_off_prints_as_zero():
    from singletrack.reduced import steering_tendency

    assert steering_tendency(1.0 + 1e-13) == "neutral steer"
    assert steering_tendency(0.97) == "understeer" and steering_tendency(1.03) == "oversteer"
    r = _run(["analyze", "--preset", "commonroad-bmw320i"])  # its index is 1 up to round-off
    assert r.exit_code == 0
    assert "(neutral steer)" in r.output and "(understeer)" not in r.output
    assert "e-4" not in r.output and "-0 " not in r.output    # no r* = 1.02634e-48, no "-0"
    d = json.loads(_run(["analyze", "--preset", "commonroad-bmw320i", "--json"]).output)
    assert d["steering_tendency"] == "neutral steer" and d["oversteer"] is False


def test_analyze_says_neutral_steer_for_an_index_of_one():
    """Seen from outside: ``analyze`` labelled the BMW's understeer index 1 "(understeer)"."""
    r = _run(["analyze", "--preset", "commonroad-bmw320i"])
    assert r.exit_code == 0
    assert "(neutral steer)" in r.output and "(understeer)" not in r.output


def test_equilibria_and_phase_print_round_off_as_zero_and_eigenvalues_without_plus_0j(tmp_path):
    """``equilibria`` printed "r* = -0 rad/s" for the zero equilibrium and "0.226787+0j" for a
    real eigenvalue; ``phase`` printed the same coordinates."""
    import re

    from singletrack.cli._shared import eigenvalues_text, state_value

    assert state_value(-0.0) == "0" and state_value(1.02634e-48) == "0" and state_value(-0.0712357) == "-0.0712357"
    assert eigenvalues_text([-1 + 2j, -1 - 2j, 0.5 + 0j]) == "0.5, -1 ± 2j"
    for args in (["equilibria", "--no-spectra"], ["phase", "--n", "2", "--t-end", "0.2", "--no-full",
                                                  "--out", str(tmp_path)]):
        r = _run(args)
        assert r.exit_code == 0, r.output
        assert "r* = 0 rad/s" in r.output and not re.search(r"= -0 |-0 rad|\+0j", r.output), r.output
