"""The one way tests run the `shadelab` command: `python -m app ...` in a subprocess.

A hang is told by lack of progress, not by a wall-clock limit a busy machine can
exceed: the command (with every process it started) is killed when it has used no
CPU for `idle_s` seconds (blocked: a FIFO, a lock, a pipe nobody reads), or when it
has used more than `cpu_s` CPU seconds (spinning). CPU seconds do not grow with
the machine's load, so a test passes on a loaded 2-core machine as on a quiet one.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
IDLE_S = 30.0   # a command that uses no CPU for this long is blocked
CPU_S = 300.0   # CPU seconds before a command counts as spinning
_POLL_S = 0.25
_TICK = os.sysconf("SC_CLK_TCK")


class Hung(AssertionError):
    """The command made no progress (or spun past its CPU budget) and was killed."""


def cli_env(display: str | None = None, **extra: str) -> dict[str, str]:
    """This process's environment for the command: the checkout importable, no display
    unless `display` is given (the command must not open a window by accident)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(REPO)
    if display is not None:
        env["DISPLAY"] = display
    env.update(extra)
    return env


def command(*args: str) -> list[str]:
    """The argv of `shadelab ARGS` as the tests run it."""
    return [sys.executable, "-m", "app", *args]


def start(*args: str, cwd: Path, env: dict[str, str] | None = None, argv: list[str] | None = None,
          **popen) -> subprocess.Popen:
    """`shadelab ARGS` (or `argv`) started, in a session of its own (so its whole tree can
    be killed), stdout and stderr piped unless given."""
    popen.setdefault("stdout", subprocess.PIPE)
    popen.setdefault("stderr", subprocess.PIPE)
    env = {**(env or cli_env()), **getattr(popen.get("preexec_fn"), "child_env", {})}
    return subprocess.Popen(argv or command(*args), cwd=cwd, env=env, text=True,
                            start_new_session=True, **popen)


def shadelab(*args: str, cwd: Path, env: dict[str, str] | None = None, input: str | None = None,
             idle_s: float = IDLE_S, cpu_s: float = CPU_S, **popen) -> subprocess.CompletedProcess:
    """Run `shadelab ARGS` to its end; its exit code and output (raises Hung, see above)."""
    return run(command(*args), cwd, env, input, idle_s, cpu_s, **popen)


def python(code: str, *args: str, cwd: Path, env: dict[str, str] | None = None,
           idle_s: float = IDLE_S, cpu_s: float = CPU_S) -> subprocess.CompletedProcess:
    """Run `python -c CODE ARGS` (the package importable) as `shadelab` runs."""
    return run([sys.executable, "-c", code, *args], cwd, env, None, idle_s, cpu_s)


def run(argv: list[str], cwd: Path, env: dict[str, str] | None = None, input: str | None = None,
        idle_s: float = IDLE_S, cpu_s: float = CPU_S, **popen) -> subprocess.CompletedProcess:
    """Run any command to its end, watched as `shadelab` is."""
    if input is not None:
        popen["stdin"] = subprocess.PIPE
    proc = start(cwd=cwd, env=env, argv=argv, **popen)
    out, err = finish(proc, input, idle_s, cpu_s)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def finish(proc: subprocess.Popen, input: str | None = None, idle_s: float = IDLE_S,
           cpu_s: float = CPU_S) -> tuple[str | None, str | None]:
    """Wait for `proc` (and collect its output) while it makes progress; else kill it."""
    last_cpu, last_change = -1.0, time.monotonic()
    pending = input
    while True:
        try:
            return proc.communicate(pending, timeout=_POLL_S)
        except subprocess.TimeoutExpired:
            pending = None  # communicate keeps what it has sent and read
        used = tree_cpu_seconds(proc.pid)
        now = time.monotonic()
        if used != last_cpu:
            last_cpu, last_change = used, now
        if now - last_change > idle_s or used > cpu_s:
            kill_tree(proc)
            out, err = proc.communicate()
            why = (f"no CPU used for {idle_s:g} s" if used <= cpu_s
                   else f"over {cpu_s:g} CPU seconds")
            raise Hung(f"{' '.join(map(str, proc.args[1:]))[:300]}: killed, {why}\n"
                       f"stdout: {(out or '')[-2000:]}\nstderr: {(err or '')[-2000:]}")


def wait_until(proc: subprocess.Popen, condition, idle_s: float = IDLE_S,
               cpu_s: float = CPU_S) -> None:
    """Poll `condition()` while `proc` runs and makes progress (as `finish` judges it);
    return once it holds. Raises AssertionError if `proc` ends first, Hung if it stalls
    or spins with the condition still false."""
    last_cpu, last_change = -1.0, time.monotonic()
    while not condition():
        if proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"the command ended ({proc.returncode}) before the condition "
                                 f"held\nstdout: {(out or '')[-2000:]}\nstderr: {(err or '')[-2000:]}")
        used, now = tree_cpu_seconds(proc.pid), time.monotonic()
        if used != last_cpu:
            last_cpu, last_change = used, now
        if now - last_change > idle_s or used > cpu_s:
            kill_tree(proc)
            proc.communicate()
            raise Hung(f"{' '.join(map(str, proc.args[1:]))[:300]}: killed waiting for a condition")
        time.sleep(0.01)


def tree_cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system, every thread) of `pid` and its live descendants,
    plus what their finished children used."""
    children: dict[int, list[int]] = {}
    stats: dict[int, list[str]] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        stats[int(entry)] = fields
        children.setdefault(int(fields[1]), []).append(int(entry))
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        if p in stats:  # fields after the name: state ppid ... utime(11) stime(12) cutime cstime
            total += sum(int(x) for x in stats[p][11:15])
        todo += children.get(p, [])
    return total / _TICK


def kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL the command's whole session (it was started with a session of its own)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
