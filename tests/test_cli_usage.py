"""Usage mistakes, unexpected exceptions and the shared options, through ``gaittool.cli.main``."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest
from typer.testing import CliRunner

import gaittool.session
from gaittool.cli import COMMANDS, build_app, commands_to_build, main

PACKAGE = Path(__file__).resolve().parents[1] / "gaittool"


@pytest.mark.parametrize("argv, usage, error", [
    (["solve"], "Usage: gaittool solve [OPTIONS] {SESSION}", "Error: Missing argument 'SESSION'."),
    (["solve", "--bogus", "S"], "Usage: gaittool solve [OPTIONS] {SESSION}", "Error: No such option: --bogus"),
    (["reprt", "x"], "Usage: gaittool [OPTIONS] COMMAND [ARGS]...", "Error: No such command 'reprt'."),
    (["batch", "--jobs", "0", "ROOT"], "Usage: gaittool batch [OPTIONS] {ROOT}", "Error: Invalid value for '--jobs'"),
])
def test_usage_mistake_prints_usage_and_one_error_line_and_exits_2(argv, usage, error, capsys):
    assert main(argv) == 2
    cap = capsys.readouterr()
    text = cap.out + cap.err
    assert "Traceback" not in text and cap.out == ""
    lines = [line for line in cap.err.splitlines() if line]
    assert lines[0] == usage                       # typer >= 0.29 writes a required argument as {NAME}
    assert lines[-1].startswith(error) and sum(line.startswith("Error:") for line in lines) == 1
    assert len(lines) == 3                         # usage, "Try ... -h for help.", the error


def test_no_arguments_print_the_help_and_exit_2(capsys):
    """typer's convention (click >= 8.2's NoArgsIsHelpError): the help, exit 2 as for any usage mistake."""
    assert main([]) == 2
    text = capsys.readouterr()
    text = text.out + text.err
    assert text.startswith("Usage: gaittool [OPTIONS] COMMAND [ARGS]...") and "Traceback" not in text
    for command in ("report", "batch", "solve", "events", "export"):
        assert f"\n  {command} " in text


def test_help_and_version_exit_0(capsys):
    assert main(["solve", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--json" in out and "--quiet" in out and "--verbose" in out
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("gaittool ")


def test_unexpected_exception_is_one_sentence_with_the_debug_hint_and_exit_70(monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("float division by zero")

    import gaittool.pipeline  # noqa: F401  (imported first: it binds load_session at import, and must keep the real one)

    monkeypatch.setattr(gaittool.session, "load_session", broken)
    assert main(["solve", "somewhere"]) == 70
    cap = capsys.readouterr()
    assert cap.out == "" and "Traceback" not in cap.err
    assert cap.err.count("\n") == 1 and "ZeroDivisionError: float division by zero" in cap.err
    assert "--debug" in cap.err
    with pytest.raises(ZeroDivisionError):
        main(["--debug", "solve", "somewhere"])


def test_input_error_is_one_sentence_and_exit_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "nowhere")]) == 2
    cap = capsys.readouterr()
    assert cap.err == f"error: {tmp_path / 'nowhere'}: does not exist; give a session folder or its session.toml.\n"


def test_quiet_and_verbose_together_are_refused(tmp_path, capsys):
    assert main(["calibrate", str(tmp_path), "-q", "-v"]) == 2
    assert "--quiet and --verbose were both given" in capsys.readouterr().err


def test_every_command_takes_quiet_and_verbose(capsys):
    for command in (["calibrate"], ["solve"], ["events"], ["report"], ["batch"], ["export"], ["browse"],
                    ["simulate"], ["normative", "build"], ["normative", "import"]):
        assert main([*command, "--help"]) == 0
        out = capsys.readouterr().out
        assert "--quiet" in out and "--verbose" in out, command


def test_nothing_imports_click_directly():
    """typer >= 0.29 ships its own click (typer._click); a direct import breaks where click is not installed."""
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n == "click" or n.startswith("click.") for n in names), path


@pytest.mark.parametrize("args, built", [
    (["solve", "S", "--force"], ("solve",)),
    (["--debug", "report", "S"], ("report",)),
    (["normative", "build", "--help"], ("normative",)),
    (["solv", "S"], COMMANDS),              # a mistyped command: typer suggests from all of them
    (["--help"], COMMANDS), (["--version"], COMMANDS), ([], COMMANDS),
])
def test_a_command_line_builds_the_command_it_names_or_all(args, built):
    assert commands_to_build(args) == built


@pytest.mark.parametrize("args", [["solve", "--help"], ["solve"], ["solve", "--cutoff", "x", "S"],
                                  ["batch", "--jobs", "0", "R"], ["normative", "import", "--help"],
                                  ["simulate", "OUT", "--seed", "1.5"], ["export", "--help"]])
def test_a_command_built_alone_prints_what_it_prints_in_the_whole_app(args):
    """The help and usage mistakes of a command are the same whether its siblings are registered or not."""
    name = args[0]
    alone = CliRunner().invoke(build_app((name,)), args, prog_name="gaittool")
    whole = CliRunner().invoke(build_app(), args, prog_name="gaittool")
    assert (alone.exit_code, alone.output) == (whole.exit_code, whole.output)
    assert whole.exit_code in (0, 2) and whole.output.count("\n") >= 3
