"""The rig emulator: the rig's I/O server (C, ``fmus/build/rig_server``) with the plant FMU as its driver.

::

    python -m hardware.emulator --port 50000 [--loss 0.1] [--delay-ms 2] [--jitter-ms 0.5] [--dropout 0.01]
                                [--kill-after-s 5] [--scenario scenarios/turkseven_smc.toml] [--set line_length=5]

serves the rig protocol on 127.0.0.1:PORT until Ctrl-C, prints its sessions, watchdog trips and counters, and
a final report. The same server runs on a real rig with a DAQ driver (``PROTOCOL.md``); here the driver
advances the plant FMU one period per command, in the order of the command sequence numbers, so that at 0 %
loss the emulated loop reproduces the simulated one exactly (``--sampling end``, the default) and a lost command
holds the valve for its period. Python cannot hold 1 kHz reliably; the server is C, Python only starts it and
reads its report (JSON lines on its stdout).

:class:`Emulator` does the same for tests and benches::

    with Emulator(parameters={"line_length": 10.0}, loss=0.1) as emu:
        ...  # connect to emu.port
    emu.report  # the final counters

Any contract with a rig adapter: ``--plant robot2dof`` serves the 2-DOF robot's channels with its FMU
(``fmus/build/robot2dof.fmu``) as the driver. The driver writes only the command channels; the FMU's other inputs,
the robot's disturbance inputs ``F_ex`` and ``F_ey``, stay at their start value 0 N. That is the emulated rig's own
load: none (a rig's load is the physical world's; the master sends none, ``cosim/loop.py``).
"""
from __future__ import annotations

import argparse
import collections
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
import tomllib
from pathlib import Path
from typing import Any, Mapping

import fmpy

from cosim.binary_check import BinaryError, check_shared_library, probe_load
from cosim.contracts import load_contract

from .contract import REPO, rig_channels

__all__ = ["SERVER", "Emulator", "EmulatorError", "default_fmu", "server_arguments"]

SERVER = REPO / "fmus" / "build" / "rig_server"
LOADING = "rig_server: fmu driver: loading "
"""The server's stderr line before it dlopens the plant binary (driver_fmu.c): its last one if the binary kills it."""


def default_fmu(plant: str) -> Path:
    """The plant FMU that emulates the rig of the contract ``plant``: ``fmus/build/<plant>.fmu``."""
    return REPO / "fmus" / "build" / f"{plant}.fmu"


class EmulatorError(RuntimeError):
    """The server could not start, or it stopped unexpectedly (the message has its last stderr lines).

    ``started`` is False when the server never reported ready: nothing ran (the command line's exit status 2)."""

    def __init__(self, message: str, started: bool = True):
        super().__init__(message)
        self.started = started


def plant_binary(unzipdir: str | os.PathLike, md=None) -> Path:
    """The Co-Simulation shared library of an extracted plant FMU (the one the server's driver dlopens)."""
    md = fmpy.read_model_description(str(unzipdir)) if md is None else md
    if md.coSimulation is None:
        raise ValueError(f"the plant FMU {md.modelName} has no Co-Simulation interface")
    return Path(unzipdir) / "binaries" / "linux64" / (md.coSimulation.modelIdentifier + ".so")


def server_arguments(unzipdir: str | os.PathLike, plant: str = "actuator",
                     parameters: Mapping[str, float | int] | None = None, *, sampling: str = "end",
                     clock: str = "sequence") -> list[str]:
    """The rig_server options that make an extracted plant FMU the driver of the contract ``plant``'s channels.

    Raises:
        ValueError: a contract channel or a parameter the FMU does not have (named), a parameter of a type the
            driver cannot set. Parameter aliases (cosim.aliases) are expanded as for the simulated plant.
    """
    md = fmpy.read_model_description(str(unzipdir))
    binary = plant_binary(unzipdir, md)
    variables = {v.name: v for v in md.modelVariables}
    ch = rig_channels(plant)

    def vr(name: str, causality: str) -> str:
        v = variables.get(name)
        if v is None or v.causality != causality or v.type != "Real":
            raise ValueError(f"the plant FMU {md.modelName} has no Real {causality} {name!r}, which the "
                             f"{plant} contract's rig channels need")
        return str(v.valueReference)

    options = [f"binary={binary}",
               f"guid={md.guid}", f"sampling={sampling}", f"clock={clock}",
               "command_vr=" + ",".join(vr(n, "input") for n in ch.command),
               "measure_vr=" + ",".join(vr(n, "output") for n in ch.measure)]
    resources = Path(unzipdir) / "resources"
    if resources.is_dir():
        options.append(f"resources={resources.as_uri()}")
    for name, value in load_contract(plant).expand_parameters(parameters or {}).items():  # line_length: both lines
        v = variables.get(name)
        if v is None or v.causality != "parameter":
            raise ValueError(f"the plant FMU {md.modelName} has no parameter {name!r}")
        if v.type == "Real":
            options.append(f"real={v.valueReference}:{float(value)!r}")
        elif v.type == "Integer":
            options.append(f"integer={v.valueReference}:{int(value)}")
        else:
            raise ValueError(f"plant parameter {name!r} is {v.type}; the emulator sets Real and Integer parameters")
    args = ["--command", ",".join(ch.command), "--measure", ",".join(ch.measure)]
    for o in options:
        args += ["--driver-option", o]
    return args


class Emulator:
    """The rig server with the plant FMU behind it, as a child process (a context manager).

    Args:
        port: UDP port on 127.0.0.1 (0: a free one; read :attr:`port` after :meth:`start`).
        fmu: the plant FMU (default: the contract's, :func:`default_fmu`); its inputs other than the command
            channels (the robot's disturbance inputs) keep their start values.
        plant: the contract whose channels are served.
        parameters: plant FMU parameters (the emulated rig's physics).
        loss: probability of dropping each arriving frame and each reply (or ``loss_in`` / ``loss_out``).
        delay_ms, jitter_ms: each reply is delayed by delay plus a uniform [0, jitter] (ms).
        dropout: probability per channel and sample that a sensor reads nothing.
        kill_after_commands, kill_after_s: the server kills itself (SIGKILL) after that many commands or
            seconds after the first command.
        watchdog_periods: periods without a command before the server applies the safe command.
        sampling: ``"end"`` (the outputs after the command's period, as the simulated FMU) or ``"arrival"``
            (sampled when the command arrives, as a DAQ: one period older).
        clock: ``"sequence"`` (the plant follows the command sequence numbers) or ``"wall"`` (the periods
            elapsed on the server's clock).
        seed: seed of the fault stream.
    """

    def __init__(self, port: int = 0, fmu: str | os.PathLike | None = None, plant: str = "actuator",
                 parameters: Mapping[str, float | int] | None = None, *, loss: float = 0.0,
                 loss_in: float | None = None, loss_out: float | None = None, delay_ms: float = 0.0,
                 jitter_ms: float = 0.0, dropout: float = 0.0, kill_after_commands: int | None = None,
                 kill_after_s: float | None = None, watchdog_periods: int = 10, sampling: str = "end",
                 clock: str = "sequence", seed: int = 1, server: str | os.PathLike = SERVER):
        fmu = default_fmu(plant) if fmu is None else fmu
        if not Path(server).exists():
            raise FileNotFoundError(f"{server} is missing: build it with `make hardware`")
        if not Path(fmu).exists():
            raise FileNotFoundError(f"the plant FMU {fmu} is missing: build it with `make fmus`")
        self._unzipdir = fmpy.extract(str(fmu))
        try:
            self.fmu = Path(fmu)
            self.binary = plant_binary(self._unzipdir).relative_to(self._unzipdir)  # as in the FMU's zip
            try:  # the server would die of SIGBUS (truncated) or in dlopen (corrupt) without a word
                check_shared_library(Path(self._unzipdir) / self.binary)
                probe_load(Path(self._unzipdir) / self.binary)
            except BinaryError as e:
                raise ValueError(f"the plant FMU {fmu}: {self.binary} {e} (rebuild or replace the FMU)") from None
            self.args = [str(server), "--port", str(port), "--watchdog-periods", str(watchdog_periods),
                         "--seed", str(seed), "--loss-in", repr(loss if loss_in is None else loss_in),
                         "--loss-out", repr(loss if loss_out is None else loss_out), "--delay-ms", repr(delay_ms),
                         "--jitter-ms", repr(jitter_ms), "--dropout", repr(dropout), "--rig-name", "emulator"]
            if kill_after_commands is not None:  # 0 or < 0: refused by the server
                self.args += ["--kill-after-commands", str(kill_after_commands)]
            if kill_after_s is not None:
                self.args += ["--kill-after-s", repr(kill_after_s)]
            self.args += server_arguments(self._unzipdir, plant, parameters, sampling=sampling, clock=clock)
        except BaseException:
            shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise
        self.watchdog_periods = watchdog_periods
        self.process: subprocess.Popen | None = None
        self.events: list[dict[str, Any]] = []
        self.stderr: collections.deque[str] = collections.deque(maxlen=50)
        self.report: dict[str, Any] | None = None
        self._changed = threading.Condition()
        self._threads: list[threading.Thread] = []
        self._started_at = self._ended_at = None  # time.monotonic() of the start and of the server's exit

    # -- process -----------------------------------------------------------------
    def start(self, timeout: float = 10.0) -> "Emulator":
        """Start the server and wait until it listens."""
        self._started_at = time.monotonic()
        self.process = subprocess.Popen(self.args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                        bufsize=1)
        self._threads = [threading.Thread(target=self._read_events, daemon=True),
                         threading.Thread(target=self._read_stderr, daemon=True)]
        for t in self._threads:
            t.start()
        ready = self.wait_event("ready", timeout)
        self.port = int(ready["port"])
        self.contract_hash = int(ready["contract_hash"], 16)
        return self

    def _read_events(self) -> None:
        for line in self.process.stdout:
            try:
                event = json.loads(line)
            except json.JSONDecodeError:
                event = {"event": "text", "text": line.rstrip()}
            with self._changed:
                self.events.append(event)
                self._changed.notify_all()
        with self._changed:  # end of its stdout: the server has exited
            self._ended_at = time.monotonic()
            self._changed.notify_all()

    def _read_stderr(self) -> None:
        for line in self.process.stderr:
            self.stderr.append(line.rstrip())

    def _how_it_ended(self) -> str | None:
        """How the server ended ("exited with status 2 0.01 s after it was started"), None while it runs. Reads
        its stderr to the end first: the message a server exits with is never lost to the reader thread."""
        code = self.process.poll() if self.process else None
        if code is None:
            return None
        self._threads[1].join(5.0)  # its stderr is closed at exit: the reader reaches the end at once
        if code < 0:
            name = signal.Signals(-code).name if -code in signal.valid_signals() else "?"
            how = f"was killed by signal {-code} ({name})"
        else:
            how = f"exited with status {code}"
        ended = self._ended_at if self._ended_at is not None else time.monotonic()
        return f"{how}, {ended - self._started_at:.2f} s after it was started"

    def _failure(self, what: str, started: bool = True) -> EmulatorError:
        """EmulatorError: ``what``, how the server ended if it has, and its stderr."""
        how = self._how_it_ended()
        own = [line for line in self.stderr if line.startswith("rig_server: ")]
        if not started and how and own and own[-1].startswith(LOADING):  # it died in dlopen: nothing after it
            what = (f"the plant FMU {self.fmu}: loading its binary {self.binary} killed the server: the binary is "
                    f"corrupt (rebuild or replace the FMU)")
        status = f"; the server {how}" if how else ""
        tail = "\n  ".join(self.stderr)
        return EmulatorError(f"rig emulator: {what}{status}" + (f"; its stderr:\n  {tail}" if tail else ""), started)

    def wait_event(self, name: str, timeout: float, after: int = 0) -> dict[str, Any]:
        """The first event ``name`` at index >= ``after`` in :attr:`events`, waiting up to ``timeout`` s."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                for e in self.events[after:]:
                    if e.get("event") == name:
                        return e
                started = any(e.get("event") == "ready" for e in self.events)
                if not self._threads[0].is_alive():  # its stdout has ended: the server has exited
                    try:
                        self.process.wait(5.0)
                    except subprocess.TimeoutExpired:
                        pass
                    raise self._failure(f"no {name!r} report", started)
                left = deadline - time.monotonic()
                if left <= 0:
                    raise self._failure(f"no {name!r} report within {timeout:g} s; the server is still running",
                                        started)
                self._changed.wait(min(left, 0.1))

    def counters(self, timeout: float = 5.0) -> dict[str, Any]:
        """The server's counters now (it reports them on SIGUSR1)."""
        n = len(self.events)
        self.process.send_signal(signal.SIGUSR1)
        return self.wait_event("counters", timeout, after=n)

    @property
    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout: float = 10.0) -> dict[str, Any] | None:
        """SIGTERM (the server applies the safe command and reports), wait; the final counters, or None if it
        had died already."""
        if self.process is None:
            return self.report
        if self.alive:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
                raise self._failure(f"did not stop within {timeout:g} s of SIGTERM") from None
        for t in self._threads:
            t.join(timeout)
        stopped = [e for e in self.events if e.get("event") == "stopped"]
        self.report = stopped[-1] if stopped else None
        return self.report

    def kill(self) -> None:
        """SIGKILL: the server dies without a word, like a rig PC losing power."""
        if self.alive:
            self.process.kill()
            self.process.wait()

    def close(self) -> None:
        try:
            self.stop()
        finally:
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self) -> "Emulator":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


# ---------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------

def _probability(text: str) -> float:
    v = float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {text}")
    return v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"got {text}; expected a finite number >= 0")
    return v


def _parameters(scenario: str | None, sets: list[str]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    if scenario:
        with open(scenario, "rb") as f:
            params.update(tomllib.load(f).get("plant", {}).get("parameters", {}))
    for item in sets:
        name, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"error: --set {item!r}: expected NAME=VALUE")
        params[name.strip()] = tomllib.loads(f"v = {value}")["v"]
    return params


def _describe(e: dict[str, Any]) -> str | None:
    kind = e.get("event")
    if kind == "session":
        return (f"session {e['session']} from {e['peer']}: period {e['period_ns'] / 1e6:g} ms, "
                f"safe command {e['safe_command']}")
    if kind == "session_end":
        return f"session {e['session']} ended ({e['reason']}): {e['message']}"
    if kind == "watchdog":
        return (f"WATCHDOG: no command for {e['quiet_ns'] / 1e6:.3f} ms (limit {e['periods']} periods of "
                f"{e['period_ns'] / 1e6:g} ms): safe command {e['safe_command']} applied")
    if kind == "reject":
        return f"refused a session from {e['peer']} ({e['reason']}): {e['message']}"
    if kind == "safe_failed":
        return f"SAFE COMMAND FAILED: {e['message']}"
    return None


COUNTER_LABELS = (("commands", "commands served"), ("commands_lost", "commands lost before the rig (sequence gaps)"),
                  ("dropped_commands", "  of which dropped by --loss"), ("dropped_replies", "replies dropped by --loss"),
                  ("delayed", "replies delayed"), ("stale", "stale commands ignored"),
                  ("rejected_session", "frames of another session or rig ignored"),
                  ("rejected_format", "frames failing the checksum or format"), ("dropouts", "sensor dropouts"),
                  ("watchdog_trips", "watchdog trips"), ("sessions", "sessions"), ("busy", "sessions refused busy"),
                  ("cycle_max_ns", "slowest I/O cycle (ns)"), ("timer_late_max_ns", "largest timer lateness (ns)"))


def format_counters(c: Mapping[str, Any]) -> str:
    """The server's counters as aligned lines."""
    return "\n".join(f"  {label:45s} {c.get(key, 0)}" for key, label in COUNTER_LABELS)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hardware.emulator", description=__doc__.split("\n\n")[0])
    p.add_argument("--port", type=int, required=True, help="UDP port on 127.0.0.1 (0: any free one)")
    p.add_argument("--fmu", help="the plant FMU (default: fmus/build/PLANT.fmu)")
    p.add_argument("--plant", default="actuator", help="the contract (fmus/contracts/PLANT.csv)")
    p.add_argument("--scenario", help="take the plant parameters from this scenario's [plant.parameters]")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a plant parameter")
    p.add_argument("--loss", type=_probability, default=0.0, help="drop each frame, both ways, with this probability")
    p.add_argument("--loss-in", type=_probability, help="drop arriving frames with this probability")
    p.add_argument("--loss-out", type=_probability, help="drop replies with this probability")
    p.add_argument("--delay-ms", type=_non_negative, default=0.0, help="delay every reply (ms)")
    p.add_argument("--jitter-ms", type=_non_negative, default=0.0, help="plus a uniform random delay up to this (ms)")
    p.add_argument("--dropout", type=_probability, default=0.0, help="sensor dropout probability per channel and sample")
    p.add_argument("--kill-after-s", type=_non_negative, help="die (SIGKILL) this long after the first command")
    p.add_argument("--kill-after-commands", type=int, help="die (SIGKILL) after this many commands")
    p.add_argument("--watchdog-periods", type=int, default=10, help="safe command after this many silent periods")
    p.add_argument("--sampling", choices=("end", "arrival"), default="end",
                   help="end: outputs after the command's period (as the simulated FMU); arrival: as a DAQ")
    p.add_argument("--clock", choices=("sequence", "wall"), default="sequence",
                   help="the plant follows the command sequence numbers, or the server's clock")
    p.add_argument("--seed", type=int, default=1, help="seed of the fault stream")
    p.add_argument("--report-s", type=_non_negative, default=0.0,
                   help="print the counters every this many seconds (0: only at the end)")
    a = p.parse_args(argv)
    try:
        emu = Emulator(a.port, a.fmu, a.plant, _parameters(a.scenario, a.set), loss=a.loss, loss_in=a.loss_in,
                       loss_out=a.loss_out, delay_ms=a.delay_ms, jitter_ms=a.jitter_ms, dropout=a.dropout,
                       kill_after_commands=a.kill_after_commands, kill_after_s=a.kill_after_s,
                       watchdog_periods=a.watchdog_periods, sampling=a.sampling, clock=a.clock, seed=a.seed)
    except (ValueError, FileNotFoundError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    try:
        emu.start()
        print(f"rig emulator on 127.0.0.1:{emu.port} (contract {a.plant}, hash 0x{emu.contract_hash:08x}); "
              f"Ctrl-C stops it", file=sys.stderr)
        shown, last_report = 0, time.monotonic()
        while not stop.is_set() and emu.alive:
            stop.wait(0.1)
            for e in emu.events[shown:]:
                text = _describe(e)
                if text:
                    print(text, file=sys.stderr)
            shown = len(emu.events)
            if a.report_s > 0 and time.monotonic() - last_report >= a.report_s:
                last_report = time.monotonic()
                print(format_counters(emu.counters()), file=sys.stderr)
        died = not emu.alive
        report = emu.stop()
        for e in emu.events[shown:]:
            text = _describe(e)
            if text:
                print(text, file=sys.stderr)
        if died:
            print(str(emu._failure("the server stopped while serving")), file=sys.stderr)
            return 1
        print("final counters:\n" + format_counters(report or {}), file=sys.stderr)
        return 0
    except EmulatorError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1 if e.started else 2  # 2: refused before anything ran (bad arguments, plant, FMU)
    finally:
        emu.kill()
        emu.close()


if __name__ == "__main__":
    sys.exit(main())
