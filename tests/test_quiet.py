"""Quiet by default: MuJoCo's warning text reaches no terminal raw (issue 40).

A program that only imports towelsim sees none of it (the ``towelsim`` logger has a
``NullHandler``); the command line writes it to the run's log file, and says in its
summary how many tries raised which warning and where that file is. Help texts show no
reST markup.
"""

from __future__ import annotations

import argparse
import logging
import os
import subprocess
import sys
from pathlib import Path

import pytest

from towelsim import logs
from towelsim.cli import build_parser, command_words, main, plain_help
from towelsim.reporting.summary import console_lines
from towelsim.reporting.tally import warning_counts, warning_tries, warnings_line

INERTIA_TEXT = "Inertia matrix is too close to singular at DOF 7. Check model. Time = 0.1000."
FLEX_TEXT = "Flex stiffness is too ill-conditioned for the effective-metric block preconditioner"


def _python(code: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter, with no towelsim log settings inherited."""
    environ = {k: v for k, v in os.environ.items() if k not in (logs.FILE_ENV, logs.VERBOSE_ENV)}
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**environ, **env},
        timeout=120,
    )


def test_a_program_that_only_imports_towelsim_sees_no_mujoco_text(tmp_path):
    """Routed to ``towelsim.mujoco``, a warning (here a real one from a NaN state) reaches
    neither standard error nor a MUJOCO_LOG.TXT, when nothing configures logging."""
    code = (
        "import mujoco, towelsim.sim.scene\n"
        "from towelsim.sim import mujoco_log\n"
        f"mujoco_log._log({INERTIA_TEXT!r})\n"
        'model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/>'
        "<geom size='0.1'/></body></worldbody></mujoco>\")\n"
        "data = mujoco.MjData(model)\n"
        "data.qpos[0] = float('nan')\n"
        "mujoco.mj_step(model, data)\n"
        "assert data.warning[mujoco.mjtWarning.mjWARN_BADQPOS].number == 1\n"
        "print('done')\n"
    )
    result = _python(code, tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout == "done\n" and result.stderr == ""
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT, no log file


def test_a_program_that_configures_logging_still_receives_the_records(tmp_path):
    code = (
        "import logging, towelsim.sim.scene\n"
        "from towelsim.sim import mujoco_log\n"
        "logging.basicConfig(format='%(name)s|%(message)s')\n"
        f"mujoco_log._log({FLEX_TEXT!r})\n"
    )
    result = _python(code, tmp_path)
    assert result.returncode == 0 and result.stderr == f"towelsim.mujoco|{FLEX_TEXT}\n"


def test_a_worker_of_a_command_writes_to_the_commands_log(tmp_path):
    """A spawned worker finds the command's log file in its environment (set by
    ``logs.run_log``) when MuJoCo's warnings are routed, and writes nothing to stderr."""
    log = tmp_path / "run" / "towelsim.log"
    code = (
        "import towelsim.sim.scene\n"
        "from towelsim.sim import mujoco_log\n"
        f"mujoco_log._log({INERTIA_TEXT!r})\n"
    )
    result = _python(code, tmp_path, **{logs.FILE_ENV: str(log), logs.VERBOSE_ENV: "0"})
    assert result.returncode == 0 and result.stderr == ""
    assert INERTIA_TEXT in log.read_text()


@pytest.fixture
def no_log_env(monkeypatch):
    for name in (logs.FILE_ENV, logs.VERBOSE_ENV):
        monkeypatch.delenv(name, raising=False)


def _ours() -> list[logging.Handler]:
    return [
        h for h in logging.getLogger("towelsim").handlers if type(h).__module__ == logs.__name__
    ]


def test_the_run_log_takes_mujoco_text_off_stderr_and_into_the_out_folder(
    tmp_path, capsys, no_log_env
):
    out = tmp_path / "out" / "reproduce"
    path = logs.log_file(argparse.Namespace(out=out, log_file=None))
    assert path == out / "towelsim.log"
    with logs.run_log(path) as log:
        assert os.environ[logs.FILE_ENV] == str(path.absolute())  # for worker processes
        logging.getLogger("towelsim.mujoco").warning(INERTIA_TEXT)
        logging.getLogger("towelsim.mujoco").warning(FLEX_TEXT)
        logging.getLogger("towelsim.runs").info("a message for the user")
    assert log == path
    assert capsys.readouterr().err == "towelsim.runs: INFO: a message for the user\n"
    text = path.read_text()
    assert INERTIA_TEXT in text and FLEX_TEXT in text and "towelsim.mujoco WARNING" in text
    # afterwards: as before
    assert _ours() == [] and logs.FILE_ENV not in os.environ
    with logs.run_log(path):  # appended
        logging.getLogger("towelsim.mujoco").warning("again")
    assert path.read_text().startswith(text) and "again" in path.read_text()


def test_a_command_run_inside_another_gives_it_its_log_back(tmp_path, no_log_env):
    """``bench smoke`` runs ``towelsim reproduce`` through ``main``: two run logs nested."""
    outer, inner = tmp_path / "outer.log", tmp_path / "inner.log"
    mujoco_logger = logging.getLogger("towelsim.mujoco")
    with logs.run_log(outer):
        with logs.run_log(inner):
            assert os.environ[logs.FILE_ENV] == str(inner.absolute())
            mujoco_logger.warning("inside")
        assert os.environ[logs.FILE_ENV] == str(outer.absolute())
        mujoco_logger.warning("after")
    assert "inside" in inner.read_text() and "inside" not in outer.read_text()
    assert "after" in outer.read_text() and "after" not in inner.read_text()
    assert _ours() == [] and logs.FILE_ENV not in os.environ


def test_verbose_shows_mujoco_text_on_stderr_too(tmp_path, capsys, no_log_env):
    path = tmp_path / "towelsim.log"
    with logs.run_log(path, verbose=True):
        assert os.environ[logs.VERBOSE_ENV] == "1"
        logging.getLogger("towelsim.mujoco").warning(FLEX_TEXT)
    assert FLEX_TEXT in capsys.readouterr().err and FLEX_TEXT in path.read_text()


def test_a_run_without_records_makes_no_log_file(tmp_path, no_log_env):
    path = tmp_path / "out" / "towelsim.log"
    with logs.run_log(path):
        pass
    assert not (tmp_path / "out").exists() and logs.written_log(path) is None


def test_an_unwritable_log_is_said_once(tmp_path, capsys, no_log_env):
    (tmp_path / "file").write_text("")
    with logs.run_log(tmp_path / "file" / "towelsim.log"):  # its folder is a file
        for _ in range(3):
            logging.getLogger("towelsim.mujoco").warning(INERTIA_TEXT)
    err = capsys.readouterr().err
    assert err.count("towelsim: cannot write the log") == 1 and INERTIA_TEXT not in err


def test_where_the_log_goes(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    assert logs.state_log_file() == tmp_path / "state" / "towelsim" / "towelsim.log"
    monkeypatch.setenv("XDG_STATE_HOME", "relative/ignored")
    assert logs.state_log_file() == Path.home() / ".local" / "state" / "towelsim" / "towelsim.log"
    monkeypatch.delenv("XDG_STATE_HOME")
    assert logs.log_file(argparse.Namespace(log_file=None)) == logs.state_log_file()
    assert logs.log_file(argparse.Namespace(out=None, log_file=None)) == logs.state_log_file()
    chosen = argparse.Namespace(out=tmp_path, log_file=tmp_path / "mine.log")
    assert logs.log_file(chosen) == tmp_path / "mine.log"


def test_log_options_before_or_after_the_command(tmp_path):
    argv = ["-v", "--log-file", "a.log", "pack", str(tmp_path)]
    assert command_words(argv) == ["pack", str(tmp_path)]
    args = build_parser(argv).parse_args(argv)
    assert args.verbose and args.log_file == Path("a.log") and args.run_dirs == [tmp_path]
    argv = ["pack", str(tmp_path), "--log-file", "b.log"]
    args = build_parser(argv).parse_args(argv)
    assert not args.verbose and args.log_file == Path("b.log")
    argv = ["--log-file", "c.log", "pack", str(tmp_path)]
    assert build_parser(argv).parse_args(argv).log_file == Path("c.log")  # not reset


def test_main_leaves_logging_as_it_found_it(tmp_path, capsys, no_log_env):
    assert main(["pack", "--unpack", str(tmp_path), "--log-file", str(tmp_path / "x.log")]) == 0
    assert "0 files unpacked" in capsys.readouterr().out
    assert _ours() == [] and logs.FILE_ENV not in os.environ


def test_the_summary_line_counts_tries_per_warning_and_names_the_log():
    records = [
        {"mujoco_warnings": {"inertia": 40}},
        {"mujoco_warnings": {"inertia": 2, "bad_ctrl": 1}},
        {"mujoco_warnings": {"inertia": 1}},
        *[{"mujoco_warnings": {}}] * 17,
    ]
    counts = {**warning_counts(records), "tries_by_name": warning_tries(records)}
    assert warning_tries(records) == {"bad_ctrl": 1, "inertia": 3}
    log = Path("out/reproduce/towelsim.log")
    assert warnings_line(counts, log) == (
        "MuJoCo warnings: 3 of 20 tries raised them (bad_ctrl 1, inertia 3); "
        "their text is in out/reproduce/towelsim.log"
    )
    assert (
        warnings_line(counts)
        == "MuJoCo warnings: 3 of 20 tries raised them (bad_ctrl 1, inertia 3)"
    )
    quiet = [{"mujoco_warnings": {}}] * 20
    assert warnings_line(warning_counts(quiet)) == "MuJoCo warnings: none in 20 tries"
    assert warnings_line(warning_counts(quiet), log) == (
        "MuJoCo warnings: none in 20 tries; the run's log is out/reproduce/towelsim.log"
    )
    assert "not counted" in warnings_line(warning_counts([{}]))
    # the end of towelsim reproduce prints it last
    assert console_lines({"tables": [], "mujoco_warnings": counts}, log)[-1] == warnings_line(
        counts, log
    )


@pytest.mark.parametrize(
    ("rst", "plain"),
    [
        ("The ``towelsim`` command line.", "The towelsim command line."),
        (":func:`run_log` of :mod:`towelsim.logs`", "run_log of towelsim.logs"),
        (":class:`~towelsim.errors.ConfigError`", "ConfigError"),
        (":py:meth:`the scene <towelsim.sim.scene.TowelScene>`", "the scene"),
        ("**strong** and *Picking Towels*", "strong and Picking Towels"),
        ("2 * 3 * 4 and ``a*b*c`` and ``:func:`x```", "2 * 3 * 4 and a*b*c and :func:`x`"),
        ("Run it like this::\n\n    towelsim pick\n", "Run it like this:\n\n    towelsim pick\n"),
        ("Run it ::\n\n    towelsim pick\n", "Run it\n\n    towelsim pick\n"),
        ("text\n\n::\n\n    code\n", "text\n\n\n    code\n"),
        ("the `default role` and `a link <https://x.org>`_", "the default role and a link"),
        ("plain text, std::vector in C++", "plain text, std::vector in C++"),
    ],
)
def test_help_text_loses_its_rest_markup(rst, plain):
    assert plain_help(rst) == plain


def test_towelsim_help_shows_no_markup():
    text = build_parser([]).format_help()
    assert "The towelsim command line." in text and "``" not in text
