"""Hostile input on the command line: every output checked before the run and written on its
own, no traceback for any value, Ctrl-C everywhere, progress without a terminal."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from predik.cli import common, run
from predik.cli.main import main
from predik.simulation.log import RunLog

SHORT = ["--duration", "0.02"]


def invoke(*args: str) -> object:
    return CliRunner().invoke(main, list(args))


def unwritable(tmp_path: Path) -> list[str]:
    """Paths no process can write, root included: under /proc, and below a plain file."""
    blocker = tmp_path / "a-file"
    blocker.write_text("x", encoding="utf-8")
    return ["/proc/predik/out.json", str(blocker / "out.json")]


@pytest.mark.parametrize(
    ("command", "option"),
    [
        ("run", "--json"),
        ("run", "--log"),
        ("run", "--plots"),
        ("compare", "--out"),
        ("bench", "--json"),
    ],
)
def test_an_unwritable_output_is_refused_before_the_run(
    tmp_path: Path, command: str, option: str
) -> None:
    for path in unwritable(tmp_path):
        extra = SHORT if command != "bench" else ["--quick"]
        args = [command, "paper-planar4"] if command != "bench" else [command]
        result = invoke(*args, *extra, option, path)
        assert result.exit_code == 2, result.output
        assert f"{option} {path}: cannot write in" in result.output
        assert "Traceback" not in result.output
        assert "cycles" not in result.output  # nothing was simulated
        assert result.exception is None or isinstance(result.exception, SystemExit)


def test_an_output_that_is_the_scenario_or_another_output_is_refused(tmp_path: Path) -> None:
    scenario = tmp_path / "s.toml"
    scenario.write_text((Path("examples/scenarios/planar4_fast_circle.toml")).read_text())
    result = invoke("run", str(scenario), *SHORT, "--json", str(scenario))
    assert result.exit_code == 2
    assert "is the scenario file itself" in result.output
    assert scenario.read_text().startswith(
        Path("examples/scenarios/planar4_fast_circle.toml").read_text()[:20]
    )
    same = str(tmp_path / "x.out")
    result = invoke("run", "paper-planar4", *SHORT, "--json", same, "--log", same)
    assert result.exit_code == 2
    assert "--log and --json both write" in result.output
    plots = tmp_path / "plots"
    result = invoke(
        "run",
        "paper-planar4",
        *SHORT,
        "--plots",
        str(plots),
        "--json",
        str(plots / "velocities.png"),
    )
    assert result.exit_code == 2
    assert "both write" in result.output
    result = invoke("run", "paper-planar4", *SHORT, "--json", str(tmp_path))
    assert result.exit_code == 2
    assert "is a directory" in result.output  # click's own check of --json


def test_log_is_written_at_the_path_given_and_said_so(tmp_path: Path) -> None:
    target = tmp_path / "x.txt"
    result = invoke("run", "paper-planar4", *SHORT, "--log", str(target))
    assert result.exit_code == 0, result.output
    assert f"log written to {target}" in result.output
    assert not (tmp_path / "x.txt.npz").exists()
    log = RunLog.load(target)
    assert log.cycles_done == 20


def test_one_failing_output_loses_nothing_else(tmp_path: Path, monkeypatch) -> None:
    def broken(path, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run, "write_json", broken)
    result = invoke(
        "run", "paper-planar4", *SHORT,
        "--json", str(tmp_path / "m.json"),
        "--log", str(tmp_path / "run.npz"),
        "--plots", str(tmp_path / "plots"),
    )  # fmt: skip
    assert result.exit_code == 1
    assert "could not write the metrics" in result.output
    assert "No space left on device" in result.output
    assert (tmp_path / "run.npz").is_file()
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == sorted(
        ["positions.png", "velocities.png", "accelerations.png", "task_error.png", "arm.png"]
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "0", "-1", "abc", ""])
def test_a_duration_that_is_not_positive_and_finite_is_refused(value: str) -> None:
    result = invoke("run", "paper-planar4", "--duration", value)
    assert result.exit_code == 2, result.output
    assert "Invalid value for '--duration'" in result.output


@pytest.mark.parametrize("duration", ["1e9", "36000"])
def test_a_run_too_long_for_memory_is_refused_before_its_first_cycle(duration: str) -> None:
    start = time.monotonic()
    result = invoke("run", "paper-planar4", "--duration", duration)
    assert result.exit_code == 1
    assert "GiB for its log and metrics" in result.output
    assert "shorten the duration" in result.output
    assert time.monotonic() - start < 30  # refused, not run for hours


def test_the_memory_estimate_is_the_log_that_is_allocated() -> None:
    log = RunLog.allocate(1000, 7, 2, 1e-3)
    arrays = sum(np.asarray(getattr(log, name)).nbytes for name in log.__dataclass_fields__)
    assert abs(RunLog.nbytes_for(1000, 7, 2) - arrays) <= 64


def test_bench_refuses_a_core_that_does_not_exist() -> None:
    result = invoke("bench", "--quick", "--cpu", "4096")
    assert result.exit_code == 2
    assert "--cpu 4096: no such core" in result.output


def test_progress_without_a_terminal_prints_lines(capsys) -> None:
    lines = common.ProgressLines(interval=0.0)
    lines("run", 10, 100)
    lines("run", 10, 100)  # the same again: not repeated
    lines("run", 100, 100)
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("run: 10/100 cycles (10 %)")
    assert err[1].startswith("run: 100/100 cycles (100 %)")
    assert len(err) == 2
    result = CliRunner().invoke(main, ["run", "paper-planar4", *SHORT])
    assert "paper-planar4 · predictive k=2: 20/20 cycles (100 %)" in result.output


# Ctrl-C, in a real process: SIGINT as a terminal sends it ----------------------------------


def interrupt(args: list[str], after: float, cwd: Path) -> tuple[int, str, float]:
    """Run ``predik args``, send SIGINT after ``after`` seconds; (exit code, stderr, seconds
    from the signal to the exit)."""
    process = subprocess.Popen(
        [sys.executable, "-c", "from predik.cli.entry import main; main()", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        # A shell's background job ignores SIGINT, and children inherit that: restore it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    time.sleep(after)
    sent = time.monotonic()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    return process.returncode, err, time.monotonic() - sent


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
def test_ctrl_c_during_a_run_writes_what_it_has_and_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    code, err, _ = interrupt(
        ["run", "paper-planar4", "--duration", "60", "--json", str(out)], 4.0, tmp_path
    )
    assert code == 130, err
    assert "Traceback" not in err
    metrics = json.loads(out.read_text(encoding="utf-8"))
    assert metrics["interrupted"] is True
    assert 0 < metrics["cycles"] < 60_000


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
def test_ctrl_c_during_compare_stops_and_marks_what_is_incomplete(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    code, err, _ = interrupt(
        ["compare", "paper-planar4", "--duration", "60", "--out", str(out)], 4.0, tmp_path
    )
    assert code == 130, err
    assert "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert metrics[-1]["interrupted"] is True
    assert len(metrics) < 5  # the runs after the interrupted one were not made
    document = (out / "metrics.md").read_text(encoding="utf-8")
    assert document.startswith("Interrupted (Ctrl-C):")
    assert "not run:" in document


@pytest.mark.slow
@pytest.mark.skipif(os.name != "posix", reason="SIGINT delivery")
@pytest.mark.parametrize("after", [0.3, 0.8])
def test_ctrl_c_during_start_up_gives_no_traceback(tmp_path: Path, after: float) -> None:
    code, err, seconds = interrupt(["compare", "panda-circle", "--out", "x"], after, tmp_path)
    assert "Traceback" not in err
    assert code == 130, err
    # At 0.8 s a fast machine may already simulate: the figures of what is complete are drawn
    # before the exit (about 2 s for the Panda's), so the bound is loose.
    assert seconds < 10.0


# Ctrl-C inside an import: extension modules that import from C lose it -------------------------

# A meta-path finder that, when ``NAME`` is looked up, sends the process SIGINT as a terminal
# would; ``signal.raise_signal`` runs the handler there and then, inside the import.
_SIGINT_AT_IMPORT = """
import signal, sys
NAME = sys.argv.pop(1)
class SigintAt:
    def find_spec(self, name, path=None, target=None):
        if name == NAME:
            sys.stderr.write("SIGINT at " + name + "\\n")
            signal.raise_signal(signal.SIGINT)
        return None
sys.meta_path.insert(0, SigintAt())
"""


def test_the_shield_is_the_outermost_frame_of_the_import_under_way(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "predik_probe_module.py").write_text(
        "import sys\n"
        "from predik.cli.entry import shielding_frame\n"
        "SHIELD = shielding_frame(sys._getframe())\n",
        encoding="utf-8",
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "predik_probe_module", raising=False)
    import predik_probe_module  # type: ignore[import-not-found]

    from predik.cli.entry import shielding_frame

    shield = predik_probe_module.SHIELD
    assert shield is not None
    assert shield.f_code.co_filename == "<frozen importlib._bootstrap>"
    assert shield.f_back is sys._getframe()  # the frame of the import statement is this one
    assert shielding_frame(sys._getframe()) is None
    assert shielding_frame(None) is None


@pytest.mark.parametrize("handler", ["python", "predik"])
def test_a_ctrl_c_in_an_import_run_from_c_is_raised_once_the_import_is_over(handler: str) -> None:
    """CPython's ``_elementtree`` imports ``pyexpat`` from C while it initialises; a
    KeyboardInterrupt there makes ElementTree fall back to Python without a word. Python's own
    handler loses the Ctrl-C so (the control case); predik's defers it until the import is over
    (the import statement raises it, the module loaded with its C parser)."""
    script = _SIGINT_AT_IMPORT + (
        "from predik.cli.entry import interrupt_outside_shielded_code\n"
        f"if {handler == 'predik'}:\n"
        "    signal.signal(signal.SIGINT, interrupt_outside_shielded_code)\n"
        "try:\n"
        "    import xml.etree.ElementTree as ElementTree\n"
        "    import time\n"
        "    time.sleep(2.0)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted')\n"
        "accelerator = getattr(sys.modules.get('_elementtree'), 'XMLParser', None)\n"
        "parser = sys.modules['xml.etree.ElementTree'].XMLParser\n"
        "print('C parser:', parser is accelerator)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script, "pyexpat"], capture_output=True, text=True, timeout=60
    )
    assert "SIGINT at pyexpat" in done.stderr, done.stderr
    if handler == "python":
        assert done.stdout.split() == ["not", "interrupted", "C", "parser:", "False"]
    else:
        assert done.stdout.split() == ["interrupted", "C", "parser:", "True"], done.stderr


@pytest.mark.parametrize("handler", ["python", "predik"])
def test_a_ctrl_c_in_numbas_compiler_is_raised_once_the_compiler_returns(
    tmp_path: Path, handler: str
) -> None:
    """LLVM hands numba the machine code through a ctypes callback; a KeyboardInterrupt there
    cannot be raised, and with Python's handler it is lost: the compilation goes on, or fails
    later with "no compiled object yet" (the CLI's case with an empty cache; the control case
    here). predik's raises it as numba's compiler returns, and the kernel compiles and runs
    when it is called again."""
    pytest.importorskip("numba")
    (tmp_path / "kernel.py").write_text(
        "import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n",
        encoding="utf-8",
    )
    script = (
        "import signal, sys\n"
        "from predik.cli.entry import interrupt_outside_shielded_code\n"
        f"if {handler == 'predik'}:\n"
        "    signal.signal(signal.SIGINT, interrupt_outside_shielded_code)\n"
        "import kernel\n"
        "def sigint_in_the_callback(frame, event, arg):\n"
        "    if event == 'call' and frame.f_code.co_name == '_object_compiled_hook':\n"
        "        sys.settrace(None)\n"
        "        print('SIGINT in', frame.f_code.co_name, flush=True)\n"
        "        signal.raise_signal(signal.SIGINT)\n"
        "sys.settrace(sigint_in_the_callback)\n"
        "try:\n"
        "    kernel.twice(1.5)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted')\n"
        "except RuntimeError as error:\n"
        "    print('RuntimeError:', error)\n"
        "sys.settrace(None)\n"
        "print('again:', kernel.twice(1.5))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
        env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")},
    )
    lines = done.stdout.splitlines()
    assert lines[0] == "SIGINT in _object_compiled_hook", done.stderr
    if handler == "python":  # lost: the kernel compiles on, or numba fails later
        assert lines[1] == "not interrupted" or lines[1].startswith("RuntimeError: no compiled")
    else:
        assert lines[1:] == ["interrupted", "again: 3.0"], done.stderr


@pytest.mark.parametrize("hook", ["python", "predik"])
def test_a_ctrl_c_in_a_finaliser_is_raised_again(hook: str) -> None:
    """Python prints a KeyboardInterrupt raised in ``__del__`` and goes on (the control case);
    the command's unraisable hook delivers it again (into the sleep that follows)."""
    script = (
        "import signal, sys\n"
        "from predik.cli import entry\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)  # not a background job's\n"
        f"if {hook == 'predik'}:\n"
        "    sys.unraisablehook = entry._raise_unraisable_interrupts_again\n"
        "class Finaliser:\n"
        "    def __del__(self):\n"
        "        raise KeyboardInterrupt\n"
        "try:\n"
        "    Finaliser()\n"
        "    import time\n"
        "    time.sleep(2.0)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted')\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    if hook == "python":
        assert done.stdout == "not interrupted\n"
        assert "Exception ignored" in done.stderr
    else:
        assert done.stdout == "interrupted\n"
        assert done.stderr == ""


@pytest.mark.parametrize("presses", [1, 2])
def test_one_ctrl_c_waits_for_the_import_and_a_second_is_raised_at_once(
    tmp_path: Path, presses: int
) -> None:
    """A module that takes 3 s to import; Ctrl-C 0.3 s (and 0.6 s) into it. One is raised
    after the module's last line; a second breaks into it (an import that hangs)."""
    (tmp_path / "slow_module.py").write_text(
        "import time\nfor _ in range(30):\n    time.sleep(0.1)\nprint('module finished')\n",
        encoding="utf-8",
    )
    script = (
        "import os, signal, sys, threading, time\n"
        "from predik.cli.entry import interrupt_outside_shielded_code\n"
        "signal.signal(signal.SIGINT, interrupt_outside_shielded_code)\n"
        f"for after in [0.3, 0.6][:{presses}]:\n"
        "    threading.Timer(after, os.kill, (os.getpid(), signal.SIGINT)).start()\n"
        "try:\n"
        "    import slow_module\n"
        "    time.sleep(5.0)\n"
        "    print('not interrupted')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, cwd=tmp_path
    )
    expected = ["module finished", "interrupted"] if presses == 1 else ["interrupted"]
    assert done.stdout.splitlines() == expected, done.stderr


@pytest.mark.parametrize(
    ("module", "package"),
    [
        # numba's _helperlib prints the traceback and goes on (the CI failure of 2026-12-22)
        ("numba._devicearray", "numba"),
        # pybind11 turns it into an ImportError, which the mink baseline read as "not installed"
        ("mujoco._structs", "mujoco"),
    ],
)
def test_ctrl_c_in_an_extension_modules_import_exits_130(
    tmp_path: Path, module: str, package: str
) -> None:
    pytest.importorskip(package)
    pytest.importorskip("pinocchio")
    script = _SIGINT_AT_IMPORT + "from predik.cli.entry import main\nmain()\n"
    command = ["compare", "panda-circle", "--duration", "0.05", "--out", str(tmp_path / "out")]
    done = subprocess.run(
        [sys.executable, "-c", script, module, *command],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert f"SIGINT at {module}" in done.stderr, f"{module} was not imported: {done.stderr}"
    assert "Traceback" not in done.stderr
    assert "not installed" not in done.stderr
    assert done.returncode == 130, done.stderr


def test_a_ctrl_c_while_click_parses_the_command_line_exits_130(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """click itself would print "Aborted!" and exit with 1."""

    def interrupted(*_: object, **__: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(type(main), "parse_args", interrupted)
    result = CliRunner().invoke(main, ["run", "paper-planar4"])
    assert result.exit_code == 130
    assert "predik: interrupted" in result.output
    assert "Aborted!" not in result.output


def test_the_group_keeps_clicks_exit_codes() -> None:
    assert CliRunner().invoke(main, ["--version"]).exit_code == 0
    assert CliRunner().invoke(main, ["--help"]).exit_code == 0
    unknown = CliRunner().invoke(main, ["no-such-command"])
    assert unknown.exit_code == 2
    assert "No such command" in unknown.output
    assert CliRunner().invoke(main, ["run", "paper-planar4", "--duration", "x"]).exit_code == 2
